#pragma once
// Reference generator: evaluates x^d, ẋ^d, ẍ^d analytically from a definition (the plan carries definitions,
// not samples). Mirrors finhil::msg::Reference (idl/finhil.idl) without depending on DDS.
//
// Kinds (every one is C² in time except at table knots, where ẍ jumps but stays finite):
//   constant   x = offset
//   sine       x = offset + A sin(2π f t + φ)
//   step       offset before t_start; then a quintic (minimum-jerk) transition s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ of
//              height A over ramp_s (ramp_s = 0 → kDefaultEdge = 20 ms), then offset + A
//   chirp      offset + A sin(φ + 2π(f0 τ + (f1 − f0) τ² / (2 sweep_s))), τ = clamp(t − t_start, 0, sweep_s),
//              continuing at f1 after the sweep (phase continuous); before t_start: offset + A sin(φ)
//   square     offset ± A with quintic edges of duration ramp_s (0 → min(20 ms, period/4)); the rising edge
//              starts at t = −φ/(2πf) (mod period), the value before it is −A
//   trapezoid  offset before t_start; quintic rise over ramp_s to offset + A, plateau hold_s, quintic fall
//              over ramp_s, offset afterwards ("smoothed trapezoid": velocity and acceleration continuous)
//   table      monotone cubic Hermite (Fritsch–Carlson) through (table_t_s, table_value_rad); held constant
//              outside the table
// axis = fin → values are fin angles, converted to motor angle by dividing by K1 K2.
#include <cstdint>
#include <string>
#include <vector>

#include "finhil/controller/types.hpp"

namespace finhil::controller {

enum class RefKind : std::uint8_t { kConstant, kSine, kStep, kChirp, kSquare, kTrapezoid, kTable };
enum class RefAxis : std::uint8_t { kFin, kMotor };

/// The one reference definition of finhil: scenarios (bench), the plan (msg::ReferenceDef on the wire, converted
/// in finhil/dds/reference_def.hpp), the plugin ABI and the controllers. Default: hold 0 on the fin axis.
struct Reference {
  RefKind kind = RefKind::kConstant;
  RefAxis axis = RefAxis::kFin;
  double amplitude_rad = 0.0;
  double offset_rad = 0.0;
  double frequency_hz = 0.0;
  double frequency_end_hz = 0.0;
  double phase_rad = 0.0;
  double t_start_s = 0.0;
  double ramp_s = 0.0;
  double hold_s = 0.0;
  double sweep_s = 0.0;
  std::vector<double> table_t_s;
  std::vector<double> table_value_rad;
};

[[nodiscard]] const char* to_string(RefKind k) noexcept;
[[nodiscard]] const char* to_string(RefAxis a) noexcept;
/// "constant|sine|step|chirp|square|trapezoid|table" → kind; throws DesignError naming the value.
[[nodiscard]] RefKind parse_ref_kind(const std::string& s);
/// "fin|motor" → axis; throws DesignError.
[[nodiscard]] RefAxis parse_ref_axis(const std::string& s);

/// The largest |x^d| of a reference on its own axis [rad]: |offset| + |amplitude| (constant: |offset|; table:
/// the largest |value + offset|, the monotone interpolation does not overshoot).
[[nodiscard]] double peak_abs_on_axis(const Reference& ref) noexcept;
/// The same on the fin [rad] (θ_L = gear · θ_m for a motor-axis reference).
[[nodiscard]] double peak_abs_fin(const Reference& ref, double gear) noexcept;

/// The paper's command: 5 sin(2π·3t) degrees on the given axis (the paper: motor angle).
[[nodiscard]] Reference paper_reference(RefAxis axis);

class ReferenceGenerator {
 public:
  static constexpr double kDefaultEdge = 0.02;  ///< [s] edge time when ramp_s = 0 (step, square)

  /// Validates the definition (throws DesignError naming the field and value); gear = K1 K2 (> 0).
  ReferenceGenerator(Reference ref, double gear);

  /// Motor-angle reference x^d, ẋ^d, ẍ^d at time t. Real-time: no allocation.
  [[nodiscard]] RefSample motor(double t) const noexcept;
  /// The same on the reference's own axis (fin or motor). Real-time.
  [[nodiscard]] RefSample on_axis(double t) const noexcept;
  [[nodiscard]] const Reference& definition() const noexcept { return ref_; }
  [[nodiscard]] double gear() const noexcept { return gear_; }
  /// A horizon that covers the reference's behaviour (for design ranges): periodic kinds one period
  /// (at least 1 s), transitional kinds until they settle + 0.5 s.
  [[nodiscard]] double natural_horizon() const noexcept;

 private:
  Reference ref_;
  double gear_;
  double scale_;  // 1 (motor axis) or 1/gear (fin axis)
  std::vector<double> slopes_;  // table: Hermite tangents
  double edge_ = 0.0;
};

}  // namespace finhil::controller
