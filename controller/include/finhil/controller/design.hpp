#pragma once
// The design of a controller: every derived quantity (the certificate), computed by ONE function that both
// `finhil design` and the controller node call. Pure; may allocate; throws DesignError on bad parameters.
#include <Eigen/Dense>
#include <array>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "finhil/controller/bounding.hpp"
#include "finhil/controller/certificate.hpp"
#include "finhil/controller/certificate_augmented.hpp"
#include "finhil/controller/reference.hpp"
#include "finhil/controller/certificate_kind.hpp"
#include "finhil/controller/certificate_store.hpp"
#include "finhil/controller/types.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::controller {

enum class ControllerKind : std::uint8_t { kPid, kRobustFullState, kRobustOutput, kRobustObserver };
enum class ObserverVariant : std::uint8_t { kNone, kFullOrder, kReducedOrder };
/// How γ's lower bound is computed (docs/controllers.md): cone = (44) in componentwise form (QᵀQ diagonal,
/// |e| ≤ m1 + m2θ|x̃1| + m2ω|x̃2|); cone_isotropic = (44) as printed (λmin(QᵀQ), m2 on ‖x̃‖);
/// lipschitz = (46) corrected (the paper prints 4 C1, the derivation gives 2 C1); general = (33), whose
/// maximum equals the componentwise (44) for a cone-bounded ρ (Cauchy–Schwarz is tight); pointwise = (33)
/// evaluated in every cycle at the measured state: γ(x,t) = γ_lin + ρ(x,t)²/(2(C2 + C1 q1 x̃1²)) ≥ the bound
/// of (40) at that point (docs/controllers.md, "pointwise γ").
enum class GammaRule : std::uint8_t { kGeneral33, kCone44, kConeIsotropic44, kLipschitz46, kPointwise33 };

[[nodiscard]] const char* to_string(ControllerKind k) noexcept;
[[nodiscard]] const char* to_string(ObserverVariant v) noexcept;
[[nodiscard]] const char* to_string(GammaRule g) noexcept;
/// "pid|robust_full_state|robust_output|robust_observer" → kind; throws DesignError listing the names.
[[nodiscard]] ControllerKind parse_controller_kind(const std::string& name);
/// The four controller names, in the order of the paper's scenario table.
[[nodiscard]] const std::vector<std::string>& controller_names();
/// Whether a built-in controller with these parameters reads the tachometer (what its design will set as
/// Design::uses_tachometer; the bench derives the run's `tachometer` capability from it without designing).
/// Unknown names (a plugin decides in create()) → false. Throws DesignError for a malformed switch value.
[[nodiscard]] bool needs_tachometer(const std::string& controller, const ParamMap& params);

using Poles2 = std::array<std::complex<double>, 2>;

/// PID baseline (Fig. 2): u = kp e + ki ∫e + kd ė_f, e = θ^d − θ.
struct PidPart {
  double kp = 0.0, ki = 0.0, kd = 0.0;
  double deriv_tau = 0.0;                  ///< [s] filter of the angle error's derivative
  bool use_tach = false;                   ///< ė from the tachometer instead of the filtered derivative
  std::vector<std::complex<double>> poles; ///< the three closed-loop poles the PID was tuned to
};

/// Robust full-state law, eq. (26)–(28) (also the law of the observer-based controller).
struct FullStatePart {
  double epsilon = 0.0;                    ///< boundary layer of eq. (27) [V²]
};

/// Robust output feedback, eq. (30)–(46).
struct OutputPart {
  double gamma = 0.0, gamma_min = 0.0, C1 = 0.0, C2 = 0.0, m1 = 0.0, m2 = 0.0;
  double m2_theta = 0.0, m2_omega = 0.0;   ///< directional cone bound |e| ≤ m1 + m2θ|x̃1| + m2ω|x̃2|
  GammaRule gamma_rule = GammaRule::kCone44;
  Eigen::RowVector2d W = Eigen::RowVector2d::Zero();  ///< [w1 0]
  double lambda = 0.0;                     ///< C ∝ [λ 1]: the output is y = λθ̃ + θ̃̇
  double deriv_tau = 0.0;                  ///< [s] filter of the angle derivative
  /// gamma_rule = pointwise: γ(x,t) = gamma_lin + ρ(x,t)²/(2(C2 + C1 Q(0,0) x̃1²)) in every cycle; `gamma` is
  /// then its maximum along the reference (x̃ = 0) and gamma_min = ρ_max²/(2 C2).
  double gamma_lin = 0.0;                  ///< [V/(rad/s)] the γ floor: W + gamma_lin C = the shared linear part
  /// x̃2 is the filtered derivative of the angle ERROR θ − θ^d (true: unbiased, lags only on x̃2) or, false,
  /// the filtered derivative of θ minus θ̇^d (the earlier realisation; lags on all of θ̇).
  bool deriv_of_error = true;
  /// Motor-side angle resolution δ the design assumes (pot LSB + 2σ noise) and the output's response to one
  /// step δ of the measured angle, Δy = δ(λ + (1 − e^{−T/τ})/T) (derivative-of-error form).
  double angle_resolution = 0.0, output_step = 0.0;
  /// Spectral radius of the sampled linearised loop (ZOH plant, derivative filter, one sample of
  /// computation-free delay) at the largest gain that runs (γ = gamma); < 1 is required.
  double discrete_radius = 0.0;
};

/// Observer of the observer-based controller, eq. (53)–(66) (its law is the FullStatePart's).
struct ObserverPart {
  ObserverVariant variant = ObserverVariant::kFullOrder;
  Eigen::Vector2d G = Eigen::Vector2d::Zero();  ///< continuous gain (full: A − GC; reduced: [0, l])
  /// Discrete observer at the control period (what update() runs): full order = current-estimator gain L
  /// with eig(Φ(I − L C)) = e^{p_i T}; reduced order = [0, l_d] with φ22 − l_d φ12 = e^{p T}.
  Eigen::Vector2d G_discrete = Eigen::Vector2d::Zero();
  std::vector<std::complex<double>> poles;
  std::string placement;                   ///< "poles" | "butterworth"
  plant::LoadParams load_nominal;          ///< the card's nominal load: the observer's model term g(x̂)
};

/// A design: the part every controller has (plant coefficients, linear part, Lyapunov pair, bounding function,
/// certificate) and one part per controller law. pid: kPid; full_state: kRobustFullState and kRobustObserver;
/// output: kRobustOutput; observer: kRobustObserver. The accessors throw DesignError for a part the design
/// does not have.
struct Design {
  std::string controller;                 ///< name as given to make_design
  ControllerKind kind = ControllerKind::kPid;
  double control_period = 1e-3;           ///< [s]
  ParamMap params;                        ///< every parameter, resolved (defaults filled in), as strings

  // Plant coefficients, eq. (16)–(17)
  double I_eq = 0.0, a1 = 0.0, b1 = 0.0, c1 = 0.0, gear = 0.0, u_c_max = 0.0;
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d B = Eigen::Vector2d::Zero();

  // Linear part: u = −K x̃ (+ p). Output control: K = W + γC (the effective gains on [θ̃, θ̃̇]).
  Eigen::RowVector2d K = Eigen::RowVector2d::Zero();
  Poles2 poles{};                          ///< eig(A − BK) (PID: the dominant pair of its 3rd-order loop)
  Eigen::Matrix2d Q = Eigen::Matrix2d::Zero();  ///< Lyapunov Q (output control: QᵀQ of eq. 37)
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  Eigen::Vector2d P_eig = Eigen::Vector2d::Zero();
  double lyapunov_residual = 0.0;          ///< ‖ĀᵀP + PĀ + Q‖/‖Q‖
  Eigen::RowVector2d C = Eigen::RowVector2d::Zero();  ///< C = BᵀP (output of eq. 31; full state: S of μ)

  // Bounding function (Assumption 2)
  BoundingFunction rho_fn;
  Lumping lumping = Lumping::kFeedforward;
  double rho_margin = 1.0, rho_extra = 0.0;
  double rho_min = 0.0, rho_max = 0.0;     ///< ρ range along the reference (x̃ = 0) [V]
  double feedforward_max = 0.0;            ///< max |u_ff| along the reference [V]
  double reference_horizon = 0.0;          ///< [s] horizon the ranges were computed on
  std::string reference_summary;

  // Certificate
  CertificateKind certificate = CertificateKind::kNone;
  double V_bound = 0.0;                    ///< V = x̃ᵀPx̃ ≤ V_bound (full state; output control: the
                                           ///< smallest V level set containing the set where V̇ ≥ 0 is possible)
  double R = 0.0;                          ///< ‖x̃‖ ≤ R (output control, eq. 42)
  double theta_m_bound_rad = 0.0, theta_m_bound_deg = 0.0, theta_L_bound_deg = 0.0;
  /// Full state / observer: the tighter invariant level set V ≤ ε/(2 λmin(P⁻¹Q)) (V̇ ≤ −λmin(P⁻¹Q) V + ε/2),
  /// always ≤ V_bound; reported beside the formula, not used for the verdicts.
  double V_bound_tight = 0.0, theta_L_bound_tight_deg = 0.0;
  std::string certificate_note;
  /// The sampled-data certificate (kind kSampledEllipsoid) and the assumptions it was proved under.
  struct SampledCertificate {
    EllipseCertificate ellipse;           ///< M, c, bounds, the proving check
    SampledLoop loop;                     ///< the loop it was proved for (T, K, S, ε, ρ_max, δ, noise)
    double delta_feedforward = 0.0;       ///< [V] ZOH error of u_ff within a step (+ the command's wire quantum)
    double delta_rho = 0.0;               ///< [V] change of ρ within a step and between measured and true state
    Eigen::Vector2d quantisation = Eigen::Vector2d::Zero();  ///< half LSB of pot (motor side) and tach [rad, rad/s]
    Eigen::Vector2d noise_bound = Eigen::Vector2d::Zero();   ///< declared noise beyond quantisation [rad, rad/s]
    double u_peak_bound = 0.0;            ///< [V] largest |u_c| the law can command inside E
    bool saturation_free = false;         ///< u_peak_bound ≤ u_c_max
    double compute_s = 0.0;               ///< wall time of the proof [s]
    plant::UncertaintyBox box;            ///< the card's box the bounding function covers
    // The same construction with the armature inductance as a third state (informative).
    bool inductance_exists = false;
    double inductance_bound_fin_deg = 0.0, inductance_bound_motor_deg = 0.0;
    std::string inductance_note;
    AugmentedCertificate inductance_cert;          ///< the 3-state proof (norm/LDI construction, certificate_loops.hpp)
    double inductance_same_method_2state_fin_deg = 0.0;  ///< the 2-state bound by that same construction
    /// robust_observer / robust_output: the proof is on the augmented state (certificate_augmented.hpp); `ellipse`
    /// then holds its projection on the tracking error (M, c, bounds) and `loop` only the assumption values.
    bool augmented = false;
    AugmentedCertificate aug;
    AugmentedLoop aug_loop;
  };
  SampledCertificate sampled;
  /// The cross-process certificate cache for this design (design.json certificate.cache): "off" (no store given,
  /// or a construction the store does not cover), "hit" (every proof came from the store and was re-checked),
  /// "miss" (at least one proof was computed, and stored).
  std::string certificate_cache = "off";

  // SPR / KYP (eq. 36–38)
  bool spr_holds = false;
  std::string spr_detail;

  bool uses_tachometer = false;

  // The per-controller parts (see above for which kind has which).
  std::optional<PidPart> pid_part;
  std::optional<FullStatePart> full_state_part;
  std::optional<OutputPart> output_part;
  std::optional<ObserverPart> observer_part;

  [[nodiscard]] const PidPart& pid() const { return part(pid_part, "pid"); }
  [[nodiscard]] PidPart& pid() { return part(pid_part, "pid"); }
  [[nodiscard]] const FullStatePart& full_state() const { return part(full_state_part, "full_state"); }
  [[nodiscard]] FullStatePart& full_state() { return part(full_state_part, "full_state"); }
  [[nodiscard]] const OutputPart& output() const { return part(output_part, "output"); }
  [[nodiscard]] OutputPart& output() { return part(output_part, "output"); }
  [[nodiscard]] const ObserverPart& observer() const { return part(observer_part, "observer"); }
  [[nodiscard]] ObserverPart& observer() { return part(observer_part, "observer"); }

 private:
  template <class T>
  T& part(std::optional<T>& p, const char* name) const {
    if (!p) throw_missing_part(name);
    return *p;
  }
  template <class T>
  const T& part(const std::optional<T>& p, const char* name) const {
    if (!p) throw_missing_part(name);
    return *p;
  }
  /// DesignError "design of '<controller>' (<kind>) has no <name> part".
  [[noreturn]] void throw_missing_part(const char* name) const;
};

/// Compute the design. `reference` sets the horizon over which ρ's range, m1 and ε's default are computed
/// (defaults to the paper's reference on the motor axis). Throws DesignError (message: controller, key,
/// value, why) for an unknown controller or parameter key, unparsable value, non-Hurwitz K, ε ≤ 0,
/// γ below its bound, observer poles not in the open left half plane, Q not positive definite, …
/// `store` (optional): proved certificates from earlier processes, looked up by their inputs and re-checked;
/// new proofs are saved to it (Design::certificate_cache says which happened).
[[nodiscard]] Design make_design(const std::string& controller, const plant::PlantParams& plant,
                                 const ParamMap& params, double control_period,
                                 const std::optional<Reference>& reference = std::nullopt,
                                 CertificateStore* store = nullptr);

/// design.json (docs/records.md). One code path for `finhil design --json` and the controller node.
[[nodiscard]] std::string design_to_json(const Design& d, int indent = 2);
/// Human-readable table of every derived quantity (what `finhil design` prints).
[[nodiscard]] std::string design_to_text(const Design& d);

/// Parameter keys each controller accepts (for --help and error messages).
[[nodiscard]] std::vector<std::string> parameter_keys(ControllerKind kind);

}  // namespace finhil::controller
