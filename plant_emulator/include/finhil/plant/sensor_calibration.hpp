#pragma once
// The sensors' ideal calibration: counts ↔ physical values for the potentiometer and the tachometer of a
// plant card. The emulator's sensor models quantise with it, and the controller side converts readings and
// sizes quantisation bounds with it. Pure functions, real-time safe.
#include <cstdint>

#include "finhil/plant/plant_params.hpp"

namespace finhil::plant {

/// Full-scale count of the pot (2^bits − 1, bits clamped to 1…24).
[[nodiscard]] std::uint32_t pot_full_scale(const PotentiometerParams& pot) noexcept;
/// Largest signed tach count (2^(bits−1) − 1); the smallest is −(this + 1).
[[nodiscard]] std::int32_t tach_max_counts(const TachometerParams& tach) noexcept;
/// One potentiometer step [rad of the measured shaft].
[[nodiscard]] double pot_lsb(const PotentiometerParams& pot) noexcept;
/// Tach volts per rad/s: V_per_krpm · 60 / (2π · 1000).
[[nodiscard]] double tach_volts_per_radps(const TachometerParams& tach) noexcept;
/// One tachometer step [rad/s of the motor].
[[nodiscard]] double tach_lsb_omega(const TachometerParams& tach) noexcept;
/// Counts → angle of the measured shaft [rad] (the ideal calibration: no offset or gain error).
[[nodiscard]] double pot_counts_to_angle(const PotentiometerParams& pot, std::uint32_t counts) noexcept;
/// Counts → motor speed [rad/s].
[[nodiscard]] double tach_counts_to_omega(const TachometerParams& tach, std::int32_t counts) noexcept;
/// Motor radians per radian of the pot's shaft: 1/(K1K2) for a fin-shaft pot, 1 for a motor-shaft pot.
[[nodiscard]] double pot_to_motor(const PlantParams& plant) noexcept;

}  // namespace finhil::plant
