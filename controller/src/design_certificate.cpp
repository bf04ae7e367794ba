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

// The construction in named stages: the sensors' terms, the preconditions, the fixed point between the set's
// extent and the ρ range it assumes, the assumption record, the export (projection, intersample peak) and the
// 3-state bound. One object per call; every stage reads and writes the design it was made for.
class AugmentedCertificateBuilder {
 public:
  AugmentedCertificateBuilder(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                              CertificateStore* store)
      : P_(P), d_(d), plant_(plant), ref_(ref), store_(store), sc_(d.sampled), T_(d.control_period),
        required_(P.number("require_certificate", 1.0) != 0.0), angle_limit_(plant.theta_L_max / d.gear),
        start_(std::chrono::steady_clock::now()) {}

  void run(const std::string& tuning_key, const std::string& tuning_value) {
    sensor_terms();
    if (!preconditions()) return;
    const bool converged = fixed_point(tuning_key, tuning_value);
    if (C_.exists && !converged) {
      C_.exists = false;
      C_.reason = "the set's own extent and the rho range it assumes did not converge";
    }
    sc_.compute_s = elapsed();
    record_loop();
    if (!C_.exists) {
      no_set();
      return;
    }
    if (!usable()) return;
    export_projection();
    inductance_bound();
    sc_.compute_s = elapsed();
  }

 private:
  Params& P_;
  Design& d_;
  const plant::PlantParams& plant_;
  const ReferenceGenerator& ref_;
  CertificateStore* store_;
  bool all_hit_ = true;  // every 2-state proof of the fixed point came from the store
  Design::SampledCertificate& sc_;
  const double T_;
  const bool required_;
  const double angle_limit_;
  const std::chrono::steady_clock::time_point start_;
  Eigen::Vector2d noise_ = Eigen::Vector2d::Zero();
  double th_max_ = 0.0, om_max_ = 0.0, al_max_ = 0.0;
  // Guesses of the set's extents: the estimate x̂̃ (where ρ_k is evaluated), the estimate's error, the true ω̃.
  Eigen::Vector2d g_est_ = Eigen::Vector2d::Zero(), g_err_ = Eigen::Vector2d::Zero();
  double g_om_ = 20.0;
  std::optional<double> eps_design_;  // the observer's ε before the certificate's own default
  LoopUncertainty u_;
  AugmentedLoop L_;
  AugmentedCertificate C_;

  [[nodiscard]] double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

  // No proved set (none found, none exists, not converged, or a set that would need saturation): kind none with
  // the reason, no certificate verdict, never a fallback. Only an unstable loop is refused (fixed_point).
  void decline(const std::string& why) {
    d_.certificate = CertificateKind::kNone;
    d_.certificate_note = std::string(required_ ? "" : "(require_certificate=0) ") + why;
  }

  void sensor_terms() {
    const double per_motor = plant::pot_to_motor(plant_);
    // No tachometer in these loops: only the angle's error enters.
    sc_.quantisation << 0.5 * plant::pot_lsb(plant_.pot) * per_motor, 0.0;
    const double nb_pot = P_.number("noise_bound_pot_rad", 0.0);
    if (!(nb_pot >= 0.0))
      P_.fail("noise_bound_pot_rad", num(nb_pot), "must be >= 0 (pot angle noise bound at its shaft)");
    sc_.noise_bound << nb_pot * per_motor, 0.0;
    sc_.box = plant_.box;
    noise_ = sc_.quantisation + sc_.noise_bound;
  }

  bool preconditions() {
    if (d_.kind == ControllerKind::kRobustOutput && !d_.output().deriv_of_error) {
      d_.certificate = CertificateKind::kNone;
      d_.certificate_note = "no sampled-data certificate for derivative_of=angle (its velocity estimate lags the "
                            "reference's own velocity: a reference-dependent bias the construction does not cover); "
                            "derivative_of=error is certified";
      return false;
    }
    // The nominal load the observer subtracts is bounded by ρ at the estimate only if it lies in the box.
    if (d_.kind == ControllerKind::kRobustObserver) {
      const auto& l = plant_.load;
      bool in = l.U >= plant_.box.U_min && l.U <= plant_.box.U_max;
      for (std::size_t i = 0; i < 5; ++i) in = in && l.d[i] >= plant_.box.d_min[i] && l.d[i] <= plant_.box.d_max[i];
      if (!in) {
        decline("the card's nominal load (the observer's model term) lies outside its uncertainty box, so rho does "
                "not bound it");
        return false;
      }
    }
    sc_.delta_feedforward = feedforward_zoh_error(d_, ref_);
    const ReferenceExtremes ex = reference_extremes(d_, ref_);
    th_max_ = ex.theta;
    om_max_ = ex.omega;
    al_max_ = ex.alpha;
    g_est_ << 4.0 * noise_(0) + 1e-4 * angle_limit_, 20.0;
    g_err_ << 2.0 * noise_(0), 20.0;
    if (d_.full_state_part) eps_design_ = d_.full_state_part->epsilon;
    return true;
  }

  [[nodiscard]] AugmentedLoop build(const LoopUncertainty& u, bool inductance) const {
    return d_.kind == ControllerKind::kRobustObserver ? observer_loop(d_, plant_, u)
                                                      : output_loop(d_, plant_, u, inductance);
  }

  // The uncertainty a set with these extents is proved under (δ_ρ from the Lipschitz constants over the extents).
  [[nodiscard]] LoopUncertainty uncertainty(const Eigen::Vector2d& ge, const Eigen::Vector2d& gr, double go) const {
    const auto lip = d_.rho_fn.lipschitz_components(d_.gear * (th_max_ + ge(0)), d_.gear * (om_max_ + ge(1)));
    const double om_step = om_max_ + go;
    const double al_step = al_max_ + std::abs(d_.a1) * go + d_.b1 * (d_.u_c_max + d_.rho_max);
    LoopUncertainty w;
    w.delta_load = lip.a * (T_ * om_step + gr(0)) + lip.b * (T_ * al_step + gr(1));
    w.rho_max = d_.rho_max + lip.a * ge(0) + lip.b * ge(1);
    w.delta_input = sc_.delta_feedforward;
    w.noise = noise_;
    return w;
  }

  // The fixed point's test: the set's extents are covered by the guesses it was proved under; otherwise grow them.
  static bool covered_or_grow(const AugmentedLoop& Lc, const AugmentedCertificate& Cc, Eigen::Vector2d& ge,
                              Eigen::Vector2d& gr, double& go) {
    const EstimateExtents ex = estimate_extents(Lc, Cc.M, Cc.c);
    if ((ex.estimate.array() <= ge.array()).all() && (ex.error.array() <= gr.array()).all() &&
        Cc.bound_velocity_radps <= go)
      return true;
    ge = ge.cwiseMax(1.1 * ex.estimate);
    gr = gr.cwiseMax(1.1 * ex.error);
    go = std::max(go, 1.1 * Cc.bound_velocity_radps);
    return false;
  }

  bool fixed_point(const std::string& tuning_key, const std::string& tuning_value) {
    for (int it = 0; it < 8; ++it) {
      u_ = uncertainty(g_est_, g_err_, g_om_);
      sc_.delta_rho = u_.delta_load;
      // Observer, default ε: the boundary layer's velocity gain at the largest ρ the law can evaluate inside the
      // set equals κ/(b1 T) (the full state's rule with the loop's ρ range, not only the reference's).
      if (d_.kind == ControllerKind::kRobustObserver && !P_.has("epsilon")) {
        const double kappa = std::stod(d_.params.at("kappa"));
        d_.full_state().epsilon = std::max(1e-12, u_.rho_max * u_.rho_max * d_.b1 * d_.b1 * d_.P(1, 1) * T_ / kappa);
        P_.record("epsilon", d_.full_state().epsilon);
      }
      L_ = build(u_, false);
      // The previous round's set competes with the shape search's own start (the loop changed only through the
      // guesses): the rounds do not lose a good shape to the random search, and the search starts closer.
      const Eigen::MatrixXd warm = C_.exists ? C_.M : Eigen::MatrixXd();
      bool hit = false;
      C_ = certify_augmented_stored(L_, angle_limit_, C_.exists ? &warm : nullptr, store_, hit);
      all_hit_ = all_hit_ && hit;
      d_.certificate_cache = !store_ ? "off" : all_hit_ ? "hit" : "miss";
      // Unstable at a gain the design itself can take (the reference's ρ range plus the sensors' resolution).
      if (it == 0 && !(C_.spectral_radius < 1.0) && required_)
        P_.fail(tuning_key, tuning_value, "the sampled loop is unstable at some rho in [0, rho_max]: " + C_.reason);
      if (!C_.exists) return false;
      if (covered_or_grow(L_, C_, g_est_, g_err_, g_om_)) return true;
    }
    return false;
  }

  // The loop's assumption record (the common fields of the full-state certificate).
  void record_loop() {
    sc_.loop = SampledLoop{};
    sc_.loop.a1 = d_.a1;
    sc_.loop.b1 = d_.b1;
    sc_.loop.T = T_;
    sc_.loop.K = d_.K;
    sc_.loop.S = d_.kind == ControllerKind::kRobustOutput ? d_.C : Eigen::RowVector2d(d_.B.transpose() * d_.P);
    sc_.loop.epsilon = d_.full_state_part ? d_.full_state_part->epsilon : 0.0;
    sc_.loop.rho_max = u_.rho_max;
    sc_.loop.delta = u_.delta_load + u_.delta_input;
    sc_.loop.noise = noise_;
    sc_.augmented = true;
    sc_.aug = C_;
    sc_.aug_loop = L_;
  }

  void no_set() {
    if (d_.kind == ControllerKind::kRobustObserver && !P_.has("epsilon") && eps_design_) {
      // No set: keep the design's own ε (the certificate's default only applies to a proved set).
      d_.full_state().epsilon = *eps_design_;
      P_.record("epsilon", *eps_design_);
      sc_.loop.epsilon = *eps_design_;
    }
    std::string why = "no sampled-data certificate: " + C_.reason;
    if (d_.kind == ControllerKind::kRobustOutput && plant_.L > 0.0) {
      const double sr3 = augmented_spectral_radius(build(u_, true));
      sc_.inductance_note = "no 2-state set, so no 3-state bound; with the armature inductance as a third state the "
                            "sampled loop's spectral radius (max over the gain range) is " + num(sr3) +
                            " (2 states: " + num(C_.spectral_radius) + ")";
      why += "; " + sc_.inductance_note;
    }
    decline(why);
  }

  // A set that spans a large part of the fin's range says nothing about tracking, and a set that needs more
  // command than the amplifier gives is outside its own no-saturation assumption: neither is exported.
  bool usable() {
    const double fin_bound = C_.bound_motor_rad * d_.gear;
    if (fin_bound > 0.1 * plant_.theta_L_max) {
      decline("a set is proved, but it is vacuous: its fin-angle projection " + num(fin_bound * kRad2Deg) +
              " deg exceeds 10 % of the mechanical range " + num(plant_.theta_L_max * kRad2Deg) +
              " deg (the norm/LDI construction is conservative; docs/certificate.md)");
      return false;
    }
    sc_.u_peak_bound = C_.v_peak + d_.feedforward_max;
    sc_.saturation_free = sc_.u_peak_bound <= d_.u_c_max;
    if (!sc_.saturation_free) {
      decline("the certified set needs up to " + num(sc_.u_peak_bound) + " V of command, beyond u_c_max = " +
              num(d_.u_c_max) + " V: the proof assumes no saturation");
      return false;
    }
    return true;
  }

  // Exported: the projection on the tracking error (what the reporter scores) with the same level c.
  void export_projection() {
    EllipseCertificate& E = sc_.ellipse;
    E = EllipseCertificate{};
    E.exists = true;
    E.M = C_.M2;
    E.c = C_.c;
    E.c_grid = C_.c_grid;
    E.bound_motor_rad = C_.bound_motor_rad;
    E.bound_velocity_radps = C_.bound_velocity_radps;
    E.spectral_radius = C_.spectral_radius;
    E.shapes_tried = C_.shapes_tried;
    E.reason = C_.reason;
    E.intersample_motor_rad = intersample_peak();
    d_.certificate = CertificateKind::kSampledEllipsoid;
    d_.V_bound = C_.c;
    d_.theta_m_bound_rad = C_.bound_motor_rad;
    d_.theta_m_bound_deg = C_.bound_motor_rad * kRad2Deg;
    d_.theta_L_bound_deg = d_.theta_m_bound_deg * d_.gear;
    std::string states;
    for (const auto& nme : C_.state_names) states += (states.empty() ? "" : ", ") + nme;
    d_.certificate_note = "sampled-data invariant ellipsoid z'Mz <= c of the ZOH loop at T with the law as "
                          "implemented, z = [" + states +
                          "] (docs/certificate.md, augmented loops); exported M, c: its projection on the tracking "
                          "error: " + C_.reason;
  }

  // Intersample: θ̃(t_k + τ) = θ̃_k + t(τ) ω̃_k + G1(τ)(v + w) with t(τ) = (e^{a1τ} − 1)/a1 ∈ [0, T]: the
  // linear part is largest at t = 0 or t = t(T) (convex in t), G1(τ) ≤ G1(T).
  [[nodiscard]] double intersample_peak() const {
    const Eigen::MatrixXd Minv = C_.M.inverse();
    const double tT = std::expm1(d_.a1 * T_) / d_.a1;
    Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(C_.M.rows());
    r(L_.angle) = 1.0;
    r(L_.velocity) = tT;
    const double lin = std::max(C_.bound_motor_rad, std::sqrt(C_.c * (r * Minv * r.transpose())(0)));
    const double G1 = d_.b1 * (std::expm1(d_.a1 * T_) - d_.a1 * T_) / (d_.a1 * d_.a1);
    return lin + G1 * (C_.v_peak + u_.rho_max + u_.delta_load + u_.delta_input);
  }

  // 3-state (armature inductance) bound, informative.
  void inductance_bound() {
    sc_.inductance_exists = false;
    if (!(plant_.L > 0.0)) {
      sc_.inductance_note = "L = 0 on the card: the 2-state model is exact (no third state)";
    } else if (d_.kind == ControllerKind::kRobustObserver && P_.number("inductance_bound", 0.0) == 0.0) {
      sc_.inductance_note = "not computed (inductance_bound=0; --param inductance_bound=1 computes it)";
    } else if (d_.kind == ControllerKind::kRobustObserver) {
      observer_inductance_bound();
    } else {
      output_inductance_bound();
    }
  }

  // The 2-state predictor against the 3-state plant: its model mismatch along the reference is a held channel.
  // Its own fixed point (ε is the design's now): the 3-state set's extents must be covered by the guesses its
  // ρ range and δ_ρ were computed for, starting from the 2-state set's.
  void observer_inductance_bound() {
    const double tau_e = plant_.L / plant_.R_c;
    const double w_jerk = tau_e * reference_jerk_max(d_, ref_) / d_.b1;
    Eigen::Vector2d ge = g_est_, gr = g_err_;
    double go = g_om_;
    AugmentedCertificate C3;
    bool covered = false;
    double rho3 = u_.rho_max;
    int rounds = 0;
    for (int it = 0; it < 8; ++it, ++rounds) {
      LoopUncertainty u3 = uncertainty(ge, gr, go);
      rho3 = u3.rho_max;
      u3.delta_input += w_jerk;
      const AugmentedLoop L3 = observer_loop_inductance(d_, plant_, u3, ref_);
      const Eigen::MatrixXd warm = C3.exists ? C3.M : Eigen::MatrixXd();
      C3 = certify_augmented(L3, angle_limit_, C3.exists ? &warm : nullptr);
      if (!C3.exists) break;
      if (covered_or_grow(L3, C3, ge, gr, go)) {
        covered = true;
        break;
      }
    }
    sc_.inductance_cert = C3;
    sc_.inductance_same_method_2state_fin_deg = d_.theta_L_bound_deg;
    if (covered) {
      set_inductance_bound(C3);
      sc_.inductance_note = "3-state loop (theta, omega, j = K_t i/I_eq; tau_e = " + num(tau_e) + " s) with the "
                            "2-state predictor (model mismatch along the reference as a held channel): " +
                            num(sc_.inductance_bound_fin_deg) + " deg fin vs " + num(d_.theta_L_bound_deg) +
                            " deg with 2 states (same construction); spectral radius " + num(C3.spectral_radius);
    } else if (C3.exists) {
      sc_.inductance_note = "a 3-state set is proved (" + num(C3.bound_motor_rad * kRad2Deg * d_.gear) +
                            " deg fin) but its extent and the rho range it assumes did not converge: not claimed";
    } else {
      sc_.inductance_note = "no invariant set with the armature inductance as a third state (round " +
                            std::to_string(rounds + 1) + " of its fixed point, rho_max " + num(u_.rho_max) + " -> " +
                            num(rho3) + " V as the 3-state set grew; spectral radius max " +
                            num(C3.spectral_radius) + ", 2 states: " + num(C_.spectral_radius) + "): " + C3.reason;
    }
  }

  void output_inductance_bound() {
    const double tau_e = plant_.L / plant_.R_c;
    LoopUncertainty u3 = u_;
    u3.delta_input = sc_.delta_feedforward + tau_e * reference_jerk_max(d_, ref_) / d_.b1;
    const AugmentedCertificate C3 = certify_augmented(build(u3, true), angle_limit_);
    sc_.inductance_cert = C3;
    sc_.inductance_same_method_2state_fin_deg = d_.theta_L_bound_deg;
    if (C3.exists) {
      set_inductance_bound(C3);
      sc_.inductance_note = "3-state loop (theta, omega, j = K_t i/I_eq; tau_e = " + num(tau_e) + " s): " +
                            num(sc_.inductance_bound_fin_deg) + " deg fin vs " + num(d_.theta_L_bound_deg) +
                            " deg with 2 states (same construction); spectral radius " + num(C3.spectral_radius);
    } else {
      sc_.inductance_note = "no invariant set with the armature inductance as a third state (spectral radius max " +
                            num(C3.spectral_radius) + ", 2 states: " + num(C_.spectral_radius) + "): " + C3.reason;
    }
  }

  void set_inductance_bound(const AugmentedCertificate& C3) {
    sc_.inductance_exists = true;
    sc_.inductance_bound_motor_deg = C3.bound_motor_rad * kRad2Deg;
    sc_.inductance_bound_fin_deg = sc_.inductance_bound_motor_deg * d_.gear;
  }
};

}  // namespace

void augmented_certificate(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                           const std::string& tuning_key, const std::string& tuning_value, CertificateStore* store) {
  AugmentedCertificateBuilder(P, d, plant, ref, store).run(tuning_key, tuning_value);
}

}  // namespace finhil::controller::detail
