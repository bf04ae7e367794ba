#pragma once
// finhil::plant — parameters of the fin actuator (the "plant card"), SI units throughout.
// Symbols follow the paper, eqs. (2)–(15). Pure data; loading/validation lives in plant_card.hpp.
#include <array>
#include <cstdint>
#include <string>

namespace finhil::plant {

/// Which torque-coefficient law C_Q(θ_L, θ̇_L) the load uses.
enum class LoadModel : std::uint8_t {
  kEq14,  ///< C_Q = d1 θ + d2 θ³                                   (paper eq. 14)
  kEq15,  ///< C_Q = d1 θ + d2 θ² + d3 θ̇ + d4 θ̇² + d5              (paper eq. 15)
};

/// Fixed-step integrator of the plant (card key `integrator`, optional, default rk4).
enum class Integrator : std::uint8_t {
  kRk4,          ///< classical RK4 on the whole state (reference; every extra)
  kExponential,  ///< exact ZOH exponential of the linear part + Taylor-polynomial forcing of the load (ETD);
                 ///< falls back to RK4 with Coulomb friction, backlash or end stops (docs/plant.md)
};

/// Load-torque coefficients and flow. T_L = C_Q(θ_L, θ̇_L) · ½ ρ_f A_R U².
struct LoadParams {
  LoadModel model = LoadModel::kEq14;
  std::array<double, 5> d{0.0756, -0.6710, 0.0, 0.0, 0.0};  ///< d1..d5 (dimensionless / per rad, per rad/s …)
  double rho_f = 1025.0;  ///< fluid density [kg/m³]
  double A_R = 0.02;      ///< fin area [m²]
  double U = 15.0;        ///< nominal flow speed [m/s]
};

/// Bounds the controllers may assume (Assumption 2): each d_i and U in an interval.
/// Defaults = the reference card: d1, d2 within ±50 % of nominal; d3..d5 (absent from eq. 14) within small
/// absolute bounds (docs/plant.md explains the choice).
struct UncertaintyBox {
  std::array<double, 5> d_min{0.0378, -1.0065, -0.002, -0.001, -0.001};
  std::array<double, 5> d_max{0.1134, -0.3355, 0.002, 0.001, 0.001};
  double U_min = 10.0;  ///< [m/s]
  double U_max = 20.0;  ///< [m/s]
};

/// Potentiometer: measures the fin (load) or the motor shaft angle.
struct PotentiometerParams {
  enum class Shaft : std::uint8_t { kFin, kMotor };
  Shaft shaft = Shaft::kFin;
  double range_min = -0.6108652381980153;  ///< [rad] angle at ADC count 0 (−35°)
  double range_max = 0.6108652381980153;   ///< [rad] angle at full scale (+35°)
  int adc_bits = 12;
  double offset = 0.0;       ///< [rad] additive offset error
  double gain_error = 0.0;   ///< relative (0.01 = +1 %)
  double noise_sigma = 0.0;  ///< [rad] white noise σ before quantisation
  double rate_hz = 1000.0;   ///< sampling rate
};

/// Tachometer on the motor shaft.
struct TachometerParams {
  bool present = true;
  double volts_per_krpm = 3.0;   ///< [V/krpm]
  double v_range = 10.0;         ///< ± full scale [V]
  int adc_bits = 12;
  double noise_sigma = 0.0;      ///< [V] white noise σ
  double ripple_amplitude = 0.0; ///< [V] commutator ripple amplitude
  double ripple_per_rev = 12.0;  ///< ripple cycles per motor revolution
  double rate_hz = 1000.0;
};

/// Extras a real fin has; each is off by default.
struct ExtrasParams {
  double viscous_friction = 0.0;   ///< b_v [N·m·s/rad] on the motor shaft (0 = off)
  double coulomb_friction = 0.0;   ///< T_c [N·m] on the motor shaft (0 = off)
  double coulomb_velocity_scale = 0.1;  ///< ω_s [rad/s]: smooth Coulomb T_c·tanh(ω_m/ω_s)
  double backlash = 0.0;           ///< total gear backlash at the fin [rad] (0 = off)
  double backlash_stiffness = 2.0e4;  ///< gear mesh stiffness at the fin when engaged [N·m/rad]
  double backlash_damping = 2.0;      ///< gear mesh damping at the fin when engaged [N·m·s/rad]
  bool end_stops = false;          ///< mechanical stops at ±theta_L_max
  double end_stop_stiffness = 1.0e5;  ///< [N·m/rad] at the fin when in contact
  double end_stop_damping = 20.0;     ///< [N·m·s/rad] at the fin when in contact
  double amplifier_lag_tau = 0.0;  ///< first-order amplifier lag τ [s] (0 = off)
};

/// The whole plant card.
struct PlantParams {
  // Electrical, eqs. (5)–(7)
  double R_c = 0.299;      ///< armature resistance [Ω]
  double L = 0.082e-3;     ///< armature inductance [H] (0 → eq. 12)
  double K_t = 0.0302;     ///< torque constant [N·m/A]
  double K_e = 0.0302;     ///< back-EMF constant [V·s/rad]
  // Amplifier
  double K_a = 2.4;        ///< amplifier gain, u = K_a u_c
  double u_c_max = 10.0;   ///< command saturation ±u_c,max [V]
  double V_supply = 24.0;  ///< supply limit on u [V]
  // Mechanics, eqs. (2)–(4), (11)
  double I_m = 1.42e-5, I_s1 = 2.0e-6, I_s2 = 8.0e-6, I_s3 = 2.0e-6, I_s4 = 2.0e-5;  ///< [kg·m²]
  double I_L = 5.0e-3;     ///< fin inertia [kg·m²]
  double K1 = 0.1, K2 = 0.1;  ///< gear ratios (θ_L = K1 K2 θ_m)
  double theta_L_max = 0.5235987755982988;  ///< mechanical limit [rad] (30°)
  LoadParams load;
  UncertaintyBox box;
  PotentiometerParams pot;
  TachometerParams tach;
  ExtrasParams extras;
  double dt = 2.0e-5;      ///< integration step [s]
  Integrator integrator = Integrator::kRk4;  ///< optional card key `integrator: rk4 | exponential`

  /// Reflected inertia at the motor, eq. (11).
  [[nodiscard]] constexpr double I_eq() const noexcept {
    const double k1s = K1 * K1;
    return I_m + I_s1 + (I_s2 + I_s3) * k1s + (I_s4 + I_L) * k1s * K2 * K2;
  }
  [[nodiscard]] constexpr double gear() const noexcept { return K1 * K2; }
  /// State-space coefficients of eq. (16)/(17) (K_p→K_t, J_eq→I_eq as the issue corrects).
  [[nodiscard]] constexpr double a1() const noexcept { return -K_t * K_e / (R_c * I_eq()); }
  [[nodiscard]] constexpr double b1() const noexcept { return K_t * K_a / (R_c * I_eq()); }
  [[nodiscard]] constexpr double c1() const noexcept { return -gear() / I_eq(); }
};

/// The hinge-moment coefficient C_Q(θ_L, θ̇_L) of eq. (14) or (15). Inline: the integrator's right-hand side
/// evaluates it at every stage.
[[nodiscard]] inline double load_coefficient(LoadModel model, const std::array<double, 5>& d, double th,
                                             double w) noexcept {
  if (model == LoadModel::kEq14) return th * (d[0] + d[1] * th * th);                // eq. (14)
  return d[0] * th + d[1] * th * th + d[2] * w + d[3] * w * w + d[4];                 // eq. (15)
}

/// T_L = C_Q(θ_L, θ̇_L) · ½ ρ_f A_R U² for given coefficients, angle, rate and flow speed. Pure.
[[nodiscard]] double load_torque(LoadModel model, const std::array<double, 5>& d, double theta_L,
                                 double theta_L_dot, double rho_f, double A_R, double U) noexcept;

}  // namespace finhil::plant
