#pragma once
// finhil::plant — the fin actuator model (Drake-style: the model holds parameters and is const;
// the state lives in a separate struct the caller owns). Pure: no I/O, no threads, no allocation in step().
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
  double e_stop = 0.0;        ///< ∫ end-stop power dt
};

/// The actuator model. Construct from validated PlantParams.
class FinActuator {
 public:
  explicit FinActuator(PlantParams params);

  [[nodiscard]] const PlantParams& params() const noexcept { return p_; }

  /// Initial state at rest at fin angle theta_L0 [rad].
  [[nodiscard]] PlantState initial_state(double theta_L0 = 0.0) const noexcept;

  /// Advance by exactly one integration step params().dt with the amplifier command u_c held (ZOH).
  /// Real-time safe: no allocation, no exceptions.
  void step(PlantState& x, double u_c, const Disturbance& dist, PlantOutputs* out = nullptr) const noexcept;

  /// Advance by duration (an integer number of steps of params().dt, the last one shortened if needed).
  void advance(PlantState& x, double duration, double u_c, const Disturbance& dist,
               PlantOutputs* out = nullptr) const noexcept;

  /// Stored energy: ½ I_eq ω_m² + ½ L i_a² (+ end-stop spring energy) [J].
  [[nodiscard]] double stored_energy(const PlantState& x) const noexcept;

 private:
  PlantParams p_;
};

/// One potentiometer reading.
struct PotReading {
  std::uint16_t counts = 0;  ///< raw ADC counts
  double angle = 0.0;        ///< physical angle of the measured shaft after calibration [rad]
  double fin_angle = 0.0;    ///< the reading expressed as fin angle [rad]
  bool out_of_range = false;
};

/// One tachometer reading.
struct TachReading {
  std::int16_t counts = 0;   ///< signed raw ADC counts
  double omega_m = 0.0;      ///< motor speed [rad/s] from the counts
  bool out_of_range = false;
};

/// Sensor models with their own seeded noise generator (reproducible bit for bit).
class Sensors {
 public:
  Sensors(const PotentiometerParams& pot, const TachometerParams& tach, double gear, std::uint64_t seed);

  /// Sample the potentiometer from the true state. Real-time safe.
  [[nodiscard]] PotReading sample_pot(const PlantState& x) noexcept;
  /// Sample the tachometer from the true state. Real-time safe.
  [[nodiscard]] TachReading sample_tach(const PlantState& x) noexcept;

  /// Convert raw counts back to physical values (used by the controller side too).
  [[nodiscard]] static double pot_counts_to_angle(const PotentiometerParams& pot, std::uint16_t counts) noexcept;
  [[nodiscard]] static double tach_counts_to_omega(const TachometerParams& tach, std::int16_t counts) noexcept;

 private:
  PotentiometerParams pot_;
  TachometerParams tach_;
  double gear_;
  std::uint64_t rng_state_[4];
  double next_gaussian() noexcept;
};

}  // namespace finhil::plant
