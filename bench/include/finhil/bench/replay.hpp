#pragma once
// finhil::bench — `finhil replay RUN_DIR` (docs/records.md §Replay): a recorded run checked against a fresh
// execution.
//  * controller replay: the run's plan.json builds a controller exactly as finhil-controller does
//    (controller/node/controller_cycle.hpp, the node's own code), the recorded can.log frames are fed to it in
//    their order (lockstep: a tick is the arrival of SYNC(k)), and every AMP_CMD it produces is compared bit
//    for bit (id, DLC, payload with counter and CRC) with the AMP_CMD recorded after SYNC(k);
//  * full replay: the plan re-runs in lockstep through a RunSlot (real finhil-plant and finhil-controller
//    processes, DDS, udp CAN) into another directory, and the two records are compared (timeseries.csv column
//    by column, can.log payloads, verdict and metrics).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "finhil/hil_io/can_frame.hpp"

namespace finhil::bench {

/// Exit codes of both replays.
enum class ReplayExit : int { kIdentical = 0, kDiffers = 1, kBadInput = 2 };

/// What a replay could not run on: names the file (and key) and why.
struct ReplayInputError {
  std::string message;
};

/// The node options a run's controller had, from the first line of logs/controller.log (the bench writes the
/// node's command line there when it starts the node): --pot-source, --safety, --safety-sensors, --config
/// (controller.pot_source). A long-lived node serves later runs without a new command line in their logs: then
/// the node's defaults (from_log = false).
struct NodeArgs {
  bool from_log = false;
  bool pot_from_counts = true;
  std::string safety_kv;
  bool safety_sensors_from_card = true;
  std::vector<std::string> extra;  ///< the node's arguments except the slot's (--domain, --partition, --node-name,
                                   ///< --dds-profile, --once)
};
/// Parses `# finhil bench: started EXE ARGS… (pid N)` (a missing log: the defaults). Throws
/// std::runtime_error naming the file when an option is malformed.
[[nodiscard]] NodeArgs node_args_from_log(const std::filesystem::path& log);

struct ControllerReplayOptions {
  /// --param k=v: design parameters replacing (or adding to) the plan's; a changed controller.
  std::vector<std::pair<std::string, std::string>> params;
};

struct AmpDiff {
  std::uint64_t tick = 0;
  bool recorded_present = false;  ///< false: no AMP_CMD was recorded for this tick
  hil_io::CanFrame recorded{}, replayed{};
};

struct ControllerReplayResult {
  ReplayExit exit = ReplayExit::kBadInput;
  std::string error;                 ///< kBadInput: what and where
  std::string controller;            ///< the plan's controller name
  double period_s = 0.0;
  std::uint64_t planned_ticks = 0;   ///< N of the plan
  std::uint64_t ticks_compared = 0;  ///< SYNC ticks the replayed controller answered
  std::uint64_t identical = 0;       ///< of which the recorded AMP_CMD is the same bytes
  std::optional<AmpDiff> first_diff;
  /// The node's closing Amp_Enable = 0 frames after the last tick (SafetyGate::send_disable), replayed and
  /// compared with the AMP_CMDs recorded after the last answer.
  std::uint64_t closing_compared = 0, closing_identical = 0;
  std::optional<AmpDiff> closing_diff;
  /// "" when the rebuilt design equals design.json as JSON values (the proof's compute_s and cache excepted),
  /// else the JSON pointer of the first difference.
  std::string design_diff;
  bool node_options_from_log = false;  ///< the node's options came from logs/controller.log (else its defaults)
  std::uint64_t can_log_frames = 0;
};

/// The controller replay of `run_dir` (lockstep runs of built-in or plugin controllers only). Never throws:
/// bad input is kBadInput with the file named in `error`.
[[nodiscard]] ControllerReplayResult replay_controller(const std::filesystem::path& run_dir,
                                                       const ControllerReplayOptions& options);
/// Human-readable summary (both payloads of the first difference decoded to volts).
void print(const ControllerReplayResult& r, const std::filesystem::path& run_dir, std::ostream& out);

struct FullReplayOptions {
  std::filesystem::path out;         ///< where the re-run's record goes ("" = a temporary directory, removed)
  int domain = 100;                  ///< DDS domain of the re-run's slot
  int can_port = 45800;              ///< its bus: udp://239.74.163.2:PORT?iface=127.0.0.1
  double tolerance = 0.0;            ///< |a − b| ≤ tolerance · max(1, |a|) for timeseries numbers (0: exact text)
  std::string bin_dir;               ///< finhil-plant / finhil-controller (default: next to the running exe)
  double startup_timeout_s = 20.0;
};

struct RecordDiff {
  std::string what;  ///< "timeseries.csv row 12 (t_s = 0.011) column u_c_V: 1.5 vs 1.25", …
};

struct FullReplayResult {
  ReplayExit exit = ReplayExit::kBadInput;
  std::string error;
  std::filesystem::path rerun_dir;
  std::string outcome;                     ///< the re-run's run.json outcome
  std::uint64_t rows = 0, columns = 0;     ///< timeseries.csv cells compared
  std::uint64_t can_frames = 0;            ///< can.log frames compared (heartbeats excepted)
  std::size_t metrics = 0;                 ///< scored metrics compared
  std::vector<RecordDiff> diffs;           ///< first difference of each compared record (empty: identical)
};

/// Re-runs the plan of `run_dir` and compares the records. Never throws.
[[nodiscard]] FullReplayResult replay_full(const std::filesystem::path& run_dir, const FullReplayOptions& options);
void print(const FullReplayResult& r, const std::filesystem::path& run_dir, std::ostream& out);

/// The comparisons of replay_full, on two record directories (exposed for tests). Each returns the first
/// difference, or nullopt; counts go to `compared`.
[[nodiscard]] std::optional<RecordDiff> compare_timeseries(const std::filesystem::path& a, const std::filesystem::path& b,
                                                           double tolerance, std::uint64_t& rows, std::uint64_t& columns);
[[nodiscard]] std::optional<RecordDiff> compare_can_logs(const std::filesystem::path& a, const std::filesystem::path& b,
                                                         std::uint64_t& frames);

}  // namespace finhil::bench
