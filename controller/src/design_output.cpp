// Robust output-feedback controller, eqs. (30)–(46): the SPR realisation (W, λ, KYP P and Q), the γ rule and
// the constant C2 of eq. (33), the output-ball certificate of eqs. (41)–(42) and the sampled loop's stability.
#include <algorithm>
#include <cmath>
#include <utility>

#include "design_certificate.hpp"
#include "design_internal.hpp"
#include "finhil/controller/linalg.hpp"
#include "finhil/plant/sensor_calibration.hpp"

namespace finhil::controller::detail {

namespace {

/// The intermediate quantities passed between the steps of the output design.
struct OutputDesign {
  Poly2 cp{};           ///< characteristic polynomial of the shared target poles
  double abs_a1 = 0.0;  ///< |a1|
  double T = 0.0;       ///< control period [s]
  std::string rule;     ///< gamma_rule as given
  bool pointwise = false, iso = false;
  double gamma_lin = 0.0, kappa = 0.0, gamma = 0.0;
  double lam = 0.0, C1 = 0.0, C2 = 0.0;
  double m1 = 0.0, m2 = 0.0, ma = 0.0, mb = 0.0;
  double w1 = 0.0;
  double q1 = 0.0, q2 = 0.0, lq = 0.0;
};

/// The γ rule, γ_lin, κ and (fixed rules) the one γ.
void gamma_rule(Params& P, Design& d, OutputDesign& o) {
  const Poles2 target = target_poles(P);
  o.cp = poly_from_roots(target);
  o.abs_a1 = -d.a1;
  o.T = d.control_period;
  // γ rule. pointwise (default unless a fixed `gamma` is given): (33) evaluated in every cycle at the
  // measured state, γ(x,t) = γ_lin + ρ(x,t)²/(2(C2 + C1 q1 x̃1²)); the fixed rules keep one γ ≥ γ_min.
  const bool gamma_given = P.has("gamma");
  o.rule = P.choice("gamma_rule", gamma_given ? "cone" : "pointwise",
                    {"pointwise", "cone", "cone_isotropic", "lipschitz", "general"});
  const std::string& rule = o.rule;
  d.output().gamma_rule = rule == "pointwise" ? GammaRule::kPointwise33
                 : rule == "cone" ? GammaRule::kCone44
                 : rule == "cone_isotropic" ? GammaRule::kConeIsotropic44
                 : rule == "lipschitz" ? GammaRule::kLipschitz46
                                       : GammaRule::kGeneral33;
  o.pointwise = d.output().gamma_rule == GammaRule::kPointwise33;
  o.iso = d.output().gamma_rule == GammaRule::kConeIsotropic44;
  if (o.pointwise && gamma_given)
    P.fail("gamma", P.raw("gamma"), "gamma_rule=pointwise computes gamma in every cycle; give C2 or kappa "
                                    "(or choose a fixed rule: cone|cone_isotropic|lipschitz|general)");
  // γ_lin: the shared target poles' velocity gain. Pointwise: W + γ_lin C IS the shared linear part.
  o.gamma_lin = (o.cp.c1 + d.a1) / d.b1;
  // κ: the robust velocity gain at the largest ρ, κ/(b1 T) (full state: the same rule for its boundary layer)
  o.kappa = P.number("kappa", o.pointwise ? 1.0 : 0.2);
  if (!(o.kappa > 0.0)) P.fail("kappa", num(o.kappa), "must be > 0");
  if (o.pointwise) {
    if (!(o.gamma_lin > 0.0))
      P.fail("poles", poles_str(target),
             "the linear part's velocity gain (c1 + a1)/b1 must be > 0 (target poles slower than the motor's "
             "own pole a1 = " + num(d.a1) + ")");
  } else {
    const double gamma_def = o.gamma_lin + o.kappa / (d.b1 * o.T);
    o.gamma = gamma_given ? P.required_after_default("gamma") : gamma_def;
    if (!(o.gamma > 0.0))
      P.fail(gamma_given ? "gamma" : "poles", num(o.gamma),
             "gamma must be > 0 (target poles slower than the motor's own pole a1 = " + num(d.a1) + ")");
    P.record("gamma", o.gamma);
  }
}

/// λ, C1, the derivative filter and the angle resolution δ.
void zero_and_filter(Params& P, Design& d, const plant::PlantParams& plant, OutputDesign& o) {
  // λ (the SPR zero): 0.9|a1|, and for pointwise also below c0/(c1 + a1) so that w1 = c0/b1 − γ_lin λ > 0.
  double lam_def = 0.9 * o.abs_a1;
  if (o.pointwise) lam_def = std::min(lam_def, 0.9 * o.cp.c0 / (o.cp.c1 + d.a1));
  o.lam = P.number("lambda", lam_def);
  if (!(o.lam > 0.0 && o.lam < o.abs_a1))
    P.fail("lambda", num(o.lam), "SPR needs 0 < lambda < |a1| = " + num(o.abs_a1) + " (zero of H(s) at -lambda)");
  o.C1 = P.number("C1", o.pointwise ? 0.2 : 0.5);
  if (!(o.C1 > 0.0 && o.C1 < 1.0)) P.fail("C1", num(o.C1), "must be in (0, 1) (eq. 33)");
  d.output().C1 = o.C1;
  const double tau_def = std::max(d.control_period, 1.0 / (5.0 * std::sqrt(o.cp.c0)));
  d.output().deriv_tau = P.number("deriv_tau", tau_def);
  if (!(d.output().deriv_tau > 0.0)) P.fail("deriv_tau", num(d.output().deriv_tau), "must be > 0");
  d.output().deriv_of_error = P.choice("derivative_of", "error", {"error", "angle"}) == "error";
  // Angle resolution δ (motor side): one pot LSB plus 2σ of its noise.
  const double per_motor = plant::pot_to_motor(plant);
  d.output().angle_resolution = (plant::pot_lsb(plant.pot) + 2.0 * plant.pot.noise_sigma) * per_motor;
  d.output().output_step = d.output().angle_resolution * (o.lam + (1.0 - std::exp(-o.T / d.output().deriv_tau)) / o.T);
}

/// Cone bound of e over the physical region |θ_L| ≤ θ_L,max, |ω_m| ≤ b1 u_c,max/|a1| (no-load speed).
void cone_bound(Params& P, Design& d, const plant::PlantParams& plant, OutputDesign& o) {
  const double omega_max = d.b1 * d.u_c_max / o.abs_a1;
  const auto lip = d.rho_fn.lipschitz_components(plant.theta_L_max, d.gear * omega_max);
  const double m1 = P.number("m1", d.rho_max);
  const double ma = P.number("m2_theta", lip.a), mb = P.number("m2_omega", lip.b);
  const double m2 = P.number("m2", std::hypot(ma, mb));
  for (auto [k, v] : {std::pair{"m1", m1}, {"m2_theta", ma}, {"m2_omega", mb}, {"m2", m2}})
    if (!(v >= 0.0)) P.fail(k, num(v), "must be >= 0");
  d.output().m1 = o.m1 = m1;
  d.output().m2 = o.m2 = m2;
  d.output().m2_theta = o.ma = ma;
  d.output().m2_omega = o.mb = mb;
}

/// W = [w1 0], the KYP solution P (C = BᵀP = [λ 1]), Q and the SPR check.
void spr_realisation(Params& P, Design& d, OutputDesign& o) {
  const double lam = o.lam, ma = o.ma;
  // w1. pointwise: the shared target poles (W + γ_lin C places them). Fixed rules: the target stiffness,
  // raised until the angle term of (44) uses at most half of γ: m2θ²/(C1 q1) ≤ γ with q1 = 2 w1 λ.
  double w1 = 0.0;
  if (o.pointwise) {
    w1 = (o.cp.c0 - (o.cp.c1 + d.a1) * lam) / d.b1;
  } else {
    w1 = o.cp.c0 / d.b1 - o.gamma * lam;
    if (!o.iso) w1 = std::max(w1, ma * ma / (2.0 * o.C1 * o.gamma * lam));
  }
  if (P.has("w1")) w1 = P.required_after_default("w1"); else P.record("w1", w1);
  if (!(w1 > 0.0)) P.fail("w1", num(w1), "must be > 0 (A - BW Hurwitz); lower lambda or gamma");
  o.w1 = w1;
  d.output().W << w1, 0.0;
  d.output().lambda = lam;
  // KYP: P = p22 [[b1 w1 + |a1| λ, λ],[λ, 1]], p22 = 1/b1 → C = BᵀP = [λ 1]; ĀᵀP + PĀ = −QᵀQ with
  // QᵀQ = diag(2 b1 w1 λ, 2(|a1| − λ))/b1 (Ā = A − BW).
  const double beta = d.b1 * w1, p22 = 1.0 / d.b1;
  d.P << p22 * (beta + o.abs_a1 * lam), p22 * lam, p22 * lam, p22;
  d.Q << 2.0 * beta * lam * p22, 0.0, 0.0, 2.0 * (o.abs_a1 - lam) * p22;
  const Eigen::Matrix2d Abar = d.A - d.B * d.output().W;
  d.lyapunov_residual = lyapunov_residual(Abar, d.P, d.Q);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(d.P);
  d.P_eig = es.eigenvalues();
  d.C = d.B.transpose() * d.P;
  spr_check(d, Abar, d.C);
  o.q1 = d.Q(0, 0);
  o.q2 = d.Q(1, 1);
  o.lq = std::min(o.q1, o.q2);
}

/// C2 of eq. (33) (given, or from the gain limits), γ_min, and K = W + γ C.
void c2_rule(Params& P, Design& d, OutputDesign& o) {
  const double C1 = o.C1, m1 = o.m1, m2 = o.m2, ma = o.ma, mb = o.mb;
  const double q1 = o.q1, q2 = o.q2, lq = o.lq;
  const std::string& rule = o.rule;
  double C2 = 0.0;
  if (o.pointwise) {
    // C2 from the gain limits below: at ρ_max the robust gain ρ²/(2 C2) adds Δγ to γ_lin.
    const double nu = P.number("noise_ratio", 1.0);
    if (!(nu > 0.0)) P.fail("noise_ratio", num(nu), "must be > 0");
    if (P.has("C2")) {
      C2 = P.required_after_default("C2");
      if (!(C2 > 0.0)) P.fail("C2", num(C2), "must be > 0 (eq. 33)");
    } else {
      // The robust gain at ρ_max, Δγ = ρ_max²/(2 C2), is the smaller of (a) the discrete-time limit κ/(b1 T)
      // and (b) the resolution limit: one resolution step δ of the angle must not move the robust term by
      // more than ν ρ_max (Δγ Δy ≤ ν ρ_max) — below that the certificate would claim what the sensor cannot see.
      double dgamma = o.kappa / (d.b1 * o.T);
      if (d.output().output_step > 0.0) dgamma = std::min(dgamma, nu * d.rho_max / d.output().output_step);
      C2 = std::max(d.rho_max * d.rho_max / (2.0 * dgamma), 1e-12);
      P.record("C2", C2);
    }
    d.output().gamma_lin = o.gamma_lin;
    o.gamma = o.gamma_lin + d.rho_max * d.rho_max / (2.0 * C2);
    d.output().gamma_min = d.rho_max * d.rho_max / (2.0 * C2);
    d.K = d.output().W + o.gamma_lin * d.C;  // the linear part (= the shared target poles)
  } else {
    // S = the x̃-dependent part of 2γ_min: γ_min = ½ (m1²/C2 + S)
    const double S = o.iso ? m2 * m2 / (C1 * lq) : ma * ma / (C1 * q1) + mb * mb / (C1 * q2);
    if (d.output().gamma_rule == GammaRule::kLipschitz46 && m1 > 0.0)
      P.fail("gamma_rule", rule,
             "Lipschitz bound (45) needs e(0,t) = 0 but m1 = " + num(m1) + " V along the reference");
    if (P.has("C2")) {
      C2 = P.required_after_default("C2");
      if (!(C2 > 0.0)) P.fail("C2", num(C2), "must be > 0 (eq. 33)");
    } else {
      const double den = 2.0 * o.gamma - S;
      if (!(den > 0.0))
        P.fail("gamma", num(o.gamma), "below the bound: (44) needs gamma > " + num(0.5 * S) +
                                          " for any C2 (rule " + rule + "; raise gamma, C1 or w1)");
      C2 = std::max(m1 * m1 / den, 1e-12);
      P.record("C2", C2);
    }
    const double gmin = 0.5 * (m1 * m1 / C2 + S);
    d.output().gamma_min = gmin;
    if (o.gamma < gmin * (1.0 - 1e-9))
      P.fail("gamma", num(o.gamma), "below the bound gamma_min = " + num(gmin) + " (" + rule + " rule, C1 = " +
                                        num(C1) + ", C2 = " + num(C2) + ", m1 = " + num(m1) + ", m2_theta = " +
                                        num(ma) + ", m2_omega = " + num(mb) + ")");
    d.K = d.output().W + o.gamma * d.C;
  }
  o.C2 = C2;
  d.output().C2 = C2;
  d.output().gamma = o.gamma;
  d.poles = eig2(d.A - d.B * d.K);
}

/// The output-ball certificate, eqs. (41)–(42).
void output_certificate(Design& d, const OutputDesign& o) {
  const double C1 = o.C1, C2 = o.C2, lq = o.lq;
  // The continuous-time ball of eqs. (41)–(42) assumes the exact velocity and no sampling; it is reported as
  // information only and is not a certificate of the loop that runs (no sampled-data proof for this law yet).
  d.certificate = CertificateKind::kNone;
  d.R = std::sqrt(C2 / ((1.0 - C1) * lq));  // eq. (42)
  // V̇ ≤ −(1 − C1) x̃ᵀ D x̃ + C2 (D = QᵀQ, or λmin I for the isotropic rule): V̇ < 0 outside the ellipse
  // x̃ᵀ D x̃ ≤ C2/(1 − C1); the certified (invariant) region is the smallest V level set containing it.
  const double c = C2 / (1.0 - C1);
  Eigen::Matrix2d Dm = o.iso ? Eigen::Matrix2d(lq * Eigen::Matrix2d::Identity()) : d.Q;
  const Eigen::Matrix2d Dih = Dm.diagonal().cwiseSqrt().cwiseInverse().asDiagonal();
  d.V_bound = c * Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(Dih * d.P * Dih).eigenvalues()(1);
  d.theta_m_bound_rad = std::sqrt(d.V_bound * d.P.inverse()(0, 0));
  d.theta_m_bound_deg = d.theta_m_bound_rad * kRad2Deg;
  d.theta_L_bound_deg = d.theta_m_bound_deg * d.gear;
  d.certificate_note =
      std::string("no sampled-data certificate for the output controller (its filtered derivative and the armature "
                  "inductance are not covered by a proof yet); informative continuous-time ball only: ") +
      (o.pointwise
          ? "eq. (33)/(40) pointwise: gamma(x,t) = gamma_lin + rho(x,t)^2/(2(C2 + C1 q1 x~1^2)) >= "
            "rho^2/(2(C2 + C1 x~'Q'Qx~)) in every cycle => Vdot <= -(1-C1) x~'Q'Qx~ + C2, Vdot < 0 for ||x~|| > R "
            "= sqrt(C2/((1-C1) lmin(Q'Q))) (eq. 42; norm over rad, rad/s); certified invariant region V = x~'Px~ "
            "<= V_bound (smallest level set containing {x~'Q'Qx~ <= C2/(1-C1)}); no cone bound needed; rho is "
            "evaluated at the measured angle; the law uses a filtered derivative of the angle error for x~2"
          : "eq. (41)-(42): Vdot < 0 for ||x~|| > R = sqrt(C2/((1-C1) lmin(Q'Q))) (norm over rad, rad/s); "
            "certified invariant region V = x~'Px~ <= V_bound (smallest level set containing {x~'Q'Qx~ <= "
            "C2/(1-C1)}); valid while |theta_L| <= theta_L_max and |omega_m| <= b1 u_c_max/|a1| (region of the "
            "cone bound); the law uses a filtered angle derivative for the velocity part of C x~");
}

/// Spectral radius of the sampled linearised loop at the largest gain; pointwise: must be < 1.
void sampled_loop_radius(Params& P, Design& d, const OutputDesign& o) {
  const double T = o.T, gamma = o.gamma, C2 = o.C2;
  // Sampled linearised loop at the largest gain (γ = gamma): z = [θ̃_k, ω̃_k, v_{k−1}, θ̃_{k−1}],
  // v_k = α v_{k−1} + β(θ̃_k − θ̃_{k−1}), u_k = −(w1 + γλ) θ̃_k − γ v_k, x̃_{k+1} = Φ x̃_k + Γ u_k.
  {
    const Discrete dz = discretize_zoh(d.A, Eigen::MatrixXd(d.B), T);
    const double al = std::exp(-T / d.output().deriv_tau), be = (1.0 - al) / T;
    const double k1 = o.w1 + gamma * o.lam, k2 = gamma;
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
    // u = −(k1 + k2 β) θ̃_k − k2 α v_{k−1} + k2 β θ̃_{k−1}
    const Eigen::RowVector4d u(-(k1 + k2 * be), 0.0, -k2 * al, k2 * be);
    for (int i = 0; i < 2; ++i) {
      M(i, 0) = dz.Phi(i, 0);
      M(i, 1) = dz.Phi(i, 1);
      M.row(i) += dz.Gamma(i, 0) * u;
    }
    M.row(2) << be, 0.0, al, -be;
    M(3, 0) = 1.0;
    d.output().discrete_radius = Eigen::EigenSolver<Eigen::Matrix4d>(M).eigenvalues().cwiseAbs().maxCoeff();
  }
  if (o.pointwise && !(d.output().discrete_radius < 1.0))
    P.fail(P.has("C2") ? "C2" : "kappa", P.has("C2") ? num(C2) : num(o.kappa),
           "too small a C2 (too large a kappa): at rho_max the pointwise gain gamma = " + num(gamma) +
               " makes the sampled loop unstable (spectral radius " + num(d.output().discrete_radius) + " >= 1 at T = " +
               num(T) + " s)");
}

}  // namespace

void design_output(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                   CertificateStore* store) {
  d.output_part.emplace();
  OutputDesign o;
  gamma_rule(P, d, o);
  zero_and_filter(P, d, plant, o);
  make_bounding(P, d, plant);
  reference_ranges(d, ref);
  cone_bound(P, d, plant, o);
  spr_realisation(P, d, o);
  c2_rule(P, d, o);
  output_certificate(d, o);
  sampled_loop_radius(P, d, o);
  d.uses_tachometer = false;
  // The sampled-data certificate of the loop that runs: tracking error + the derivative filter's state
  // (design_certificate.cpp); the continuous-time ball above stays as information only.
  const std::string note_ct = d.certificate_note;
  const double V_ct = d.V_bound, th_ct = d.theta_L_bound_deg;
  const std::string key = o.pointwise ? (P.has("C2") ? "C2" : "kappa") : "gamma";
  const std::string val = o.pointwise ? (P.has("C2") ? P.raw("C2") : num(o.kappa)) : num(o.gamma);
  augmented_certificate(P, d, plant, ref, key, val, store);
  if (d.certificate == CertificateKind::kNone) {
    d.V_bound = V_ct;
    d.theta_L_bound_deg = th_ct;
    d.theta_m_bound_deg = th_ct / d.gear;
    d.theta_m_bound_rad = d.theta_m_bound_deg / kRad2Deg;
    d.certificate_note += "; " + note_ct;
  }
}

}  // namespace finhil::controller::detail
