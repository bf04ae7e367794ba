// The parts shared by the four controller designs: the parameter reader, pole parsing, the target poles,
// the bounding function ρ and its range along the reference, Q of eq. (29), the numerical SPR check; and the
// public name tables (to_string, controller_names, parse_controller_kind, parameter_keys).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "design_internal.hpp"
#include "finhil/controller/linalg.hpp"

namespace finhil::controller {
namespace detail {

std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

void Params::fail(const std::string& key, const std::string& value, const std::string& why) const {
  throw DesignError(ctl_ + ": parameter '" + key + "': value '" + value + "': " + why);
}
bool Params::has(const std::string& k) {
  known_.insert(k);
  return m_.count(k) != 0;
}
double Params::number(const std::string& k, double def) {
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
double Params::required_after_default(const std::string& k) {
  known_.insert(k);
  out_[k] = m_.at(k);
  return parse(k, m_.at(k));
}
void Params::record(const std::string& k, double v) { out_[k] = num(v); }
void Params::record(const std::string& k, const std::string& v) { out_[k] = v; }
std::string Params::choice(const std::string& k, const std::string& def, const std::vector<std::string>& allowed) {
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
void Params::check_unknown() const {
  for (const auto& [k, v] : m_)
    if (!known_.count(k)) {
      std::string list;
      for (const auto& a : known_) list += (list.empty() ? "" : ", ") + a;
      fail(k, v, "unknown parameter key (accepted: " + list + ")");
    }
}
double Params::parse(const std::string& k, const std::string& s) const {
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

}  // namespace detail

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
    case CertificateKind::kSampledEllipsoid: return "sampled_ellipsoid";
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

bool needs_tachometer(const std::string& controller, const ParamMap& params) {
  if (controller == to_string(ControllerKind::kRobustFullState)) return true;
  if (controller == to_string(ControllerKind::kPid)) {  // the same switch and parsing as design_pid.cpp
    ParamMap resolved;
    detail::Params P(controller, params, resolved);
    return P.number("use_tach", 0.0) != 0.0;
  }
  return false;
}

ControllerKind parse_controller_kind(const std::string& name) {
  for (ControllerKind k : {ControllerKind::kPid, ControllerKind::kRobustFullState, ControllerKind::kRobustOutput,
                           ControllerKind::kRobustObserver})
    if (name == to_string(k)) return k;
  throw DesignError("controller '" + name + "' unknown (pid|robust_full_state|robust_output|robust_observer)");
}

std::vector<std::string> parameter_keys(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kPid:
      return {"bandwidth", "zeta", "poles", "integrator_ratio", "kp", "ki", "kd", "deriv_tau", "use_tach",
              "lumping", "rho_margin", "rho_extra"};
    case ControllerKind::kRobustFullState:
      return {"bandwidth", "zeta", "poles", "k1", "k2", "q11", "q12", "q22", "epsilon", "kappa", "lumping",
              "rho_margin", "rho_extra", "noise_bound_pot_rad", "noise_bound_tach_radps", "require_certificate",
              "inductance_bound"};
    case ControllerKind::kRobustObserver:
      return {"bandwidth", "zeta", "poles", "k1", "k2", "q11", "q12", "q22", "epsilon", "kappa", "lumping",
              "rho_margin", "rho_extra", "variant", "observer_placement", "observer_poles", "observer_ratio",
              "observer_radius", "noise_bound_pot_rad", "require_certificate", "inductance_bound"};
    case ControllerKind::kRobustOutput:
      return {"bandwidth", "zeta", "poles", "gamma", "lambda", "w1", "C1", "C2", "m1", "m2", "m2_theta", "m2_omega",
              "gamma_rule", "kappa", "deriv_tau", "derivative_of", "noise_ratio", "lumping", "rho_margin", "rho_extra",
              "noise_bound_pot_rad", "require_certificate"};
  }
  return {};
}

}  // namespace finhil::controller
