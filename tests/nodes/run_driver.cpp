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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"finhil_run_driver: minimal bench stand-in for node tests"};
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
  app.add_option("--run-id", run_id);
  app.add_option("--controller", controller);
  app.add_option("--param", params, "controller design parameter k=v");
  app.add_option("--set", overrides, "plant override k=v (the plant's truth, not the design model)");
  app.add_option("--card", card);
  app.add_option("--card-text", raw_card_text, "plant card YAML text (instead of --card)");
  app.add_option("--mode", mode)->check(CLI::IsMember({"lockstep", "realtime"}));
  app.add_option("--axis", axis)->check(CLI::IsMember({"motor", "fin"}));
  app.add_option("--duration", duration);
  app.add_option("--period", period);
  app.add_option("--seed", seed);
  app.add_option("--watchdog-s", watchdog);
  app.add_option("--start-delay", start_delay, "real time: START at now + this [s]");
  app.add_option("--arm-delay", arm_delay, "wait this long between plan and ARM [s] (late-joiner test)");
  app.add_option("--can", can_uri);
  app.add_option("--timeout", timeout);
  app.add_option("--expect", expect)->check(CLI::IsMember({"completed", "error", "aborted", "rejected"}));
  app.add_option("--expect-reason", expect_reason, "substring every non-completed node result must contain");
  app.add_option("--plant-name", plant_name);
  app.add_option("--controller-name", controller_name);
  app.add_option("--truth-csv", truth_csv);
  app.add_option("--candump", candump, "record the run's CAN bus (passive listener, node 3) to this candump log");
  app.add_flag("--compare-in-process", compare);
  app.add_flag("--no-wait-nodes", no_wait_nodes, "publish without waiting for the nodes' status first");
  app.add_flag("--plan-only", plan_only, "publish the plan and exit after --arm-delay (late-joiner setup)");
  app.add_option("--domain", domain);
  app.add_option("--partition", partition);
  app.add_option("--dds-profile", profile);
  CLI11_PARSE(app, argc, argv);

  try {
    const std::string card_text = raw_card_text.empty() ? read_file(card) : raw_card_text;
    dds::ParticipantOptions po;
    po.domain_id = domain;
    po.partition = partition;
    po.profile_file = profile;
    po.name = "finhil_run_driver";
    dds::Participant dp(po);

    std::mutex mu;
    std::condition_variable cv;
    std::atomic<bool> run_active{false};
    std::map<std::string, msg::NodeStatus> status;
    std::map<std::string, msg::RunResult> results;
    std::map<std::uint32_t, std::vector<msg::TruthSample>> truth;
    std::map<std::uint32_t, std::vector<msg::TelemetrySample>> telem;
    std::vector<std::int64_t> liveliness_lost_ns;
    std::string design_json;
    std::string last_state_log;

    std::map<std::string, std::int64_t> last_status_ns;  // receipt time (CLOCK_REALTIME) per node
    std::string lost_node;
    dds::ReaderHooks<msg::NodeStatus> sh;
    sh.on_data = [&](const msg::NodeStatus& s, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu);
      status[s.node_name()] = s;
      last_status_ns[s.node_name()] = now_rt();
      cv.notify_all();
    };
    sh.on_liveliness_changed = [&](const dds::LivelinessStatus& l) {
      std::fprintf(stderr, "driver: status liveliness: alive %d (%+d), not alive %d (%+d)\n", l.alive_count,
                   l.alive_count_change, l.not_alive_count, l.not_alive_count_change);
      // A writer that lost its lease (not_alive +1), or one that vanished while alive (alive −1 without
      // not_alive: Fast DDS removes a dead process's writer that way when it notices the process is gone
      // first) — during a run, before that node's result, both mean "node lost".
      if (l.not_alive_count_change > 0 || (l.alive_count_change < 0 && l.not_alive_count_change == 0)) {
        std::lock_guard<std::mutex> lk(mu);
        if (run_active.load() && results.size() < 2) liveliness_lost_ns.push_back(now_rt());
        cv.notify_all();
      }
    };
    dds::StatusReader status_reader(dp, std::move(sh));
    // Status silence watchdog: every node publishes NodeStatus every 100 ms; silent for longer than the
    // liveliness lease (500 ms) during a run, before its result → lost. (Fast DDS 2.9 does not raise
    // NOT_ALIVE for one of two writers on the status topic — docs/nodes.md — so the bench must do this too.)
    std::atomic<bool> watch_stop{false};
    std::thread silence_watch([&] {
      while (!watch_stop.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        std::lock_guard<std::mutex> lk(mu);
        if (!run_active.load() || !lost_node.empty()) continue;
        const std::int64_t now = now_rt();
        for (const auto& [n, t] : last_status_ns) {
          if (results.count(n) == 0 && now - t > 500'000'000) {
            lost_node = n;
            liveliness_lost_ns.push_back(now);
            cv.notify_all();
          }
        }
      }
    });
    struct Joiner {
      std::atomic<bool>& f;
      std::thread& t;
      ~Joiner() {
        f.store(true);
        t.join();
      }
    } joiner{watch_stop, silence_watch};
    dds::ReaderHooks<msg::RunResult> rh;
    std::int64_t results_done_ns = 0;
    rh.on_data = [&](const msg::RunResult& r, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu);
      if (r.run_id() == run_id) results[r.node_name()] = r;
      if (results.size() == 2 && results_done_ns == 0) results_done_ns = now_rt();
      cv.notify_all();
    };
    dds::ResultReader result_reader(dp, std::move(rh));
    dds::ReaderHooks<msg::TruthBatch> th;
    th.on_data = [&](const msg::TruthBatch& b, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu);
      if (b.run_id() == run_id) truth[b.batch_index()] = b.samples();
      cv.notify_all();
    };
    dds::TruthReader truth_reader(dp, std::move(th));
    dds::ReaderHooks<msg::TelemetryBatch> eh;
    eh.on_data = [&](const msg::TelemetryBatch& b, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu);
      if (b.run_id() == run_id) telem[b.batch_index()] = b.samples();
      cv.notify_all();
    };
    dds::TelemetryReader telem_reader(dp, std::move(eh));
    dds::ReaderHooks<msg::Design> dh;
    dh.on_data = [&](const msg::Design& d, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(mu);
      if (d.run_id() == run_id) design_json = d.json();
    };
    dds::DesignReader design_reader(dp, std::move(dh));
    dds::PlanWriter plan_writer(dp);
    dds::RunControlWriter control_writer(dp);

    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
    const auto wait_for = [&](auto pred) {
      std::unique_lock<std::mutex> lk(mu);
      return cv.wait_until(lk, deadline, pred);
    };
    const auto node_state = [&](const std::string& n) -> int {
      const auto it = status.find(n);
      return it == status.end() ? -1 : static_cast<int>(it->second.state());
    };
    std::vector<std::string> nodes{plant_name, controller_name};
    if (!no_wait_nodes) {
      if (!wait_for([&] { return node_state(plant_name) >= 0 && node_state(controller_name) >= 0; })) {
        std::fprintf(stderr, "driver: nodes not seen on DDS within %.1f s\n", timeout);
        return 2;
      }
      // The nodes' volatile writers must be matched from our side before any data flows (matching is
      // one-sided): wait for our readers to see their writers.
      truth_reader.wait_for_matched(1, std::chrono::seconds(5));
      telem_reader.wait_for_matched(1, std::chrono::seconds(5));
    }

    // ---- the plan ----
    msg::Plan plan;
    plan.run_id(run_id);
    plan.suite("nodes-test");
    plan.scenario("paper");
    plan.seed(seed);
    plan.time_mode(mode == "lockstep" ? msg::TIME_LOCKSTEP : msg::TIME_REALTIME);
    plan.duration_s(duration);
    plan.settle_time_s(1.0);
    plan.control_period_s(period);
    plan.start_delay_s(0.0);
    plan.plant_card_yaml(card_text);
    std::vector<msg::KeyValue> ov;
    for (const auto& s : overrides) {
      const auto eq = s.find('=');
      msg::KeyValue kv;
      kv.key(s.substr(0, eq));
      kv.value(eq == std::string::npos ? "" : s.substr(eq + 1));
      ov.push_back(kv);
    }
    plan.plant_overrides(ov);
    msg::ControllerSpec cs;
    cs.name(controller);
    std::vector<msg::KeyValue> pk;
    ctl::ParamMap pmap;
    for (const auto& s : params) {
      const auto eq = s.find('=');
      msg::KeyValue kv;
      kv.key(s.substr(0, eq));
      kv.value(eq == std::string::npos ? "" : s.substr(eq + 1));
      pmap[kv.key()] = kv.value();
      pk.push_back(kv);
    }
    cs.params(pk);
    plan.controller(cs);
    const ctl::Reference refdef = ctl::paper_reference(axis == "fin" ? ctl::RefAxis::kFin : ctl::RefAxis::kMotor);
    plan.reference(finhil::dds::reference_to_def(refdef));
    plan.can_uri(can_uri);
    plan.watchdog_s(watchdog);
    if (!plan_writer.write(plan)) {
      std::fprintf(stderr, "driver: plan write refused\n");
      return 2;
    }
    if (arm_delay > 0) std::this_thread::sleep_for(std::chrono::duration<double>(arm_delay));
    if (plan_only) {
      plan_writer.wait_for_acknowledgments(std::chrono::seconds(2));
      std::printf("{\"run_id\": %s, \"plan_published\": true}\n", json_str(run_id).c_str());
      return 0;
    }
    if (no_wait_nodes) {
      if (!wait_for([&] { return node_state(plant_name) >= 0 && node_state(controller_name) >= 0; })) {
        std::fprintf(stderr, "driver: nodes not seen on DDS within %.1f s\n", timeout);
        return 2;
      }
      truth_reader.wait_for_matched(1, std::chrono::seconds(5));
      telem_reader.wait_for_matched(1, std::chrono::seconds(5));
    }
    std::unique_ptr<finhil::hil_io::CandumpLogWriter> log;
    std::unique_ptr<finhil::hil_io::Bus> listener;
    std::mutex log_mu;
    if (!candump.empty()) {
      log = std::make_unique<finhil::hil_io::CandumpLogWriter>(candump, "can0");
      std::string uri = can_uri + (can_uri.find('?') == std::string::npos ? "?" : "&") + "node=3";
      listener = finhil::hil_io::make_bus(uri);
      listener->set_receive_callback([&](const finhil::hil_io::CanFrame& f) {
        std::lock_guard<std::mutex> g(log_mu);
        log->write(f);
      });
      listener->open();
    }
    const auto t_wall0 = std::chrono::steady_clock::now();
    msg::RunControl rc;
    rc.run_id(run_id);
    rc.command(msg::CMD_ARM);
    rc.sequence_number(1);
    control_writer.write(rc);
    // ARMED (both) or a result (rejection) from anyone.
    const auto armed = [&](const std::string& n) {
      const auto it = status.find(n);
      return it != status.end() && it->second.run_id() == run_id && it->second.state() == msg::NS_ARMED;
    };
    wait_for([&] { return (armed(plant_name) && armed(controller_name)) || !results.empty(); });
    bool started = false;
    {
      std::lock_guard<std::mutex> lk(mu);
      started = armed(plant_name) && armed(controller_name) && results.empty();
    }
    std::int64_t start_ns = 0, start_pub_ns = 0;
    if (started) {
      start_pub_ns = now_rt();
      start_ns = start_pub_ns + static_cast<std::int64_t>(start_delay * 1e9);
      rc.command(msg::CMD_START);
      rc.start_time_ns(start_ns);
      rc.sequence_number(2);
      run_active.store(true);
      control_writer.write(rc);
    }
    const std::uint64_t N = static_cast<std::uint64_t>(std::llround(duration / period));
    const auto count = [](const auto& m) {
      std::size_t n = 0;
      for (const auto& [i, v] : m) n += v.size();
      return n;
    };
    bool lost = false;
    if (started) {
      // Both results, and every sample of each series; a lost node (liveliness) ends the wait: the run is
      // then an error with that cause (what the bench does), after a grace period for the survivor's result.
      wait_for([&] {
        if (!liveliness_lost_ns.empty()) return true;
        return results.size() >= 2 && count(truth) >= N && count(telem) >= N;
      });
      {
        std::lock_guard<std::mutex> lk(mu);
        lost = !liveliness_lost_ns.empty();
      }
      if (lost) {
        wait_for([&] { return results.count(plant_name) != 0; });
      } else {
        // the results may arrive just before the last batches: a short bounded wait for stragglers
        std::unique_lock<std::mutex> lk(mu);
        cv.wait_for(lk, std::chrono::milliseconds(500), [&] { return count(truth) >= N && count(telem) >= N; });
      }
    } else {
      // Not started (a rejection): give the other node a moment to reject too, then ABORT the run so that
      // a node that armed releases it (the bench does the same).
      std::unique_lock<std::mutex> lk(mu);
      cv.wait_for(lk, std::chrono::milliseconds(1000), [&] { return results.size() >= 2; });
      lk.unlock();
      rc.command(msg::CMD_ABORT);
      rc.sequence_number(3);
      rc.reason("rejected by a node");
      control_writer.write(rc);
      control_writer.wait_for_acknowledgments(std::chrono::seconds(2));
    }
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_wall0).count();
    if (listener) {
      listener->close();
      std::lock_guard<std::mutex> g(log_mu);
      log->flush();
    }
    // End of run: dispose the run's plan so that later nodes no longer get it (docs/dds-qos.md).
    plan_writer.dispose(plan);

    std::lock_guard<std::mutex> lk(mu);
    std::vector<msg::TruthSample> tr;
    for (auto& [i, v] : truth) tr.insert(tr.end(), v.begin(), v.end());
    std::vector<msg::TelemetrySample> te;
    for (auto& [i, v] : telem) te.insert(te.end(), v.begin(), v.end());
    Fnv fnv;
    for (const auto& s : tr) {
      for (double v : {s.t_s(), s.theta_m(), s.omega_m(), s.i_a(), s.theta_L(), s.omega_L(), s.T_L(), s.u_amp(),
                       s.u_c_applied(), s.U(), s.e_bound()})
        fnv.add(v);
      const unsigned char b[3] = {s.saturated(), s.at_end_stop(), s.safe_state()};
      fnv.add(b, 3);
    }
    // Outcome (the bench's rule): rejected if anyone rejected, error if a node was lost or reported error,
    // aborted if aborted, completed if both completed with every sample.
    std::string outcome = "completed", cause;
    for (const auto& [n, r] : results) {
      if (r.outcome() == msg::OUTCOME_REJECTED) {
        outcome = "rejected";
        cause = n + ": " + r.reason();
      }
    }
    if (outcome != "rejected") {
      if (lost) {
        outcome = "error";
        cause = "node lost: " + (lost_node.empty() ? std::string("?") : lost_node) +
                " (NodeStatus liveliness: silent longer than the 500 ms lease)";
      }
      for (const auto& [n, r] : results) {
        if (r.outcome() == msg::OUTCOME_ERROR && outcome != "error") {
          outcome = "error";
          cause = n + ": " + r.reason();
        } else if (r.outcome() == msg::OUTCOME_ABORTED && outcome == "completed") {
          outcome = "aborted";
          cause = n + ": " + r.reason();
        }
      }
      if (outcome == "completed" && (results.size() < 2 || tr.size() < N || te.size() < N)) {
        outcome = "error";
        cause = "incomplete: " + std::to_string(results.size()) + " results, " + std::to_string(tr.size()) +
                " truth / " + std::to_string(te.size()) + " telemetry samples of " + std::to_string(N);
      }
    }
    bool ok = outcome == expect;
    if (!expect_reason.empty()) {
      bool found = cause.find(expect_reason) != std::string::npos;
      for (const auto& [n, r] : results) found = found || r.reason().find(expect_reason) != std::string::npos;
      ok = ok && found;
    }

    std::ostringstream js;
    js.precision(17);
    js << "{\"run_id\": " << json_str(run_id) << ", \"mode\": " << json_str(mode) << ", \"outcome\": "
       << json_str(outcome) << ", \"cause\": " << json_str(cause) << ", \"wall_s\": " << wall_s
       << ", \"sim_s\": " << duration
       << ", \"run_wall_s\": " << (results_done_ns > 0 && start_pub_ns > 0 ? 1e-9 * static_cast<double>(results_done_ns - start_pub_ns) : 0.0)
       << ", \"speedup\": "
       << (results_done_ns > start_pub_ns && start_pub_ns > 0 ? duration / (1e-9 * static_cast<double>(results_done_ns - start_pub_ns)) : 0.0)
       << ", \"truth_samples\": " << tr.size() << ", \"telemetry_samples\": " << te.size()
       << ", \"truth_hash\": \"" << std::hex << fnv.h << std::dec << "\"";
    js << ", \"results\": {";
    bool first = true;
    for (const auto& [n, r] : results) {
      js << (first ? "" : ", ") << json_str(n) << ": {\"outcome\": " << json_str(dds::to_string(r.outcome()))
         << ", \"reason\": " << json_str(r.reason()) << ", \"t_end_s\": " << r.t_end_s() << "}";
      first = false;
    }
    js << "}, \"status\": {";
    first = true;
    for (const auto& [n, s] : status) {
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
    for (std::size_t i = 0; i < liveliness_lost_ns.size(); ++i) js << (i ? ", " : "") << liveliness_lost_ns[i];
    js << "], \"start_time_ns\": " << start_ns << ", \"design_json_bytes\": " << design_json.size();
    // First / last safe_state sample (kill test).
    double safe_t = -1;
    for (const auto& s : tr)
      if (s.safe_state()) {
        safe_t = s.t_s();
        break;
      }
    js << ", \"first_safe_state_t_s\": " << safe_t;
    {
      std::vector<std::uint32_t> cns;
      for (const auto& e : te) cns.push_back(e.compute_ns());
      std::sort(cns.begin(), cns.end());
      const auto pct = [&](double q) { return cns.empty() ? 0U : cns[std::min(cns.size() - 1, static_cast<std::size_t>(q * static_cast<double>(cns.size())))]; };
      js << ", \"controller_compute_ns\": {\"p50\": " << pct(0.5) << ", \"p99\": " << pct(0.99) << "}";
    }

    if (compare && outcome == "completed") {
      finhil::plant::PlantParams pp = finhil::plant::parse_plant_card(card_text, card);
      finhil::plant::apply_overrides(pp, dds::to_map(ov), "--set");
      const ctl::ReferenceGenerator gen(refdef, pp.gear());
      const ctl::Design d = ctl::make_design(controller, pp, pmap, period, refdef);
      finhil::sim::LoopConfig lc;
      lc.duration = duration;
      lc.seed = seed;
      WireController wire(ctl::make_controller(d), gen);
      const finhil::sim::LoopResult wired = finhil::sim::run_closed_loop(pp, wire, gen, lc);
      auto plain_ctl = ctl::make_controller(d);
      const finhil::sim::LoopResult plain = finhil::sim::run_closed_loop(pp, *plain_ctl, gen, lc);
      std::size_t identical = 0, n_cmp = std::min(tr.size(), wired.samples.size());
      double max_dev_wire = 0, max_dev_plain_theta_L = 0, max_dev_plain_u = 0;
      std::size_t first_diff = n_cmp;
      for (std::size_t i = 0; i < n_cmp; ++i) {
        const auto& a = tr[i];
        const auto& b = wired.samples[i];
        const bool same = a.t_s() == b.t && a.theta_m() == b.theta_m && a.omega_m() == b.omega_m &&
                          a.i_a() == b.i_a && a.theta_L() == b.theta_L && a.T_L() == b.T_L &&
                          quantised(te[i].u_c()) == b.cmd.u_c;
        if (same) ++identical;
        else if (first_diff == n_cmp) first_diff = i;
        max_dev_wire = std::max(max_dev_wire, std::abs(a.theta_L() - b.theta_L));
        if (i < plain.samples.size()) {
          max_dev_plain_theta_L = std::max(max_dev_plain_theta_L, std::abs(a.theta_L() - plain.samples[i].theta_L));
          max_dev_plain_u = std::max(max_dev_plain_u, std::abs(te[i].u_c() - plain.samples[i].cmd.u_c));
        }
      }
      const bool bit_identical = identical == n_cmp && n_cmp == N;
      js << ", \"compare\": {\"samples\": " << n_cmp << ", \"bit_identical_to_wire_loop\": "
         << (bit_identical ? "true" : "false") << ", \"identical_samples\": " << identical
         << ", \"first_difference_tick\": " << (first_diff == n_cmp ? -1 : static_cast<long>(first_diff))
         << ", \"max_abs_dev_theta_L_wire_rad\": " << max_dev_wire
         << ", \"max_abs_dev_theta_L_plain_rad\": " << max_dev_plain_theta_L
         << ", \"max_abs_dev_u_c_plain_V\": " << max_dev_plain_u
         << ", \"rms_err_fin_deg_node\": " << [&] {
              double se = 0;
              std::size_t n = 0;
              for (std::size_t i = 0; i < tr.size(); ++i)
                if (tr[i].t_s() >= lc.metrics_after - 1e-12) {
                  const double e = tr[i].theta_L() - pp.gear() * te[i].xd1();
                  se += e * e;
                  ++n;
                }
              return n ? std::sqrt(se / static_cast<double>(n)) * 180.0 / std::numbers::pi : 0.0;
            }()
         << ", \"rms_err_fin_deg_in_process\": " << plain.metrics.rms_err_fin_deg << "}";
      ok = ok && bit_identical && max_dev_plain_theta_L < 1e-4;
    }
    js << ", \"pass\": " << (ok ? "true" : "false") << "}";
    std::printf("%s\n", js.str().c_str());
    if (!truth_csv.empty()) {
      std::ofstream o(truth_csv);
      o.precision(17);
      o << "t_s,theta_m,omega_m,i_a,theta_L,T_L,u_amp,safe_state,u_c\n";
      for (std::size_t i = 0; i < tr.size(); ++i)
        o << tr[i].t_s() << ',' << tr[i].theta_m() << ',' << tr[i].omega_m() << ',' << tr[i].i_a() << ','
          << tr[i].theta_L() << ',' << tr[i].T_L() << ',' << tr[i].u_amp() << ',' << (tr[i].safe_state() ? 1 : 0)
          << ',' << (i < te.size() ? te[i].u_c() : 0.0) << '\n';
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "driver: error: %s\n", e.what());
    return 2;
  }
}
