// One orchestrator slot: DDS endpoints, node processes, the run protocol (docs/run-protocol.md) and the records.
#include "finhil/dds/node_host.hpp"
#include "finhil/bench/run_slot.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <iomanip>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <finhil/dds/dds.hpp>
#include <nlohmann/json.hpp>

#include "finhil/bench/bus_integrity.hpp"
#include "finhil/bench/bus_telemetry.hpp"
#include "finhil/bench/can_recorder.hpp"
#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/node_process.hpp"
#include "finhil/bench/plan_msg.hpp"
#include "finhil/bench/records_writer.hpp"
#include "finhil/hil_io/bus.hpp"
#include "finhil/plant/plant_card.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace finhil::bench {
namespace {

constexpr double kBenchLeaseS = 0.6;  // the slot participant's DDS lease [s] (docs/dds-qos.md, "Liveliness")

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

struct NodeSeen {
  msg::NodeStatus status;
  Clock::time_point rx;
};

// Everything the DDS threads deliver, guarded by one mutex.
struct Store {
  std::mutex mu;
  std::condition_variable cv;
  std::string run_id;  // the run being collected ("" between runs)
  std::uint64_t run_token = 0;  // its plan's token: statuses and results of another token are not this run's
  std::vector<msg::TruthSample> truth;
  std::vector<msg::TelemetrySample> telemetry;
  std::optional<std::string> design_json;
  std::optional<msg::Design> design;  // the sample itself (run.mcap)
  std::map<std::string, msg::RunResult> results;     // node name → result of the current run
  std::map<std::string, NodeSeen> nodes;             // node name → last status (any run)
  std::map<std::string, msg::NodeStatus> run_status;  // node name → last status naming the current run
  int status_alive = 0;
  int liveliness_lost = 0;      // cumulative not-alive transitions of status writers
  std::uint32_t deadline_missed = 0;
  int truth_matches = 0, telemetry_matches = 0;  // cumulative matched writers
  std::int32_t samples_lost = 0;

  void begin(const std::string& id) {
    std::lock_guard<std::mutex> lk(mu);
    run_id = id;
    truth.clear();
    telemetry.clear();
    design_json.reset();
    design.reset();
    results.clear();
    run_status.clear();
    samples_lost = 0;
  }
  void end() {
    std::lock_guard<std::mutex> lk(mu);
    run_id.clear();
  }
};

// This bench process's identity in its plans and commands: host, pid and a random session number, so that a node
// tells two benches apart (also two with one pid in different namespaces). Every slot of the process shares it.
const std::string& bench_identity() {
  static const std::string id = [] {
    char host[65] = {};
    if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
    std::random_device rd;
    const std::uint64_t session = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.24s:%d:%016llx", host, static_cast<int>(::getpid()),
                  static_cast<unsigned long long>(session));
    return std::string(buf);
  }();
  return id;
}

// A run's token: random, never 0 (0 is "none" to the nodes).
std::uint64_t new_run_token() {
  static std::mt19937_64 gen{std::random_device{}()};
  std::uint64_t t = 0;
  while (t == 0) t = gen();
  return t;
}

bool is_terminal(msg::NodeState s) {
  return s == msg::NS_DONE || s == msg::NS_FAULT || s == msg::NS_REJECTED;
}

msg::RunOutcome outcome_of_state(msg::NodeState s) {
  return s == msg::NS_DONE ? msg::OUTCOME_COMPLETED : s == msg::NS_REJECTED ? msg::OUTCOME_REJECTED
                                                                             : msg::OUTCOME_ERROR;
}

}  // namespace

struct RunSlot::Impl {
  SlotConfig cfg;
  Store store;
  // DDS (declared after the participant: destroyed first).
  std::unique_ptr<dds::Participant> dp;
  std::unique_ptr<dds::PlanWriter> plan_w;
  std::unique_ptr<dds::RunControlWriter> control_w;
  std::unique_ptr<dds::TruthReader> truth_r;
  std::unique_ptr<dds::TelemetryReader> telemetry_r;
  std::unique_ptr<dds::DesignReader> design_r;
  std::unique_ptr<dds::StatusReader> status_r;
  std::unique_ptr<dds::ResultReader> result_r;
  // Local node processes, by role name ("plant", "controller").
  std::map<std::string, std::unique_ptr<NodeProcess>> procs;
  std::map<std::string, Clock::time_point> spawned_at;
  std::map<std::string, std::string> pending_log;  // output of a node not yet attributed to a run
  std::uint32_t control_seq = 0;
  std::uint64_t run_token = 0;  // the current run's token (in its plan and every command)
  std::optional<bool> last_ext_ctl;  // the previous run's ext_ctl
  bool ext_ctl = false;  // this run's controller is external (a profile of kind external): no controller node
  int truth_matches_at_spawn = 0, telemetry_matches_at_spawn = 0;

  explicit Impl(SlotConfig c) : cfg(std::move(c)) {
    dds::ParticipantOptions o;
    o.domain_id = cfg.domain_id;
    o.partition = cfg.partition;
    o.profile_file = cfg.dds_profile;
    o.security_dir = cfg.security_dir;
    o.security_role = cfg.security_role;
    o.name = "finhil-bench-slot" + std::to_string(cfg.index);
    // A short lease: nodes that did not come from this bench (--attach) have no parent-death signal and
    // see its death only when this participant's lease runs out (its RunControl writer is then unmatched and
    // the node stops the run as "bench lost"): 0.6 s, within the 1 s a node may run unsupervised.
    o.lease_s = kBenchLeaseS;
    dp = std::make_unique<dds::Participant>(o);
    plan_w = std::make_unique<dds::PlanWriter>(*dp);
    control_w = std::make_unique<dds::RunControlWriter>(*dp);

    make_data_readers();

    dds::ReaderHooks<msg::NodeStatus> sh;
    sh.on_data = [this](const msg::NodeStatus& s, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(store.mu);
      store.nodes[s.node_name().to_string()] = NodeSeen{s, Clock::now()};
      if (!store.run_id.empty() && s.run_id() == store.run_id && s.run_token() == store.run_token)
        store.run_status[s.node_name().to_string()] = s;
      store.cv.notify_all();
    };
    sh.on_liveliness_changed = [this](const dds::LivelinessStatus& l) {
      std::lock_guard<std::mutex> lk(store.mu);
      store.status_alive = l.alive_count;
      if (l.not_alive_count_change > 0) store.liveliness_lost += l.not_alive_count_change;
      store.cv.notify_all();
    };
    sh.on_requested_deadline_missed = [this](const dds::DeadlineStatus& d) {
      std::lock_guard<std::mutex> lk(store.mu);
      store.deadline_missed = d.total_count;
    };
    status_r = std::make_unique<dds::StatusReader>(*dp, std::move(sh));

    dds::ReaderHooks<msg::RunResult> rh;
    rh.on_data = [this](const msg::RunResult& r, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(store.mu);
      if (r.run_id() != store.run_id || store.run_id.empty() || r.run_token() != store.run_token) return;
      store.results[r.node_name().to_string()] = r;
      store.cv.notify_all();
    };
    result_r = std::make_unique<dds::ResultReader>(*dp, std::move(rh));
  }

  // A series reader's hooks: the batches of the current run appended to `rows`, the writers it matched counted
  // in `matches` (wait_ready), lost batches noted.
  template <class Batch, class Sample>
  dds::ReaderHooks<Batch> series_hooks(std::vector<Sample>& rows, int& matches) {
    dds::ReaderHooks<Batch> h;
    h.on_data = [this, &rows](const Batch& b, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(store.mu);
      if (b.run_id() != store.run_id || store.run_id.empty()) return;
      rows.insert(rows.end(), b.samples().begin(), b.samples().end());
      store.cv.notify_all();
    };
    h.on_subscription_matched = [this, &matches](const dds::MatchedStatus& m) {
      std::lock_guard<std::mutex> lk(store.mu);
      matches = m.total_count;
      store.cv.notify_all();
    };
    h.on_sample_lost = [this](std::int32_t n) {
      std::lock_guard<std::mutex> lk(store.mu);
      store.samples_lost = n;
    };
    return h;
  }

  // Truth, telemetry and design readers. The data readers allow 16 instances (= runs) each
  // (config/dds/*.xml) while the nodes keep their instances registered: the orchestrator therefore replaces
  // the whole slot (participant + nodes) every kRunsPerSlot runs (run_slot.hpp).
  void make_data_readers() {
    design_r.reset();
    telemetry_r.reset();
    truth_r.reset();
    {
      std::lock_guard<std::mutex> lk(store.mu);
      store.truth_matches = 0;
      store.telemetry_matches = 0;
      truth_matches_at_spawn = 0;
      telemetry_matches_at_spawn = 0;
    }
    truth_r = std::make_unique<dds::TruthReader>(*dp, series_hooks<msg::TruthBatch>(store.truth, store.truth_matches));
    telemetry_r = std::make_unique<dds::TelemetryReader>(
        *dp, series_hooks<msg::TelemetryBatch>(store.telemetry, store.telemetry_matches));

    dds::ReaderHooks<msg::Design> dh;
    dh.on_data = [this](const msg::Design& d, const dds::SampleMeta&) {
      std::lock_guard<std::mutex> lk(store.mu);
      if (d.run_id() != store.run_id || store.run_id.empty()) return;
      store.design_json = d.json();
      store.design = d;
      store.cv.notify_all();
    };
    design_r = std::make_unique<dds::DesignReader>(*dp, std::move(dh));

  }

  ~Impl() {
    release_nodes();
    stop_nodes();
  }

  // Tells the nodes this bench is done with them (they serve any bench again; docs/run-protocol.md).
  void release_nodes() noexcept {
    try {
      msg::RunControl c;
      c.command(msg::CMD_RELEASE);
      c.sequence_number(++control_seq);
      c.bench_id(bench_identity());
      c.run_token(run_token);
      if (control_w->write(c)) control_w->wait_for_acknowledgments(std::chrono::milliseconds(300));
    } catch (...) {
    }
  }

  // ---------------------------------------------------------------- nodes
  std::vector<std::string> roles() const {
    std::vector<std::string> r;
    if (!cfg.external_actuator) r.push_back("plant");
    if (!ext_ctl) r.push_back("controller");
    return r;
  }
  static msg::NodeRole role_enum(const std::string& role) {
    return role == "plant" ? msg::ROLE_PLANT : msg::ROLE_CONTROLLER;
  }

  std::vector<std::string> node_args(const std::string& role) const {
    std::vector<std::string> a{"--domain",    std::to_string(cfg.domain_id), "--partition", cfg.partition,
                               "--node-name", role};
    if (!cfg.dds_profile.empty()) {
      a.push_back("--dds-profile");
      a.push_back(cfg.dds_profile);
    }
    if (!cfg.security_dir.empty()) {
      a.push_back("--security");
      a.push_back(cfg.security_dir);
    }
    if (cfg.fresh_nodes) a.push_back("--once");
    const auto& extra = role == "plant" ? cfg.plant_args : cfg.controller_args;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  void collect_log(const std::string& role) {
    auto it = procs.find(role);
    if (it != procs.end() && it->second) pending_log[role] += it->second->take_log();
  }

  void stop_node(const std::string& role) {
    auto it = procs.find(role);
    if (it == procs.end() || !it->second) return;
    const pid_t pid = it->second->pid();
    it->second->stop();
    collect_log(role);
    if (cfg.on_reap) cfg.on_reap(pid);
    procs.erase(it);
  }

  void stop_nodes() {
    for (const auto& r : roles()) stop_node(r);
    stop_node("controller");  // also when the last run's controller was external
  }

  // Starts missing or dead node processes. Returns "" or the reason why not (infrastructure).
  std::string ensure_nodes() {
    if (cfg.attach) return "";
    bool plant_spawned = false, controller_spawned = false;
    // The marks are taken BEFORE spawning: a node that starts and matches its writer before the marks were
    // taken would otherwise count as already matched, and wait_ready() would wait for a match that came
    // ("nodes not ready … no truth writer (writer matches: truth 1 since 1)").
    int truth_mark = 0, telemetry_mark = 0;
    {
      std::lock_guard<std::mutex> lk(store.mu);
      truth_mark = store.truth_matches;
      telemetry_mark = store.telemetry_matches;
    }
    for (const auto& role : roles()) {
      auto& p = procs[role];
      if (p && p->running()) continue;
      if (p) {
        collect_log(role);
        if (cfg.on_reap) cfg.on_reap(p->pid());
        p.reset();
      }
      // FINHIL_BENCH_ID: the node serves this bench from its start (not whichever bench's plan comes first).
      SpawnSpec s{role, role == "plant" ? cfg.plant_exe : cfg.controller_exe, node_args(role),
                  {"FINHIL_BENCH_ID=" + bench_identity()}};
      try {
        p = std::make_unique<NodeProcess>(std::move(s));
      } catch (const std::exception& e) {
        procs.erase(role);
        return e.what();
      }
      pending_log[role] += "# finhil bench: started " + p->command_line() + " (pid " + std::to_string(p->pid()) + ")\n";
      if (cfg.on_spawn) cfg.on_spawn(p->pid(), p->spec().exe);
      spawned_at[role] = Clock::now();
      (role == "plant" ? plant_spawned : controller_spawned) = true;
    }
    // wait_ready() waits for a writer match newer than these marks, so each mark moves only when the node that
    // owns the writer was (re)started: a node that kept running keeps its match (a controller restarted after
    // a crash next to a living plant must not wait for a truth writer that matched long ago).
    std::lock_guard<std::mutex> lk(store.mu);
    if (plant_spawned) truth_matches_at_spawn = truth_mark;
    if (controller_spawned) telemetry_matches_at_spawn = telemetry_mark;
    return "";
  }

  // A local node process that has exited: "plant exited with code 1", else "".
  std::string dead_node() {
    if (cfg.attach) return "";
    for (const auto& role : roles()) {
      auto it = procs.find(role);
      if (it == procs.end() || !it->second) return role + " node not running";
      if (!it->second->running()) return role + " node " + it->second->exit_description();
    }
    return "";
  }

  // The node name that plays `role` (from its status): local nodes are named like their role.
  std::optional<std::string> node_of_role_locked(const std::string& role) const {
    if (!cfg.attach) return role;
    for (const auto& [name, seen] : store.nodes)
      if (seen.status.role() == role_enum(role)) return name;
    return std::nullopt;
  }

  // Waits until every expected node has published a status since it was started and the volatile readers
  // matched their writers. Returns "" or the reason.
  std::string wait_ready(const std::atomic<bool>& stop) {
    const auto deadline = Clock::now() + seconds(cfg.startup_timeout_s);
    std::unique_lock<std::mutex> lk(store.mu);
    for (;;) {
      std::string missing;
      for (const auto& role : roles()) {
        const auto name = node_of_role_locked(role);
        auto it = name ? store.nodes.find(*name) : store.nodes.end();
        const bool seen = it != store.nodes.end() &&
                          (cfg.attach || it->second.rx >= spawned_at[role]) &&
                          it->second.status.state() != msg::NS_ARMED && it->second.status.state() != msg::NS_RUNNING;
        if (!seen) missing += (missing.empty() ? "" : ", ") + role + " status";
      }
      if (!cfg.external_actuator && store.truth_matches <= truth_matches_at_spawn && !(cfg.attach && truth_r->matched() > 0))
        missing += std::string(missing.empty() ? "" : ", ") + "truth writer";
      if (!ext_ctl && store.telemetry_matches <= telemetry_matches_at_spawn &&
          !(cfg.attach && telemetry_r->matched() > 0))
        missing += std::string(missing.empty() ? "" : ", ") + "telemetry writer";
      if (missing.empty()) return "";
      if (stop.load()) return "interrupted";
      lk.unlock();
      const std::string dead = dead_node();
      lk.lock();
      if (!dead.empty()) return dead + " during start-up";
      if (Clock::now() >= deadline) {
        std::ostringstream m;
        m << "nodes not ready after " << cfg.startup_timeout_s << " s (domain " << cfg.domain_id << ", partition '"
          << cfg.partition << "'): no " << missing << " (writer matches: truth " << store.truth_matches << " since "
          << truth_matches_at_spawn << ", telemetry " << store.telemetry_matches << " since " << telemetry_matches_at_spawn
          << ")";
        if (!cfg.security_dir.empty())
          m << "; with --security " << cfg.security_dir << " only nodes whose identity the CA of that directory "
            << "signed are discovered";
        return m.str();
      }
      store.cv.wait_for(lk, std::chrono::milliseconds(10));
    }
  }

  // Publishes a plan; every kPlansPerWriter plans the writer is recreated (its transient-local history of
  // finished runs dies with it; the nodes match the new writer and get the new plan as late joiners).
  static constexpr int kPlansPerWriter = 200;
  int plans_in_writer = 0;
  bool publish_plan(const msg::Plan& m) {
    if (plans_in_writer >= kPlansPerWriter) {
      plan_w.reset();
      plan_w = std::make_unique<dds::PlanWriter>(*dp);
      plan_w->wait_for_matched(static_cast<int>(roles().size()), std::chrono::milliseconds(3000));
      plans_in_writer = 0;
    }
    ++plans_in_writer;
    return plan_w->write(m);
  }

  void send_control(const std::string& run_id, msg::RunCommand cmd, std::int64_t start_ns, const std::string& why) {
    msg::RunControl c;
    c.run_id(run_id);
    c.command(cmd);
    c.start_time_ns(start_ns);
    c.sequence_number(++control_seq);
    c.reason(why);
    c.run_token(run_token);
    c.bench_id(bench_identity());
    control_w->write(c);
  }

  // ---------------------------------------------------------------- one run
  // ---------------------------------------------------------------- one run, in phases
  // prepare (run dir, nodes up and ready, the CAN listener) → arm (plan, ARM → ARMED + Design) → pre-run checks
  // of an external controller → start (START → every node's result, drain) → collect (the store, can.log, an
  // external controller's telemetry) → finish (node health, logs, records). A phase that fails sets the outcome;
  // the later ones see it and only collect and write what there is.
  struct Attempt {
    Attempt(const RunSpec& spec_in, const fs::path& dir, const std::atomic<bool>& stop_flag)
        : spec(spec_in), cprof(spec_in.controller_profile), run_dir(dir), stop(stop_flag) {}
    RunSpec spec;
    const RunControllerProfile& cprof;
    const fs::path& run_dir;
    const std::atomic<bool>& stop;
    const Clock::time_point t0 = Clock::now();
    SlotRunResult res;
    RunData data;
    std::size_t n_ticks = 0;
    bool lockstep = true;
    std::unique_ptr<CanRecorder> rec;
    Clock::time_point rec_opened;
    bool plan_published = false;
    std::size_t lost_before = 0;

    const Plan& plan() const { return spec.plan; }
    const std::string& id() const { return spec.plan.run_id; }
    bool ok() const { return res.outcome.empty(); }
    void fail(const std::string& outcome, const std::string& why, bool infra) {
      if (res.outcome.empty()) {
        res.outcome = outcome;
        res.reason = why;
        res.infrastructure_error = infra;
      }
      data.stop_reasons.push_back("bench: " + why);
    }
  };

  SlotRunResult execute(const RunSpec& spec_in, const fs::path& run_dir, const std::atomic<bool>& stop) {
    Attempt a(spec_in, run_dir, stop);
    ext_ctl = a.cprof.kind == "external";
    if (ext_ctl && !a.cprof.bus.empty() && a.spec.plan.can_uri.empty()) a.spec.plan.can_uri = a.cprof.bus;
    if (a.spec.plan.can_uri.empty()) a.spec.plan.can_uri = cfg.can_uri;
    a.n_ticks = static_cast<std::size_t>(std::llround(a.plan().duration_s / a.plan().control_period_s));
    a.lockstep = a.plan().time_mode == TimeMode::kLockstep;
    prepare(a);
    if (a.ok()) arm(a);
    if (a.ok() && ext_ctl && a.rec) prerun_checks(a);
    // A node that armed while another rejected (or a timeout) must not stay armed: ABORT returns it to IDLE.
    if (!a.ok() && a.plan_published) send_control(a.id(), msg::CMD_ABORT, 0, a.res.reason);
    if (a.ok()) start_and_wait(a);
    collect(a);
    return finish(a);
  }

  // 1. the run directory; nodes up (an external controller: no controller node). Switching between an external
  // and a started controller restarts the slot's nodes, so every node is new and the readers match their writers
  // again. The bench's passive CAN listener opens before ARM.
  void prepare(Attempt& a) {
    reset_run_dir(a.run_dir);
    if (a.id().size() > dds::detail::kMaxRunIdLength)
      a.fail("error", "run_id '" + a.id() + "' longer than " + std::to_string(dds::detail::kMaxRunIdLength) +
                          " bytes (the DDS key limit)", true);
    if (!cfg.attach && last_ext_ctl && *last_ext_ctl != ext_ctl) stop_nodes();
    last_ext_ctl = ext_ctl;
    if (a.ok()) {
      if (const std::string why = ensure_nodes(); !why.empty()) a.fail("error", why, true);
    }
    if (a.ok()) {
      if (const std::string why = wait_ready(a.stop); !why.empty()) a.fail("error", why, dead_node().empty());
    }
    a.rec_opened = Clock::now();
    if (a.ok()) {
      try {
        a.rec = std::make_unique<CanRecorder>(a.plan().can_uri, a.run_dir);
      } catch (const std::exception& e) {
        a.fail("error", e.what(), true);
      }
    }
  }

  // Supervision common to every wait: process exit, liveliness, stop. Returns the reason or "".
  std::string supervise_locked(const Attempt& a, std::unique_lock<std::mutex>& lk) {
    if (a.stop.load()) return "interrupted (signal)";
    if (static_cast<std::size_t>(store.liveliness_lost) > a.lost_before &&
        store.status_alive < static_cast<int>(roles().size()))
      return "node status liveliness lost (lease 500 ms)";
    lk.unlock();
    std::string dead = dead_node();
    lk.lock();
    return dead;
  }
  // A node's outcome for the run: its RunResult, else a terminal status naming the run.
  std::optional<std::pair<msg::RunOutcome, std::string>> node_outcome_locked(const std::string& role) const {
    const auto name = node_of_role_locked(role);
    if (!name) return std::nullopt;
    if (auto it = store.results.find(*name); it != store.results.end())
      return std::make_pair(it->second.outcome(), it->second.reason());
    if (auto it = store.run_status.find(*name); it != store.run_status.end() && is_terminal(it->second.state()))
      return std::make_pair(outcome_of_state(it->second.state()), it->second.detail());
    return std::nullopt;
  }
  bool all_nodes_done_locked() const {
    for (const auto& role : roles())
      if (!node_outcome_locked(role)) return false;
    return true;
  }

  // 2. the plan, ARM → every node ARMED (+ the Design) or rejected
  void arm(Attempt& a) {
    store.begin(a.id());
    run_token = new_run_token();
    {
      std::lock_guard<std::mutex> lk(store.mu);
      a.lost_before = static_cast<std::size_t>(store.liveliness_lost);
      store.run_token = run_token;
    }
    msg::Plan plan_msg = to_msg(a.plan());
    plan_msg.run_token(run_token);
    plan_msg.bench_id(bench_identity());
    if (!publish_plan(plan_msg)) {
      a.fail("error", "DDS refused the plan", true);
      return;
    }
    a.plan_published = true;
    send_control(a.id(), msg::CMD_ARM, 0, "");
    std::unique_lock<std::mutex> lk(store.mu);
    const auto deadline = Clock::now() + seconds(cfg.arm_timeout_s);
    for (;;) {
      std::string rejected;
      bool all_armed = true;
      for (const auto& role : roles()) {
        if (auto o = node_outcome_locked(role); o && o->first != msg::OUTCOME_COMPLETED)
          rejected += (rejected.empty() ? "" : "; ") + role + " " + finhil::dds::to_string(o->first) + ": " + o->second;
        const auto name = node_of_role_locked(role);
        auto it = name ? store.run_status.find(*name) : store.run_status.end();
        if (it == store.run_status.end() || it->second.state() != msg::NS_ARMED) all_armed = false;
      }
      if (!rejected.empty()) {
        const bool is_reject = rejected.find("rejected") != std::string::npos;
        lk.unlock();
        a.fail(is_reject ? "rejected" : "error", "plan not accepted: " + rejected, false);
        return;
      }
      if (all_armed && (ext_ctl || store.design_json)) return;
      if (const std::string why = supervise_locked(a, lk); !why.empty()) {
        lk.unlock();
        a.fail("error", why + " before START", false);
        return;
      }
      if (Clock::now() >= deadline) {
        std::string which;
        for (const auto& role : roles()) {
          const auto name = node_of_role_locked(role);
          auto it = name ? store.run_status.find(*name) : store.run_status.end();
          which += " " + role + "=" + (it == store.run_status.end() ? "no status for this run" : to_string(it->second.state()));
        }
        if (!store.design_json) which += " design=missing";
        lk.unlock();
        std::ostringstream m;
        m << "not armed within " << cfg.arm_timeout_s << " s:" << which;
        a.fail("error", m.str(), false);
        return;
      }
      store.cv.wait_for(lk, std::chrono::milliseconds(10));
    }
  }

  // An external controller's pre-run checks (docs/controller-contract.md §6): before START the bench's listener
  // must see its heartbeat HB_CONTROLLER (fresh, Operational) and the controller disabled: no AMP_CMD with
  // Amp_Enable = 1 for the last `quiet` (the previous run's ramp-down — sensor timeout + ramp, 0.1 s in the
  // SDK — may still be finishing when the next run's check begins). Enabling frames still arriving when the
  // window ends abort the run.
  void prerun_checks(Attempt& a) {
    const RunControllerProfile& cprof = a.cprof;
    const double window = cprof.prerun_window_s > 0.0 ? cprof.prerun_window_s : 1.0;
    const auto deadline = a.rec_opened + seconds(window);
    const auto quiet = std::chrono::duration_cast<Clock::duration>(seconds(std::min(0.3, 0.5 * window)));
    for (;;) {
      const ControllerPresence pr = a.rec->controller_presence();
      const auto now = Clock::now();
      const bool enabling = pr.amp_enable_frames > 0 && now - pr.last_enable < quiet;
      std::ostringstream m;
      if (enabling && now >= deadline) {
        m << "prerun_controller_enabled_early: " << pr.amp_enable_frames
          << " AMP_CMD frame(s) with Amp_Enable = 1 before the run started, the last " << std::fixed
          << std::setprecision(3) << std::chrono::duration<double>(now - pr.last_enable).count()
          << " s ago (the controller must be disabled for " << std::chrono::duration<double>(quiet).count()
          << " s before a run; controller profile '" << cprof.name << "')";
        a.fail("aborted", m.str(), false);
        return;
      }
      if (!enabling && pr.heartbeats >= 2 && now - a.rec_opened >= std::chrono::milliseconds(250)) {
        if (pr.last_state != 0x05) {
          m << "prerun_controller_heartbeat: HB_CONTROLLER (0x702) reports NMT state 0x" << std::hex
            << static_cast<int>(pr.last_state) << std::dec << ", not Operational (0x05)";
          a.fail("aborted", m.str(), false);
        }
        return;
      }
      if (a.stop.load()) {
        a.fail("aborted", "interrupted (signal) before START", false);
        return;
      }
      if (Clock::now() >= deadline) {
        m << "prerun_controller_heartbeat: no controller on " << a.plan().can_uri << ": " << pr.heartbeats
          << " HB_CONTROLLER (0x702) frame(s) within " << window << " s (controller profile '" << cprof.name
          << "' is external: start it first)";
        a.fail("aborted", m.str(), false);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  // 3. START → every node's result (supervised, with a run timeout), then the drain of every series; the nodes'
  // outcomes and the completeness of the data decide the run's outcome.
  void start_and_wait(Attempt& a) {
    const Plan& plan = a.plan();
    std::int64_t start_ns = 0;
    if (!a.lockstep)
      start_ns = hil_io::realtime_now_ns() + static_cast<std::int64_t>(std::max(plan.start_delay_s, 0.25) * 1e9);
    send_control(a.id(), msg::CMD_START, start_ns, "");
    const double timeout =
        cfg.run_timeout_s > 0 ? cfg.run_timeout_s : 20.0 + 3.0 * (plan.duration_s + std::max(plan.start_delay_s, 0.25));
    const auto deadline = Clock::now() + seconds(timeout);
    auto next_progress = Clock::now() + std::chrono::milliseconds(500);
    std::unique_lock<std::mutex> lk(store.mu);
    for (;;) {
      if (all_nodes_done_locked()) break;
      if (cfg.on_progress && Clock::now() >= next_progress) {
        next_progress += std::chrono::milliseconds(500);
        const double t = !store.truth.empty() ? store.truth.back().t_s()
                         : !store.telemetry.empty() ? store.telemetry.back().t_s() : 0.0;
        lk.unlock();
        cfg.on_progress(t, plan.duration_s);
        lk.lock();
        continue;
      }
      if (const std::string why = supervise_locked(a, lk); !why.empty()) {
        lk.unlock();
        a.fail("error", why + " during the run", false);
        send_control(a.id(), msg::CMD_ABORT, 0, why);
        break;
      }
      if (Clock::now() >= deadline) {
        lk.unlock();
        std::ostringstream m;
        m << "run timeout: no result from every node within " << timeout << " s";
        a.fail("error", m.str(), false);
        send_control(a.id(), msg::CMD_ABORT, 0, "bench run timeout");
        break;
      }
      store.cv.wait_for(lk, std::chrono::milliseconds(10));
    }
    if (!lk.owns_lock()) lk.lock();
    // An aborted run (signal, node loss, timeout): the surviving nodes ramp down and disable the amplifier on
    // ABORT; wait (bounded) for their results so the records — the CAN log above all — show how the hardware
    // was left, not just that the bench gave up.
    if (!a.ok()) {
      const auto grace_end =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(cfg.abort_grace_s));
      while (!all_nodes_done_locked() && Clock::now() < grace_end) store.cv.wait_for(lk, std::chrono::milliseconds(10));
    }
    // drain: every sample of each series (bounded)
    if (a.ok()) {
      const auto drain_end = Clock::now() + seconds(cfg.drain_timeout_s);
      for (;;) {
        const bool truth_done =
            cfg.external_actuator || distinct_ticks(store.truth, plan.control_period_s, a.n_ticks) >= a.n_ticks;
        const bool tel_done = ext_ctl || distinct_ticks(store.telemetry, plan.control_period_s, a.n_ticks) >= a.n_ticks;
        if ((truth_done && tel_done) || Clock::now() >= drain_end) break;
        store.cv.wait_for(lk, std::chrono::milliseconds(10));
      }
    }
    // node results → outcome
    for (const auto& role : roles()) {
      auto o = node_outcome_locked(role);
      if (!o) continue;
      a.data.stop_reasons.push_back(role + ": " + finhil::dds::to_string(o->first) +
                                    (o->second.empty() ? "" : ": " + o->second));
      if (a.ok() && o->first != msg::OUTCOME_COMPLETED) {
        a.res.outcome = finhil::dds::to_string(o->first);
        a.res.reason = role + ": " + o->second;
      } else if (a.ok() && !o->second.empty() && a.res.reason.empty()) {
        a.res.reason = role + ": " + o->second;  // a completed run's note (e.g. the pre-run fault reset)
      }
    }
    if (!a.ok()) return;
    const std::size_t nt = distinct_ticks(store.truth, plan.control_period_s, a.n_ticks);
    const std::size_t ne = distinct_ticks(store.telemetry, plan.control_period_s, a.n_ticks);
    if ((!cfg.external_actuator && nt < a.n_ticks) || (!ext_ctl && ne < a.n_ticks)) {
      std::ostringstream m;
      m << "incomplete data after " << cfg.drain_timeout_s << " s: truth " << nt << "/" << a.n_ticks << ", telemetry "
        << ne << "/" << a.n_ticks << " ticks";
      if (store.samples_lost) m << " (" << store.samples_lost << " batches lost by DDS)";
      a.res.outcome = "error";
      a.res.reason = m.str();
      a.data.stop_reasons.push_back("bench: " + m.str());
    }
  }

  // A node that ignored plans or commands of another bench since the previous run's records: this run's stop
  // reasons say so (status.json, the report), naming the intruder. The runs were not disturbed (the node ignored
  // them). Counted from the node's cumulative foreign_plans, so an intrusion between two runs is reported too.
  std::map<std::string, std::uint32_t> foreign_reported;  // node name → foreign_plans already reported
  void note_intrusion(Attempt& a, const std::string& name, const msg::NodeStatus& s) {
    std::uint32_t& reported = foreign_reported[name];
    if (s.foreign_plans() < reported) reported = 0;  // a new node process: its count restarted
    if (s.foreign_plans() == reported) return;
    const std::uint32_t n = s.foreign_plans() - reported;
    reported = s.foreign_plans();
    char tok[24];
    std::snprintf(tok, sizeof tok, "%016llx", static_cast<unsigned long long>(s.foreign_run_token()));
    a.data.stop_reasons.push_back("bench: intrusion: node '" + name + "' ignored " +
                                  std::to_string(n) +
                                  " plan(s)/command(s) of another bench '" + s.foreign_bench() + "' (run token " + tok +
                                  "); it serves bench '" + s.bench_id() + "'");
  }

  // The bus integrity check over what the listener recorded, on its receive stamps (bus_integrity.hpp): a contract
  // id with a second sender or off its schedule makes the run an ERROR "bus integrity" naming the first offending
  // frame — whatever else the run ended with (a rogue command explains a fault). Foreign ids are only reported.
  static void check_integrity(Attempt& a) {
    const fs::path log = a.run_dir / (a.lockstep ? "can.wall.log" : "can.log");
    std::error_code ec;
    if (!fs::exists(log, ec)) return;
    BusIntegrityReport r;
    try {
      r = check_bus_integrity(log, schedule_of(a.plan()));
    } catch (const std::exception& e) {
      a.data.stop_reasons.push_back(std::string("bench: bus integrity not checked: ") + e.what());
      return;
    }
    if (r.foreign_frames > 0)
      a.data.stop_reasons.push_back("bench: bus: " + std::to_string(r.foreign_frames) + " frame(s) of " +
                                    std::to_string(r.foreign_ids.size()) + " id(s) outside the contract, first " +
                                    r.first_foreign->text() + " (reported, not an error)");
    if (r.exempt_violations > 0)
      a.data.stop_reasons.push_back("bench: bus integrity: " + std::to_string(r.exempt_violations) +
                                    " finding(s) on ids the plan's can_faults act on (injected, not an error)");
    if (r.ok()) return;
    const std::string why = "bus integrity: " + std::to_string(r.violations) +
                            " contract frame(s) broke their sender's sequence or schedule; first " + r.first->text();
    a.data.stop_reasons.push_back("bench: " + why);
    a.res.reason = a.res.outcome.empty() || a.res.reason.empty() ? why : why + " (and: " + a.res.reason + ")";
    a.res.outcome = "error";
    a.res.infrastructure_error = false;
  }

  // 4. collect the run's samples and statuses, clean up its DDS state, close can.log; an external controller's
  // telemetry is what the bus carried, its design.json the profile's claim.
  void collect(Attempt& a) {
    {
      std::lock_guard<std::mutex> lk(store.mu);
      a.data.truth = store.truth;
      a.data.telemetry = store.telemetry;
      a.data.design_json = store.design_json;
      a.data.design = store.design;
      for (const auto& [name, r] : store.results) a.data.results.push_back(r);
      const auto rs = roles();
      for (const auto& [name, seen] : store.nodes) {
        auto it = store.run_status.find(name);
        const bool mine = cfg.attach ? (it != store.run_status.end()) : std::find(rs.begin(), rs.end(), name) != rs.end();
        if (!mine) continue;
        a.data.status[name] = it != store.run_status.end() && is_terminal(it->second.state()) ? it->second : seen.status;
        note_intrusion(a, name, seen.status);
      }
    }
    store.end();
    // No dispose(): with Fast DDS 2.9 here a disposed Plan instance stops every later plan from reaching
    // the nodes (measured: ARM then "no plan received"). The writer's history (max_instances 256) is kept
    // bounded by recreating the writer instead (publish_plan).
    const Plan& plan = a.plan();
    if (a.rec) {
      try {
        a.data.bus = a.rec->finish(a.run_dir / "can.log", a.lockstep, plan.duration_s, plan.control_period_s);
      } catch (const std::exception& e) {
        a.fail("error", std::string("can.log: ") + e.what(), true);
      }
      check_integrity(a);
    }
    if (std::error_code tec; a.rec && fs::exists(a.run_dir / "can.log", tec)) {
      try {
        a.data.timing = bus_timing_from_can_log(a.run_dir / "can.log");
      } catch (const std::exception& e) {
        a.data.stop_reasons.push_back(std::string("bench: loop latency not measured: ") + e.what());
      }
    }
    if (!ext_ctl) return;
    std::error_code ec;
    if (fs::exists(a.run_dir / "can.log", ec)) {
      try {
        BusTelemetryStats bs;
        a.data.telemetry = telemetry_from_can_log(a.run_dir / "can.log", a.spec, &bs);
        std::ostringstream m;
        m << "bench: controller '" << a.cprof.name << "' (external): telemetry from the CAN log: " << bs.answered_ticks
          << " ticks answered, " << bs.held_ticks << " held (no answer of their own), " << bs.bad_amp_frames
          << " AMP_CMD frames failed the E2E check";
        a.data.stop_reasons.push_back(m.str());
      } catch (const std::exception& e) {
        a.fail("error", e.what(), false);
      }
    }
    try {
      const plant::PlantParams card = plant::parse_plant_card(plan.plant_card_yaml, a.spec.plant_card_path);
      a.data.design_json = external_design_json(a.spec, card.gear(), card.u_c_max).dump(2);
    } catch (const std::exception& e) {
      a.fail("error", std::string("design.json of the external controller: ") + e.what(), false);
    }
  }

  // 5. nodes in an unknown state are restarted before the next run (with --once they exit by themselves); the
  // logs and the records.
  SlotRunResult finish(Attempt& a) {
    SlotRunResult& res = a.res;
    if (res.outcome.empty()) res.outcome = "completed";
    if (!cfg.attach) {
      const bool unhealthy = res.outcome == "error" || res.outcome == "aborted";
      for (const auto& role : roles()) {
        auto it = procs.find(role);
        if (it == procs.end() || !it->second) continue;
        if (cfg.fresh_nodes) {
          const auto end = Clock::now() + std::chrono::seconds(3);
          while (it->second->running() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
          stop_node(role);
        } else if (unhealthy || !it->second->running()) {
          stop_node(role);
        } else {
          collect_log(role);
        }
      }
    }
    std::map<std::string, std::string> logs;
    for (auto& [role, text] : pending_log) logs[role] = std::move(text);
    pending_log.clear();
    if (cfg.attach)
      logs["bench"] = "# nodes attached (domain " + std::to_string(cfg.domain_id) + ", partition '" + cfg.partition +
                      "'): their logs stay on their hosts\n";
    RunOutcome o;
    o.outcome = res.outcome;
    o.reason = res.reason;
    res.wall_s = std::chrono::duration<double>(Clock::now() - a.t0).count();
    o.wall_s = res.wall_s;
    o.actuator = cfg.external_actuator ? "external" : "emulator";
    o.truth = !cfg.external_actuator;
    o.controller_kind = a.cprof.kind.empty() ? "builtin" : a.cprof.kind;
    o.controller_profile = a.cprof.name;
    try {
      write_run_records(a.run_dir, a.spec, a.data, o, logs, cfg.mcap);
    } catch (const std::exception& e) {
      res.outcome = "error";
      res.reason = std::string("cannot write records: ") + e.what();
      res.infrastructure_error = true;
    }
    return res;
  }
};

RunSlot::RunSlot(SlotConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
RunSlot::~RunSlot() = default;
SlotRunResult RunSlot::execute(const RunSpec& spec, const fs::path& run_dir, const std::atomic<bool>& stop) {
  return impl_->execute(spec, run_dir, stop);
}
void RunSlot::shutdown() { impl_->stop_nodes(); }
const SlotConfig& RunSlot::config() const noexcept { return impl_->cfg; }

}  // namespace finhil::bench
