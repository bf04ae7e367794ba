#pragma once
// finhil::bench — the I/O side of actuator profiles: a passive pre-run probe of a bus and the
// `finhil bench run --dry-run` report. Never sends a frame; never enables an amplifier.
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "finhil/bench/actuator_profile.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/hil_io/interlocks.hpp"

namespace finhil::bench {

/// What the probe saw of the sensors' calibration: the raw counts and the actuator's calibrated values, and
/// the same counts converted with the profile's declared calibration (hil_io::pot_counts_to_angle …).
struct CalibrationSeen {
  std::uint64_t pot_frames = 0, tach_frames = 0;
  std::uint16_t pot_counts_min = 0xFFFF, pot_counts_max = 0;  ///< raw Pot_Counts range seen
  double pot_angle_rad = 0.0;         ///< last Pot_Angle (the actuator's calibration)
  double pot_from_counts_rad = 0.0;   ///< last Pot_Counts under the profile's calibration
  double tach_speed_radps = 0.0;      ///< last Tach_Speed
  double tach_from_counts_radps = 0.0;
  /// |Pot_Angle − profile(Pot_Counts)| beyond 2 LSB + 0.05°: the declared calibration does not match the ECU.
  [[nodiscard]] bool pot_mismatch(const hil_io::SafetyConfig& cfg) const noexcept;
};

/// Listen on `uri` for `seconds` and evaluate the pre-run interlock checks with `cfg` (hil_io::SafetySupervisor).
/// `seen` (optional) receives what the sensor frames say about the calibration.
/// Throws std::invalid_argument / std::runtime_error when the bus cannot be opened.
[[nodiscard]] hil_io::PreRunReport probe_pre_run(const std::string& uri, const hil_io::SafetyConfig& cfg,
                                                 double seconds, CalibrationSeen* seen = nullptr);

/// "calibration: … declared …; seen: Pot_Counts 2040..2056, Pot_Angle 0.012 deg, by the profile 0.012 deg …".
[[nodiscard]] std::string describe_calibration_seen(const hil_io::SafetyConfig& cfg, bool tachometer,
                                                    const CalibrationSeen& seen);

/// Human-readable lines for a pre-run report ("  ok   bus_alive  …").
void print_pre_run(const hil_io::PreRunReport& r, std::ostream& out);

/// `--dry-run`: the profile, every run's decision (run / skip + reason / contradiction) with its resolved
/// safety limits, what the bench would start, and — for an external actuator — the pre-run checks on its bus.
/// Returns 0 (all fine), 1 (pre-run checks failed on the bus), 2 (contradictions or bus error).
int dry_run(const ActuatorProfile& profile, const std::vector<const RunSpec*>& runs, std::ostream& out,
            std::ostream& err);

}  // namespace finhil::bench
