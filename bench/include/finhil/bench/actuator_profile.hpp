#pragma once
// finhil::bench — actuator profiles (config/actuators/*.yaml, docs/actuator-contract.md §Profiles): which
// actuator a suite runs against, what it can do, and the safety limits the controller node enforces on it.
// Pure: YAML text in, validated struct out; capability negotiation is a function of (profile, run).
//
//   ActuatorProfile p = load_actuator_profile("config/actuators/standin.yaml");   // throws ProfileError
//   Negotiation n = negotiate(p, run);          // kRun / kSkip (reason) / kError (contradiction)
//   if (n.decision == Decision::kRun) { … n.safety (hil_io::SafetyConfig), n.start_plant, n.can_uri … }
//
// Exit-code convention at the CLI: a ProfileError or a kError negotiation is bad input → exit 2.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "finhil/bench/scenario.hpp"
#include "finhil/hil_io/interlocks.hpp"

namespace finhil::bench {

enum class ActuatorKind : std::uint8_t {
  kEmulator,  ///< the bench starts finhil-plant on the run's bus (ground truth available)
  kExternal,  ///< something else answers on `bus` (a real ECU, the stand-in); the bench starts no plant
};
[[nodiscard]] const char* to_string(ActuatorKind k) noexcept;  ///< "emulator" | "external"

/// A validated actuator profile. SI units (the YAML's `_deg` keys are converted).
struct ActuatorProfile {
  std::string name;         ///< `name:` (defaults to the file stem)
  std::string path;         ///< file it came from ("" for parse_actuator_profile of a string)
  std::string description;
  ActuatorKind kind = ActuatorKind::kEmulator;
  /// external: the CAN URI (hil_io bus grammar: socketcan:IFACE | udp://GROUP:PORT?iface=… | inproc://NAME).
  /// emulator: "" = the bench's per-slot udp bus.
  std::string bus;
  std::uint8_t node_id = 1;  ///< CANopen node id of the actuator (the contract fixes 1)

  // capabilities
  bool from_card = false;      ///< emulator: tachometer, potentiometer range and rates come from the plant card
  bool tachometer = true;      ///< TACH (0x281) is sent
  bool load_rig = false;       ///< a load-rig node applies commanded load torques
  std::string load_rig_topic;  ///< DDS topic the load-rig driver subscribes to (load_rig only)
  bool lockstep = false;       ///< SYNC time master (emulator only)
  bool sensor_faults = false;  ///< injects sensor faults on request (emulator only)
  bool ground_truth = false;   ///< publishes the true state (emulator only)

  // sensors and rates (ignored when from_card)
  double pot_range_min_rad = -0.6108652381980153;
  double pot_range_max_rad = 0.6108652381980153;
  double pot_rate_hz = 1000.0;
  double tach_rate_hz = 1000.0;
  double tach_range_radps = 349.0;
  double status_rate_hz = 100.0;
  double heartbeat_rate_hz = 10.0;
  double u_c_max_V = 10.0;   ///< the actuator's own command saturation (informational; 0 = from the card)
  double watchdog_s = 0.05;  ///< the actuator's AMP_CMD watchdog (informational for external actuators)

  // safety (soft limits in SI; gear ratio, pot range/rate and tachometer use are filled by negotiate())
  hil_io::SafetyConfig safety;
  double prerun_window_s = 0.5;  ///< how long the pre-run checks observe the bus before deciding
};

/// A profile that does not parse or validate. what(): "FILE:LINE:COL: KEY: got 'VALUE', expected …"
/// (one line per problem).
class ProfileError : public std::runtime_error {
 public:
  explicit ProfileError(const std::string& what) : std::runtime_error(what) {}
};

/// Load and validate a profile file. Throws ProfileError (file missing, YAML syntax, unknown key, bad value,
/// unknown bus, inconsistent capabilities).
[[nodiscard]] ActuatorProfile load_actuator_profile(const std::string& path);
/// Same, from YAML text; origin names it in messages.
[[nodiscard]] ActuatorProfile parse_actuator_profile(const std::string& yaml_text, const std::string& origin);
/// Resolve `--actuator NAME_OR_PATH`: an existing file path, else config/actuators/NAME.yaml under
/// config_dir (default: FINHIL_CONFIG_DIR env, else ./config). Throws ProfileError when not found.
[[nodiscard]] ActuatorProfile resolve_actuator_profile(const std::string& name_or_path,
                                                       const std::string& config_dir = "");
/// The built-in emulator profile (what the bench uses without --actuator).
[[nodiscard]] ActuatorProfile default_emulator_profile();

enum class Decision : std::uint8_t {
  kRun,    ///< run it
  kSkip,   ///< the actuator lacks something the run needs: skip, with the reason
  kError,  ///< profile and scenario contradict each other: bad input (exit 2)
};
[[nodiscard]] const char* to_string(Decision d) noexcept;  ///< "run" | "skip" | "error"

struct Negotiation {
  Decision decision = Decision::kRun;
  std::string reason;                 ///< why skipped / the contradiction ("" when kRun)
  std::vector<std::string> missing;   ///< capabilities the run requires and the actuator lacks
  bool start_plant = true;            ///< emulator: the bench starts finhil-plant
  bool truth = true;                  ///< ground truth available (run.json "truth")
  std::string can_uri;                ///< the bus to use ("" = the bench's slot bus)
  hil_io::SafetyConfig safety;        ///< for the controller node (gear ratio, pot range, tach use resolved)
  double prerun_window_s = 0.5;
  TimeMode time_mode = TimeMode::kLockstep;  ///< the run's time mode on this target (effective_time_mode)
};

/// The run's time mode on `profile`: the scenario's when it pins `time_mode:`, else the target's — lockstep on
/// an actuator that can be a SYNC time master (the emulator), real time on an external actuator.
[[nodiscard]] TimeMode effective_time_mode(const ActuatorProfile& profile, const RunSpec& run) noexcept;

/// Decide whether `run` can run on `profile`. Never throws (a card that does not parse is a kError).
[[nodiscard]] Negotiation negotiate(const ActuatorProfile& profile, const RunSpec& run);

/// The capabilities the profile provides for this run (sorted names from known_capabilities()).
[[nodiscard]] std::vector<std::string> provided_capabilities(const ActuatorProfile& profile, const RunSpec& run);

/// Multi-line human summary (for `finhil actuator check` and `--dry-run`).
[[nodiscard]] std::string describe(const ActuatorProfile& p);
/// One line: the declared sensor calibration (source, ADC bits, range, gain, offset, LSB) in `s`.
[[nodiscard]] std::string describe_calibration(const hil_io::SafetyConfig& s, bool tachometer);

}  // namespace finhil::bench
