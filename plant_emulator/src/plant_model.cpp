// finhil::plant_model — the load of eqs. (13)–(15) and the sensors' ideal calibration.
#include <algorithm>
#include <numbers>

#include "finhil/plant/plant_params.hpp"
#include "finhil/plant/sensor_calibration.hpp"

namespace finhil::plant {

double load_torque(LoadModel model, const std::array<double, 5>& d, double theta_L, double theta_L_dot,
                   double rho_f, double A_R, double U) noexcept {
  return load_coefficient(model, d, theta_L, theta_L_dot) * (0.5 * rho_f * A_R * U * U);  // eq. (13)
}

std::uint32_t pot_full_scale(const PotentiometerParams& pot) noexcept {
  const int bits = std::clamp(pot.adc_bits, 1, 24);
  return (std::uint32_t{1} << bits) - 1U;
}

std::int32_t tach_max_counts(const TachometerParams& tach) noexcept {
  const int bits = std::clamp(tach.adc_bits, 1, 24);
  return (std::int32_t{1} << (bits - 1)) - 1;
}

double pot_lsb(const PotentiometerParams& pot) noexcept {
  return (pot.range_max - pot.range_min) / static_cast<double>(pot_full_scale(pot));
}

double tach_volts_per_radps(const TachometerParams& tach) noexcept {
  // V/krpm → V per rad/s: 1 rad/s = 60/(2π) rpm = 60/(2π·1000) krpm.
  return tach.volts_per_krpm * 60.0 / (2.0 * std::numbers::pi * 1000.0);
}

double tach_lsb_omega(const TachometerParams& tach) noexcept {
  const double lsb_v = tach.v_range / static_cast<double>(tach_max_counts(tach) + 1);
  return lsb_v / tach_volts_per_radps(tach);
}

double pot_counts_to_angle(const PotentiometerParams& pot, std::uint32_t counts) noexcept {
  return pot.range_min + static_cast<double>(counts) * pot_lsb(pot);
}

double tach_counts_to_omega(const TachometerParams& tach, std::int32_t counts) noexcept {
  return static_cast<double>(counts) * tach_lsb_omega(tach);
}

double pot_to_motor(const PlantParams& plant) noexcept {
  return plant.pot.shaft == PotentiometerParams::Shaft::kFin ? 1.0 / plant.gear() : 1.0;
}

}  // namespace finhil::plant
