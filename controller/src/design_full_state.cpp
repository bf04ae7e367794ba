// Robust full-state controller, eqs. (16)–(29): state feedback K on the shared target poles, Q and the Lyapunov
// solution P, the bounding function ρ, the boundary layer ε and the Lyapunov-ball certificate.
#include <algorithm>
#include <cmath>

#include "design_internal.hpp"
#include "finhil/controller/linalg.hpp"

namespace finhil::controller::detail {

namespace {

void lyapunov_certificate(Design& d) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eq(d.Q);
  const double lq = eq.eigenvalues()(0);
  const double lpmax = d.P_eig(1);
  d.certificate = CertificateKind::kLyapunovBall;
  d.V_bound = lpmax * (*d.epsilon) / (2.0 * lq);
  const double Pinv11 = d.P.inverse()(0, 0);
  d.theta_m_bound_rad = std::sqrt(d.V_bound * Pinv11);
  d.theta_m_bound_deg = d.theta_m_bound_rad * kRad2Deg;
  d.theta_L_bound_deg = d.theta_m_bound_deg * d.gear;
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> ge(d.Q, d.P);  // Q v = λ P v
  d.V_bound_tight = (*d.epsilon) / (2.0 * ge.eigenvalues()(0));
  d.theta_L_bound_tight_deg = std::sqrt(d.V_bound_tight * Pinv11) * kRad2Deg * d.gear;
  d.certificate_note =
      "Vdot <= -x~'Qx~ + eps/2 (boundary layer) => Vdot < 0 outside ||x~||^2 = eps/(2 lmin(Q)); the smallest "
      "V-level set containing that ball is V <= lmax(P) eps/(2 lmin(Q)); |x~1| <= sqrt(V_bound (P^-1)_11)";
}

}  // namespace

void state_feedback_part(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref) {
  const Poles2 target = target_poles(P);
  if (P.has("k1") || P.has("k2")) {
    if (!(P.has("k1") && P.has("k2"))) P.fail(P.has("k1") ? "k2" : "k1", "(missing)", "give both k1 and k2");
    d.K << P.required_after_default("k1"), P.required_after_default("k2");
    d.poles = eig2(d.A - d.B * d.K);
    require_lhp(P, "k1,k2", num(d.K(0)) + "," + num(d.K(1)), d.poles, "A-BK closed-loop");
  } else {
    d.K = place_state_feedback(d.a1, d.b1, target);
    d.poles = eig2(d.A - d.B * d.K);
    P.record("k1", d.K(0));
    P.record("k2", d.K(1));
  }
  d.Q = parse_Q(P, (d.A - d.B * d.K).determinant());
  const Eigen::Matrix2d Abar = d.A - d.B * d.K;
  d.P = solve_lyapunov(Abar, d.Q);
  d.lyapunov_residual = lyapunov_residual(Abar, d.P, d.Q);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(d.P);
  d.P_eig = es.eigenvalues();
  if (!(d.P_eig(0) > 0.0)) throw DesignError(d.controller + ": Lyapunov solution P is not positive definite");
  make_bounding(P, d, plant);
  reference_ranges(d, ref);
  // ε: default so that the boundary layer's velocity gain at ρ_max, (ρ_max²/ε)·b1·P22, equals κ/(b1 T).
  const double kappa = P.number("kappa", 1.0);
  if (!(kappa > 0.0)) P.fail("kappa", num(kappa), "must be > 0");
  const double eps_default =
      std::max(1e-12, d.rho_max * d.rho_max * d.b1 * d.b1 * d.P(1, 1) * d.control_period / kappa);
  const double eps = P.number("epsilon", eps_default);
  if (!(eps > 0.0)) P.fail("epsilon", num(eps), "must be > 0 (boundary-layer width of eq. 27)");
  d.epsilon = eps;
  lyapunov_certificate(d);
  spr_check(d, Abar, d.B.transpose() * d.P);
  d.C = d.B.transpose() * d.P;
}

void design_full_state(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref) {
  state_feedback_part(P, d, plant, ref);
  d.uses_tachometer = true;
  d.spr_detail = "by construction (A-BK Hurwitz, C = B'P from the Lyapunov equation); numeric: " + d.spr_detail;
}

}  // namespace finhil::controller::detail
