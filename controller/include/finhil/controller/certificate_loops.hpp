#pragma once
// The augmented sampled loops of the three robust controllers as the certificate engine sees them
// (certificate_augmented.hpp; docs/certificate.md "Augmented loops"): state, law as implemented in
// controllers.cpp, measurement errors and disturbance channels, with the plant as two states (eq. 16) or with
// the armature inductance as a third. Pure math: no I/O.
#include <Eigen/Dense>
#include <limits>

#include "finhil/controller/certificate.hpp"
#include "finhil/controller/certificate_augmented.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::controller {

/// The uncertainty a loop is proved under (motor side).
struct LoopUncertainty {
  double rho_max = 0.0;      ///< ρ_k ∈ [0, rho_max] [V]
  double delta_load = 0.0;   ///< |c1 T_L(x(t))/b1| ≤ ρ_k + delta_load within a step [V] (δ_ρ)
  double delta_input = 0.0;  ///< |input-side error| ≤ delta_input [V]: feed-forward ZOH error (+ the L-term of
                             ///< the reference's jerk, τ_e |x⃛^d|/b1, for the 3-state plant)
  Eigen::Vector2d noise = Eigen::Vector2d::Zero();  ///< |θ_meas − θ| ≤ noise(0) [rad], |ω_meas − ω| ≤ noise(1)
};

/// The plant the disturbances pass through: 2 states [θ̃, ω̃] (A, B of eq. 16) or 3 with j̃ = (K_t/I_eq) ĩ
/// (τ_e = L/R_c): θ̇ = ω, ω̇ = j + c1 T_L, τ_e j̇ = b1 u + a1 ω − j. inductance=true needs L > 0.
struct PlantModel {
  Eigen::MatrixXd A;           ///< p×p
  Eigen::VectorXd B_u, B_w;    ///< command input, load input (equal for 2 states)
  double tau_e = 0.0;
};
[[nodiscard]] PlantModel plant_model(const Design& d, const plant::PlantParams& plant, bool inductance);

/// robust_full_state: z = x̃ (2 or 3), x_m = [θ̃ + n_θ, ω̃ + n_ω], boundary-layer law (RobustFullStateController).
[[nodiscard]] AugmentedLoop full_state_loop(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u,
                                            bool inductance);
/// robust_observer, full order: z = [x̃, ε] with ε = x − x̂⁻ the prediction error (current estimator
/// x̂ = x̂⁻ + L(y − x̂⁻₁)); reduced order: z = [x̃, ē] with ω − x̂2 = ē − l n_θ. 2-state plant only.
[[nodiscard]] AugmentedLoop observer_loop(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u);
/// robust_observer (full order) with the armature inductance: z = [x̃3, ε], the plant's 3 states and the 2-state
/// predictor's error; the predictor's model mismatch along the reference (m_k, at the control instants) and the
/// nominal load it subtracts are held channels into ε (docs/certificate.md, "Armature inductance").
[[nodiscard]] AugmentedLoop observer_loop_inductance(const Design& d, const plant::PlantParams& plant,
                                                     const LoopUncertainty& u, const ReferenceGenerator& ref);
/// robust_output (derivative of the error): z = [x̃, v_{k−1}, e1_{k−1}] (the filter's state and its previous
/// input, e1 = θ̃ + n_θ), law u − u_ff = −W0 e1 − γ (C0 e1 + C1 v_k) with γ as its rule computes it.
[[nodiscard]] AugmentedLoop output_loop(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u,
                                        bool inductance);

/// Extents over E = {zᵀMz ≤ c} (plus the noise) of the law's estimate of the tracking error x̂̃ (where ρ_k is
/// evaluated) and of the estimate's error x̂̃ − x̃, per component (θ, ω).
struct EstimateExtents {
  Eigen::Vector2d estimate = Eigen::Vector2d::Zero(), error = Eigen::Vector2d::Zero();
};
[[nodiscard]] EstimateExtents estimate_extents(const AugmentedLoop& L, const Eigen::MatrixXd& M, double c);

/// robust_full_state on the 3-state plant in the exact 2-D construction (docs/certificate.md, "The 3-state bound on
/// the exact construction"): E = {x̃ᵀMx̃ ≤ c} with |j̃_k − P_j x̃_k| ≤ r_bar at every sample is invariant for the
/// exact 3-state ZOH with the 2-state law. Uses d.sampled (the 2-state certificate) as the start of its fixed point.
struct FullStateLagCertificate {
  bool exists = false;
  std::string reason;
  SampledLoop loop;                                  ///< the loop it was proved for (loop.lag on)
  EllipseCertificate ellipse;
  Eigen::RowVector2d P_j = Eigen::RowVector2d::Zero();  ///< j̃_k's linear prediction from x̃_k [rad/s² per (rad, rad/s)]
  double r_bar = 0.0;                                ///< |j̃_k − P_j x̃_k| ≤ r_bar [rad/s²]
  Eigen::Vector2d memory = Eigen::Vector2d::Zero();  ///< the remainder's effect per step, (e^{A3T})_{x̃,j} r_bar
  double delta_rho = 0.0, delta_input = 0.0;         ///< |load − ρ_k| excess and |input-side error| [V]
  double u_peak = 0.0;                               ///< the largest command inside the set [V]
  int rounds = 0;
};
/// give_up_above_motor_rad: stop the fixed point (not claimed) once a round's bound exceeds it.
[[nodiscard]] FullStateLagCertificate full_state_lag_certificate(
    const Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
    double give_up_above_motor_rad = std::numeric_limits<double>::infinity());

/// robust_full_state with the armature inductance: the 3-state bound next to the 2-state one, the tighter of
/// full_state_lag_certificate and the norm/LDI construction on the 3-state loop. Uses the
/// uncertainty terms the full-state certificate already computed (d.sampled.loop, δ's) plus the reference's
/// jerk term; fills d.sampled.inductance_* (exists, bounds, note). Call after the 2-state certificate.
void full_state_inductance(Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref);

/// max over the reference of |x⃛^d| (motor side) by differences at T/16 closed with the largest change of the
/// difference between sub-steps [rad/s³].
[[nodiscard]] double reference_jerk_max(const Design& d, const ReferenceGenerator& ref);

}  // namespace finhil::controller
