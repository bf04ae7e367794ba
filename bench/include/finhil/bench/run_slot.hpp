#pragma once
// finhil::bench — one execution slot of the orchestrator: its own DDS participant (domain/partition), its own
// CAN bus, its own node processes (or attached remote nodes), running one run at a time per
// docs/run-protocol.md: Plan → ARM → (Design, ARMED) → START → data → RunResult; supervision (process exit,
// status liveliness/deadline, per-run timeout); then the records (docs/records.md).
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <sys/types.h>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

struct SlotConfig {
  int index = 0;                 ///< slot number (0-based), names the CAN bus port offset
  int domain_id = 42;            ///< DDS domain of this slot
  std::string partition = "finhil";
  std::string dds_profile;       ///< "" = finhil::dds resolution (env FINHIL_DDS_PROFILE, localhost.xml)
  std::string security_dir;      ///< "" = no DDS-Security; else the bench and its nodes use DIR's identities
  std::string security_role = "bench";  ///< the bench's identity in security_dir
  std::string can_uri;           ///< the slot's bus (used when the plan names none)
  bool attach = false;           ///< nodes run elsewhere: start nothing, wait for their status
  bool external_actuator = false;  ///< no plant emulator: no truth, no plant node expected
  bool fresh_nodes = false;      ///< start the nodes with --once for every run (else: long-lived per slot)
  bool mcap = true;              ///< write run.mcap with the records (bench/run_mcap.hpp)
  std::string plant_exe, controller_exe;
  std::vector<std::string> plant_args, controller_args;  ///< extra arguments for the node processes
  double startup_timeout_s = 20.0;  ///< nodes must report status (and match) within this
  double arm_timeout_s = 15.0;      ///< ARM → both ARMED (or a rejection)
  double run_timeout_s = 0.0;       ///< START → both results; 0: 20 s + 3 × (duration + start delay)
  double drain_timeout_s = 3.0;     ///< results → all N samples of each series
  double abort_grace_s = 1.0;       ///< after an ABORT (signal, node loss, timeout): wait ≤ this for the nodes
                                    ///< to ramp down, disable and report before the records close
  /// Called when a node process was started / has been reaped (the orchestrator keeps a pid file).
  std::function<void(pid_t, const std::string& exe)> on_spawn;
  std::function<void(pid_t)> on_reap;
  /// During a run, about every 0.5 s: the newest simulated time the bench has received (truth, else telemetry)
  /// and the run's duration [s]. Called from the slot's thread, without the slot's locks held.
  std::function<void(double t_sim_s, double duration_s)> on_progress;
};

/// What the slot reports for one run (the records are on disk when it returns).
struct SlotRunResult {
  std::string outcome;           ///< run.json outcome: completed | error | aborted | rejected
  std::string reason;
  bool infrastructure_error = false;  ///< the bench could not do its part (spawn, DDS, CAN, disk)
  double wall_s = 0.0;
};

/// Runs one slot may execute: the truth/telemetry readers allow 16 instances (runs) each (config/dds/*.xml)
/// and the nodes keep theirs registered, so the orchestrator replaces a slot (new participant, new nodes)
/// after this many runs. (Recreating only the readers was tried: they did not match the nodes' writers again.)
inline constexpr int kRunsPerSlot = 12;

class RunSlot {
 public:
  /// Creates the DDS participant and endpoints (throws std::runtime_error on DDS failure).
  explicit RunSlot(SlotConfig config);
  ~RunSlot();
  RunSlot(const RunSlot&) = delete;
  RunSlot& operator=(const RunSlot&) = delete;

  /// Runs one run and writes its records into run_dir (created / reset). Never throws for a run problem:
  /// the run is then an error with the reason. `stop` (Ctrl-C) aborts the run.
  SlotRunResult execute(const RunSpec& spec, const std::filesystem::path& run_dir, const std::atomic<bool>& stop);
  /// Stops the node processes (end of the suite).
  void shutdown();
  [[nodiscard]] const SlotConfig& config() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace finhil::bench
