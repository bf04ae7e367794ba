#pragma once
// finhil::dds::NodeHost — the DDS side of a long-lived finhil node (plant emulator, controller, load rig):
// the run protocol of docs/run-protocol.md, generic over what the node does in a run.
//
//   * joins the domain/partition, publishes NodeStatus (keyed by node name) every status period (≥ 2 Hz,
//     the topic's offered deadline is 500 ms) from its own thread, unregisters it on a clean exit;
//   * takes every Plan (reliable, transient-local: late joiners get it), validates each once through the
//     NodeBehaviour; an unexecutable plan is REJECTED (RunResult + NodeStatus NS_REJECTED, reason), never run;
//   * RunControl ARM(run_id) → NodeBehaviour::arm() (the only setup/allocation point) → NS_ARMED;
//     START → NS_RUNNING, NodeBehaviour::run() on the serving thread; STOP/ABORT during a run set the
//     RunContext stop flag; afterwards RunResult{outcome, reason, t_end_s} and NS_DONE / NS_FAULT;
//   * serves runs one after another until the stop flag (SIGINT/SIGTERM) — or one run with `once`.
// Nothing here runs in a real-time cycle: the behaviour's run() owns its cycle and must only exchange
// atomics / lock-free rings with fill_status() (called on the status thread).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include <finhil/dds/endpoint.hpp>
#include <finhil/dds/participant.hpp>

namespace finhil::dds {

/// Identity and DDS settings every finhil node has (config keys / flags of docs/nodes.md).
struct NodeHostConfig {
  std::string node_name;                   ///< NodeStatus key (< 255 characters)
  msg::NodeRole role = msg::ROLE_PLANT;
  std::string version;                     ///< reported in NodeStatus
  ParticipantOptions dds;                  ///< domain, profile file, partition, participant name
  bool once = false;                       ///< exit after one run (or one rejection)
  std::chrono::milliseconds status_period{100};
  std::chrono::milliseconds plan_wait{5000};  ///< ARM received before its plan: wait this long for it
  std::chrono::milliseconds ack_wait{2000};   ///< before exiting: wait for readers to acknowledge results
  /// The node serves one bench at a time (Plan::bench_id; from the start the one in environment FINHIL_BENCH_ID,
  /// set by a bench for the nodes it spawns): plans and commands of any other bench are ignored and counted in
  /// NodeStatus::foreign_plans. It is free again on that bench's CMD_RELEASE, or (not with FINHIL_BENCH_ID:
  /// such a node stops with its bench) when it is idle and has heard nothing from that bench for this long.
  std::chrono::milliseconds bench_lease{10000};
};

/// A stop request seen during a run (RunControl STOP / ABORT, the process stop flag — SIGINT/SIGTERM, also the
/// parent-death signal of a node the bench spawned —, or the bench's RunControl writer lost its liveliness).
enum class StopRequest : int { kNone = 0, kStop = 1, kAbort = 2, kShutdown = 3, kBenchLost = 4 };
/// The RunResult reason of a run ended by `stop` (a StopRequest as int); "" for kNone.
[[nodiscard]] std::string stop_reason(int stop);

/// A node started by the bench (environment FINHIL_PARENT_PID = the bench's pid): PR_SET_PDEATHSIG (SIGHUP, made
/// into one SIGTERM), so the node's stop handler ends a run the safe way when the bench dies (also when it died
/// before this call).
/// SIGPIPE is ignored in every node: its log pipe to a dead bench returns EPIPE instead of killing it.
/// Returns what was set up, for the node's log ("" when not spawned by a bench).
std::string watch_parent_process();

/// What NodeBehaviour::run() is given.
struct RunContext {
  const msg::Plan& plan;
  std::int64_t start_time_ns = 0;          ///< RunControl START start_time_ns (CLOCK_REALTIME epoch ns)
  const std::atomic<int>& stop;            ///< StopRequest as int; poll it (relaxed) in the cycle
};

/// What a run ended with.
struct RunReport {
  msg::RunOutcome outcome = msg::OUTCOME_COMPLETED;
  std::string reason;
  double t_end_s = 0.0;
};

/// The node-specific part. All methods run on the serving thread except fill_status (status thread).
class NodeBehaviour {
 public:
  NodeBehaviour() = default;
  NodeBehaviour(const NodeBehaviour&) = delete;
  NodeBehaviour& operator=(const NodeBehaviour&) = delete;
  virtual ~NodeBehaviour() = default;
  /// Can this node execute the plan? Empty: yes; otherwise the rejection reason (names the field).
  [[nodiscard]] virtual std::string validate(const msg::Plan& plan) = 0;
  /// Configure for the run (build models, open the CAN bus, size buffers, publish the design …).
  /// An exception rejects the run with its message.
  virtual void arm(const msg::Plan& plan) = 0;
  /// Execute the armed run on the calling thread; returns when it ended.
  [[nodiscard]] virtual RunReport run(const RunContext& ctx) = 0;
  /// Release what arm() acquired (after run(), or when a run is stopped while armed). Never throws.
  virtual void disarm() noexcept = 0;
  /// Fill the node's counters (cycles, misses, lateness, CAN, E2E, watchdog, RSS). Status thread; only
  /// read atomics or lock-free hand-offs here.
  virtual void fill_status(msg::NodeStatus& status) = 0;
};

/// Copies a node's counter reading (any struct with NodeStatus's field names, e.g. hil_io::rt::NodeCounterValues)
/// into its NodeStatus: the fill_status of both finhil nodes.
template <class Values>
void fill_counters(msg::NodeStatus& s, const Values& v) {
  s.cycles(v.cycles);
  s.deadline_misses(v.deadline_misses);
  s.lateness_p50_us(v.lateness_p50_us);
  s.lateness_p99_us(v.lateness_p99_us);
  s.lateness_max_us(v.lateness_max_us);
  s.can_tx(v.can_tx);
  s.can_rx(v.can_rx);
  s.can_errors(v.can_errors);
  s.e2e_errors(v.e2e_errors);
  s.e2e_timeouts(v.e2e_timeouts);
  s.watchdog_trips(v.watchdog_trips);
  s.rss_mib(v.rss_mib);
}

class NodeHost {
 public:
  /// Creates the participant and the plan/run-control readers, status/result writers. Throws
  /// std::runtime_error (profile, participant) or std::invalid_argument (node name too long / empty).
  explicit NodeHost(NodeHostConfig config);
  ~NodeHost();
  NodeHost(const NodeHost&) = delete;
  NodeHost& operator=(const NodeHost&) = delete;

  /// Serve runs until `process_stop` becomes true (or one run with `once`). Returns the exit code of
  /// docs/run-protocol.md: 0 (served / completed), 1 (the `once` run failed or was aborted), 2 (rejected).
  int serve(NodeBehaviour& behaviour, const std::atomic<bool>& process_stop);

  [[nodiscard]] Participant& participant() noexcept { return *participant_; }
  [[nodiscard]] const NodeHostConfig& config() const noexcept { return config_; }
  /// Publish a status now (besides the periodic one), e.g. right after a state change.
  void publish_status_now();

 private:
  enum class Event : std::uint8_t { kPlan, kCommand };
  struct Command {
    msg::RunControl rc;
  };
  void on_plan(const msg::Plan& p);
  void on_command(const msg::RunControl& rc);
  // Under mutex_: is `bench` the bench this node serves (binding a free node to it)? Else counts the intrusion.
  bool own_bench_locked(const std::string& bench, std::uint64_t token, const char* what, const std::string& run_id);
  [[nodiscard]] std::uint64_t token_of_locked(const std::string& run_id) const;
  void on_control_liveliness(const LivelinessStatus& st);
  void status_loop();
  void set_state(msg::NodeState s, const std::string& run_id, const std::string& detail);
  void publish_result(const std::string& run_id, msg::RunOutcome o, const std::string& reason, double t_end);
  void reject(const std::string& run_id, const std::string& reason);
  std::optional<msg::Plan> wait_plan(const std::string& run_id, const std::atomic<bool>& process_stop);
  int handle(const msg::RunControl& rc, const std::atomic<bool>& process_stop, bool& finished_once);

  NodeHostConfig config_;
  NodeBehaviour* behaviour_ = nullptr;  // set by serve() (under status_mutex_)
  std::unique_ptr<Participant> participant_;
  std::unique_ptr<StatusWriter> status_writer_;
  std::unique_ptr<ResultWriter> result_writer_;

  std::mutex mutex_;  // guards everything below (never taken by a real-time cycle)
  std::condition_variable cv_;
  std::map<std::string, msg::Plan> plans_;
  std::deque<std::string> plans_to_validate_;
  std::map<std::string, std::string> verdicts_;  // run_id → "" (ok) or rejection reason
  std::deque<msg::RunControl> commands_;
  std::set<std::string> finished_runs_;
  std::string armed_run_;
  std::string running_run_;
  msg::NodeState state_ = msg::NS_IDLE;
  std::string state_run_id_;
  std::string state_detail_;
  std::string bench_;                               // the bench this node serves ("" none)
  std::chrono::steady_clock::time_point bench_seen_;  // when it was last heard from
  bool bench_pinned_ = false;                       // set by FINHIL_BENCH_ID: no lease
  bool release_pending_ = false;                    // RELEASE came while ARMED/RUNNING: applied when the run ends
  std::uint32_t foreign_plans_ = 0;                 // plans/commands of other benches ignored
  std::string foreign_bench_;
  std::uint64_t foreign_token_ = 0;
  std::atomic<int> run_stop_{0};
  std::atomic<std::uint64_t> deadline_missed_{0};

  std::mutex status_mutex_;  // serialises status writes (status thread vs publish_status_now)
  std::atomic<bool> status_stop_{false};
  std::thread status_thread_;

  // Readers last: they call back into the members above (also from their constructors).
  std::unique_ptr<PlanReader> plan_reader_;
  std::unique_ptr<RunControlReader> control_reader_;
};

/// The run-independent facts every node checks in a plan (docs/run-protocol.md): time mode, duration,
/// control period (SYNC carries it in µs: ≤ 65.535 ms), tick count N = round(duration / T), the CAN URI
/// (`can_override` wins over plan.can_uri; `node=<can_node_id>` is appended to udp/inproc URIs that have
/// none). Throws std::invalid_argument("plan.<field>: why").
struct PlanBasics {
  bool lockstep = true;
  double T = 1e-3;
  std::uint64_t N = 0;
  std::string can_uri;
};
[[nodiscard]] PlanBasics plan_basics(const msg::Plan& plan, const std::string& can_override, int can_node_id);

/// KeyValue sequence → map (later duplicates win).
[[nodiscard]] std::map<std::string, std::string> to_map(const std::vector<msg::KeyValue>& kv);
/// Short human names of the enums (for logs and reasons).
[[nodiscard]] const char* to_string(msg::RunCommand c) noexcept;
[[nodiscard]] const char* to_string(msg::NodeState s) noexcept;
[[nodiscard]] const char* to_string(msg::RunOutcome o) noexcept;

}  // namespace finhil::dds
