#pragma once
// finhil::plant — the fin actuator model (Drake-style: the model holds parameters and is const;
// the state lives in a separate struct the caller owns). Pure: no I/O, no threads, no allocation in step().
#include <array>
#include <cstdint>

#include "finhil/plant/plant_params.hpp"

namespace finhil::plant {

/// Continuous state of the actuator.
struct PlantState {
  double theta_m = 0.0;   ///< motor angle [rad]
  double omega_m = 0.0;   ///< motor speed [rad/s]
  double i_a = 0.0;       ///< armature current [A]
  double u_amp = 0.0;     ///< amplifier output after the lag [V] (== K_a u_c clamped when lag is off)
  double theta_L = 0.0;   ///< fin angle [rad] (== K1 K2 θ_m without backlash)
  double omega_L = 0.0;   ///< fin rate [rad/s]
  double t = 0.0;         ///< simulated time [s]
};

/// Time-varying disturbance inputs the plant evaluates (from the scenario's schedule).
struct Disturbance {
  LoadModel model = LoadModel::kEq14;
  std::array<double, 5> d{0.0756, -0.6710, 0.0, 0.0, 0.0};
  double U = 15.0;          ///< flow speed [m/s]
  double extra_torque = 0.0;  ///< additional fin torque [N·m] (sudden load change)
};

/// Quantities computed alongside a step (for ground truth, energy balance, logging).
struct PlantOutputs {
  double T_L = 0.0;        ///< load torque at the fin [N·m]
  double u = 0.0;          ///< amplifier voltage applied to the motor [V]
  double u_c_applied = 0.0;  ///< command after saturation [V]
  bool saturated = false;  ///< u_c or V_supply limit active
  bool at_end_stop = false;
  // Energies integrated over the last step [J] (for the energy-balance test).
  double e_electrical = 0.0;  ///< ∫ u i_a dt
  double e_copper = 0.0;      ///< ∫ R_c i_a² dt
  double e_friction = 0.0;    ///< ∫ (friction torque · ω_m) dt, ≥ 0
  double e_load = 0.0;        ///< ∫ K1K2 T_L ω_m dt (work done against the load)
  double e_stop = 0.0;        ///< ∫ end-stop dissipated power dt (damping part; the spring part is stored)
  double e_backlash = 0.0;    ///< ∫ gear-mesh dissipated power dt (backlash model only)
  // Energy balance (K_t = K_e): e_electrical = e_copper + e_friction + e_load + e_stop + e_backlash
  //                                           + Δ stored_energy()   (within the RK4 error).
};

namespace detail {
/// Coefficients of the right-hand side, precomputed once by FinActuator's constructor (internal).
struct PlantCoefficients {
  double R_c = 0, inv_R_c = 0, inv_L = 0, K_e = 0, K_t = 0, b_v = 0, T_c = 0, inv_ws = 0, inv_tau = 0;
  double theta_max = 0, k_stop = 0, c_stop = 0, half_b = 0, k_g = 0, c_g = 0;
  double inv_I_eq = 0, inv_I_ms = 0, inv_I_fin = 0, gear = 0, half_rho_A = 0;
  bool has_L = false, has_lag = false, has_backlash = false, has_stops = false, has_coulomb = false;
};
}  // namespace detail

/// The actuator model. Construct from validated PlantParams.
class FinActuator {
 public:
  explicit FinActuator(PlantParams params);

  [[nodiscard]] const PlantParams& params() const noexcept { return p_; }

  /// Initial state at rest at fin angle theta_L0 [rad].
  [[nodiscard]] PlantState initial_state(double theta_L0 = 0.0) const noexcept;

  /// Advance by exactly one integration step params().dt with the amplifier command u_c held (ZOH).
  /// Real-time safe: no allocation, no exceptions. `out` (optional) also integrates the energies (a little
  /// slower); its T_L/u/flags are evaluated at the end of the step.
  void step(PlantState& x, double u_c, const Disturbance& dist, PlantOutputs* out = nullptr) const noexcept;

  /// Advance by duration (an integer number of steps of params().dt, the last one shortened if needed;
  /// a duration that is a multiple of dt within 1e-9 takes whole steps only). `out`: energies summed over the
  /// steps, instantaneous values at the end. x.t ends at exactly t0 + duration. Real-time safe.
  void advance(PlantState& x, double duration, double u_c, const Disturbance& dist,
               PlantOutputs* out = nullptr) const noexcept;

  /// Stored energy: ½ I_eq ω_m² + ½ L i_a² (+ end-stop spring energy) [J].
  /// With backlash: ½ I_ms ω_m² + ½ I_fin ω_L² + ½ L i_a² + gear-mesh and end-stop spring energy.
  [[nodiscard]] double stored_energy(const PlantState& x) const noexcept;

  /// Instantaneous outputs (T_L, u, saturation, end stop) at state x for command u_c; energies are zero.
  [[nodiscard]] PlantOutputs evaluate(const PlantState& x, double u_c, const Disturbance& dist) const noexcept;

  /// The disturbance that corresponds to the card's nominal load (model, d, U; no extra torque).
  [[nodiscard]] Disturbance nominal_disturbance() const noexcept;

  /// Amplifier target voltage for command u_c: clamp(K_a·clamp(u_c, ±u_c_max), ±V_supply).
  [[nodiscard]] double amplifier_target(double u_c, bool* saturated = nullptr) const noexcept;

  /// Integrate one step of length h (0 < h; used by advance() for a shortened last step). Real-time safe.
  void step_h(PlantState& x, double u_c, const Disturbance& dist, double h, PlantOutputs* out) const noexcept;

  /// Advance by n whole steps of params().dt with u_c held (the fast path of a closed loop: the integrator
  /// loop runs inside, the constants of the step are set up once). The state is bitwise the same as n calls of
  /// step(x, u_c, dist) (x.t too: it ends on the grid k·dt when it started on it). `out` as for advance().
  /// Real-time safe.
  void advance_steps(PlantState& x, long n, double u_c, const Disturbance& dist,
                     PlantOutputs* out = nullptr) const noexcept;  // real-time

  /// Advance by n whole steps of params().dt with u_c held and step k under dist[k] (a schedule sampled at
  /// each step's start, as the plant node steps it: a U(t) ramp changes the load every step). Bitwise the same
  /// as n calls of step(x, u_c, dist[k]) (x.t too); with the exponential integrator the state stays in the
  /// kernel between steps (the fast path for ramps). Real-time safe.
  void advance_steps_varying(PlantState& x, long n, double u_c, const Disturbance* dist) const noexcept;  // real-time

  /// True when steps without PlantOutputs use the exponential integrator (integrator = exponential and no
  /// Coulomb friction, backlash or end stops); false: RK4.
  [[nodiscard]] bool uses_exponential() const noexcept { return use_exp_; }

  /// Coefficients of the exponential integrator (internal; exposed for tests). Linear state z = [θ_m, ω_m,
  /// (i_a if L > 0), (u_amp if lag)], ż = A z + b u* + e_ω n(θ_m, ω_m), n = −K1K2 (T_L + T_extra)/I_eq.
  /// Over one step: z⁺ = Φ z + Γ u* + Σ_k n_k G_k with n(s) ≈ Σ_k n_k s^k (Taylor coefficients along the
  /// trajectory, k ≤ kExpOrder), G_k = ∫₀^dt e^{A(dt−s)} e_ω s^k ds — all from one augmented matrix exponential.
  static constexpr int kExpOrder = 3;
  struct ExpCoefficients {
    int m = 0;                       ///< linear state dimension (2..4)
    double A[4][4]{};                ///< continuous system matrix
    double b[4]{};                   ///< input column (u*)
    double Phi[4][4]{};              ///< e^{A dt}
    double Gamma[4]{};               ///< ∫₀^dt e^{A s} ds · b
    double G[kExpOrder + 1][4]{};    ///< forcing columns for s^k
  };
  [[nodiscard]] const ExpCoefficients& exp_coefficients() const noexcept { return e_; }

 private:
  PlantParams p_;
  // Derived constants (computed once in the constructor).
  double gear_ = 0.0;       // K1 K2
  double I_eq_ = 0.0;       // eq. (11)
  double I_ms_ = 0.0;       // motor-side inertia I_m + I_s1 + (I_s2 + I_s3) K1² (backlash model)
  double I_fin_ = 0.0;      // fin-side inertia I_s4 + I_L (backlash model)
  bool has_L_ = false, has_lag_ = false, has_backlash_ = false, has_stops_ = false, has_coulomb_ = false;
  detail::PlantCoefficients c_{};
  bool use_exp_ = false;
  ExpCoefficients e_{};
  void exp_steps(PlantState& x, long n, double u_target, const Disturbance& dist) const noexcept;
  void exp_load(const PlantState& x, double (&z)[4]) const noexcept;
  void exp_store(PlantState& x, const double (&z)[4], double u_target) const noexcept;
  void advance_time(PlantState& x, double t0, long n) const noexcept;
};

/// One potentiometer reading.
struct PotReading {
  std::uint32_t counts = 0;  ///< raw ADC counts, 0 … 2^adc_bits − 1 (adc_bits ≤ 24)
  double angle = 0.0;        ///< physical angle of the measured shaft after calibration [rad]
  double fin_angle = 0.0;    ///< the reading expressed as fin angle [rad]
  bool out_of_range = false;
};

/// One tachometer reading.
struct TachReading {
  std::int32_t counts = 0;   ///< signed raw ADC counts, −2^(bits−1) … 2^(bits−1) − 1
  double omega_m = 0.0;      ///< motor speed [rad/s] from the counts
  bool out_of_range = false;
  bool valid = true;         ///< false: tachometer absent or lost (fault); counts/omega_m are 0
};

/// Sensor faults a plant node injects (pure state on Sensors; the node switches them by schedule).
/// Values are SI of the measured quantity, as finhil::msg::SensorFault carries them.
struct SensorFaults {
  bool pot_stuck = false;          ///< the pot reports pot_stuck_value instead of the shaft angle
  double pot_stuck_value = 0.0;    ///< [rad] of the measured shaft (quantised like a real reading)
  double pot_noise_burst_sigma = 0.0;   ///< [rad] extra white noise σ (0 = none)
  bool tach_stuck = false;         ///< the tach reports tach_stuck_value instead of ω_m
  double tach_stuck_value = 0.0;   ///< [rad/s] motor speed
  double tach_noise_burst_sigma = 0.0;  ///< [rad/s] extra white noise σ on the speed (0 = none)
  bool tach_loss = false;          ///< the tach delivers nothing (reading.valid = false)
};

/// Sensor models with their own seeded noise generator (reproducible bit for bit).
class Sensors {
 public:
  Sensors(const PotentiometerParams& pot, const TachometerParams& tach, double gear, std::uint64_t seed);

  /// Sample the potentiometer from the true state. Real-time safe.
  [[nodiscard]] PotReading sample_pot(const PlantState& x) noexcept;
  /// Sample the tachometer from the true state. Real-time safe.
  [[nodiscard]] TachReading sample_tach(const PlantState& x) noexcept;

  /// Fault hooks. Real-time safe (plain assignments). Noise draws continue while a fault is active, so the
  /// noise stream after the fault clears is the same as in a run without the fault.
  void set_faults(const SensorFaults& f) noexcept { faults_ = f; }
  void clear_faults() noexcept { faults_ = SensorFaults{}; }
  [[nodiscard]] const SensorFaults& faults() const noexcept { return faults_; }

  /// Re-seed the generator (same seed → same sequence, bit for bit).
  void reseed(std::uint64_t seed) noexcept;
  /// Draws from the generator (exposed for tests / other pure models): uniform in [0, 1) with 53 bits,
  /// and standard normal (Marsaglia polar method).
  [[nodiscard]] double next_uniform() noexcept;
  [[nodiscard]] double next_normal() noexcept { return next_gaussian(); }

  [[nodiscard]] const PotentiometerParams& pot_params() const noexcept { return pot_; }
  [[nodiscard]] const TachometerParams& tach_params() const noexcept { return tach_; }

 private:
  PotentiometerParams pot_;
  TachometerParams tach_;
  double gear_;
  std::uint64_t rng_state_[4];
  double next_gaussian() noexcept;
  std::uint64_t next_u64() noexcept;
  double cached_gaussian_ = 0.0;
  bool has_cached_gaussian_ = false;
  SensorFaults faults_{};
};

}  // namespace finhil::plant
