#pragma once
// finhil::bench — writes one run's records exactly per docs/records.md. Every file is written atomically
// (temp file + rename, reports/atomic_file.hpp); run.json is written last, so a directory without run.json is
// an incomplete run (a killed bench) and is never mistaken for a complete one.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <finhil/msg/finhil.h>
#include <nlohmann/json.hpp>

#include "finhil/bench/bus_timing.hpp"
#include "finhil/bench/can_recorder.hpp"
#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

/// Everything the bench collected for one run.
struct RunData {
  std::vector<msg::TruthSample> truth;          ///< every sample received (any order, duplicates allowed)
  std::vector<msg::TelemetrySample> telemetry;
  std::optional<std::string> design_json;       ///< Design.json as published by the controller
  std::optional<msg::Design> design;            ///< the Design sample itself (run.mcap)
  std::map<std::string, msg::NodeStatus> status;  ///< last status of each node, by node name
  std::vector<msg::RunResult> results;          ///< RunResult of each node
  std::vector<std::string> stop_reasons;        ///< why the run ended (bench + nodes)
  std::optional<BusStats> bus;
  std::optional<BusTiming> timing;              ///< loop latency and fault resets, from can.log
};

/// run.json.
struct RunOutcome {
  std::string outcome = "error";  ///< completed | error | aborted | rejected
  std::string reason;
  double wall_s = 0.0;
  std::string actuator = "emulator";  ///< emulator | external
  bool truth = true;
  std::string controller_kind = "builtin";  ///< builtin | plugin | external (docs/controller-contract.md)
  std::string controller_profile;           ///< the controller profile's name ("" = none)
};

/// Column names of timeseries.csv (docs/records.md), in order.
[[nodiscard]] const std::vector<std::string>& timeseries_columns();
/// timeseries.csv: one row per control tick k (t = k·period) that truth or telemetry has, merged by tick
/// k = round(t_s / period). NaN → empty cell; numbers `%.17g`. Later duplicates of a tick replace earlier ones.
[[nodiscard]] std::string timeseries_csv(const std::vector<msg::TruthSample>& truth,
                                         const std::vector<msg::TelemetrySample>& telemetry, double period_s);
/// Number of distinct ticks in [0, n) present in a series.
[[nodiscard]] std::size_t distinct_ticks(const std::vector<msg::TruthSample>& s, double period_s, std::size_t n);
[[nodiscard]] std::size_t distinct_ticks(const std::vector<msg::TelemetrySample>& s, double period_s, std::size_t n);

/// status.json.
[[nodiscard]] nlohmann::json status_json(const RunData& data);
[[nodiscard]] nlohmann::json node_status_json(const msg::NodeStatus& s);
[[nodiscard]] const char* to_string(msg::NodeState s) noexcept;
[[nodiscard]] const char* to_string(msg::NodeRole r) noexcept;

/// Writes plan.json (to_json(spec)), design.json (when received), timeseries.csv, status.json, logs/<node>.log
/// (from `logs`, node → text), run.mcap (unless !mcap; bench/run_mcap.hpp), then run.json (`complete: true`).
/// `dir` must exist; can.log is put there by the CanRecorder. Every file is written atomically. When a record
/// cannot be written (a full disk; or can.log: data.bus->record_error), run.json says `complete: false`,
/// outcome "error" and the error (path, bytes, cause), if it can be written at all, and this throws
/// std::runtime_error "records incomplete: ERROR".
void write_run_records(const std::filesystem::path& dir, const RunSpec& spec, const RunData& data,
                       const RunOutcome& outcome, const std::map<std::string, std::string>& logs, bool mcap = true);

/// Makes `dir` an empty-of-records run directory: removes run.json first (so it is incomplete from now on),
/// then every other file and the logs/ folder. Creates it when missing.
void reset_run_dir(const std::filesystem::path& dir);

}  // namespace finhil::bench
