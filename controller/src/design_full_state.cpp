// Robust full-state controller, eqs. (16)–(29): state feedback K on the shared target poles, Q and the Lyapunov
// solution P, the bounding function ρ, the boundary layer ε and the sampled-data certificate (certificate_sampled.cpp).
#include <algorithm>
#include <chrono>
#include <cmath>

#include "design_internal.hpp"
#include "finhil/controller/certificate_loops.hpp"
#include "finhil/controller/linalg.hpp"
#include "finhil/plant/sensor_calibration.hpp"

namespace finhil::controller::detail {

/// Feed-forward ZOH error within a step: max over the reference of |u_ff(t_k + τ) − u_ff(t_k)|, τ ∈ [0, T],
/// sampled at T/16 and closed with the largest sampled change per sub-step (a smooth reference changes by at
/// most that much more between sub-samples), plus half the command's 1 mV wire quantum.
double feedforward_zoh_error(const Design& d, const ReferenceGenerator& ref) {
  const int sub = 16;
  const double T = d.control_period, h = T / sub;
  const auto n = static_cast<long>(std::ceil(d.reference_horizon / T));
  double worst = 0.0, worst_sub = 0.0;
  for (long k = 0; k <= n; ++k) {
    const double t0 = static_cast<double>(k) * T;
    const double u0 = d.rho_fn.feedforward(ref.motor(t0));
    double prev = u0;
    for (int j = 1; j <= sub; ++j) {
      const double u = d.rho_fn.feedforward(ref.motor(t0 + j * h));
      worst = std::max(worst, std::abs(u - u0));
      worst_sub = std::max(worst_sub, std::abs(u - prev));
      prev = u;
    }
  }
  return worst + worst_sub + 0.5e-3;
}

ReferenceExtremes reference_extremes(const Design& d, const ReferenceGenerator& ref) {
  ReferenceExtremes e;
  const double T = d.control_period;
  const auto n = static_cast<long>(std::ceil(d.reference_horizon / T));
  for (long k = 0; k <= 4 * n; ++k) {
    const RefSample r = ref.motor(0.25 * static_cast<double>(k) * T);
    e.theta = std::max(e.theta, std::abs(r.x1));
    e.omega = std::max(e.omega, std::abs(r.x2));
    e.alpha = std::max(e.alpha, std::abs(r.x2_dot));
  }
  return e;
}

namespace {

/// The sampled-data certificate (docs/certificate.md): the loop's uncertainty terms from the plant card, the
/// reference and the sensors, then the smallest proved invariant ellipse; a design without one is refused.
void sampled_certificate(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                         CertificateStore* store) {
  Design::SampledCertificate& sc = d.sampled;
  const double T = d.control_period;
  const double per_motor = plant::pot_to_motor(plant);
  sc.quantisation << 0.5 * plant::pot_lsb(plant.pot) * per_motor,
      plant.tach.present ? 0.5 * plant::tach_lsb_omega(plant.tach) : 0.0;
  const double nb_pot = P.number("noise_bound_pot_rad", 0.0), nb_tach = P.number("noise_bound_tach_radps", 0.0);
  if (!(nb_pot >= 0.0)) P.fail("noise_bound_pot_rad", num(nb_pot), "must be >= 0 (pot angle noise bound at its shaft)");
  if (!(nb_tach >= 0.0)) P.fail("noise_bound_tach_radps", num(nb_tach), "must be >= 0 (motor speed noise bound)");
  sc.noise_bound << nb_pot * per_motor, nb_tach;
  sc.box = plant.box;
  const Eigen::Vector2d noise = sc.quantisation + sc.noise_bound;
  sc.delta_feedforward = feedforward_zoh_error(d, ref);
  const auto [th_max, om_max, al_max] = reference_extremes(d, ref);
  // ρ at the true state differs from ρ_k (measured state at t_k) by the Lipschitz terms of the bounding function
  // over the state change within a step plus the measurement error; ρ_k itself may exceed the reference's ρ
  // range by the set's own extent. Both depend on the set: iterate to a consistent guess (guess ≥ result).
  const double angle_limit = plant.theta_L_max / d.gear;
  double guess_th = 4.0 * noise(0) + 1e-4 * angle_limit, guess_om = 20.0;
  const auto start = std::chrono::steady_clock::now();
  bool all_hit = true;
  const bool eps_given = P.has("epsilon");
  const double kappa = std::stod(d.params.at("kappa"));
  for (int it = 0; it < 8; ++it) {
    const auto lip = d.rho_fn.lipschitz_components(d.gear * (th_max + guess_th), d.gear * (om_max + guess_om));
    const double om_step = om_max + guess_om;
    const double al_step = al_max + std::abs(d.a1) * guess_om + d.b1 * (d.u_c_max + d.rho_max);
    sc.delta_rho = lip.a * (T * om_step + noise(0)) + lip.b * (T * al_step + noise(1));
    SampledLoop& L = sc.loop;
    L.a1 = d.a1;
    L.b1 = d.b1;
    L.T = T;
    L.K = d.K;
    L.S = d.B.transpose() * d.P;
    L.rho_max = d.rho_max + lip.a * (guess_th + noise(0)) + lip.b * (guess_om + noise(1));
    // Default ε: the boundary layer's velocity gain at the largest ρ the law can evaluate inside the set,
    // (ρ_max²/ε) b1 P22, equals κ/(b1 T) (state_feedback_part used the reference's ρ range only).
    if (!eps_given) {
      d.full_state().epsilon = std::max(1e-12, L.rho_max * L.rho_max * d.b1 * d.b1 * d.P(1, 1) * T / kappa);
      P.record("epsilon", d.full_state().epsilon);
    }
    L.epsilon = d.full_state().epsilon;
    L.delta = sc.delta_feedforward + sc.delta_rho;
    L.noise = noise;
    bool hit = false;
    sc.ellipse = certify_full_state_stored(L, angle_limit, store, hit);
    all_hit = all_hit && hit;
    if (!sc.ellipse.exists) break;
    if (sc.ellipse.bound_motor_rad <= guess_th && sc.ellipse.bound_velocity_radps <= guess_om) break;
    guess_th = std::max(guess_th, 1.1 * sc.ellipse.bound_motor_rad);
    guess_om = std::max(guess_om, 1.1 * sc.ellipse.bound_velocity_radps);
    sc.ellipse.exists = it < 7 ? sc.ellipse.exists : false;
    if (it == 7) sc.ellipse.reason = "the set's own extent and the rho range it assumes did not converge";
  }
  sc.compute_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  d.certificate_cache = !store ? "off" : all_hit ? "hit" : "miss";
  const EllipseCertificate& E = sc.ellipse;
  const std::string eps_key = P.has("epsilon") ? "epsilon" : "kappa";
  const std::string eps_val = P.has("epsilon") ? P.raw("epsilon") : d.params.at("kappa");
  // require_certificate=0: the user declines a certificate (kind none, no certificate verdict) instead of a refusal.
  const bool required = P.number("require_certificate", 1.0) != 0.0;
  if (!E.exists && !required) {
    d.certificate = CertificateKind::kNone;
    d.certificate_note = "no certificate (require_certificate=0): " + E.reason;
    return;
  }
  if (!E.exists)
    P.fail(eps_key, eps_val, "no sampled-data certificate: " + E.reason + " (epsilon = " + num(d.full_state().epsilon) +
                                 ", k1 = " + num(d.K(0)) + ", k2 = " + num(d.K(1)) + ")");
  // Saturation: the largest command inside E (|K x~ + K n| + |u_ff| + ρ).
  const double Kx = std::sqrt(E.c * (d.K * E.M.inverse() * d.K.transpose())(0));
  sc.u_peak_bound = Kx + std::abs(d.K(0)) * noise(0) + std::abs(d.K(1)) * noise(1) + d.feedforward_max +
                    sc.loop.rho_max;
  sc.saturation_free = sc.u_peak_bound <= d.u_c_max;
  if (!sc.saturation_free && !required) {
    d.certificate = CertificateKind::kNone;
    d.certificate_note = "no certificate (require_certificate=0): the set needs " + num(sc.u_peak_bound) + " V > u_c_max";
    return;
  }
  if (!sc.saturation_free)
    P.fail(eps_key, eps_val, "the certified set needs up to " + num(sc.u_peak_bound) + " V of command, beyond u_c_max = " +
                                 num(d.u_c_max) + " V: the proof assumes no saturation");
  d.certificate = CertificateKind::kSampledEllipsoid;
  d.V_bound = E.c;
  d.theta_m_bound_rad = E.bound_motor_rad;
  d.theta_m_bound_deg = E.bound_motor_rad * kRad2Deg;
  d.theta_L_bound_deg = d.theta_m_bound_deg * d.gear;
  d.certificate_note = "sampled-data invariant ellipse x~'Mx~ <= c of the ZOH loop at T with the law as implemented "
                       "(docs/certificate.md): " + E.reason;
  sc.inductance_exists = false;
  sc.inductance_note = "the three-state (armature inductance) construction is not built yet: no bound is claimed for it";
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
  d.full_state_part.emplace().epsilon = eps;
  spr_check(d, Abar, d.B.transpose() * d.P);
  d.C = d.B.transpose() * d.P;
}

void design_full_state(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                       CertificateStore* store) {
  state_feedback_part(P, d, plant, ref);
  sampled_certificate(P, d, plant, ref, store);
  // The same loop with the armature inductance as a third state (norm/LDI construction, certificate_loops.cpp),
  // reported beside the 2-state bound. It costs about a second and is informative (no verdict uses it), so it is
  // computed on request: inductance_bound=1 (`finhil design` asks for it by default; the nodes do not).
  if (P.number("inductance_bound", 0.0) != 0.0) full_state_inductance(d, plant, ref);
  else d.sampled.inductance_note = "not computed (inductance_bound=0; `finhil design` computes it)";
  d.uses_tachometer = true;
  d.spr_detail = "by construction (A-BK Hurwitz, C = B'P from the Lyapunov equation); numeric: " + d.spr_detail;
}

}  // namespace finhil::controller::detail
