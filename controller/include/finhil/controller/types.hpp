#pragma once
// finhil::controller — the data every controller exchanges in its real-time cycle.
// Plain fixed-size structs (Ruckig style): no allocation, no strings in the cycle. SI units, motor side.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>

namespace finhil::controller {

/// Key/value design parameters as `finhil design --param k=v` and msg::ControllerSpec carry them.
using ParamMap = std::map<std::string, std::string>;

/// Raised at setup (make_design / make_controller / ReferenceGenerator) with a message naming the
/// controller, the parameter and the offending value. Never raised in the real-time cycle.
class DesignError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// One measurement as the controller receives it (the node converts pot/tach frames to motor-side values).
struct Measurement {
  double t = 0.0;               ///< sample time [s]
  double theta_m = 0.0;         ///< measured motor angle [rad] (pot reading / (K1 K2) for a fin pot)
  bool theta_m_valid = false;   ///< false: no new/valid pot sample (controller holds its estimate)
  double omega_m = 0.0;         ///< measured motor speed [rad/s] (tachometer)
  bool omega_m_valid = false;   ///< false: tachometer absent / lost / stale
};

/// Motor-angle reference at one instant: x^d = [x1, x2], and ẋ2^d (eq. 18–24).
struct RefSample {
  double x1 = 0.0;      ///< θ_m^d [rad]
  double x2 = 0.0;      ///< θ̇_m^d [rad/s]
  double x2_dot = 0.0;  ///< θ̈_m^d [rad/s²]
};

/// Result code of one cycle (real-time path reports, never throws).
enum class ControlResult : std::uint8_t {
  kOk = 0,
  kSaturated,        ///< command clipped to ±u_c,max
  kStaleAngle,       ///< theta_m_valid == false: the controller predicted / held (observer runs open loop)
  kNoVelocity,       ///< a tachometer controller got omega_m_valid == false: it used its fallback
                     ///< (filtered angle derivative) for this cycle
};

/// The controller's output in one cycle, plus internals for telemetry (msg::TelemetrySample).
struct Command {
  double u_c = 0.0;     ///< amplifier input command [V], already clipped to ±u_c,max
  double xhat1 = 0.0;   ///< state used by the law: θ_m (measured or estimated) [rad]
  double xhat2 = 0.0;   ///< θ̇_m used by the law (tach, filtered derivative or estimate) [rad/s]
  double mu = 0.0;      ///< μ = x̃ᵀPBρ (robust full-state / observer), y~ = Cx̃ for output control
  double p = 0.0;       ///< robust term p [V] (output control: −γ C x̃)
  double rho = 0.0;     ///< bounding function value ρ [V]
  double u_unsat = 0.0; ///< command before clipping [V]
  ControlResult result = ControlResult::kOk;
};

[[nodiscard]] const char* to_string(ControlResult r) noexcept;

}  // namespace finhil::controller
