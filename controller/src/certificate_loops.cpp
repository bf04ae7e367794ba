// The augmented loops of the robust controllers for the certificate engine (docs/certificate.md, "Augmented
// loops"). Each builder mirrors the controller's update() in controllers.cpp; the tests compare them.
#include "finhil/controller/certificate_loops.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>

#include "design_internal.hpp"
#include "finhil/controller/linalg.hpp"

namespace finhil::controller {

namespace {
using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

/// Exact ZOH of the plant's command input.
void zoh(const PlantModel& pm, double T, MatrixXd& Phi, VectorXd& Gam) {
  const Discrete dz = discretize_zoh(pm.A, MatrixXd(pm.B_u), T);
  Phi = dz.Phi;
  Gam = dz.Gamma.col(0);
}

/// The disturbance channels of a loop whose first p states are the plant's: the load (into the mechanics,
/// |w| ≤ ρ_k + δ_load) and the input-side error (|w| ≤ δ_input); on 2 states they share B and are one channel.
void plant_channels(AugmentedLoop& L, const PlantModel& pm, const LoopUncertainty& u, const MatrixXd& E_load,
                    const MatrixXd& E_input) {
  L.A_p = pm.A;
  const bool same = (pm.B_u - pm.B_w).norm() == 0.0 && (E_load - E_input).norm() == 0.0;
  // With the inductance the kernels turn within a step (τ_e < T): two pieces per step instead of one.
  const int pieces = pm.A.rows() == 3 ? 2 : 1;
  if (same) {
    L.channels.push_back({"load+input", pm.B_w, E_load, u.delta_load + u.delta_input, 1.0, false, pieces});
  } else {
    L.channels.push_back({"load", pm.B_w, E_load, u.delta_load, 1.0, false, pieces});
    if (u.delta_input > 0.0) L.channels.push_back({"input", pm.B_u, E_input, u.delta_input, 0.0, false, pieces});
  }
}

/// The observer's law on the loop: boundary layer with the design's K, S = BᵀP, ε; the pot's error only.
void observer_law(AugmentedLoop& L, const Design& d, const LoopUncertainty& u, const MatrixXd& A_p) {
  L.K = d.K;
  L.S = d.B.transpose() * d.P;
  L.gain = AugmentedLoop::Gain::kBoundaryLayer;
  L.epsilon = d.full_state().epsilon;
  L.rho_max = u.rho_max;
  L.A_p = A_p;
  L.noise = Eigen::VectorXd::Constant(1, u.noise(0));
}

std::vector<std::string> plant_names(int p) {
  std::vector<std::string> n{"theta_m_err_rad", "omega_m_err_radps"};
  if (p == 3) n.push_back("j_err_radps2");
  return n;
}
}  // namespace

PlantModel plant_model(const Design& d, const plant::PlantParams& plant, bool inductance) {
  PlantModel pm;
  if (!inductance) {
    pm.A = d.A;
    pm.B_u = d.B;
    pm.B_w = d.B;
    return pm;
  }
  pm.tau_e = plant.L / plant.R_c;
  pm.A = MatrixXd::Zero(3, 3);
  pm.A(0, 1) = 1.0;
  pm.A(1, 2) = 1.0;
  pm.A(2, 1) = d.a1 / pm.tau_e;
  pm.A(2, 2) = -1.0 / pm.tau_e;
  pm.B_u = VectorXd::Zero(3);
  pm.B_u(2) = d.b1 / pm.tau_e;
  pm.B_w = VectorXd::Zero(3);
  pm.B_w(1) = d.b1;
  return pm;
}

AugmentedLoop full_state_loop(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u, bool inductance) {
  const PlantModel pm = plant_model(d, plant, inductance);
  const auto p = pm.A.rows();
  AugmentedLoop L;
  L.T = d.control_period;
  L.state_names = plant_names(static_cast<int>(p));
  MatrixXd Phi;
  VectorXd Gam;
  zoh(pm, L.T, Phi, Gam);
  L.A = Phi;
  L.N = MatrixXd::Zero(p, 2);
  L.G_v = Gam;
  L.C_m = MatrixXd::Zero(2, p);
  L.C_m(0, 0) = L.C_m(1, 1) = 1.0;
  L.D_m = MatrixXd::Identity(2, 2);
  L.K = d.K;
  L.S = d.B.transpose() * d.P;
  L.noise = u.noise;
  L.gain = AugmentedLoop::Gain::kBoundaryLayer;
  L.epsilon = d.full_state().epsilon;
  L.rho_max = u.rho_max;
  const MatrixXd I = MatrixXd::Identity(p, p);
  plant_channels(L, pm, u, I, I);
  return L;
}

AugmentedLoop observer_loop(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u) {
  const PlantModel pm = plant_model(d, plant, false);
  AugmentedLoop L;
  L.T = d.control_period;
  MatrixXd Phi;
  VectorXd Gam;
  zoh(pm, L.T, Phi, Gam);
  observer_law(L, d, u, pm.A);
  const MatrixXd I2 = MatrixXd::Identity(2, 2);
  if (d.observer().variant == ObserverVariant::kFullOrder) {
    // x̂ = x̂⁻ + L(θ + n − x̂⁻₁): x − x̂ = (I − L C) ε − L n; x̂⁻⁺ = Φ x̂ + Γ u + Γ e_nom(x̂) (controllers.cpp).
    const Eigen::Vector2d Lg = d.observer().G_discrete;
    Eigen::Matrix2d ILC = Eigen::Matrix2d::Identity();
    ILC.col(0) -= Lg;
    L.state_names = {"theta_m_err_rad", "omega_m_err_radps", "theta_m_pred_err_rad", "omega_m_pred_err_radps"};
    L.A = MatrixXd::Zero(4, 4);
    L.A.topLeftCorner(2, 2) = Phi;
    L.A.bottomRightCorner(2, 2) = Phi * ILC;
    L.N = MatrixXd::Zero(4, 1);
    L.N.bottomRows(2) = -Phi * Lg;
    L.G_v = VectorXd::Zero(4);
    L.G_v.head(2) = Gam;
    L.C_m = MatrixXd::Zero(2, 4);
    L.C_m.leftCols(2) = I2;
    L.C_m.rightCols(2) = -ILC;
    L.D_m = MatrixXd(Lg);
    MatrixXd El = MatrixXd::Zero(4, 2), Ef = MatrixXd::Zero(4, 2), En = MatrixXd::Zero(4, 2);
    El.topRows(2) = I2;
    El.bottomRows(2) = I2;
    Ef.topRows(2) = I2;
    En.bottomRows(2) = I2;
    L.channels.push_back({"load", pm.B_w, El, u.delta_load, 1.0, false});
    L.channels.push_back({"feedforward", pm.B_u, Ef, u.delta_input, 0.0, false});
    L.channels.push_back({"nominal_load_at_estimate", pm.B_w, En, 0.0, 1.0, true});
  } else {
    // x̂1 = θ + n; x̂2_k = φ22 x̂2 + Γ2 w + l (y_k − y_{k−1} − φ12 x̂2 − Γ1 w) → ω − x̂2 = ē − l n with
    // ē⁺ = (φ22 − l φ12) ē + l (1 − φ22 + l φ12) n + (d2 − l d1).
    const double l = d.observer().G_discrete(1), a = Phi(1, 1) - l * Phi(0, 1);
    L.state_names = {"theta_m_err_rad", "omega_m_err_radps", "omega_m_est_err_rad"};
    L.A = MatrixXd::Zero(3, 3);
    L.A.topLeftCorner(2, 2) = Phi;
    L.A(2, 2) = a;
    L.N = MatrixXd::Zero(3, 1);
    L.N(2, 0) = l * (1.0 - a);
    L.G_v = VectorXd::Zero(3);
    L.G_v.head(2) = Gam;
    L.C_m = MatrixXd::Zero(2, 3);
    L.C_m(0, 0) = 1.0;
    L.C_m(1, 1) = 1.0;
    L.C_m(1, 2) = -1.0;
    L.D_m = MatrixXd(2, 1);
    L.D_m << 1.0, l;
    MatrixXd El = MatrixXd::Zero(3, 2), Ef = MatrixXd::Zero(3, 2), En = MatrixXd::Zero(3, 2);
    El.topRows(2) = I2;
    El(2, 0) = -l;
    El(2, 1) = 1.0;
    Ef.topRows(2) = I2;
    En(2, 0) = -l;
    En(2, 1) = 1.0;
    L.channels.push_back({"load", pm.B_w, El, u.delta_load, 1.0, false});
    L.channels.push_back({"feedforward", pm.B_u, Ef, u.delta_input, 0.0, false});
    L.channels.push_back({"nominal_load_at_estimate", pm.B_w, En, 0.0, 1.0, true});
  }
  return L;
}

namespace {

/// What both observer loops with the inductance start from: the 3-state and 2-state plants at the control period
/// (ZOH) and the projection P = [I 0] of the 3-state error on the two the observer estimates.
struct ThreeStateZoh {
  PlantModel p3, p2;
  MatrixXd Phi3, Phi, P;
  VectorXd Gam3, Gam;
  ThreeStateZoh(const Design& d, const plant::PlantParams& plant)
      : p3(plant_model(d, plant, true)), p2(plant_model(d, plant, false)), P(MatrixXd::Zero(2, 3)) {
    zoh(p3, d.control_period, Phi3, Gam3);
    zoh(p2, d.control_period, Phi, Gam);
    P(0, 0) = P(1, 1) = 1.0;
  }
};

/// The reduced-order observer (x̂1 = y, the velocity recursion of update()) against the 3-state plant: z = [x̃3, ē],
/// ē = ω − x̂2 + l n as for 2 states. With D = PΦ3 − ΦP, D_g = PΓ3 − Γ and the row ℓ = [−l, 1] (ē's combination of
/// the step's angle and velocity errors):
///   ē⁺ = ℓD x̃3 + a ē + l(1 − a) n + ℓD_g v + ℓP d_load − ℓΓ e_nom + m_k,   a = φ22 − l φ12,
///   m_k = ℓD x3^d_k + ℓD_g u_ff(t_k)   (the predictor's model mismatch along the reference, a held channel).
AugmentedLoop reduced_observer_loop_inductance(const Design& d, const plant::PlantParams& plant,
                                               const LoopUncertainty& u, const ReferenceGenerator& ref) {
  const ThreeStateZoh z(d, plant);
  const PlantModel& p3 = z.p3;
  const MatrixXd &Phi3 = z.Phi3, &Phi = z.Phi, &P = z.P;
  const VectorXd &Gam3 = z.Gam3, &Gam = z.Gam;
  AugmentedLoop L;
  L.T = d.control_period;
  const double l = d.observer().G_discrete(1), a = Phi(1, 1) - l * Phi(0, 1);
  const Eigen::RowVector2d ell(-l, 1.0);
  const Eigen::RowVectorXd Dx = ell * (P * Phi3 - Phi * P);
  const double Dg = ell.dot(P * Gam3 - Gam);
  L.state_names = {"theta_m_err_rad", "omega_m_err_radps", "j_err_radps2", "omega_m_est_err_rad"};
  L.A = MatrixXd::Zero(4, 4);
  L.A.topLeftCorner(3, 3) = Phi3;
  L.A.block(3, 0, 1, 3) = Dx;
  L.A(3, 3) = a;
  L.N = MatrixXd::Zero(4, 1);
  L.N(3, 0) = l * (1.0 - a);
  L.G_v = VectorXd::Zero(4);
  L.G_v.head(3) = Gam3;
  L.G_v(3) = Dg;
  L.C_m = MatrixXd::Zero(2, 4);
  L.C_m(0, 0) = 1.0;
  L.C_m(1, 1) = 1.0;
  L.C_m(1, 3) = -1.0;
  L.D_m = MatrixXd(2, 1);
  L.D_m << 1.0, l;
  observer_law(L, d, u, p3.A);
  MatrixXd El = MatrixXd::Zero(4, 3), Ei = MatrixXd::Zero(4, 3);
  El.topRows(3) = MatrixXd::Identity(3, 3);
  El.row(3) = ell * P;
  Ei.topRows(3) = MatrixXd::Identity(3, 3);
  L.channels.push_back({"load", p3.B_w, El, u.delta_load, 1.0, false, 2});
  L.channels.push_back({"input", p3.B_u, Ei, u.delta_input, 0.0, false, 2});
  // Held scalars into ē through the plant's angle input (A_p's first column is zero: ∫₀ᵀ e^{A_p s} e1 ds = T e1).
  auto held = [&](const std::string& name, double q, double r0, double r1) {
    MatrixXd E = MatrixXd::Zero(4, 3);
    E(3, 0) = q / L.T;
    VectorXd B = VectorXd::Zero(3);
    B(0) = 1.0;
    L.channels.push_back({name, B, E, r0, r1, true, 1});
  };
  held("nominal_load_at_estimate", ell.dot(Gam), 0.0, 1.0);
  double mmax = 0.0;
  const auto nk = static_cast<long>(std::ceil(d.reference_horizon / L.T));
  for (long k = 0; k <= nk; ++k) {
    const RefSample r = ref.motor(static_cast<double>(k) * L.T);
    const Eigen::Vector3d xd(r.x1, r.x2, r.x2_dot);
    mmax = std::max(mmax, std::abs(Dx.dot(xd) + Dg * d.rho_fn.feedforward(r)));
  }
  held("model_mismatch_omega_est", 1.0, mmax, 0.0);
  return L;
}

}  // namespace

AugmentedLoop observer_loop_inductance(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u,
                                       const ReferenceGenerator& ref) {
  if (d.observer().variant != ObserverVariant::kFullOrder) return reduced_observer_loop_inductance(d, plant, u, ref);
  const ThreeStateZoh z(d, plant);
  const PlantModel& p3 = z.p3;
  const MatrixXd &Phi3 = z.Phi3, &Phi = z.Phi, &P = z.P;
  const VectorXd &Gam3 = z.Gam3, &Gam = z.Gam;
  AugmentedLoop L;
  L.T = d.control_period;
  const Eigen::Vector2d Lg = d.observer().G_discrete;
  Eigen::Matrix2d ILC = Eigen::Matrix2d::Identity();
  ILC.col(0) -= Lg;
  // z = [x̃3, ε]: x3 = x3^d + x̃3 (x3^d = [θ^d, ω^d, θ̈^d]), ε = P x3 − x̂⁻. With x̂ = P x3 − (I − LC)ε + L n and
  // x̂⁻⁺ = Φ x̂ + Γ u + Γ e_nom(x̂) (the 2-state predictor of update()):
  //   ε⁺ = (PΦ3 − ΦP) x̃3 + Φ(I − LC) ε − ΦL n + (PΓ3 − Γ) v + P d_load − Γ e_nom + m_k,
  //   m_k = (PΦ3 − ΦP) x3^d_k + (PΓ3 − Γ) u_ff(t_k)   (the predictor's model mismatch along the reference).
  const MatrixXd Dx = P * Phi3 - Phi * P;
  const VectorXd Dg = P * Gam3 - Gam;
  L.state_names = {"theta_m_err_rad", "omega_m_err_radps", "j_err_radps2", "theta_m_pred_err_rad", "omega_m_pred_err_radps"};
  L.A = MatrixXd::Zero(5, 5);
  L.A.topLeftCorner(3, 3) = Phi3;
  L.A.block(3, 0, 2, 3) = Dx;
  L.A.bottomRightCorner(2, 2) = Phi * ILC;
  L.N = MatrixXd::Zero(5, 1);
  L.N.bottomRows(2) = -Phi * Lg;
  L.G_v = VectorXd::Zero(5);
  L.G_v.head(3) = Gam3;
  L.G_v.tail(2) = Dg;
  L.C_m = MatrixXd::Zero(2, 5);
  L.C_m.leftCols(3) = P;
  L.C_m.rightCols(2) = -ILC;
  L.D_m = MatrixXd(Lg);
  observer_law(L, d, u, p3.A);
  MatrixXd El = MatrixXd::Zero(5, 3), Ei = MatrixXd::Zero(5, 3);
  El.topRows(3) = MatrixXd::Identity(3, 3);
  El.bottomRows(2) = P;
  Ei.topRows(3) = MatrixXd::Identity(3, 3);
  L.channels.push_back({"load", p3.B_w, El, u.delta_load, 1.0, false, 2});
  L.channels.push_back({"input", p3.B_u, Ei, u.delta_input, 0.0, false, 2});
  // Held vectors injected into ε through the plant's angle input (A_p's first column is zero, so
  // ∫₀ᵀ e^{A_p s} e1 ds = T e1): E = [0; q/T] e1ᵀ gives exactly q per unit amplitude.
  auto held_vector = [&](const std::string& name, const Eigen::Vector2d& q, double r0, double r1) {
    MatrixXd E = MatrixXd::Zero(5, 3);
    E.block(3, 0, 2, 1) = q / L.T;
    VectorXd B = VectorXd::Zero(3);
    B(0) = 1.0;
    L.channels.push_back({name, B, E, r0, r1, true, 1});
  };
  held_vector("nominal_load_at_estimate", Gam, 0.0, 1.0);
  // m_k at every control instant of the reference's horizon (exact: the predictor sees the reference only there).
  Eigen::Vector2d mmax = Eigen::Vector2d::Zero();
  const auto nk = static_cast<long>(std::ceil(d.reference_horizon / L.T));
  for (long k = 0; k <= nk; ++k) {
    const RefSample r = ref.motor(static_cast<double>(k) * L.T);
    const Eigen::Vector3d xd(r.x1, r.x2, r.x2_dot);
    const Eigen::Vector2d m = Dx * xd + Dg * d.rho_fn.feedforward(r);
    mmax = mmax.cwiseMax(m.cwiseAbs());
  }
  held_vector("model_mismatch_theta", Eigen::Vector2d(1.0, 0.0), mmax(0), 0.0);
  held_vector("model_mismatch_omega", Eigen::Vector2d(0.0, 1.0), mmax(1), 0.0);
  return L;
}

AugmentedLoop output_loop(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u, bool inductance) {
  const PlantModel pm = plant_model(d, plant, inductance);
  const auto p = pm.A.rows(), n = p + 2;
  AugmentedLoop L;
  L.T = d.control_period;
  L.state_names = plant_names(static_cast<int>(p));
  L.state_names.push_back("deriv_filter_prev_radps");
  L.state_names.push_back("angle_err_meas_prev_rad");
  MatrixXd Phi;
  VectorXd Gam;
  zoh(pm, L.T, Phi, Gam);
  // v_k = α v_{k−1} + β (e1_k − e1_{k−1}), e1 = θ̃ + n (DirtyDerivative, derivative of the error).
  const double al = std::exp(-L.T / d.output().deriv_tau), be = (1.0 - al) / L.T;
  const auto iv = p, ip = p + 1;
  L.C_m = MatrixXd::Zero(2, n);
  L.C_m(0, 0) = 1.0;
  L.C_m(1, 0) = be;
  L.C_m(1, iv) = al;
  L.C_m(1, ip) = -be;
  L.D_m = MatrixXd(2, 1);
  L.D_m << 1.0, be;
  L.A = MatrixXd::Zero(n, n);
  L.A.topLeftCorner(p, p) = Phi;
  L.A.row(iv) = L.C_m.row(1);
  L.A(ip, 0) = 1.0;
  L.N = MatrixXd::Zero(n, 1);
  L.N(iv, 0) = be;
  L.N(ip, 0) = 1.0;
  L.G_v = VectorXd::Zero(n);
  L.G_v.head(p) = Gam;
  // u − u_ff = −W0 e1 − γ (C0 e1 + C1 v), γ = γ_lin + g (pointwise) or the fixed γ.
  L.S = d.C;
  const OutputPart& o = d.output();
  if (o.gamma_rule == GammaRule::kPointwise33) {
    L.K = Eigen::RowVector2d(o.W(0) + o.gamma_lin * d.C(0), o.gamma_lin * d.C(1));
    L.gain = AugmentedLoop::Gain::kPointwise;
    L.C2 = o.C2;
    L.c1q1 = o.C1 * d.Q(0, 0);
    L.e_row = Eigen::RowVectorXd::Zero(n);
    L.e_row(0) = 1.0;
    L.e_noise = Eigen::RowVectorXd::Ones(1);
  } else {
    L.K = Eigen::RowVector2d(o.W(0), 0.0);
    L.gain = AugmentedLoop::Gain::kConstant;
    L.g_const = o.gamma;
  }
  L.noise = Eigen::VectorXd::Constant(1, u.noise(0));
  L.rho_max = u.rho_max;
  MatrixXd E = MatrixXd::Zero(n, p);
  E.topRows(p) = MatrixXd::Identity(p, p);
  plant_channels(L, pm, u, E, E);
  return L;
}

EstimateExtents estimate_extents(const AugmentedLoop& L, const Eigen::MatrixXd& M, double c) {
  EstimateExtents out;
  const MatrixXd Minv = M.inverse();
  const double sc = std::sqrt(c);
  for (int i = 0; i < 2; ++i) {
    Eigen::RowVectorXd est = L.C_m.row(i), err = L.C_m.row(i);
    err(i == 0 ? L.angle : L.velocity) -= 1.0;
    auto ext = [&](const Eigen::RowVectorXd& r) { return sc * std::sqrt(std::max((r * Minv * r.transpose())(0), 0.0)); };
    double ne = 0.0;
    for (Eigen::Index j = 0; j < L.D_m.cols(); ++j) ne += std::abs(L.D_m(i, j)) * L.noise(j);
    out.estimate(i) = ext(est) + ne;
    out.error(i) = ext(err) + ne;
  }
  return out;
}

double reference_jerk_max(const Design& d, const ReferenceGenerator& ref) {
  const int sub = 16;
  const double h = d.control_period / sub;
  const auto n = static_cast<long>(std::ceil(d.reference_horizon / h));
  double worst = 0.0, worst_change = 0.0, prev = 0.0;
  double a_prev = ref.motor(0.0).x2_dot;
  for (long k = 1; k <= n; ++k) {
    const double a = ref.motor(static_cast<double>(k) * h).x2_dot;
    const double j = (a - a_prev) / h;
    worst = std::max(worst, std::abs(j));
    if (k > 1) worst_change = std::max(worst_change, std::abs(j - prev));
    prev = j;
    a_prev = a;
  }
  return worst + worst_change;
}

namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

/// e^{A u} b = Σ_m Re(β_m e^{λ_m u}) (A diagonalisable): the kernel in closed form and the Lipschitz constant of
/// each component on [0, T] (Re λ ≤ 0 there: |d/du| ≤ Σ_m |β_m λ_m|).
struct ModalKernel {
  Eigen::Vector3cd lambda;
  Eigen::Matrix3cd beta;  ///< beta(i, m)
  [[nodiscard]] Eigen::Vector3d at(double u) const {
    const Eigen::Vector3cd e = (lambda * u).array().exp().matrix();
    return (beta * e).real();
  }
  [[nodiscard]] double lipschitz(int i) const {
    double l = 0.0;
    for (int m = 0; m < 3; ++m) l += std::abs(beta(i, m)) * std::abs(lambda(m));
    return l;
  }
};

ModalKernel modal_kernel(const Eigen::Matrix3d& A, const Eigen::Vector3d& b) {
  const Eigen::EigenSolver<Eigen::Matrix3d> es(A);
  const Eigen::Matrix3cd V = es.eigenvectors();
  const Eigen::Vector3cd w = V.inverse() * b.cast<std::complex<double>>();
  ModalKernel k;
  k.lambda = es.eigenvalues();
  k.beta = V * w.asDiagonal();
  return k;
}

/// ∫₀ᵀ |f(u)| du from above: on each of n cells the larger end value plus Lipschitz × h/2.
template <class F>
double integral_abs_upper(F f, double T, double lipschitz, int n = 2048) {
  const double h = T / n;
  double sum = 0.0, prev = std::abs(f(0.0));
  for (int j = 1; j <= n; ++j) {
    const double cur = std::abs(f(h * j));
    sum += h * (std::max(prev, cur) + 0.5 * lipschitz * h);
    prev = cur;
  }
  return sum;
}

}  // namespace

FullStateLagCertificate full_state_lag_certificate(const Design& d, const plant::PlantParams& plant,
                                                   const ReferenceGenerator& ref, double give_up_above_motor_rad) {
  const Design::SampledCertificate& sc = d.sampled;
  FullStateLagCertificate out;
  // The 3-state plant (θ̃, ω̃, j̃), its exact ZOH and its kernels (docs/certificate.md, "The 3-state bound on the
  // exact construction").
  const PlantModel pm = plant_model(d, plant, true);
  const double T = d.control_period, tau_e = pm.tau_e;
  const Eigen::Matrix3d A3 = pm.A;
  MatrixXd Phi3;
  VectorXd Gam3;
  zoh(pm, T, Phi3, Gam3);
  const ModalKernel kw = modal_kernel(A3, pm.B_w), ku = modal_kernel(A3, pm.B_u);
  const double a1 = d.a1, b1 = d.b1;
  auto k2 = [&](double u) { return Eigen::Vector2d(b1 * std::expm1(a1 * u) / a1, b1 * std::exp(a1 * u)); };
  const Eigen::Vector2d k2_lip(b1, b1 * std::abs(a1));
  Eigen::Vector2d res_w, res_u;
  for (int i = 0; i < 2; ++i) {
    res_w(i) = integral_abs_upper([&](double u) { return kw.at(u)(i) - k2(u)(i); }, T, kw.lipschitz(i) + k2_lip(i));
    res_u(i) = integral_abs_upper([&](double u) { return ku.at(u)(i) - k2(u)(i); }, T, ku.lipschitz(i) + k2_lip(i));
  }
  // Input-side error: the feed-forward's ZOH error and the L-term of the reference's jerk it leaves out.
  const double delta_in = sc.delta_feedforward + tau_e * reference_jerk_max(d, ref) / b1;
  const Eigen::Vector2d noise = sc.loop.noise;
  const detail::ReferenceExtremes ex = detail::reference_extremes(d, ref);
  const double limit = plant.theta_L_max / d.gear;
  const EllipseCertificate& E2 = sc.ellipse;
  double guess_th = 1.1 * E2.bound_motor_rad, guess_om = 1.1 * E2.bound_velocity_radps;
  // The current error at the sample, split into its linear prediction from the state and a remainder:
  // j̃_k = P_j x̃_k + r_k. Then x̃⁺ = (Φ + m P_j) x̃ + Γ v + m r_k + d (m = (e^{A3 T})_{x̃,j}) and
  //   r⁺ = (h − P_j Φ + ε_j P_j) x̃ + (γ − P_j Γ) v + ε_j r + (d_j − P_j d_x),   ε_j = φ_jj − P_j m,
  // with h, γ, φ_jj the current's row of the 3-state ZOH. P_j = (h − γK)(Φ − ΓK − ε_j I)⁻¹ cancels the linear
  // part of the law in r⁺ (a fixed point in ε_j, 20 iterations); what remains is driven by the robust term, the
  // noise and the disturbances only.
  const Eigen::Matrix2d Phi_x = Phi3.topLeftCorner(2, 2);
  const Eigen::Vector2d Gam_x = Gam3.head(2), mem_dir(Phi3(0, 2), Phi3(1, 2));
  const Eigen::RowVector2d h_j(Phi3(2, 0), Phi3(2, 1));
  const double g_j = Gam3(2);
  Eigen::RowVector2d Pj = Eigen::RowVector2d::Zero();
  double eps_j = Phi3(2, 2);
  for (int it = 0; it < 20; ++it) {
    Pj = (h_j - g_j * d.K) * (Phi_x - Gam_x * d.K - eps_j * Eigen::Matrix2d::Identity()).inverse();
    eps_j = Phi3(2, 2) - Pj.dot(mem_dir);
  }
  const Eigen::RowVector2d h_r = h_j - Pj * Phi_x + eps_j * Pj;
  const double g_r = g_j - Pj.dot(Gam_x);
  // Kernels of r's disturbance terms: d_j − P_j d_x per unit load / input amplitude.
  const double rw = integral_abs_upper([&](double u) { const Eigen::Vector3d k = kw.at(u); return k(2) - Pj.dot(k.head(2)); },
                                       T, kw.lipschitz(2) + std::abs(Pj(0)) * kw.lipschitz(0) + std::abs(Pj(1)) * kw.lipschitz(1));
  const double ru = integral_abs_upper([&](double u) { const Eigen::Vector3d k = ku.at(u); return k(2) - Pj.dot(k.head(2)); },
                                       T, ku.lipschitz(2) + std::abs(Pj(0)) * ku.lipschitz(0) + std::abs(Pj(1)) * ku.lipschitz(1));
  SampledLoop L3 = sc.loop;
  L3.lag.on = true;
  L3.lag.Phi = Phi_x + mem_dir * Pj;
  L3.lag.Gamma = Gam_x;
  // R̄ of a set: |r⁺| ≤ max|h_r x̃ + g_r v| + |ε_j| R̄ + (ρ + δ_ρ) ∫|…_w| + δ_in ∫|…_u| ≤ R̄ (needs |ε_j| < 1).
  auto J_of = [&](const SampledLoop& L, const Eigen::Matrix2d& M, double c) {
    return (detail::max_affine_of_law(L, M, c, h_r, g_r) + (L.rho_max + L.delta - delta_in) * rw + delta_in * ru) /
           (1.0 - std::abs(eps_j));
  };
  double J_bar = 1.1 * J_of(L3, E2.M, E2.c);  // the start: the 2-state set's extents and ρ range
  EllipseCertificate E3;
  bool converged = false;
  int rounds = 0;
  for (int it = 0; it < 8 && !converged; ++it, ++rounds) {
    // ρ range and δ_ρ over the guessed extents (the 2-state certificate's formulas, docs/certificate.md §δ).
    const auto lip = d.rho_fn.lipschitz_components(d.gear * (ex.theta + guess_th + noise(0)),
                                                   d.gear * (ex.omega + guess_om + noise(1)));
    // |ω̇| within a step: the reference's, the load's (≤ b1 (ρ + δ_ρ)) and |j̃(s)| ≤ |j̃_k| + sup|b1 (v + w_in) + a1 ω̃|
    // (j̃ is a unit-gain first-order lag of that): the 2-state formula plus |j̃_k| ≤ |P_j| (θ̃, ω̃) + r̄; the budget
    // b1 u_c_max for b1 (|v| + |w_in| + δ_ρ) is checked below.
    const double al_step = ex.alpha + std::abs(a1) * guess_om + b1 * (d.u_c_max + d.rho_max) +
                           std::abs(Pj(0)) * guess_th + std::abs(Pj(1)) * guess_om + J_bar;
    const double delta_rho = lip.a * (T * (ex.omega + guess_om) + noise(0)) + lip.b * (T * al_step + noise(1));
    L3.rho_max = d.rho_max + lip.a * (guess_th + noise(0)) + lip.b * (guess_om + noise(1));
    L3.delta = delta_rho + delta_in;
    L3.lag.residual = (L3.rho_max + delta_rho) * res_w + delta_in * res_u;

    L3.lag.memory = mem_dir * J_bar;
    E3 = certify_full_state(L3, limit);
    if (!E3.exists) break;
    const double J3 = J_of(L3, E3.M, E3.c);
    converged = J3 <= J_bar && E3.bound_motor_rad <= guess_th && E3.bound_velocity_radps <= guess_om;
    if (!converged && E3.bound_motor_rad > give_up_above_motor_rad) break;  // later rounds only grow
    J_bar = std::max(J_bar, 1.1 * J3);
    guess_th = std::max(guess_th, 1.1 * E3.bound_motor_rad);
    guess_om = std::max(guess_om, 1.1 * E3.bound_velocity_radps);
  }
  out.ellipse = E3;
  out.loop = L3;
  out.P_j = Pj;
  out.r_bar = J_bar;
  out.delta_rho = L3.delta - delta_in;
  out.delta_input = delta_in;
  out.rounds = rounds;
  out.memory = L3.lag.memory;
  // No saturation inside the 3-state set (the law's command, as for the 2-state set).
  const double Kx = E3.exists ? std::sqrt(E3.c * (d.K * E3.M.inverse() * d.K.transpose())(0)) : 0.0;
  out.u_peak = Kx + std::abs(d.K(0)) * noise(0) + std::abs(d.K(1)) * noise(1) + d.feedforward_max + L3.rho_max;
  if (!E3.exists) {
    out.reason = "no invariant set: " + E3.reason;
  } else if (!converged && E3.bound_motor_rad > give_up_above_motor_rad) {
    out.reason = "stopped after " + std::to_string(rounds + 1) + " round(s): " +
                 num(E3.bound_motor_rad * kDeg * d.gear) + " deg fin already exceeds the other construction's bound";
  } else if (!converged) {
    out.reason = "the set's extent, the rho range and the current bound it assumes did not converge in " +
                 std::to_string(rounds) + " rounds (last: " + num(E3.bound_motor_rad * kDeg * d.gear) + " deg fin)";
  } else if (out.u_peak > d.u_c_max || out.u_peak - d.feedforward_max + L3.delta > d.u_c_max) {
    out.reason = "the set needs up to " + num(out.u_peak) + " V of command (the acceleration budget assumes " +
                 "|v| + delta <= u_c_max), beyond u_c_max";
  } else {
    out.exists = true;
    out.reason = "{x~'Mx~ <= c} x {|j~_k - P_j x~_k| <= " + num(J_bar) + " rad/s^2} invariant (" +
                 std::to_string(rounds) + " rounds; current-memory generator " + num(out.memory(0)) + " rad, " +
                 num(out.memory(1)) + " rad/s per step; rho_max " + num(L3.rho_max) + " V, delta " + num(L3.delta) +
                 " V incl. input-side " + num(delta_in) + " V)";
  }
  return out;
}

void full_state_inductance(Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref) {
  Design::SampledCertificate& sc = d.sampled;
  sc.inductance_exists = false;
  if (!(plant.L > 0.0)) {
    sc.inductance_note = "L = 0 on the card: the 2-state model is exact (no third state)";
    return;
  }
  if (d.certificate != CertificateKind::kSampledEllipsoid || sc.augmented) {
    sc.inductance_note = "no 2-state certificate, so no 3-state one is computed";
    return;
  }
  const double tau_e = plant.L / plant.R_c;
  // (a) The norm/LDI construction on the 3-state loop (certificate_augmented.hpp).
  LoopUncertainty u;
  u.rho_max = sc.loop.rho_max;
  u.delta_load = sc.delta_rho;
  u.delta_input = sc.delta_feedforward + tau_e * reference_jerk_max(d, ref) / d.b1;
  u.noise = sc.loop.noise;
  const double limit = plant.theta_L_max / d.gear;
  const AugmentedCertificate C = certify_augmented(full_state_loop(d, plant, u, true), limit);
  // (b) The exact 2-D construction with the current's memory (full_state_lag_certificate); its fixed point stops
  // once a round exceeds the LDI bound (later rounds only add uncertainty: the guesses and r̄ only grow).
  const FullStateLagCertificate X = full_state_lag_certificate(
      d, plant, ref, C.exists ? C.bound_motor_rad : std::numeric_limits<double>::infinity());
  const double x_fin = X.exists ? X.ellipse.bound_motor_rad * kDeg * d.gear : 0.0;
  const double c_fin = C.exists ? C.bound_motor_rad * kDeg * d.gear : 0.0;
  const std::string both = "exact 2-D with current memory: " + (X.exists ? num(x_fin) + " deg fin" : "none (" + X.reason + ")") +
                           "; norm/LDI on 3 states: " + (C.exists ? num(c_fin) + " deg fin" : "none (" + C.reason + ")");
  sc.inductance_same_method_2state_fin_deg = d.theta_L_bound_deg;
  if (!X.exists && !C.exists) {
    sc.inductance_cert = C;
    sc.inductance_note = "no invariant set with the armature inductance as a third state: " + both;
    return;
  }
  sc.inductance_exists = true;
  const bool exact = X.exists && (!C.exists || x_fin <= c_fin);
  if (exact) {
    AugmentedCertificate& A = sc.inductance_cert;
    A = AugmentedCertificate{};
    A.exists = true;
    A.method = "zoh_sampled_invariant_ellipse_with_current_memory";
    A.state_names = {"theta_m_err_rad", "omega_m_err_radps", "j_err_minus_Pj_x_radps2 (interval)"};
    A.reason = X.reason;
    A.M = X.ellipse.M;
    A.c = X.ellipse.c;
    A.c_grid = X.ellipse.c_grid;
    A.M2 = X.ellipse.M;
    A.bound_motor_rad = X.ellipse.bound_motor_rad;
    A.bound_velocity_radps = X.ellipse.bound_velocity_radps;
    A.extent = {X.ellipse.bound_motor_rad, X.ellipse.bound_velocity_radps, X.r_bar};
    A.spectral_radius = X.ellipse.spectral_radius;
    A.check.ratio = X.ellipse.check.ratio + X.ellipse.check.closure;
    A.check.proved = X.ellipse.check.proved;
    A.v_peak = X.u_peak - d.feedforward_max;
  } else {
    sc.inductance_cert = C;
  }
  sc.inductance_bound_fin_deg = exact ? x_fin : c_fin;
  sc.inductance_bound_motor_deg = sc.inductance_bound_fin_deg / d.gear;
  sc.inductance_note = "3-state plant (theta, omega, j = K_t i/I_eq; tau_e = L/R_c = " + num(tau_e) + " s): " +
                       num(sc.inductance_bound_fin_deg) + " deg fin vs " + num(d.theta_L_bound_deg) +
                       " deg with 2 states (" + (sc.inductance_bound_fin_deg >= d.theta_L_bound_deg ? "+" : "") +
                       num(100.0 * (sc.inductance_bound_fin_deg / d.theta_L_bound_deg - 1.0)) + " %), the tighter of two proofs: " + both;
}

}  // namespace finhil::controller
