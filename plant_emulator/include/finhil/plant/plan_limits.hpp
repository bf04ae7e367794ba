#pragma once
// The limits a plan must respect to be run by the nodes, in one place: the scenario loader (`finhil scenario
// check`, `bench run --dry-run`) enforces them with file:line:col before anything starts, and the plant node
// enforces the same ones on the plan it receives. Pure: no I/O, no allocation except the returned messages.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "finhil/plant/plant_params.hpp"

namespace finhil::plant::limits {

inline constexpr double kMaxDuration_s = 86400.0;        ///< a run's duration_s ≤ one day
inline constexpr double kMaxControlPeriod_s = 0.065535;  ///< SYNC carries the period in µs (16 bits)
inline constexpr double kMaxStartDelay_s = 600.0;        ///< start_delay_s ≤ 10 min
inline constexpr double kMaxWatchdog_s = 10.0;           ///< watchdog_s ≤ 10 s
inline constexpr double kMaxCanDelay_s = 10.0;           ///< a CAN fault's delay_s ≤ 10 s
inline constexpr int kMaxAdcBits = 16;                   ///< POT / TACH frames carry 16-bit samples

/// Plant steps per `period`: n ≥ 1 when the period is a whole multiple of the plant step `dt` (relative
/// tolerance 1e-6), else 0.
[[nodiscard]] inline long steps_per_period(double period, double dt) noexcept {
  if (!(period > 0.0) || !(dt > 0.0) || !std::isfinite(period / dt) || period / dt > 1e12) return 0;
  const double r = period / dt;
  const long n = std::lround(r);
  if (n < 1 || std::abs(r - static_cast<double>(n)) > 1e-6 * std::max(1.0, r)) return 0;
  return n;
}

/// One violated limit: the plan field (as the node names it) and why.
struct Problem {
  std::string field;
  std::string why;
};

/// Every limit that ties a plan's control period to its plant card (after overrides): the control period and
/// the sensor periods are whole multiples of the plant step, and the sensor samples fit their frames.
[[nodiscard]] inline std::vector<Problem> card_problems(const PlantParams& pp, double control_period_s) {
  std::vector<Problem> out;
  auto not_multiple = [&](const std::string& field, double period) {
    if (steps_per_period(period, pp.dt) == 0)
      out.push_back({field, "period " + std::to_string(period) + " s is not a multiple of the plant step dt = " +
                                std::to_string(pp.dt) + " s"});
  };
  not_multiple("control_period_s", control_period_s);
  not_multiple("plant_card_yaml pot.rate_hz", 1.0 / pp.pot.rate_hz);
  not_multiple("plant_card_yaml tach.rate_hz", 1.0 / pp.tach.rate_hz);
  if (pp.pot.adc_bits > kMaxAdcBits)
    out.push_back({"plant_card_yaml", "pot.adc_bits > 16 does not fit the POT frame"});
  if (pp.tach.adc_bits > kMaxAdcBits)
    out.push_back({"plant_card_yaml", "tach.adc_bits > 16 does not fit the TACH frame"});
  return out;
}

}  // namespace finhil::plant::limits
