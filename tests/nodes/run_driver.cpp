// finhil_run_driver — a minimal, test-only stand-in for the bench (docs/nodes.md "Tests"): publishes one
// plan, ARMs, STARTs, collects RunResult / TruthBatch / TelemetryBatch / Design / NodeStatus and prints a
// JSON summary. Optionally compares the truth with the in-process closed loop (--compare-in-process).
//
// Exit code: 0 when the run outcome equals --expect (default completed) and every check passed, 1 otherwise,
// 2 on bad arguments / infrastructure errors.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>

#include <unistd.h>
#include <vector>

#include <CLI/CLI.hpp>

#include <finhil/sim/closed_loop.hpp>
#include <finhil/controller/controller.hpp>
#include <finhil/controller/reference.hpp>
#include <finhil/dds/dds.hpp>
#include <finhil/dds/node_host.hpp>
#include <finhil/dds/reference_def.hpp>
#include <finhil/hil_io/bus.hpp>
#include <finhil/hil_io/candump_log.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/hil_io/rt/clock.hpp>
#include <finhil/plant/plant_card.hpp>

namespace dds = finhil::dds;
namespace msg = finhil::msg;
namespace ctl = finhil::controller;

namespace {

std::int64_t now_rt() { return finhil::hil_io::rt::realtime_ns(); }

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    o += c;
  }
  return o + "\"";
}

/// FNV-1a over the raw bytes of every double/bool of the truth series (tick order).
struct Fnv {
  std::uint64_t h = 1469598103934665603ULL;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ULL;
    }
  }
  void add(double v) { add(&v, sizeof v); }
};

double quantised(double u_c);

/// The in-process loop with what the wire imposes on the controller: Amp_Uc's 1 mV quantum (encoded and
/// decoded by the same codec) and the tick time base t_k = k·T of the node (the loop uses s·dt).
class WireController final : public ctl::Controller {
 public:
  WireController(std::unique_ptr<ctl::Controller> inner, const ctl::ReferenceGenerator& ref)
      : ctl::Controller(inner->design()), inner_(std::move(inner)), ref_(ref) {}
  ctl::Command update(const ctl::Measurement& m, const ctl::RefSample&) noexcept override {
    const double t = static_cast<double>(k_++) * inner_->control_period();
    ctl::Measurement mm = m;
    mm.t = t;
    ctl::Command c = inner_->update(mm, ref_.motor(t));
    c.u_c = quantised(c.u_c);
    return c;
  }
  void reset(double theta_m0, double omega_m0) noexcept override {
    k_ = 0;
    inner_->reset(theta_m0, omega_m0);
  }

 private:
  std::unique_ptr<ctl::Controller> inner_;
  const ctl::ReferenceGenerator& ref_;
  std::uint64_t k_ = 0;
};

/// u_c as the amplifier frame carries it (the codec's 1 mV quantum).
double quantised(double u_c) {
  finhil::hil_io::AmplifierCommand a, back;
  a.u_c_V = u_c;
  finhil::hil_io::CanFrame f;
  (void)finhil::hil_io::encode(a, f);
  (void)finhil::hil_io::decode(f, back);
  return back.u_c_V;
}

struct DriverOptions {
  std::string run_id = "run-" + std::to_string(now_rt());
  std::string controller = "robust_full_state";
  std::vector<std::string> params, overrides;
  std::string card = "config/plant/reference_fin.yaml";
  std::string mode = "lockstep";
  std::string axis = "motor";
  double duration = 2.0, period = 1e-3, start_delay = 0.5, timeout = 30.0, watchdog = 0.0, arm_delay = 0.0;
  std::uint64_t seed = 1;
  std::string can_uri = "udp://239.74.163.2:43190?iface=127.0.0.1";
  std::string expect = "completed";
  std::string expect_reason;
  std::string plant_name = "plant", controller_name = "controller";
  std::string truth_csv, candump;
  bool compare = false, no_wait_nodes = false, plan_only = false;
  std::string raw_card_text;
  int domain = -1;
  std::string partition, profile;
};

void add_options(CLI::App& app, DriverOptions& o) {
  app.add_option("--run-id", o.run_id);
  app.add_option("--controller", o.controller);
  app.add_option("--param", o.params, "controller design parameter k=v");
  app.add_option("--set", o.overrides, "plant override k=v (the plant's truth, not the design model)");
  app.add_option("--card", o.card);
  app.add_option("--card-text", o.raw_card_text, "plant card YAML text (instead of --card)");
  app.add_option("--mode", o.mode)->check(CLI::IsMember({"lockstep", "realtime"}));
  app.add_option("--axis", o.axis)->check(CLI::IsMember({"motor", "fin"}));
  app.add_option("--duration", o.duration);
  app.add_option("--period", o.period);
  app.add_option("--seed", o.seed);
  app.add_option("--watchdog-s", o.watchdog);
  app.add_option("--start-delay", o.start_delay, "real time: START at now + this [s]");
  app.add_option("--arm-delay", o.arm_delay, "wait this long between plan and ARM [s] (late-joiner test)");
  app.add_option("--can", o.can_uri);
  app.add_option("--timeout", o.timeout);
  app.add_option("--expect", o.expect)->check(CLI::IsMember({"completed", "error", "aborted", "rejected"}));
  app.add_option("--expect-reason", o.expect_reason, "substring every non-completed node result must contain");
  app.add_option("--plant-name", o.plant_name);
  app.add_option("--controller-name", o.controller_name);
  app.add_option("--truth-csv", o.truth_csv);
  app.add_option("--candump", o.candump, "record the run's CAN bus (passive listener, node 3) to this candump log");
  app.add_flag("--compare-in-process", o.compare);
  app.add_flag("--no-wait-nodes", o.no_wait_nodes, "publish without waiting for the nodes' status first");
  app.add_flag("--plan-only", o.plan_only, "publish the plan and exit after --arm-delay (late-joiner setup)");
  app.add_option("--domain", o.domain);
  app.add_option("--partition", o.partition);
  app.add_option("--dds-profile", o.profile);
}

std::vector<msg::KeyValue> key_values(const std::vector<std::string>& items) {
  std::vector<msg::KeyValue> out;
  for (const auto& s : items) {
    const auto eq = s.find('=');
    msg::KeyValue kv;
    kv.key(s.substr(0, eq));
    kv.value(eq == std::string::npos ? "" : s.substr(eq + 1));
    out.push_back(kv);
  }
  return out;
}

dds::ParticipantOptions participant_options(const DriverOptions& o) {
  dds::ParticipantOptions po;
  po.domain_id = o.domain;
  po.partition = o.partition;
  po.profile_file = o.profile;
  po.name = "finhil_run_driver";
  return po;
}

template <class M>
std::size_t count_samples(const M& m) {
  std::size_t n = 0;
  for (const auto& [i, v] : m) n += v.size();
  return n;
}

// One run as the bench would drive it: the DDS readers and writers (constructed with the driver, their hooks
// filling the state under mu_), then plan → ARM → START → collect → outcome → JSON summary.
class Driver {
 public:
  explicit Driver(const DriverOptions& o)
      : o_(o), card_text_(o.raw_card_text.empty() ? read_file(o.card) : o.raw_card_text), dp_(participant_options(o)),
        status_reader_(dp_, status_hooks()), result_reader_(dp_, result_hooks()), truth_reader_(dp_, truth_hooks()),
        telem_reader_(dp_, telemetry_hooks()), design_reader_(dp_, design_hooks()), plan_writer_(dp_),
        control_writer_(dp_), silence_watch_([this] { watch_silence(); }),
        deadline_(std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(o.timeout))),
        N_(static_cast<std::uint64_t>(std::llround(o.duration / o.period))) {}

  ~Driver() {
    watch_stop_.store(true);
    silence_watch_.join();
  }

  int run() {
    if (!o_.no_wait_nodes && !wait_nodes()) return 2;
    publish_plan();
    if (!plan_writer_.write(plan_)) {
      std::fprintf(stderr, "driver: plan write refused\n");
      return 2;
    }
    if (o_.arm_delay > 0) std::this_thread::sleep_for(std::chrono::duration<double>(o_.arm_delay));
    if (o_.plan_only) {
      plan_writer_.wait_for_acknowledgments(std::chrono::seconds(2));
      std::printf("{\"run_id\": %s, \"plan_published\": true}\n", json_str(o_.run_id).c_str());
      return 0;
    }
    if (o_.no_wait_nodes && !wait_nodes()) return 2;
    start_listener();
    const auto t_wall0 = std::chrono::steady_clock::now();
    const bool started = arm_and_start();
    collect(started);
    wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_wall0).count();
    stop_listener();
    // End of run: dispose the run's plan so that later nodes no longer get it (docs/dds-qos.md), and release the
    // nodes (they serve one bench at a time: the next driver is another one).
    plan_writer_.dispose(plan_);
    rc_.command(msg::CMD_RELEASE);
    rc_.sequence_number(rc_.sequence_number() + 1);
    if (control_writer_.write(rc_)) control_writer_.wait_for_acknowledgments(std::chrono::seconds(2));

    std::lock_guard<std::mutex> lk(mu_);
    for (auto& [i, v] : truth_) tr_.insert(tr_.end(), v.begin(), v.end());
    for (auto& [i, v] : telem_) te_.insert(te_.end(), v.begin(), v.end());
    judge();
    std::ostringstream js;
    js.precision(17);
    write_summary(js);
    if (o_.compare && outcome_ == "completed") ok_ = compare_in_process(js) && ok_;
    js << ", \"pass\": " << (ok_ ? "true" : "false") << "}";
    std::printf("%s\n", js.str().c_str());
    if (!o_.truth_csv.empty()) write_truth_csv();
    return ok_ ? 0 : 1;
  }

 private:
  const DriverOptions& o_;
  const std::string card_text_;
  dds::Participant dp_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::atomic<bool> run_active_{false};
  std::map<std::string, msg::NodeStatus> status_;
  std::map<std::string, msg::RunResult> results_;
  std::map<std::uint32_t, std::vector<msg::TruthSample>> truth_;
  std::map<std::uint32_t, std::vector<msg::TelemetrySample>> telem_;
  std::vector<std::int64_t> liveliness_lost_ns_;
  std::string design_json_;
  std::map<std::string, std::int64_t> last_status_ns_;  // receipt time (CLOCK_REALTIME) per node
  std::string lost_node_;
  std::int64_t results_done_ns_ = 0;
  dds::StatusReader status_reader_;
  dds::ResultReader result_reader_;
  dds::TruthReader truth_reader_;
  dds::TelemetryReader telem_reader_;
  dds::DesignReader design_reader_;
  dds::PlanWriter plan_writer_;
  dds::RunControlWriter control_writer_;
  std::atomic<bool> watch_stop_{false};
  std::thread silence_watch_;
  const std::chrono::steady_clock::time_point deadline_;
  const std::uint64_t N_;
  msg::Plan plan_;
  msg::RunControl rc_;
  ctl::Reference refdef_;
  std::vector<msg::KeyValue> ov_;
  std::unique_ptr<finhil::hil_io::CandumpLogWriter> log_;
  std::unique_ptr<finhil::hil_io::Bus> listener_;
  std::mutex log_mu_;
  std::int64_t start_ns_ = 0, start_pub_ns_ = 0;
  bool lost_ = false, ok_ = false;
  double wall_s_ = 0.0;
  std::vector<msg::TruthSample> tr_;
  std::vector<msg::TelemetrySample> te_;
  std::string outcome_ = "completed", cause_;

  dds::ReaderHooks<msg::NodeStatus> status_hooks() {
    dds::ReaderHooks<msg::NodeStatus> sh;
    sh.on_data = [this](const msg::NodeStatus& s, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu_);
      status_[s.node_name().to_string()] = s;
      last_status_ns_[s.node_name().to_string()] = now_rt();
      cv_.notify_all();
    };
    sh.on_liveliness_changed = [this](const dds::LivelinessStatus& l) {
      std::fprintf(stderr, "driver: status liveliness: alive %d (%+d), not alive %d (%+d)\n", l.alive_count,
                   l.alive_count_change, l.not_alive_count, l.not_alive_count_change);
      // A writer that lost its lease (not_alive +1), or one that vanished while alive (alive −1 without
      // not_alive: Fast DDS removes a dead process's writer that way when it notices the process is gone
      // first) — during a run, before that node's result, both mean "node lost".
      if (l.not_alive_count_change > 0 || (l.alive_count_change < 0 && l.not_alive_count_change == 0)) {
        std::lock_guard<std::mutex> lk(mu_);
        if (run_active_.load() && results_.size() < 2) liveliness_lost_ns_.push_back(now_rt());
        cv_.notify_all();
      }
    };
    return sh;
  }

  dds::ReaderHooks<msg::RunResult> result_hooks() {
    dds::ReaderHooks<msg::RunResult> rh;
    rh.on_data = [this](const msg::RunResult& r, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu_);
      if (r.run_id() == o_.run_id) results_[r.node_name().to_string()] = r;
      if (results_.size() == 2 && results_done_ns_ == 0) results_done_ns_ = now_rt();
      cv_.notify_all();
    };
    return rh;
  }

  dds::ReaderHooks<msg::TruthBatch> truth_hooks() {
    dds::ReaderHooks<msg::TruthBatch> th;
    th.on_data = [this](const msg::TruthBatch& b, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu_);
      if (b.run_id() == o_.run_id) truth_[b.batch_index()] = b.samples();
      cv_.notify_all();
    };
    return th;
  }

  dds::ReaderHooks<msg::TelemetryBatch> telemetry_hooks() {
    dds::ReaderHooks<msg::TelemetryBatch> eh;
    eh.on_data = [this](const msg::TelemetryBatch& b, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu_);
      if (b.run_id() == o_.run_id) telem_[b.batch_index()] = b.samples();
      cv_.notify_all();
    };
    return eh;
  }

  dds::ReaderHooks<msg::Design> design_hooks() {
    dds::ReaderHooks<msg::Design> dh;
    dh.on_data = [this](const msg::Design& d, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu_);
      if (d.run_id() == o_.run_id) design_json_ = d.json();
    };
    return dh;
  }

  // Status silence watchdog: every node publishes NodeStatus every 100 ms; silent for longer than the
  // liveliness lease (500 ms) during a run, before its result → lost. (Fast DDS 2.9 does not raise
  // NOT_ALIVE for one of two writers on the status topic — docs/nodes.md — so the bench must do this too.)
  void watch_silence() {
    while (!watch_stop_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      std::lock_guard<std::mutex> lk(mu_);
      if (!run_active_.load() || !lost_node_.empty()) continue;
      const std::int64_t now = now_rt();
      for (const auto& [n, t] : last_status_ns_) {
        if (results_.count(n) == 0 && now - t > 500'000'000) {
          lost_node_ = n;
          liveliness_lost_ns_.push_back(now);
          cv_.notify_all();
        }
      }
    }
  }

  template <class Pred>
  bool wait_for(Pred pred) {
    std::unique_lock<std::mutex> lk(mu_);
    return cv_.wait_until(lk, deadline_, pred);
  }
  int node_state(const std::string& n) const {
    const auto it = status_.find(n);
    return it == status_.end() ? -1 : static_cast<int>(it->second.state());
  }
  bool armed(const std::string& n) const {
    const auto it = status_.find(n);
    return it != status_.end() && it->second.run_id() == o_.run_id && it->second.state() == msg::NS_ARMED;
  }

  bool wait_nodes() {
    if (!wait_for([&] { return node_state(o_.plant_name) >= 0 && node_state(o_.controller_name) >= 0; })) {
      std::fprintf(stderr, "driver: nodes not seen on DDS within %.1f s\n", o_.timeout);
      return false;
    }
    // The nodes' volatile writers must be matched from our side before any data flows (matching is
    // one-sided): wait for our readers to see their writers.
    truth_reader_.wait_for_matched(1, std::chrono::seconds(5));
    telem_reader_.wait_for_matched(1, std::chrono::seconds(5));
    return true;
  }

  void publish_plan() {
    plan_.run_id(o_.run_id);
    plan_.suite("nodes-test");
    plan_.scenario("paper");
    plan_.seed(o_.seed);
    plan_.time_mode(o_.mode == "lockstep" ? msg::TIME_LOCKSTEP : msg::TIME_REALTIME);
    plan_.duration_s(o_.duration);
    plan_.settle_time_s(1.0);
    plan_.control_period_s(o_.period);
    plan_.start_delay_s(0.0);
    plan_.plant_card_yaml(card_text_);
    ov_ = key_values(o_.overrides);
    plan_.plant_overrides(ov_);
    msg::ControllerSpec cs;
    cs.name(o_.controller);
    cs.params(key_values(o_.params));
    plan_.controller(cs);
    refdef_ = ctl::paper_reference(o_.axis == "fin" ? ctl::RefAxis::kFin : ctl::RefAxis::kMotor);
    plan_.reference(finhil::dds::reference_to_def(refdef_));
    plan_.can_uri(o_.can_uri);
    plan_.watchdog_s(o_.watchdog);
    // The nodes serve one bench: this driver is one (its identity and a run token, as the bench's).
    plan_.run_token(0x9E3779B97F4A7C15ull ^ (static_cast<std::uint64_t>(::getpid()) << 20) ^ (o_.seed | 1u));
    plan_.bench_id("run_driver:" + std::to_string(::getpid()));
    rc_.run_token(plan_.run_token());
    rc_.bench_id(plan_.bench_id());
  }

  void start_listener() {
    if (o_.candump.empty()) return;
    log_ = std::make_unique<finhil::hil_io::CandumpLogWriter>(o_.candump, "can0");
    const std::string uri = o_.can_uri + (o_.can_uri.find('?') == std::string::npos ? "?" : "&") + "node=3";
    listener_ = finhil::hil_io::make_bus(uri);
    listener_->set_receive_callback([this](const finhil::hil_io::CanFrame& f) {
      std::lock_guard<std::mutex> g(log_mu_);
      log_->write(f);
    });
    listener_->open();
  }

  void stop_listener() {
    if (!listener_) return;
    listener_->close();
    std::lock_guard<std::mutex> g(log_mu_);
    log_->flush();
  }

  // ARM; START when both nodes armed and nobody rejected. Returns whether the run started.
  bool arm_and_start() {
    rc_.run_id(o_.run_id);
    rc_.command(msg::CMD_ARM);
    rc_.sequence_number(1);
    control_writer_.write(rc_);
    // ARMED (both) or a result (rejection) from anyone.
    wait_for([&] { return (armed(o_.plant_name) && armed(o_.controller_name)) || !results_.empty(); });
    bool started = false;
    {
      std::lock_guard<std::mutex> lk(mu_);
      started = armed(o_.plant_name) && armed(o_.controller_name) && results_.empty();
    }
    if (!started) return false;
    start_pub_ns_ = now_rt();
    start_ns_ = start_pub_ns_ + static_cast<std::int64_t>(o_.start_delay * 1e9);
    rc_.command(msg::CMD_START);
    rc_.start_time_ns(start_ns_);
    rc_.sequence_number(2);
    run_active_.store(true);
    control_writer_.write(rc_);
    return true;
  }

  void collect(bool started) {
    if (!started) {
      // Not started (a rejection): give the other node a moment to reject too, then ABORT the run so that
      // a node that armed releases it (the bench does the same).
      std::unique_lock<std::mutex> lk(mu_);
      cv_.wait_for(lk, std::chrono::milliseconds(1000), [&] { return results_.size() >= 2; });
      lk.unlock();
      rc_.command(msg::CMD_ABORT);
      rc_.sequence_number(3);
      rc_.reason("rejected by a node");
      control_writer_.write(rc_);
      control_writer_.wait_for_acknowledgments(std::chrono::seconds(2));
      return;
    }
    // Both results, and every sample of each series; a lost node (liveliness) ends the wait: the run is
    // then an error with that cause (what the bench does), after a grace period for the survivor's result.
    wait_for([&] {
      if (!liveliness_lost_ns_.empty()) return true;
      return results_.size() >= 2 && count_samples(truth_) >= N_ && count_samples(telem_) >= N_;
    });
    {
      std::lock_guard<std::mutex> lk(mu_);
      lost_ = !liveliness_lost_ns_.empty();
    }
    if (lost_) {
      wait_for([&] { return results_.count(o_.plant_name) != 0; });
    } else {
      // the results may arrive just before the last batches: a short bounded wait for stragglers
      std::unique_lock<std::mutex> lk(mu_);
      cv_.wait_for(lk, std::chrono::milliseconds(500),
                   [&] { return count_samples(truth_) >= N_ && count_samples(telem_) >= N_; });
    }
  }

  // Outcome (the bench's rule): rejected if anyone rejected, error if a node was lost or reported error,
  // aborted if aborted, completed if both completed with every sample. Called under mu_.
  void judge() {
    for (const auto& [n, r] : results_) {
      if (r.outcome() == msg::OUTCOME_REJECTED) {
        outcome_ = "rejected";
        cause_ = n + ": " + r.reason();
      }
    }
    if (outcome_ != "rejected") {
      if (lost_) {
        outcome_ = "error";
        cause_ = "node lost: " + (lost_node_.empty() ? std::string("?") : lost_node_) +
                 " (NodeStatus liveliness: silent longer than the 500 ms lease)";
      }
      for (const auto& [n, r] : results_) {
        if (r.outcome() == msg::OUTCOME_ERROR && outcome_ != "error") {
          outcome_ = "error";
          cause_ = n + ": " + r.reason();
        } else if (r.outcome() == msg::OUTCOME_ABORTED && outcome_ == "completed") {
          outcome_ = "aborted";
          cause_ = n + ": " + r.reason();
        }
      }
      if (outcome_ == "completed" && (results_.size() < 2 || tr_.size() < N_ || te_.size() < N_)) {
        outcome_ = "error";
        cause_ = "incomplete: " + std::to_string(results_.size()) + " results, " + std::to_string(tr_.size()) +
                 " truth / " + std::to_string(te_.size()) + " telemetry samples of " + std::to_string(N_);
      }
    }
    ok_ = outcome_ == o_.expect;
    if (!o_.expect_reason.empty()) {
      bool found = cause_.find(o_.expect_reason) != std::string::npos;
      for (const auto& [n, r] : results_) found = found || r.reason().find(o_.expect_reason) != std::string::npos;
      ok_ = ok_ && found;
    }
  }

  [[nodiscard]] std::uint64_t truth_hash() const {
    Fnv fnv;
    for (const auto& s : tr_) {
      for (double v : {s.t_s(), s.theta_m(), s.omega_m(), s.i_a(), s.theta_L(), s.omega_L(), s.T_L(), s.u_amp(),
                       s.u_c_applied(), s.U(), s.e_bound()})
        fnv.add(v);
      const unsigned char b[3] = {s.saturated(), s.at_end_stop(), s.safe_state()};
      fnv.add(b, 3);
    }
    return fnv.h;
  }

  void write_summary(std::ostringstream& js) const {
    const double run_wall =
        results_done_ns_ > 0 && start_pub_ns_ > 0 ? 1e-9 * static_cast<double>(results_done_ns_ - start_pub_ns_) : 0.0;
    js << "{\"run_id\": " << json_str(o_.run_id) << ", \"mode\": " << json_str(o_.mode) << ", \"outcome\": "
       << json_str(outcome_) << ", \"cause\": " << json_str(cause_) << ", \"wall_s\": " << wall_s_
       << ", \"sim_s\": " << o_.duration << ", \"run_wall_s\": " << run_wall << ", \"speedup\": "
       << (results_done_ns_ > start_pub_ns_ && start_pub_ns_ > 0 ? o_.duration / run_wall : 0.0)
       << ", \"truth_samples\": " << tr_.size() << ", \"telemetry_samples\": " << te_.size()
       << ", \"truth_hash\": \"" << std::hex << truth_hash() << std::dec << "\"";
    js << ", \"results\": {";
    bool first = true;
    for (const auto& [n, r] : results_) {
      js << (first ? "" : ", ") << json_str(n) << ": {\"outcome\": " << json_str(dds::to_string(r.outcome()))
         << ", \"reason\": " << json_str(r.reason()) << ", \"t_end_s\": " << r.t_end_s() << "}";
      first = false;
    }
    js << "}, \"status\": {";
    first = true;
    for (const auto& [n, s] : status_) {
      js << (first ? "" : ", ") << json_str(n) << ": {\"state\": " << json_str(dds::to_string(s.state()))
         << ", \"cycles\": " << s.cycles() << ", \"deadline_misses\": " << s.deadline_misses()
         << ", \"lateness_p50_us\": " << s.lateness_p50_us() << ", \"lateness_p99_us\": " << s.lateness_p99_us()
         << ", \"lateness_max_us\": " << s.lateness_max_us() << ", \"can_tx\": " << s.can_tx()
         << ", \"can_rx\": " << s.can_rx() << ", \"e2e_errors\": " << s.e2e_errors()
         << ", \"watchdog_trips\": " << s.watchdog_trips() << ", \"rss_mib\": " << s.rss_mib()
         << ", \"detail\": " << json_str(s.detail()) << "}";
      first = false;
    }
    js << "}, \"liveliness_lost_realtime_ns\": [";
    for (std::size_t i = 0; i < liveliness_lost_ns_.size(); ++i) js << (i ? ", " : "") << liveliness_lost_ns_[i];
    js << "], \"start_time_ns\": " << start_ns_ << ", \"design_json_bytes\": " << design_json_.size();
    // First safe_state sample (kill test).
    double safe_t = -1;
    for (const auto& s : tr_)
      if (s.safe_state()) {
        safe_t = s.t_s();
        break;
      }
    js << ", \"first_safe_state_t_s\": " << safe_t;
    std::vector<std::uint32_t> cns;
    for (const auto& e : te_) cns.push_back(e.compute_ns());
    std::sort(cns.begin(), cns.end());
    const auto pct = [&](double q) {
      return cns.empty() ? 0U : cns[std::min(cns.size() - 1, static_cast<std::size_t>(q * static_cast<double>(cns.size())))];
    };
    js << ", \"controller_compute_ns\": {\"p50\": " << pct(0.5) << ", \"p99\": " << pct(0.99) << "}";
  }

  // The truth against the in-process closed loop with the wire's quantum and time base (bit for bit) and
  // against the plain loop (close). Returns whether both hold.
  bool compare_in_process(std::ostringstream& js) const {
    finhil::plant::PlantParams pp = finhil::plant::parse_plant_card(card_text_, o_.card);
    finhil::plant::apply_overrides(pp, dds::to_map(ov_), "--set");
    ctl::ParamMap pmap;
    for (const auto& kv : key_values(o_.params)) pmap[kv.key()] = kv.value();
    const ctl::ReferenceGenerator gen(refdef_, pp.gear());
    const ctl::Design d = ctl::make_design(o_.controller, pp, pmap, o_.period, refdef_);
    finhil::sim::LoopConfig lc;
    lc.duration = o_.duration;
    lc.seed = o_.seed;
    WireController wire(ctl::make_controller(d), gen);
    const finhil::sim::LoopResult wired = finhil::sim::run_closed_loop(pp, wire, gen, lc);
    auto plain_ctl = ctl::make_controller(d);
    const finhil::sim::LoopResult plain = finhil::sim::run_closed_loop(pp, *plain_ctl, gen, lc);
    std::size_t identical = 0;
    const std::size_t n_cmp = std::min(tr_.size(), wired.samples.size());
    double max_dev_wire = 0, max_dev_plain_theta_L = 0, max_dev_plain_u = 0;
    std::size_t first_diff = n_cmp;
    for (std::size_t i = 0; i < n_cmp; ++i) {
      const auto& a = tr_[i];
      const auto& b = wired.samples[i];
      const bool same = a.t_s() == b.t && a.theta_m() == b.theta_m && a.omega_m() == b.omega_m &&
                        a.i_a() == b.i_a && a.theta_L() == b.theta_L && a.T_L() == b.T_L &&
                        quantised(te_[i].u_c()) == b.cmd.u_c;
      if (same) ++identical;
      else if (first_diff == n_cmp) first_diff = i;
      max_dev_wire = std::max(max_dev_wire, std::abs(a.theta_L() - b.theta_L));
      if (i < plain.samples.size()) {
        max_dev_plain_theta_L = std::max(max_dev_plain_theta_L, std::abs(a.theta_L() - plain.samples[i].theta_L));
        max_dev_plain_u = std::max(max_dev_plain_u, std::abs(te_[i].u_c() - plain.samples[i].cmd.u_c));
      }
    }
    double se = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < tr_.size(); ++i)
      if (tr_[i].t_s() >= lc.metrics_after - 1e-12) {
        const double e = tr_[i].theta_L() - pp.gear() * te_[i].xd1();
        se += e * e;
        ++n;
      }
    const double rms_node = n ? std::sqrt(se / static_cast<double>(n)) * 180.0 / std::numbers::pi : 0.0;
    const bool bit_identical = identical == n_cmp && n_cmp == N_;
    js << ", \"compare\": {\"samples\": " << n_cmp << ", \"bit_identical_to_wire_loop\": "
       << (bit_identical ? "true" : "false") << ", \"identical_samples\": " << identical
       << ", \"first_difference_tick\": " << (first_diff == n_cmp ? -1 : static_cast<long>(first_diff))
       << ", \"max_abs_dev_theta_L_wire_rad\": " << max_dev_wire
       << ", \"max_abs_dev_theta_L_plain_rad\": " << max_dev_plain_theta_L
       << ", \"max_abs_dev_u_c_plain_V\": " << max_dev_plain_u << ", \"rms_err_fin_deg_node\": " << rms_node
       << ", \"rms_err_fin_deg_in_process\": " << plain.metrics.rms_err_fin_deg << "}";
    return bit_identical && max_dev_plain_theta_L < 1e-4;
  }

  void write_truth_csv() const {
    std::ofstream o(o_.truth_csv);
    o.precision(17);
    o << "t_s,theta_m,omega_m,i_a,theta_L,T_L,u_amp,safe_state,u_c\n";
    for (std::size_t i = 0; i < tr_.size(); ++i)
      o << tr_[i].t_s() << ',' << tr_[i].theta_m() << ',' << tr_[i].omega_m() << ',' << tr_[i].i_a() << ','
        << tr_[i].theta_L() << ',' << tr_[i].T_L() << ',' << tr_[i].u_amp() << ',' << (tr_[i].safe_state() ? 1 : 0)
        << ',' << (i < te_.size() ? te_[i].u_c() : 0.0) << '\n';
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"finhil_run_driver: minimal bench stand-in for node tests"};
  DriverOptions o;
  add_options(app, o);
  CLI11_PARSE(app, argc, argv);
  try {
    Driver driver(o);
    return driver.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "driver: error: %s\n", e.what());
    return 2;
  }
}
