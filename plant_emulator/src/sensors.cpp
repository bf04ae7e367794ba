// finhil::plant — potentiometer and tachometer models with their own seeded generator.
// Generator: xoshiro256** (Blackman & Vigna) seeded through splitmix64; normals by the Marsaglia polar
// method. Both are implemented here, so the streams do not depend on the standard library's distributions
// (std::normal_distribution is implementation-defined). Only +, ×, sqrt (IEEE exact) and log are used.
#include <algorithm>
#include <cmath>

#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/sensor_calibration.hpp"

namespace finhil::plant {

namespace {

inline std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }

inline std::uint64_t splitmix64(std::uint64_t& s) noexcept {
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace

Sensors::Sensors(const PotentiometerParams& pot, const TachometerParams& tach, double gear, std::uint64_t seed)
    : pot_(pot), tach_(tach), gear_(gear), rng_state_{} {
  reseed(seed);
}

void Sensors::reseed(std::uint64_t seed) noexcept {
  std::uint64_t s = seed;
  for (auto& w : rng_state_) w = splitmix64(s);
  has_cached_gaussian_ = false;
  cached_gaussian_ = 0.0;
}

std::uint64_t Sensors::next_u64() noexcept {
  std::uint64_t* s = rng_state_;
  const std::uint64_t result = rotl(s[1] * 5, 7) * 9;
  const std::uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = rotl(s[3], 45);
  return result;
}

double Sensors::next_uniform() noexcept {
  return static_cast<double>(next_u64() >> 11) * 0x1.0p-53;
}

double Sensors::next_gaussian() noexcept {
  if (has_cached_gaussian_) {
    has_cached_gaussian_ = false;
    return cached_gaussian_;
  }
  double v1 = 0.0, v2 = 0.0, s = 0.0;
  do {
    v1 = 2.0 * next_uniform() - 1.0;
    v2 = 2.0 * next_uniform() - 1.0;
    s = v1 * v1 + v2 * v2;
  } while (s >= 1.0 || s == 0.0);
  const double f = std::sqrt(-2.0 * std::log(s) / s);
  cached_gaussian_ = v2 * f;
  has_cached_gaussian_ = true;
  return v1 * f;
}

PotReading Sensors::sample_pot(const PlantState& x) noexcept {
  // Two normals per sample, always (base noise, burst noise): the stream does not depend on faults or σ.
  const double n1 = next_gaussian();
  const double n2 = next_gaussian();
  const double shaft = pot_.shaft == PotentiometerParams::Shaft::kFin ? x.theta_L : x.theta_m;
  double measured = 0.0;
  if (faults_.pot_stuck) {
    measured = faults_.pot_stuck_value;
  } else {
    measured = shaft * (1.0 + pot_.gain_error) + pot_.offset + pot_.noise_sigma * n1 +
               faults_.pot_noise_burst_sigma * n2;
  }
  const std::uint32_t fs = pot_full_scale(pot_);
  const double c = std::nearbyint((measured - pot_.range_min) / pot_lsb(pot_));
  PotReading r;
  if (!(c >= 0.0)) {  // also catches NaN
    r.counts = 0;
    r.out_of_range = true;
  } else if (c > static_cast<double>(fs)) {
    r.counts = fs;
    r.out_of_range = true;
  } else {
    r.counts = static_cast<std::uint32_t>(c);
  }
  r.angle = pot_counts_to_angle(pot_, r.counts);
  r.fin_angle = pot_.shaft == PotentiometerParams::Shaft::kFin ? r.angle : r.angle * gear_;
  return r;
}

TachReading Sensors::sample_tach(const PlantState& x) noexcept {
  const double n1 = next_gaussian();
  const double n2 = next_gaussian();
  TachReading r;
  if (!tach_.present || faults_.tach_loss) {
    r.valid = false;
    return r;
  }
  const double kv = tach_volts_per_radps(tach_);
  double v = 0.0;
  if (faults_.tach_stuck) {
    v = kv * faults_.tach_stuck_value;
  } else {
    v = kv * x.omega_m + tach_.noise_sigma * n1 + kv * faults_.tach_noise_burst_sigma * n2;
    if (tach_.ripple_amplitude > 0.0) v += tach_.ripple_amplitude * std::sin(tach_.ripple_per_rev * x.theta_m);
  }
  const std::int32_t cmax = tach_max_counts(tach_);
  const double lsb_v = tach_.v_range / static_cast<double>(cmax + 1);
  const double c = std::nearbyint(v / lsb_v);
  if (std::isnan(c)) {
    r.counts = 0;
    r.out_of_range = true;
  } else if (c > static_cast<double>(cmax)) {
    r.counts = cmax;
    r.out_of_range = true;
  } else if (c < static_cast<double>(-cmax - 1)) {
    r.counts = -cmax - 1;
    r.out_of_range = true;
  } else {
    r.counts = static_cast<std::int32_t>(c);
  }
  r.omega_m = tach_counts_to_omega(tach_, r.counts);
  return r;
}

}  // namespace finhil::plant
