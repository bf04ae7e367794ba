#include "finhil/controller/design.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "finhil/controller/linalg.hpp"
#include "finhil/plant/fin_actuator.hpp"

namespace finhil::controller {

namespace {
constexpr double kRad2Deg = 180.0 / std::numbers::pi;

std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

/// Reads parameters, records resolved values, rejects unknown keys at the end.
class Params {
 public:
  Params(const std::string& ctl, const ParamMap& m, ParamMap& resolved) : ctl_(ctl), m_(m), out_(resolved) {}

  [[noreturn]] void fail(const std::string& key, const std::string& value, const std::string& why) const {
    throw DesignError(ctl_ + ": parameter '" + key + "': value '" + value + "': " + why);
  }
  bool has(const std::string& k) {
    known_.insert(k);
    return m_.count(k) != 0;
  }
  double number(const std::string& k, double def) {
    known_.insert(k);
    const auto it = m_.find(k);
    if (it == m_.end()) {
      out_[k] = num(def);
      return def;
    }
    const double v = parse(k, it->second);
    out_[k] = it->second;
    return v;
  }
  double required_after_default(const std::string& k) {  // only call when has(k)
    known_.insert(k);
    out_[k] = m_.at(k);
    return parse(k, m_.at(k));
  }
  void record(const std::string& k, double v) { out_[k] = num(v); }
  void record(const std::string& k, const std::string& v) { out_[k] = v; }
  std::string choice(const std::string& k, const std::string& def, const std::vector<std::string>& allowed) {
    known_.insert(k);
    const auto it = m_.find(k);
    const std::string v = it == m_.end() ? def : it->second;
    if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : "|") + a;
      fail(k, v, "must be one of " + list);
    }
    out_[k] = v;
    return v;
  }
  const std::string& raw(const std::string& k) const { return m_.at(k); }
  void check_unknown() const {
    for (const auto& [k, v] : m_)
      if (!known_.count(k)) {
        std::string list;
        for (const auto& a : known_) list += (list.empty() ? "" : ", ") + a;
        fail(k, v, "unknown parameter key (accepted: " + list + ")");
      }
  }
  const std::set<std::string>& known() const { return known_; }

 private:
  double parse(const std::string& k, const std::string& s) const {
    std::size_t pos = 0;
    double v = 0.0;
    try {
      v = std::stod(s, &pos);
    } catch (const std::exception&) {
      fail(k, s, "not a number");
    }
    if (pos != s.size() || !std::isfinite(v)) fail(k, s, "not a finite number");
    return v;
  }
  std::string ctl_;
  const ParamMap& m_;
  ParamMap& out_;
  std::set<std::string> known_;
};

std::complex<double> parse_complex(Params& P, const std::string& key, const std::string& tok) {
  // "-150" | "-100+80j" | "-100-80j"
  std::string s = tok;
  s.erase(std::remove(s.begin(), s.end(), ' '), s.end());
  if (s.empty()) P.fail(key, tok, "empty pole");
  if (s.back() == 'j' || s.back() == 'i') {
    std::size_t split = std::string::npos;
    for (std::size_t i = 1; i + 1 < s.size(); ++i)
      if ((s[i] == '+' || s[i] == '-') && s[i - 1] != 'e' && s[i - 1] != 'E') split = i;
    try {
      if (split == std::string::npos) return {0.0, std::stod(s.substr(0, s.size() - 1))};
      return {std::stod(s.substr(0, split)), std::stod(s.substr(split, s.size() - 1 - split))};
    } catch (const std::exception&) {
      P.fail(key, tok, "cannot parse complex pole (use e.g. -100+80j)");
    }
  }
  try {
    std::size_t pos = 0;
    const double v = std::stod(s, &pos);
    if (pos != s.size()) P.fail(key, tok, "cannot parse pole");
    return {v, 0.0};
  } catch (const DesignError&) {
    throw;
  } catch (const std::exception&) {
    P.fail(key, tok, "cannot parse pole");
  }
}

/// poles=a[,b]  (one real → double pole; one complex → with its conjugate)
Poles2 parse_poles(Params& P, const std::string& key) {
  const std::string& s = P.raw(key);
  std::vector<std::complex<double>> v;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) v.push_back(parse_complex(P, key, tok));
  if (v.size() == 1) v.push_back(v[0].imag() != 0.0 ? std::conj(v[0]) : v[0]);
  if (v.size() != 2) P.fail(key, s, "give one or two poles, e.g. -150 or -120,-200 or -100+80j");
  return {v[0], v[1]};
}

void require_lhp(Params& P, const std::string& key, const std::string& val, const Poles2& p, const char* what) {
  for (const auto& z : p)
    if (!(z.real() < 0.0))
      P.fail(key, val, std::string(what) + " pole " + num(z.real()) + (z.imag() >= 0 ? "+" : "") + num(z.imag()) +
                           "j is not in the open left half plane (must be Hurwitz)");
}

std::string poles_str(const Poles2& p) {
  std::ostringstream os;
  for (std::size_t i = 0; i < 2; ++i) {
    if (i) os << ",";
    os << num(p[i].real());
    if (p[i].imag() != 0.0) os << (p[i].imag() > 0 ? "+" : "") << num(p[i].imag()) << "j";
  }
  return os.str();
}

/// Target poles of the linear part, shared by every controller (fair comparison): poles=… or
/// bandwidth ω_n [rad/s] and damping ζ (default 150 rad/s, ζ = 1: a double pole at −150).
Poles2 target_poles(Params& P) {
  Poles2 poles{};
  const double wn = P.number("bandwidth", 150.0);
  const double zeta = P.number("zeta", 1.0);
  if (P.has("poles")) {
    poles = parse_poles(P, "poles");
    require_lhp(P, "poles", P.raw("poles"), poles, "closed-loop");
    P.record("poles", P.raw("poles"));
  } else {
    if (!(wn > 0.0)) P.fail("bandwidth", num(wn), "must be > 0");
    if (!(zeta > 0.0)) P.fail("zeta", num(zeta), "must be > 0");
    if (zeta >= 1.0) {
      const double r = wn * std::sqrt(zeta * zeta - 1.0);
      poles = {std::complex<double>(-zeta * wn + r, 0.0), std::complex<double>(-zeta * wn - r, 0.0)};
    } else {
      const double wd = wn * std::sqrt(1.0 - zeta * zeta);
      poles = {std::complex<double>(-zeta * wn, wd), std::complex<double>(-zeta * wn, -wd)};
    }
    P.record("poles", poles_str(poles));
  }
  return poles;
}

Lumping parse_lumping(Params& P) {
  return P.choice("lumping", "feedforward", {"feedforward", "paper"}) == "paper" ? Lumping::kPaper
                                                                                : Lumping::kFeedforward;
}

void make_bounding(Params& P, Design& d, const plant::PlantParams& plant) {
  d.lumping = parse_lumping(P);
  d.rho_margin = P.number("rho_margin", 1.0);
  d.rho_extra = P.number("rho_extra", 0.0);
  if (!(d.rho_margin >= 1.0)) P.fail("rho_margin", num(d.rho_margin), "must be >= 1 (ρ must bound |e|)");
  if (!(d.rho_extra >= 0.0)) P.fail("rho_extra", num(d.rho_extra), "must be >= 0");
  d.rho_fn = BoundingFunction(plant, d.lumping, d.rho_margin, d.rho_extra);
}

/// ρ range and |u_ff| range along the reference (x̃ = 0).
void reference_ranges(Design& d, const ReferenceGenerator& ref) {
  d.reference_horizon = ref.natural_horizon();
  const auto n = static_cast<long>(std::ceil(d.reference_horizon / d.control_period));
  d.rho_min = std::numeric_limits<double>::infinity();
  d.rho_max = 0.0;
  d.feedforward_max = 0.0;
  for (long k = 0; k <= n; ++k) {
    const RefSample r = ref.motor(static_cast<double>(k) * d.control_period);
    const double rho = d.rho_fn(r.x1, r.x2, r);
    d.rho_min = std::min(d.rho_min, rho);
    d.rho_max = std::max(d.rho_max, rho);
    d.feedforward_max = std::max(d.feedforward_max, std::abs(d.rho_fn.feedforward(r)));
  }
  const auto& def = ref.definition();
  std::ostringstream os;
  os << to_string(def.kind) << " on " << to_string(def.axis) << " axis, amplitude " << def.amplitude_rad * kRad2Deg
     << " deg, offset " << def.offset_rad * kRad2Deg << " deg, f " << def.frequency_hz << " Hz";
  d.reference_summary = os.str();
}

/// Q of eq. (29). Default diag(ω_n², 1) with ω_n² = b1 k1 = det(A − BK): weights the angle error in the units
/// of the velocity error (rad·ω_n ~ rad/s), so that BᵀP ∝ [≈α1/2, 1] and μ acts like a sliding variable
/// x̃2 + (α1/2) x̃1 instead of a pure velocity error (Q = I would make the robust term a velocity damper).
Eigen::Matrix2d parse_Q(Params& P, double wn2) {
  const double q11 = P.number("q11", wn2), q22 = P.number("q22", 1.0), q12 = P.number("q12", 0.0);
  Eigen::Matrix2d Q;
  Q << q11, q12, q12, q22;
  if (!(q11 > 0.0 && q11 * q22 - q12 * q12 > 0.0))
    P.fail("q11/q12/q22", num(q11) + "/" + num(q12) + "/" + num(q22), "Q must be symmetric positive definite");
  return Q;
}

/// Numerical SPR check of H(s) = C (sI − Ā)⁻¹ B (Ā Hurwitz, Re H(jω) > 0 ∀ω, lim ω² Re H(jω) > 0).
void spr_check(Design& d, const Eigen::Matrix2d& Abar, const Eigen::RowVector2d& C) {
  const auto ev = eig2(Abar);
  const bool hurwitz = ev[0].real() < 0.0 && ev[1].real() < 0.0;
  double min_re = std::numeric_limits<double>::infinity(), w_at = 0.0;
  const std::complex<double> j(0.0, 1.0);
  for (int k = 0; k <= 1200; ++k) {
    const double w = std::pow(10.0, -3.0 + 10.0 * k / 1200.0);
    Eigen::Matrix2cd M = (j * w) * Eigen::Matrix2cd::Identity() - Abar.cast<std::complex<double>>();
    const std::complex<double> H = (C.cast<std::complex<double>>() * M.inverse() * d.B.cast<std::complex<double>>())(0);
    const double re = H.real() * (1.0 + w * w);  // scaled so the high-frequency condition shows
    if (re < min_re) {
      min_re = re;
      w_at = w;
    }
  }
  const double H0 = (C * (-Abar).inverse() * d.B)(0);
  d.spr_holds = hurwitz && min_re > 0.0 && H0 > 0.0;
  std::ostringstream os;
  os << (hurwitz ? "A-BK Hurwitz" : "A-BK NOT Hurwitz") << "; min over w in [1e-3,1e7] rad/s of (1+w^2) Re H(jw) = "
     << num(min_re) << " at w = " << num(w_at) << " rad/s; H(0) = " << num(H0) << "; C = [" << num(C(0)) << " "
     << num(C(1)) << "]";
  d.spr_detail = os.str();
}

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

}  // namespace

const char* to_string(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::kPid: return "pid";
    case ControllerKind::kRobustFullState: return "robust_full_state";
    case ControllerKind::kRobustOutput: return "robust_output";
    case ControllerKind::kRobustObserver: return "robust_observer";
  }
  return "?";
}
const char* to_string(CertificateKind k) noexcept {
  switch (k) {
    case CertificateKind::kNone: return "none";
    case CertificateKind::kLyapunovBall: return "lyapunov_ball";
    case CertificateKind::kOutputBall: return "output_ball";
  }
  return "?";
}
const char* to_string(ObserverVariant v) noexcept {
  switch (v) {
    case ObserverVariant::kNone: return "none";
    case ObserverVariant::kFullOrder: return "full";
    case ObserverVariant::kReducedOrder: return "reduced";
  }
  return "?";
}
const char* to_string(GammaRule g) noexcept {
  switch (g) {
    case GammaRule::kGeneral33: return "general";
    case GammaRule::kCone44: return "cone";
    case GammaRule::kLipschitz46: return "lipschitz";
    case GammaRule::kConeIsotropic44: return "cone_isotropic";
    case GammaRule::kPointwise33: return "pointwise";
  }
  return "?";
}

const std::vector<std::string>& controller_names() {
  static const std::vector<std::string> n{"pid", "robust_full_state", "robust_output", "robust_observer"};
  return n;
}

ControllerKind parse_controller_kind(const std::string& name) {
  for (ControllerKind k : {ControllerKind::kPid, ControllerKind::kRobustFullState, ControllerKind::kRobustOutput,
                           ControllerKind::kRobustObserver})
    if (name == to_string(k)) return k;
  throw DesignError("controller '" + name + "' unknown (pid|robust_full_state|robust_output|robust_observer)");
}

Design make_design(const std::string& controller, const plant::PlantParams& plant, const ParamMap& params,
                   double control_period, const std::optional<Reference>& reference) {
  Design d;
  d.controller = controller;
  d.kind = parse_controller_kind(controller);
  if (!(control_period > 0.0) || !std::isfinite(control_period))
    throw DesignError(controller + ": control period '" + num(control_period) + "' must be > 0");
  d.control_period = control_period;
  d.I_eq = plant.I_eq();
  d.a1 = plant.a1();
  d.b1 = plant.b1();
  d.c1 = plant.c1();
  d.gear = plant.gear();
  d.u_c_max = plant.u_c_max;
  d.load_nominal = plant.load;
  if (!(d.b1 > 0.0) || !(d.a1 < 0.0))
    throw DesignError(controller + ": plant gives a1 = " + num(d.a1) + ", b1 = " + num(d.b1) +
                      " (need a1 < 0 < b1: check K_t, K_e, K_a, R_c, inertias)");
  d.A << 0.0, 1.0, 0.0, d.a1;
  d.B << 0.0, d.b1;
  const ReferenceGenerator ref(reference ? *reference : paper_reference(RefAxis::kMotor), d.gear);
  Params P(controller, params, d.params);

  switch (d.kind) {
    case ControllerKind::kPid: {
      const Poles2 pair = target_poles(P);
      const double ratio = P.number("integrator_ratio", 1.0);
      if (!(ratio > 0.0)) P.fail("integrator_ratio", num(ratio), "must be > 0");
      const double slow = std::min(std::abs(pair[0]), std::abs(pair[1]));
      const std::complex<double> p3(-ratio * slow, 0.0);
      // (s − p1)(s − p2)(s − p3) = s³ + c2 s² + c1 s + c0  vs  s³ + (b1 kd − a1) s² + b1 kp s + b1 ki
      const std::complex<double> c2 = -(pair[0] + pair[1] + p3);
      const std::complex<double> c1 = pair[0] * pair[1] + pair[0] * p3 + pair[1] * p3;
      const std::complex<double> c0 = -(pair[0] * pair[1] * p3);
      d.kp = P.number("kp", c1.real() / d.b1);
      d.ki = P.number("ki", c0.real() / d.b1);
      d.kd = P.number("kd", (c2.real() + d.a1) / d.b1);
      const double wn = std::sqrt(std::abs((pair[0] * pair[1]).real()));
      d.deriv_tau = P.number("deriv_tau", std::max(control_period, 1.0 / (5.0 * wn)));
      d.pid_use_tach = P.number("use_tach", 0.0) != 0.0;
      if (!(d.deriv_tau > 0.0)) P.fail("deriv_tau", num(d.deriv_tau), "must be > 0");
      if (!(d.kp >= 0.0 && d.ki >= 0.0 && d.kd >= 0.0))
        P.fail("kp/ki/kd", num(d.kp) + "/" + num(d.ki) + "/" + num(d.kd),
               "gains must be >= 0 (poles too slow for the motor's own damping?)");
      // Closed loop (ideal derivative) must be stable: Routh for s³ + α2 s² + α1 s + α0.
      const double a2 = d.b1 * d.kd - d.a1, al1 = d.b1 * d.kp, a0 = d.b1 * d.ki;
      if (!(a2 > 0 && al1 > 0 && a0 >= 0 && a2 * al1 > a0))
        P.fail("kp/ki/kd", num(d.kp) + "/" + num(d.ki) + "/" + num(d.kd), "closed loop is not Hurwitz (Routh)");
      d.pid_poles = {pair[0], pair[1], p3};
      d.poles = pair;
      d.K << d.kp, d.kd;
      d.uses_tachometer = d.pid_use_tach;
      make_bounding(P, d, plant);  // only reported (the PID does not use ρ)
      reference_ranges(d, ref);
      d.certificate = CertificateKind::kNone;
      d.certificate_note = "PID baseline: no certificate";
      d.spr_detail = "not applicable";
      break;
    }
    case ControllerKind::kRobustFullState: {
      state_feedback_part(P, d, plant, ref);
      d.uses_tachometer = true;
      d.spr_detail = "by construction (A-BK Hurwitz, C = B'P from the Lyapunov equation); numeric: " + d.spr_detail;
      break;
    }
    case ControllerKind::kRobustObserver: {
      state_feedback_part(P, d, plant, ref);
      d.uses_tachometer = false;
      const std::string var = P.choice("variant", "full", {"full", "reduced"});
      d.observer = var == "full" ? ObserverVariant::kFullOrder : ObserverVariant::kReducedOrder;
      d.observer_placement = P.choice("observer_placement", "poles", {"poles", "butterworth"});
      // Linearisation of g(x) = [0, c1 T_L(x)] at rest with the nominal load: ∂g2/∂x1, ∂g2/∂x2.
      const double qU2 = 0.5 * plant.load.rho_f * plant.load.A_R * plant.load.U * plant.load.U;
      const double dg1 = d.c1 * qU2 * plant.load.d[0] * d.gear;
      const double dg2 = plant.load.model == plant::LoadModel::kEq15 ? d.c1 * qU2 * plant.load.d[2] * d.gear : 0.0;
      Eigen::Matrix2d Alin = d.A;
      Alin(1, 0) += dg1;
      Alin(1, 1) += dg2;
      const double ratio = P.number("observer_ratio", 3.0);
      const double slow = std::max(std::abs(d.poles[0]), std::abs(d.poles[1]));
      Poles2 op{};
      if (P.has("observer_poles")) {
        op = parse_poles(P, "observer_poles");
        require_lhp(P, "observer_poles", P.raw("observer_poles"), op, "observer");
        P.record("observer_poles", P.raw("observer_poles"));
      } else if (d.observer_placement == "butterworth") {
        const double r = P.number("observer_radius", ratio * slow);
        if (!(r > 0.0)) P.fail("observer_radius", num(r), "must be > 0");
        op = {std::polar(r, 0.75 * std::numbers::pi), std::polar(r, -0.75 * std::numbers::pi)};
        P.record("observer_poles", poles_str(op));
      } else {
        if (!(ratio > 0.0)) P.fail("observer_ratio", num(ratio), "must be > 0");
        op = {std::complex<double>(-ratio * slow, 0.0), std::complex<double>(-ratio * slow, 0.0)};
        P.record("observer_poles", poles_str(op));
      }
      const double T = control_period;
      const Discrete dzl = discretize_zoh(Alin, Eigen::MatrixXd(Eigen::Vector2d(0.0, 1.0)), T);
      const Eigen::Matrix2d Phil = dzl.Phi;
      if (d.observer == ObserverVariant::kFullOrder) {
        const Poles2 zp{std::exp(op[0] * T), std::exp(op[1] * T)};
        const Eigen::Vector2d M = place_observer(Phil, zp);  // eig(Φ − M C) = z_i, M = Φ L
        d.G_discrete = Phil.inverse() * M;
        d.observer_poles = {op[0], op[1]};
        const auto chk = eig2(Alin - d.G * Eigen::RowVector2d(1.0, 0.0));
        for (const auto& z : chk)
          if (!(z.real() < 0.0)) throw DesignError(controller + ": observer placement failed (A - GC not Hurwitz)");
      } else {
        if (op[0].imag() != 0.0)
          P.fail("observer_poles", poles_str(op), "reduced-order observer has one real pole");
        const double wo = -op[0].real();
        d.G << 0.0, Alin(1, 1) + wo;  // continuous: ż = (a22 − l) x̂2 + b1 u + g2, z = x̂2 − l y → pole −wo
        d.G_discrete << 0.0, (Phil(1, 1) - std::exp(-wo * T)) / Phil(0, 1);
        d.observer_poles = {op[0]};
      }
      break;
    }
    case ControllerKind::kRobustOutput: {
      const Poles2 target = target_poles(P);
      const Poly2 cp = poly_from_roots(target);
      const double abs_a1 = -d.a1;
      const double T = control_period;
      // γ rule. pointwise (default unless a fixed `gamma` is given): (33) evaluated in every cycle at the
      // measured state, γ(x,t) = γ_lin + ρ(x,t)²/(2(C2 + C1 q1 x̃1²)); the fixed rules keep one γ ≥ γ_min.
      const bool gamma_given = P.has("gamma");
      const std::string rule = P.choice("gamma_rule", gamma_given ? "cone" : "pointwise",
                                        {"pointwise", "cone", "cone_isotropic", "lipschitz", "general"});
      d.gamma_rule = rule == "pointwise" ? GammaRule::kPointwise33
                     : rule == "cone" ? GammaRule::kCone44
                     : rule == "cone_isotropic" ? GammaRule::kConeIsotropic44
                     : rule == "lipschitz" ? GammaRule::kLipschitz46
                                           : GammaRule::kGeneral33;
      const bool pointwise = d.gamma_rule == GammaRule::kPointwise33;
      const bool iso = d.gamma_rule == GammaRule::kConeIsotropic44;
      if (pointwise && gamma_given)
        P.fail("gamma", P.raw("gamma"), "gamma_rule=pointwise computes gamma in every cycle; give C2 or kappa "
                                        "(or choose a fixed rule: cone|cone_isotropic|lipschitz|general)");
      // γ_lin: the shared target poles' velocity gain. Pointwise: W + γ_lin C IS the shared linear part.
      const double gamma_lin = (cp.c1 + d.a1) / d.b1;
      // κ: the robust velocity gain at the largest ρ, κ/(b1 T) (full state: the same rule for its boundary layer)
      const double kappa = P.number("kappa", pointwise ? 1.0 : 0.2);
      if (!(kappa > 0.0)) P.fail("kappa", num(kappa), "must be > 0");
      double gamma = 0.0;
      if (pointwise) {
        if (!(gamma_lin > 0.0))
          P.fail("poles", poles_str(target),
                 "the linear part's velocity gain (c1 + a1)/b1 must be > 0 (target poles slower than the motor's "
                 "own pole a1 = " + num(d.a1) + ")");
      } else {
        const double gamma_def = gamma_lin + kappa / (d.b1 * T);
        gamma = gamma_given ? P.required_after_default("gamma") : gamma_def;
        if (!(gamma > 0.0))
          P.fail(gamma_given ? "gamma" : "poles", num(gamma),
                 "gamma must be > 0 (target poles slower than the motor's own pole a1 = " + num(d.a1) + ")");
        P.record("gamma", gamma);
      }
      // λ (the SPR zero): 0.9|a1|, and for pointwise also below c0/(c1 + a1) so that w1 = c0/b1 − γ_lin λ > 0.
      double lam_def = 0.9 * abs_a1;
      if (pointwise) lam_def = std::min(lam_def, 0.9 * cp.c0 / (cp.c1 + d.a1));
      const double lam = P.number("lambda", lam_def);
      if (!(lam > 0.0 && lam < abs_a1))
        P.fail("lambda", num(lam), "SPR needs 0 < lambda < |a1| = " + num(abs_a1) + " (zero of H(s) at -lambda)");
      const double C1 = P.number("C1", pointwise ? 0.2 : 0.5);
      if (!(C1 > 0.0 && C1 < 1.0)) P.fail("C1", num(C1), "must be in (0, 1) (eq. 33)");
      d.C1 = C1;
      const double tau_def = std::max(control_period, 1.0 / (5.0 * std::sqrt(cp.c0)));
      d.deriv_tau = P.number("deriv_tau", tau_def);
      if (!(d.deriv_tau > 0.0)) P.fail("deriv_tau", num(d.deriv_tau), "must be > 0");
      d.deriv_of_error = P.choice("derivative_of", "error", {"error", "angle"}) == "error";
      // Angle resolution δ (motor side): one pot LSB plus 2σ of its noise.
      {
        const double per_motor = plant.pot.shaft == plant::PotentiometerParams::Shaft::kFin ? 1.0 / d.gear : 1.0;
        d.angle_resolution = (plant::Sensors::pot_lsb(plant.pot) + 2.0 * plant.pot.noise_sigma) * per_motor;
        d.output_step = d.angle_resolution * (lam + (1.0 - std::exp(-T / d.deriv_tau)) / T);
      }
      make_bounding(P, d, plant);
      reference_ranges(d, ref);
      // Cone bound of e over the physical region |θ_L| ≤ θ_L,max, |ω_m| ≤ b1 u_c,max/|a1| (no-load speed).
      const double omega_max = d.b1 * d.u_c_max / abs_a1;
      const auto lip = d.rho_fn.lipschitz_components(plant.theta_L_max, d.gear * omega_max);
      const double m1 = P.number("m1", d.rho_max);
      const double ma = P.number("m2_theta", lip.a), mb = P.number("m2_omega", lip.b);
      const double m2 = P.number("m2", std::hypot(ma, mb));
      for (auto [k, v] : {std::pair{"m1", m1}, {"m2_theta", ma}, {"m2_omega", mb}, {"m2", m2}})
        if (!(v >= 0.0)) P.fail(k, num(v), "must be >= 0");
      d.m1 = m1;
      d.m2 = m2;
      d.m2_theta = ma;
      d.m2_omega = mb;
      // w1. pointwise: the shared target poles (W + γ_lin C places them). Fixed rules: the target stiffness,
      // raised until the angle term of (44) uses at most half of γ: m2θ²/(C1 q1) ≤ γ with q1 = 2 w1 λ.
      double w1 = 0.0;
      if (pointwise) {
        w1 = (cp.c0 - (cp.c1 + d.a1) * lam) / d.b1;
      } else {
        w1 = cp.c0 / d.b1 - gamma * lam;
        if (!iso) w1 = std::max(w1, ma * ma / (2.0 * C1 * gamma * lam));
      }
      if (P.has("w1")) w1 = P.required_after_default("w1"); else P.record("w1", w1);
      if (!(w1 > 0.0)) P.fail("w1", num(w1), "must be > 0 (A - BW Hurwitz); lower lambda or gamma");
      d.W << w1, 0.0;
      d.spr_lambda = lam;
      // KYP: P = p22 [[b1 w1 + |a1| λ, λ],[λ, 1]], p22 = 1/b1 → C = BᵀP = [λ 1]; ĀᵀP + PĀ = −QᵀQ with
      // QᵀQ = diag(2 b1 w1 λ, 2(|a1| − λ))/b1 (Ā = A − BW).
      const double beta = d.b1 * w1, p22 = 1.0 / d.b1;
      d.P << p22 * (beta + abs_a1 * lam), p22 * lam, p22 * lam, p22;
      d.Q << 2.0 * beta * lam * p22, 0.0, 0.0, 2.0 * (abs_a1 - lam) * p22;
      const Eigen::Matrix2d Abar = d.A - d.B * d.W;
      d.lyapunov_residual = lyapunov_residual(Abar, d.P, d.Q);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(d.P);
      d.P_eig = es.eigenvalues();
      d.C = d.B.transpose() * d.P;
      spr_check(d, Abar, d.C);
      const double q1 = d.Q(0, 0), q2 = d.Q(1, 1), lq = std::min(q1, q2);
      double C2 = 0.0;
      if (pointwise) {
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
          double dgamma = kappa / (d.b1 * T);
          if (d.output_step > 0.0) dgamma = std::min(dgamma, nu * d.rho_max / d.output_step);
          C2 = std::max(d.rho_max * d.rho_max / (2.0 * dgamma), 1e-12);
          P.record("C2", C2);
        }
        d.gamma_lin = gamma_lin;
        gamma = gamma_lin + d.rho_max * d.rho_max / (2.0 * C2);
        d.gamma_min = d.rho_max * d.rho_max / (2.0 * C2);
        d.K = d.W + gamma_lin * d.C;  // the linear part (= the shared target poles)
      } else {
        // S = the x̃-dependent part of 2γ_min: γ_min = ½ (m1²/C2 + S)
        const double S = iso ? m2 * m2 / (C1 * lq) : ma * ma / (C1 * q1) + mb * mb / (C1 * q2);
        if (d.gamma_rule == GammaRule::kLipschitz46 && m1 > 0.0)
          P.fail("gamma_rule", rule,
                 "Lipschitz bound (45) needs e(0,t) = 0 but m1 = " + num(m1) + " V along the reference");
        if (P.has("C2")) {
          C2 = P.required_after_default("C2");
          if (!(C2 > 0.0)) P.fail("C2", num(C2), "must be > 0 (eq. 33)");
        } else {
          const double den = 2.0 * gamma - S;
          if (!(den > 0.0))
            P.fail("gamma", num(gamma), "below the bound: (44) needs gamma > " + num(0.5 * S) +
                                            " for any C2 (rule " + rule + "; raise gamma, C1 or w1)");
          C2 = std::max(m1 * m1 / den, 1e-12);
          P.record("C2", C2);
        }
        const double gmin = 0.5 * (m1 * m1 / C2 + S);
        d.gamma_min = gmin;
        if (gamma < gmin * (1.0 - 1e-9))
          P.fail("gamma", num(gamma), "below the bound gamma_min = " + num(gmin) + " (" + rule + " rule, C1 = " +
                                          num(C1) + ", C2 = " + num(C2) + ", m1 = " + num(m1) + ", m2_theta = " +
                                          num(ma) + ", m2_omega = " + num(mb) + ")");
        d.K = d.W + gamma * d.C;
      }
      d.C2 = C2;
      d.gamma = gamma;
      d.poles = eig2(d.A - d.B * d.K);
      d.certificate = CertificateKind::kOutputBall;
      d.R = std::sqrt(C2 / ((1.0 - C1) * lq));  // eq. (42)
      // V̇ ≤ −(1 − C1) x̃ᵀ D x̃ + C2 (D = QᵀQ, or λmin I for the isotropic rule): V̇ < 0 outside the ellipse
      // x̃ᵀ D x̃ ≤ C2/(1 − C1); the certified (invariant) region is the smallest V level set containing it.
      const double c = C2 / (1.0 - C1);
      Eigen::Matrix2d Dm = iso ? Eigen::Matrix2d(lq * Eigen::Matrix2d::Identity()) : d.Q;
      const Eigen::Matrix2d Dih = Dm.diagonal().cwiseSqrt().cwiseInverse().asDiagonal();
      d.V_bound = c * Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(Dih * d.P * Dih).eigenvalues()(1);
      d.theta_m_bound_rad = std::sqrt(d.V_bound * d.P.inverse()(0, 0));
      d.theta_m_bound_deg = d.theta_m_bound_rad * kRad2Deg;
      d.theta_L_bound_deg = d.theta_m_bound_deg * d.gear;
      d.certificate_note =
          pointwise
              ? "eq. (33)/(40) pointwise: gamma(x,t) = gamma_lin + rho(x,t)^2/(2(C2 + C1 q1 x~1^2)) >= "
                "rho^2/(2(C2 + C1 x~'Q'Qx~)) in every cycle => Vdot <= -(1-C1) x~'Q'Qx~ + C2, Vdot < 0 for ||x~|| > R "
                "= sqrt(C2/((1-C1) lmin(Q'Q))) (eq. 42; norm over rad, rad/s); certified invariant region V = x~'Px~ "
                "<= V_bound (smallest level set containing {x~'Q'Qx~ <= C2/(1-C1)}); no cone bound needed; rho is "
                "evaluated at the measured angle; the law uses a filtered derivative of the angle error for x~2"
              : "eq. (41)-(42): Vdot < 0 for ||x~|| > R = sqrt(C2/((1-C1) lmin(Q'Q))) (norm over rad, rad/s); "
                "certified invariant region V = x~'Px~ <= V_bound (smallest level set containing {x~'Q'Qx~ <= "
                "C2/(1-C1)}); valid while |theta_L| <= theta_L_max and |omega_m| <= b1 u_c_max/|a1| (region of the "
                "cone bound); the law uses a filtered angle derivative for the velocity part of C x~";
      // Sampled linearised loop at the largest gain (γ = gamma): z = [θ̃_k, ω̃_k, v_{k−1}, θ̃_{k−1}],
      // v_k = α v_{k−1} + β(θ̃_k − θ̃_{k−1}), u_k = −(w1 + γλ) θ̃_k − γ v_k, x̃_{k+1} = Φ x̃_k + Γ u_k.
      {
        const Discrete dz = discretize_zoh(d.A, Eigen::MatrixXd(d.B), T);
        const double al = std::exp(-T / d.deriv_tau), be = (1.0 - al) / T;
        const double k1 = w1 + gamma * lam, k2 = gamma;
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
        d.discrete_radius = Eigen::EigenSolver<Eigen::Matrix4d>(M).eigenvalues().cwiseAbs().maxCoeff();
      }
      if (pointwise && !(d.discrete_radius < 1.0))
        P.fail(P.has("C2") ? "C2" : "kappa", P.has("C2") ? num(C2) : num(kappa),
               "too small a C2 (too large a kappa): at rho_max the pointwise gain gamma = " + num(gamma) +
                   " makes the sampled loop unstable (spectral radius " + num(d.discrete_radius) + " >= 1 at T = " +
                   num(T) + " s)");
      d.uses_tachometer = false;
      break;
    }
  }
  P.check_unknown();
  return d;
}

std::vector<std::string> parameter_keys(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kPid:
      return {"bandwidth", "zeta", "poles", "integrator_ratio", "kp", "ki", "kd", "deriv_tau", "use_tach",
              "lumping", "rho_margin", "rho_extra"};
    case ControllerKind::kRobustFullState:
      return {"bandwidth", "zeta", "poles", "k1", "k2", "q11", "q12", "q22", "epsilon", "kappa", "lumping",
              "rho_margin", "rho_extra"};
    case ControllerKind::kRobustObserver:
      return {"bandwidth", "zeta", "poles", "k1", "k2", "q11", "q12", "q22", "epsilon", "kappa", "lumping",
              "rho_margin", "rho_extra", "variant", "observer_placement", "observer_poles", "observer_ratio",
              "observer_radius"};
    case ControllerKind::kRobustOutput:
      return {"bandwidth", "zeta", "poles", "gamma", "lambda", "w1", "C1", "C2", "m1", "m2", "m2_theta", "m2_omega",
              "gamma_rule", "kappa", "deriv_tau", "derivative_of", "noise_ratio", "lumping", "rho_margin", "rho_extra"};
  }
  return {};
}

}  // namespace finhil::controller
