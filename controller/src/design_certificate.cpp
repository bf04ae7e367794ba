// The sampled-data certificate of robust_observer and robust_output (docs/certificate.md, "Augmented loops"):
// uncertainty terms (δ_ff, δ_ρ, ρ range of the set, quantisation and declared noise), the fixed point between
// the set's extent and the ρ range it assumes, the saturation check, the refusals, and the 3-state bound.
#include "design_certificate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "finhil/controller/certificate_loops.hpp"
#include "finhil/plant/sensor_calibration.hpp"

namespace finhil::controller::detail {

namespace {

AugmentedLoop build(const Design& d, const plant::PlantParams& plant, const LoopUncertainty& u, bool inductance) {
  return d.kind == ControllerKind::kRobustObserver ? observer_loop(d, plant, u) : output_loop(d, plant, u, inductance);
}

}  // namespace

void augmented_certificate(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                           const std::string& tuning_key, const std::string& tuning_value) {
  Design::SampledCertificate& sc = d.sampled;
  const double T = d.control_period;
  const bool required = P.number("require_certificate", 1.0) != 0.0;
  const double per_motor = plant::pot_to_motor(plant);
  // No tachometer in these loops: only the angle's error enters.
  sc.quantisation << 0.5 * plant::pot_lsb(plant.pot) * per_motor, 0.0;
  const double nb_pot = P.number("noise_bound_pot_rad", 0.0);
  if (!(nb_pot >= 0.0)) P.fail("noise_bound_pot_rad", num(nb_pot), "must be >= 0 (pot angle noise bound at its shaft)");
  sc.noise_bound << nb_pot * per_motor, 0.0;
  sc.box = plant.box;
  const Eigen::Vector2d noise = sc.quantisation + sc.noise_bound;
  // No proved set (none found, none exists, not converged, or a set that would need saturation): kind none with
  // the reason, no certificate verdict, never a fallback. Only an unstable loop is refused (below).
  auto decline_or_fail = [&](const std::string& why) {
    d.certificate = CertificateKind::kNone;
    d.certificate_note = std::string(required ? "" : "(require_certificate=0) ") + why;
  };
  if (d.kind == ControllerKind::kRobustOutput && !d.deriv_of_error) {
    d.certificate = CertificateKind::kNone;
    d.certificate_note = "no sampled-data certificate for derivative_of=angle (its velocity estimate lags the "
                         "reference's own velocity: a reference-dependent bias the construction does not cover); "
                         "derivative_of=error is certified";
    return;
  }
  // The nominal load the observer subtracts is bounded by ρ at the estimate only if the nominal load lies in the box.
  if (d.kind == ControllerKind::kRobustObserver) {
    const auto& l = plant.load;
    bool in = l.U >= plant.box.U_min && l.U <= plant.box.U_max;
    for (int i = 0; i < 5; ++i) in = in && l.d[static_cast<std::size_t>(i)] >= plant.box.d_min[static_cast<std::size_t>(i)] &&
                                      l.d[static_cast<std::size_t>(i)] <= plant.box.d_max[static_cast<std::size_t>(i)];
    if (!in) {
      decline_or_fail("the card's nominal load (the observer's model term) lies outside its uncertainty box, so rho does "
                      "not bound it");
      return;
    }
  }
  sc.delta_feedforward = feedforward_zoh_error(d, ref);
  const auto [th_max, om_max, al_max] = reference_extremes(d, ref);
  const double angle_limit = plant.theta_L_max / d.gear;
  // Guesses of the set's extents: the estimate x̂̃ (where ρ_k is evaluated), the estimate's error, the true ω̃.
  Eigen::Vector2d g_est(4.0 * noise(0) + 1e-4 * angle_limit, 20.0), g_err(2.0 * noise(0), 20.0);
  double g_om = 20.0;
  const auto start = std::chrono::steady_clock::now();
  const std::optional<double> eps_design = d.epsilon;  // the observer's ε before the certificate's own default
  LoopUncertainty u;
  AugmentedLoop L;
  AugmentedCertificate C;
  bool converged = false;
  // The uncertainty a set with these extents is proved under (δ_ρ from the Lipschitz constants over the extents).
  auto uncertainty = [&](const Eigen::Vector2d& ge, const Eigen::Vector2d& gr, double go) {
    const auto lip = d.rho_fn.lipschitz_components(d.gear * (th_max + ge(0)), d.gear * (om_max + ge(1)));
    const double om_step = om_max + go;
    const double al_step = al_max + std::abs(d.a1) * go + d.b1 * (d.u_c_max + d.rho_max);
    LoopUncertainty w;
    w.delta_load = lip.a * (T * om_step + gr(0)) + lip.b * (T * al_step + gr(1));
    w.rho_max = d.rho_max + lip.a * ge(0) + lip.b * ge(1);
    w.delta_input = sc.delta_feedforward;
    w.noise = noise;
    return w;
  };
  // The fixed point's test: the set's extents are covered by the guesses it was proved under; otherwise grow them.
  auto covered_or_grow = [](const AugmentedLoop& Lc, const AugmentedCertificate& Cc, Eigen::Vector2d& ge,
                            Eigen::Vector2d& gr, double& go) {
    const EstimateExtents ex = estimate_extents(Lc, Cc.M, Cc.c);
    if ((ex.estimate.array() <= ge.array()).all() && (ex.error.array() <= gr.array()).all() && Cc.bound_velocity_radps <= go)
      return true;
    ge = ge.cwiseMax(1.1 * ex.estimate);
    gr = gr.cwiseMax(1.1 * ex.error);
    go = std::max(go, 1.1 * Cc.bound_velocity_radps);
    return false;
  };
  for (int it = 0; it < 8; ++it) {
    u = uncertainty(g_est, g_err, g_om);
    sc.delta_rho = u.delta_load;
    // Observer, default ε: the boundary layer's velocity gain at the largest ρ the law can evaluate inside the set
    // equals κ/(b1 T) (the full state's rule with the loop's ρ range, not only the reference's).
    if (d.kind == ControllerKind::kRobustObserver && !P.has("epsilon")) {
      const double kappa = std::stod(d.params.at("kappa"));
      d.epsilon = std::max(1e-12, u.rho_max * u.rho_max * d.b1 * d.b1 * d.P(1, 1) * T / kappa);
      P.record("epsilon", *d.epsilon);
    }
    L = build(d, plant, u, false);
    // The previous round's set competes with the shape search's own start (the loop changed only through the
    // guesses): the rounds do not lose a good shape to the random search, and the search starts closer.
    const Eigen::MatrixXd warm = C.exists ? C.M : Eigen::MatrixXd();
    C = certify_augmented(L, angle_limit, C.exists ? &warm : nullptr);
    // Unstable at a gain the design itself can take (the reference's ρ range plus the sensors' resolution): refused.
    if (it == 0 && !(C.spectral_radius < 1.0) && required)
      P.fail(tuning_key, tuning_value, "the sampled loop is unstable at some rho in [0, rho_max]: " + C.reason);
    if (!C.exists) break;
    if (covered_or_grow(L, C, g_est, g_err, g_om)) {
      converged = true;
      break;
    }
  }
  if (C.exists && !converged) {
    C.exists = false;
    C.reason = "the set's own extent and the rho range it assumes did not converge";
  }
  sc.compute_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The loop's assumption record (the common fields of the full-state certificate).
  sc.loop = SampledLoop{};
  sc.loop.a1 = d.a1;
  sc.loop.b1 = d.b1;
  sc.loop.T = T;
  sc.loop.K = d.K;
  sc.loop.S = d.kind == ControllerKind::kRobustOutput ? d.C : Eigen::RowVector2d(d.B.transpose() * d.P);
  sc.loop.epsilon = d.epsilon.value_or(0.0);
  sc.loop.rho_max = u.rho_max;
  sc.loop.delta = u.delta_load + u.delta_input;
  sc.loop.noise = noise;
  sc.augmented = true;
  sc.aug = C;
  sc.aug_loop = L;
  if (!C.exists && d.kind == ControllerKind::kRobustObserver && !P.has("epsilon") && eps_design) {
    // No set: keep the design's own ε (the certificate's default only applies to a proved set).
    d.epsilon = eps_design;
    P.record("epsilon", *d.epsilon);
    sc.loop.epsilon = *d.epsilon;
  }
  if (!C.exists) {
    std::string why = "no sampled-data certificate: " + C.reason;
    if (d.kind == ControllerKind::kRobustOutput && plant.L > 0.0) {
      const double sr3 = augmented_spectral_radius(build(d, plant, u, true));
      sc.inductance_note = "no 2-state set, so no 3-state bound; with the armature inductance as a third state the "
                           "sampled loop's spectral radius (max over the gain range) is " + num(sr3) + " (2 states: " +
                           num(C.spectral_radius) + ")";
      why += "; " + sc.inductance_note;
    }
    decline_or_fail(why);
    return;
  }
  // A proved set that spans a large part of the fin's range says nothing about tracking: not exported (kind none).
  const double fin_bound = C.bound_motor_rad * d.gear;
  if (fin_bound > 0.1 * plant.theta_L_max) {
    decline_or_fail("a set is proved, but it is vacuous: its fin-angle projection " + num(fin_bound * kRad2Deg) +
                    " deg exceeds 10 % of the mechanical range " + num(plant.theta_L_max * kRad2Deg) +
                    " deg (the norm/LDI construction is conservative; docs/certificate.md)");
    return;
  }
  sc.u_peak_bound = C.v_peak + d.feedforward_max;
  sc.saturation_free = sc.u_peak_bound <= d.u_c_max;
  if (!sc.saturation_free) {
    decline_or_fail("the certified set needs up to " + num(sc.u_peak_bound) + " V of command, beyond u_c_max = " +
                    num(d.u_c_max) + " V: the proof assumes no saturation");
    return;
  }
  // Exported: the projection on the tracking error (what the reporter scores) with the same level c.
  EllipseCertificate& E = sc.ellipse;
  E = EllipseCertificate{};
  E.exists = true;
  E.M = C.M2;
  E.c = C.c;
  E.c_grid = C.c_grid;
  E.bound_motor_rad = C.bound_motor_rad;
  E.bound_velocity_radps = C.bound_velocity_radps;
  E.spectral_radius = C.spectral_radius;
  E.shapes_tried = C.shapes_tried;
  E.reason = C.reason;
  // Intersample: θ̃(t_k + τ) = θ̃_k + t(τ) ω̃_k + G1(τ)(v + w) with t(τ) = (e^{a1τ} − 1)/a1 ∈ [0, T]: the
  // linear part is largest at t = 0 or t = t(T) (convex in t), G1(τ) ≤ G1(T).
  {
    const Eigen::MatrixXd Minv = C.M.inverse();
    const double tT = std::expm1(d.a1 * T) / d.a1;
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(C.M.rows());
    r(L.angle) = 1.0;
    r(L.velocity) = tT;
    const double lin = std::max(C.bound_motor_rad, std::sqrt(C.c * (r * Minv * r.transpose())(0)));
    const double G1 = d.b1 * (std::expm1(d.a1 * T) - d.a1 * T) / (d.a1 * d.a1);
    E.intersample_motor_rad = lin + G1 * (C.v_peak + u.rho_max + u.delta_load + u.delta_input);
  }
  d.certificate = CertificateKind::kSampledEllipsoid;
  d.V_bound = C.c;
  d.theta_m_bound_rad = C.bound_motor_rad;
  d.theta_m_bound_deg = C.bound_motor_rad * kRad2Deg;
  d.theta_L_bound_deg = d.theta_m_bound_deg * d.gear;
  d.certificate_note = std::string("sampled-data invariant ellipsoid z'Mz <= c of the ZOH loop at T with the law as "
                                   "implemented, z = [") +
                       [&] {
                         std::string s;
                         for (const auto& nme : C.state_names) s += (s.empty() ? "" : ", ") + nme;
                         return s;
                       }() +
                       "] (docs/certificate.md, augmented loops); exported M, c: its projection on the tracking error: " +
                       C.reason;
  // 3-state (armature inductance) bound, informative.
  sc.inductance_exists = false;
  if (!(plant.L > 0.0)) {
    sc.inductance_note = "L = 0 on the card: the 2-state model is exact (no third state)";
  } else if (d.kind == ControllerKind::kRobustObserver && d.observer != ObserverVariant::kFullOrder) {
    sc.inductance_note = "not built for the reduced-order observer (its velocity estimate's recursion with the 3-state "
                         "plant is not derived); the full-order observer has it (inductance_bound=1)";
  } else if (d.kind == ControllerKind::kRobustObserver && P.number("inductance_bound", 0.0) == 0.0) {
    sc.inductance_note = "not computed (inductance_bound=0; --param inductance_bound=1 computes it)";
  } else if (d.kind == ControllerKind::kRobustObserver) {
    // The 2-state predictor against the 3-state plant: its model mismatch along the reference is a held channel.
    // Its own fixed point (ε is the design's now): the 3-state set's extents must be covered by the guesses its
    // ρ range and δ_ρ were computed for, starting from the 2-state set's.
    const double tau_e = plant.L / plant.R_c;
    const double w_jerk = tau_e * reference_jerk_max(d, ref) / d.b1;
    Eigen::Vector2d ge = g_est, gr = g_err;
    double go = g_om;
    AugmentedCertificate C3;
    bool covered = false;
    double rho3 = u.rho_max;
    int rounds = 0;
    for (int it = 0; it < 8; ++it, ++rounds) {
      LoopUncertainty u3 = uncertainty(ge, gr, go);
      rho3 = u3.rho_max;
      u3.delta_input += w_jerk;
      const AugmentedLoop L3 = observer_loop_inductance(d, plant, u3, ref);
      const Eigen::MatrixXd warm = C3.exists ? C3.M : Eigen::MatrixXd();
      C3 = certify_augmented(L3, angle_limit, C3.exists ? &warm : nullptr);
      if (!C3.exists) break;
      if (covered_or_grow(L3, C3, ge, gr, go)) {
        covered = true;
        break;
      }
    }
    sc.inductance_cert = C3;
    sc.inductance_same_method_2state_fin_deg = d.theta_L_bound_deg;
    if (covered) {
      sc.inductance_exists = true;
      sc.inductance_bound_motor_deg = C3.bound_motor_rad * kRad2Deg;
      sc.inductance_bound_fin_deg = sc.inductance_bound_motor_deg * d.gear;
      sc.inductance_note = "3-state loop (theta, omega, j = K_t i/I_eq; tau_e = " + num(tau_e) + " s) with the 2-state "
                           "predictor (model mismatch along the reference as a held channel): " +
                           num(sc.inductance_bound_fin_deg) + " deg fin vs " + num(d.theta_L_bound_deg) +
                           " deg with 2 states (same construction); spectral radius " + num(C3.spectral_radius);
    } else if (C3.exists) {
      sc.inductance_note = "a 3-state set is proved (" + num(C3.bound_motor_rad * kRad2Deg * d.gear) +
                           " deg fin) but its extent and the rho range it assumes did not converge: not claimed";
    } else {
      sc.inductance_note = "no invariant set with the armature inductance as a third state (round " +
                           std::to_string(rounds + 1) + " of its fixed point, rho_max " + num(u.rho_max) + " -> " +
                           num(rho3) + " V as the 3-state set grew; spectral radius max " + num(C3.spectral_radius) +
                           ", 2 states: " + num(C.spectral_radius) + "): " + C3.reason;
    }
  } else {
    const double tau_e = plant.L / plant.R_c;
    LoopUncertainty u3 = u;
    u3.delta_input = sc.delta_feedforward + tau_e * reference_jerk_max(d, ref) / d.b1;
    const AugmentedCertificate C3 = certify_augmented(build(d, plant, u3, true), angle_limit);
    sc.inductance_cert = C3;
    sc.inductance_same_method_2state_fin_deg = d.theta_L_bound_deg;
    if (C3.exists) {
      sc.inductance_exists = true;
      sc.inductance_bound_motor_deg = C3.bound_motor_rad * kRad2Deg;
      sc.inductance_bound_fin_deg = sc.inductance_bound_motor_deg * d.gear;
      sc.inductance_note = "3-state loop (theta, omega, j = K_t i/I_eq; tau_e = " + num(tau_e) + " s): " +
                           num(sc.inductance_bound_fin_deg) + " deg fin vs " + num(d.theta_L_bound_deg) +
                           " deg with 2 states (same construction); spectral radius " + num(C3.spectral_radius);
    } else {
      sc.inductance_note = "no invariant set with the armature inductance as a third state (spectral radius max " +
                           num(C3.spectral_radius) + ", 2 states: " + num(C.spectral_radius) + "): " + C3.reason;
    }
  }
  sc.compute_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace finhil::controller::detail
