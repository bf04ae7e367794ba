#pragma once
// finhil::bench — scenario suites: YAML → validated, expanded list of runs (no DDS here).
//
// A suite file (docs/scenarios.md, docs/scenario-schema.json) lists scenarios; each scenario may expand into
// many runs through a grid or Monte Carlo sweep. Every run is a RunSpec: a Plan that mirrors
// finhil::msg::Plan (idl/finhil.idl) field by field, plus what the bench and the reporter need besides
// (pass criteria, expect, required capabilities, where it came from).
//
// Units: SI everywhere in these structs (rad, s, m/s, N·m). Degrees only in YAML keys named `_deg` and in the
// pass criteria whose names say `_deg`.
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "finhil/controller/reference.hpp"
#include "finhil/plant/plant_card.hpp"

namespace finhil::bench {

// ---------------------------------------------------------------- Plan (mirrors finhil::msg::Plan)
enum class TimeMode : std::uint8_t { kLockstep, kRealtime };
enum class LoadModelKind : std::uint8_t { kEq14, kEq15 };
enum class SensorFaultKind : std::uint8_t { kTachLoss, kTachStuck, kTachNoiseBurst, kPotStuck, kPotNoiseBurst };
enum class CanFaultKind : std::uint8_t { kDrop, kDelay, kCorrupt, kRepeat, kStuck, kBabble, kBusOff };

struct KeyValue {
  std::string key;
  std::string value;
  bool operator==(const KeyValue&) const = default;
};

/// The reference is the controller's one type (controller/reference.hpp; the plan carries it as
/// msg::ReferenceDef, converted only in finhil/dds/reference_def.hpp). YAML `piecewise` is RefKind::kTable (table
/// from a CSV file).
using RefKind = controller::RefKind;
using RefAxis = controller::RefAxis;
using Reference = controller::Reference;

/// msg::LoadSegment: from t_start_s on, until the next segment.
struct LoadSegment {
  double t_start_s = 0.0;
  LoadModelKind model = LoadModelKind::kEq14;
  std::array<double, 5> d{};
  double extra_torque_nm = 0.0;
};

/// msg::FlowSegment: U ramps linearly to u_mps over ramp_s starting at t_start_s.
struct FlowSegment {
  double t_start_s = 0.0;
  double u_mps = 0.0;
  double ramp_s = 0.0;
};

/// msg::SensorFault. value: noise σ (SI: rad for the pot, rad/s for the tach) or stuck value (SI).
struct SensorFault {
  SensorFaultKind kind = SensorFaultKind::kTachLoss;
  double t_start_s = 0.0;
  double t_end_s = -1.0;  ///< < 0: until the end of the run
  double value = 0.0;
};

inline constexpr std::uint32_t kAnyCanId = 0xFFFFFFFFu;

/// msg::CanFault.
struct CanFault {
  CanFaultKind kind = CanFaultKind::kDrop;
  std::uint32_t can_id = kAnyCanId;  ///< 0xFFFFFFFF: every id
  std::uint8_t node_id = 0;          ///< 0: any node
  double probability = 0.0;
  double delay_s = 0.0;
  double jitter_s = 0.0;
  double t_start_s = 0.0;
  double t_end_s = -1.0;  ///< < 0: until the end of the run
};

/// msg::ControllerSpec.
struct ControllerSpec {
  std::string name;              ///< pid | robust_full_state | robust_output | robust_observer
  std::vector<KeyValue> params;  ///< design parameters (k=v, as `finhil design --param`), sorted by key
};

/// msg::Plan, field by field.
struct Plan {
  std::string run_id;
  std::string suite;
  std::string scenario;
  std::uint64_t seed = 0;
  TimeMode time_mode = TimeMode::kLockstep;
  double duration_s = 0.0;
  double settle_time_s = 0.0;
  double control_period_s = 1e-3;
  double start_delay_s = 0.0;
  std::string plant_card_yaml;  ///< the plant card text (so remote hosts need no file)
  std::vector<KeyValue> plant_overrides;
  ControllerSpec controller;
  Reference reference;
  std::vector<LoadSegment> load;
  std::vector<FlowSegment> flow;
  std::vector<SensorFault> sensor_faults;
  std::vector<CanFault> can_faults;
  std::string can_uri;      ///< empty: the bench assigns the bus of the run's slot
  double watchdog_s = 0.02;
};

// ---------------------------------------------------------------- beyond the Plan
struct SearchSpace;  // scenario_search.hpp: the `search:` block (finhil bench falsify)

/// Pass criteria; an unset criterion is not checked. Names are the YAML / JSON / reporter names.
struct Criteria {
  std::optional<double> rms_fin_error_deg_max;    ///< RMS fin tracking error after settle_time [deg]
  std::optional<double> peak_fin_error_deg_max;   ///< peak |fin error| after settle_time [deg]
  std::optional<double> margin_min;               ///< certificate margin 1 − sup √(V/c), V = x̃ᵀMx̃ (≤ 1)
  std::optional<double> saturation_fraction_max;  ///< fraction of ticks with saturated command [0, 1]
  std::optional<std::uint64_t> deadline_misses_max;
  std::optional<std::uint64_t> e2e_errors_max;
  std::optional<bool> entered_certificate;  ///< x̃ entered the certified region and stayed for t ≥ settle
  /// `margin_min: null`: switch off the reporter's implicit margin_min = 0 for certified designs.
  bool margin_disabled = false;
  /// The reporter's further criteria (docs/reports.md), by name: certified_bound_deg_max, entry_time_s_max,
  /// rms_motor_error_deg_max, peak_motor_error_deg_max, u_rms_V_max, u_peak_V_max, can_errors_max, watchdog_trips_max,
  /// lateness_p99_us_max, lateness_max_us_max, bus_load_percent_max, observer_rms_error_deg_max,
  /// observer_peak_error_deg_max.
  std::map<std::string, double> more;
  bool operator==(const Criteria&) const = default;
};

/// What the suite asserts about the run's verdict.
///  kPass: every criterion holds. kFail: at least one criterion fails (a bad controller is caught).
///  kOutsideCertificate: the reporter's assumption check finds a certificate assumption violated on the run.
///  kError: the run is an ERROR (e.g. a design the controller refuses at design time: run.json outcome
///  error/rejected with the design's message as the reason).
enum class Expect : std::uint8_t { kPass, kFail, kOutsideCertificate, kError };

/// The controller profile a run came from (config/controllers/*.yaml, docs/controller-contract.md); kind "" =
/// none (a plain `controller: {name, params}`). Written to plan.json as "controller_profile".
struct RunControllerProfile {
  std::string name, path;
  std::string kind;                ///< "" | builtin | plugin | external
  std::string bus;                 ///< external: "" = the bench's per-slot bus
  double answer_deadline_s = 0.0;  ///< external, lockstep: AMP_CMD(k) within this after SYNC(k)
  double prerun_window_s = 0.0;    ///< external: pre-run observation (heartbeat, no AMP_CMD enable)
  bool uses_tachometer = true;
  std::string certificate_json;    ///< external: the declared certificate ("" = none)
};

/// One run: a resolved Plan plus criteria, expectation, capabilities and provenance.
struct RunSpec {
  Plan plan;
  Criteria criteria;
  Expect expect = Expect::kPass;
  std::vector<std::string> requires_caps;  ///< sorted, unique: explicit `requires:` ∪ implied (docs)
  /// `time_mode:` was given (scenario or defaults). Otherwise the run's time mode follows the target
  /// (bench::negotiate: lockstep on the emulator, real time on an external actuator; plan.time_mode = lockstep
  /// until then) and lockstep is not a required capability.
  bool time_mode_pinned = false;
  /// The criteria of each target kind ("emulator" | "external", the actuator profile's kind), when the suite
  /// states `criteria_by_target:` (docs/scenarios.md, "Criteria per target"): `criteria:` merged with the
  /// target's block. Empty when it states none. `criteria` holds the emulator's until apply_target_criteria.
  std::map<std::string, Criteria> criteria_by_target;
  std::string description;
  std::string plant_card_path;  ///< resolved path of the plant card file
  std::string source_file;      ///< suite file that defined the scenario
  int source_line = 0;          ///< 1-based line of the scenario entry
  std::size_t index = 0;        ///< index of this run within its scenario's expansion (0 without sweep)
  std::size_t runs_in_scenario = 1;
  std::vector<std::pair<std::string, double>> sweep_values;  ///< the swept values of this run (sweep key, SI)
  /// Which nominal quantities of this run lie outside the plant card's uncertainty box (e.g. "d1=0.2 > 0.1134").
  std::vector<std::string> outside_box;
  std::string compare_group;  ///< runs with the same value are compared side by side ("" = reporter's default)
  double u_c_max_V = 0.0;     ///< the card's command limit (after overrides), for the saturation fraction
  RunControllerProfile controller_profile;  ///< set when the controller comes from a profile
  std::shared_ptr<const SearchSpace> search;  ///< the scenario's `search:` block (null: none; not in plan.json)

};

/// A loaded suite: every run of every scenario, in file order.
struct Suite {
  std::string name;
  std::string path;
  std::string description;
  std::vector<std::string> scenarios;  ///< scenario names in order
  std::vector<RunSpec> runs;
  [[nodiscard]] double total_simulated_s() const noexcept;
};

// ---------------------------------------------------------------- errors
/// One validation problem. line/column are 1-based (0: unknown).
struct Diagnostic {
  std::string file;
  int line = 0;
  int column = 0;
  std::string key;       ///< key path, e.g. "scenarios[2].reference.kind"
  std::string value;     ///< the offending value as written ("" if missing)
  std::string expected;  ///< what would have been accepted
  /// "FILE:LINE:COL: KEY: got 'VALUE', expected EXPECTED"
  [[nodiscard]] std::string message() const;
};

/// Thrown by the loaders: holds EVERY problem found (what() lists them all, one per line).
class ScenarioError : public std::runtime_error {
 public:
  explicit ScenarioError(std::vector<Diagnostic> diagnostics);
  [[nodiscard]] const std::vector<Diagnostic>& diagnostics() const noexcept { return diags_; }

 private:
  std::vector<Diagnostic> diags_;
};

// ---------------------------------------------------------------- API
/// Input limits of the loader (docs/scenarios.md "Limits").
inline constexpr std::size_t kMaxNameBytes = 100;              ///< suite and scenario names
inline constexpr std::uintmax_t kMaxInputFileBytes = 64u << 20;  ///< every YAML and CSV file: 64 MiB
inline constexpr std::size_t kDefaultMaxRuns = 100000;         ///< total runs of all suites of one load
inline constexpr std::size_t kMaxYamlNodes = 1000000;          ///< nodes of one document, aliases expanded

/// What the loader lets a suite reach beyond its own rules (the CLI's --allow-outside, --max-runs,
/// --allow-network).
struct LoadOptions {
  /// File references (plant cards, CSV tables, includes, controller profiles, plugin libraries) must resolve
  /// inside the top suite file's directory tree, finhil's config directory ($FINHIL_CONFIG_DIR, else ./config),
  /// finhil's own tree (the source tree or install prefix of the running executable) or one of these trees.
  std::vector<std::string> allow_outside;
  std::size_t max_runs = kDefaultMaxRuns;  ///< the total over every suite loaded together
  bool allow_network = false;              ///< a can_uri off loopback (udp iface not in 127.0.0.0/8)
};

/// A valid suite or scenario name: 1..100 bytes of letters, digits, '_', '-', '.', not "." or "..", no "..",
/// so that it is one directory name under --out. Returns "" or what is wrong.
[[nodiscard]] std::string name_problem(const std::string& name);

/// Load, validate and expand a suite file. Relative paths inside (plant cards, CSV files, includes) are
/// resolved against the directory of the file that names them. Throws ScenarioError (all problems).
[[nodiscard]] Suite load_suite(const std::string& path, const LoadOptions& options = {});

/// Load several suites; validation errors of all files are collected into one ScenarioError.
[[nodiscard]] std::vector<Suite> load_suites(const std::vector<std::string>& paths, const LoadOptions& options = {});

/// The run's criteria on a target kind ("emulator" | "external"): its `criteria_by_target` entry replaces
/// `criteria`. Returns false (criteria unchanged) when the suite states no criteria for targets.
bool apply_target_criteria(RunSpec& run, const std::string& target_kind);

/// The known controller names, capabilities and sweep keys (for docs, CLI help and tests).
[[nodiscard]] const std::vector<std::string>& known_controllers();
[[nodiscard]] const std::vector<std::string>& known_capabilities();
[[nodiscard]] const std::vector<std::string>& known_criteria();
[[nodiscard]] const std::vector<std::string>& known_criteria_targets();  ///< the keys of `criteria_by_target:`

/// plan.json: every Plan field (IDL names), plus "criteria", "expect", "requires", "sweep", provenance.
[[nodiscard]] nlohmann::json to_json(const RunSpec& run);
/// Inverse of to_json (the reporter reads plan.json with it). Throws std::runtime_error on a bad document.
[[nodiscard]] RunSpec run_spec_from_json(const nlohmann::json& j);

// Enum names as they appear in YAML and JSON.
[[nodiscard]] const char* to_string(TimeMode v) noexcept;
[[nodiscard]] const char* to_string(RefKind v) noexcept;  ///< kTable → "piecewise"
[[nodiscard]] const char* to_string(RefAxis v) noexcept;
[[nodiscard]] const char* to_string(LoadModelKind v) noexcept;
[[nodiscard]] const char* to_string(SensorFaultKind v) noexcept;
[[nodiscard]] const char* to_string(CanFaultKind v) noexcept;
[[nodiscard]] const char* to_string(Expect v) noexcept;

/// Stable 64-bit FNV-1a (used for run ids and default seeds).
[[nodiscard]] std::uint64_t fnv1a64(const std::string& s) noexcept;
/// Levenshtein distance (the "did you mean" of the loader and of the CLI): the plant card loader's.
using plant::edit_distance;

}  // namespace finhil::bench
