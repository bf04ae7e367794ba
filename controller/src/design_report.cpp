// design.json (docs/records.md) and the human table of `finhil design`; the reader of design.json's
// `certificate` sits next to its writer (one schema).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "finhil/controller/certificate_record.hpp"
#include "design_internal.hpp"
#include "finhil/controller/design.hpp"

namespace finhil::controller {

nlohmann::json detail::matrix_json(const Eigen::MatrixXd& M) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    nlohmann::json r = nlohmann::json::array();
    for (Eigen::Index j = 0; j < M.cols(); ++j) r.push_back(M(i, j));
    a.push_back(r);
  }
  return a;
}

namespace {
using nlohmann::json;

json cplx_list(const std::vector<std::complex<double>>& v) {
  json a = json::array();
  for (const auto& z : v) a.push_back({z.real(), z.imag()});
  return a;
}
/// A quantity of one controller's part: its value, or null when the design has no such part.
template <class Part, class F>
json opt(const std::optional<Part>& part, F&& get) {
  return part ? json(get(*part)) : json(nullptr);
}
json vec2(const Eigen::RowVector2d& v) { return {v(0), v(1)}; }
std::string hex64(std::uint64_t v) {
  std::ostringstream os;
  os << std::hex << std::setw(16) << std::setfill('0') << v;
  return os.str();
}
json mat(const Eigen::Matrix2d& M) { return json{{M(0, 0), M(0, 1)}, {M(1, 0), M(1, 1)}}; }
json matn(const Eigen::MatrixXd& M) { return detail::matrix_json(M); }
constexpr double kR2D = 180.0 / 3.14159265358979323846;
}  // namespace

json certificate_to_json(const Design& d) {
  json c{{"kind", to_string(d.certificate)}, {"note", d.certificate_note}, {"cache", d.certificate_cache}};
  if (d.certificate != CertificateKind::kSampledEllipsoid) return c;
  const Design::SampledCertificate& s = d.sampled;
  const EllipseCertificate& E = s.ellipse;
  const auto& b = s.box;
  c["method"] = "zoh_sampled_invariant_ellipsoid";
  c["origin"] = "derived";
  c["state"] = {"theta_m_err_rad", "omega_m_err_radps"};
  c["M"] = mat(E.M);
  c["c"] = E.c;
  c["bound_motor_deg"] = E.bound_motor_rad * kR2D;
  c["bound_fin_deg"] = E.bound_motor_rad * kR2D * d.gear;
  c["bound_velocity_radps"] = E.bound_velocity_radps;
  c["intersample_peak_fin_deg"] = E.intersample_motor_rad * kR2D * d.gear;
  c["entry_time_s"] = nullptr;
  c["inductance"] = {{"exists", s.inductance_exists}, {"note", s.inductance_note}};
  if (s.inductance_exists)
    c["inductance"].update({{"bound_fin_deg", s.inductance_bound_fin_deg}, {"bound_motor_deg", s.inductance_bound_motor_deg}});
  c["assumptions"] = {
      {"T_s", s.loop.T},
      {"rho_max", s.loop.rho_max},
      {"delta", s.loop.delta},
      {"delta_feedforward", s.delta_feedforward},
      {"delta_rho", s.delta_rho},
      {"epsilon", s.loop.epsilon},
      {"quantisation", {{"theta_m_rad", s.quantisation(0)}, {"omega_m_radps", s.quantisation(1)}}},
      {"noise_bound", {{"theta_m_rad", s.noise_bound(0)}, {"omega_m_radps", s.noise_bound(1)}}},
      {"u_c_max_V", d.u_c_max},
      {"u_peak_bound_V", s.u_peak_bound},
      {"saturation_free", s.saturation_free},
      {"box", {{"d1_min", b.d_min[0]}, {"d1_max", b.d_max[0]}, {"d2_min", b.d_min[1]}, {"d2_max", b.d_max[1]},
               {"d3_min", b.d_min[2]}, {"d3_max", b.d_max[2]}, {"d4_min", b.d_min[3]}, {"d4_max", b.d_max[3]},
               {"d5_min", b.d_min[4]}, {"d5_max", b.d_max[4]}, {"U_min", b.U_min}, {"U_max", b.U_max}}},
      {"no_can_loss", true},
      {"no_stale_samples", true}};
  c["proof"] = {{"grid", {{"boundary", E.grid.boundary}, {"rho", E.grid.rho}, {"tau", E.grid.tau}}},
                {"ratio", E.check.ratio},
                {"closure", E.check.closure},
                {"closure_terms", {E.check.closure_terms(0), E.check.closure_terms(1), E.check.closure_terms(2)}},
                {"c_grid", E.c_grid},
                {"spectral_radius_max", E.spectral_radius},
                {"shapes_tried", E.shapes_tried},
                {"compute_s", s.compute_s},
                {"design_hash", hex64(E.key)},
                {"cache", E.cache_hit ? "hit" : "miss"}};
  // Augmented loops (robust_observer, robust_output): M, c above are the projection of the proved set on the
  // tracking error; the set itself, its state and its proof (docs/certificate.md, augmented loops).
  if (s.augmented) {
    const AugmentedCertificate& A = s.aug;
    c["method"] = "zoh_sampled_invariant_ellipsoid_projection";
    c["full"] = {{"method", A.method},
                 {"state", A.state_names},
                 {"M", matn(A.M)},
                 {"c", A.c},
                 {"extent", A.extent},
                 {"projection", "M_xx = ((M^-1)_xx)^-1 on [theta_m_err_rad, omega_m_err_radps], same c"}};
    c["proof"] = {{"grid", {{"rho_cells", A.rho_cells}, {"quadrature", A.quadrature}}},
                  {"ratio", A.check.ratio},
                  {"closure", A.check.residual},
                  {"closure_terms", {A.check.residual}},
                  {"c_grid", A.c_grid},
                  {"spectral_radius_max", A.spectral_radius},
                  {"shapes_tried", A.shapes_tried},
                  {"compute_s", s.compute_s}};
    c["assumptions"]["v_peak_V"] = A.v_peak;
  }
  if (s.inductance_cert.exists || !s.inductance_cert.reason.empty()) {
    c["inductance"]["method"] = s.inductance_cert.method;
    c["inductance"]["state"] = s.inductance_cert.state_names;
    c["inductance"]["spectral_radius_max"] = s.inductance_cert.spectral_radius;
    c["inductance"]["same_method_2state_bound_fin_deg"] = s.inductance_same_method_2state_fin_deg;
  }
  // Compatibility for readers of the earlier fields (the level of V = x~'Mx~ and its projections).
  c["V_bound"] = E.c;
  c["theta_m_bound_deg"] = E.bound_motor_rad * kR2D;
  c["theta_L_bound_deg"] = E.bound_motor_rad * kR2D * d.gear;
  return c;
}

namespace {

// ---- the reader: absent or null → NaN / "" / nullopt; a wrong type → CertificateFormatError naming file and key
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
bool finite(double v) { return std::isfinite(v); }
std::string fmt(double v, int prec = 4) {
  if (!finite(v)) return std::isnan(v) ? "n/a" : (v > 0 ? "inf" : "-inf");
  std::ostringstream o;
  o << std::setprecision(prec) << v;
  return o.str();
}
[[noreturn]] void bad_key(const std::string& fd, const std::string& key, const std::string& why) {
  throw CertificateFormatError(fd + ": key '" + key + "': " + why);
}
const json* field(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return nullptr;
  return &j.at(key);
}
double num_field(const json& j, const char* key, const std::string& fd, const std::string& path) {
  const json* v = field(j, key);
  if (!v) return kNaN;
  if (!v->is_number()) bad_key(fd, path + key, "expected a number, got " + v->dump());
  return v->get<double>();
}
std::string str_field(const json& j, const char* key, const std::string& fd, const std::string& path) {
  const json* v = field(j, key);
  if (!v) return {};
  if (!v->is_string()) bad_key(fd, path + key, "expected a string, got " + v->dump());
  return v->get<std::string>();
}
std::optional<bool> bool_field(const json& j, const char* key, const std::string& fd, const std::string& path) {
  const json* v = field(j, key);
  if (!v) return std::nullopt;
  if (!v->is_boolean()) bad_key(fd, path + key, "expected true|false, got " + v->dump());
  return v->get<bool>();
}
double nonneg_field(const json& j, const char* key, const std::string& fd, const std::string& path) {
  const double v = num_field(j, key, fd, path);
  if (finite(v) && v < 0) bad_key(fd, path + key, "expected a number >= 0, got " + j.at(key).dump());
  return v;
}
const json* object_field(const json& j, const char* key, const std::string& fd, const std::string& path) {
  const json* v = field(j, key);
  if (v && !v->is_object()) bad_key(fd, path + key, "expected an object, got " + v->dump());
  return v;
}
// 2x2 matrix as [[a,b],[c,d]] or [a,b,c,d]; false when absent.
bool mat2_field(const json& j, const char* key, const std::string& fd, double out[2][2], const std::string& path) {
  const json* m = field(j, key);
  if (!m) return false;
  const auto bad = [&] { bad_key(fd, path + key, "expected a 2x2 matrix, got " + m->dump()); };
  const bool flat = m->is_array() && m->size() == 4;
  if (!m->is_array() || (!flat && m->size() != 2)) bad();
  for (std::size_t i = 0; i < 4; ++i) {
    const json* e = nullptr;
    if (flat) {
      e = &(*m)[i];
    } else {
      const json& row = (*m)[i / 2];
      if (!row.is_array() || row.size() != 2) bad();
      e = &row[i % 2];
    }
    if (!e->is_number()) bad();
    out[i / 2][i % 2] = e->get<double>();
  }
  return true;
}

CertificateAssumptions read_assumptions(const json& a, const std::string& fd) {
  const std::string p = "certificate.assumptions.";
  CertificateAssumptions A;
  A.given = true;
  A.T_s = num_field(a, "T_s", fd, p);
  if (finite(A.T_s) && !(A.T_s > 0)) bad_key(fd, p + "T_s", "expected a positive number, got " + fmt(A.T_s));
  A.rho_max = num_field(a, "rho_max", fd, p);
  A.delta = num_field(a, "delta", fd, p);
  A.delta_feedforward = num_field(a, "delta_feedforward", fd, p);
  A.delta_rho = num_field(a, "delta_rho", fd, p);
  if (const json* q = object_field(a, "quantisation", fd, p)) {
    A.quant_theta_m_rad = nonneg_field(*q, "theta_m_rad", fd, p + "quantisation.");
    A.quant_omega_m_radps = nonneg_field(*q, "omega_m_radps", fd, p + "quantisation.");
  }
  if (const json* nb = object_field(a, "noise_bound", fd, p)) {
    A.noise_theta_m_rad = nonneg_field(*nb, "theta_m_rad", fd, p + "noise_bound.");
    A.noise_omega_m_radps = nonneg_field(*nb, "omega_m_radps", fd, p + "noise_bound.");
  }
  A.u_c_max_V = num_field(a, "u_c_max_V", fd, p);
  A.saturation_free = bool_field(a, "saturation_free", fd, p);
  A.no_can_loss = bool_field(a, "no_can_loss", fd, p);
  A.no_stale_samples = bool_field(a, "no_stale_samples", fd, p);
  if (const json* box = object_field(a, "box", fd, p))
    for (auto it = box->begin(); it != box->end(); ++it) {
      const double v = num_field(*box, it.key().c_str(), fd, p + "box.");
      if (finite(v)) A.box[it.key()] = v;
    }
  return A;
}

CertificateInductance read_inductance(const json& j, const std::string& fd) {
  const std::string p = "certificate.inductance.";
  CertificateInductance I;
  I.given = true;
  I.exists = bool_field(j, "exists", fd, p);
  I.bound_fin_deg = num_field(j, "bound_fin_deg", fd, p);
  I.bound_motor_deg = num_field(j, "bound_motor_deg", fd, p);
  I.note = str_field(j, "note", fd, p);
  return I;
}

CertificateKind read_kind(const json& c, const std::string& fd) {
  const std::string kind = str_field(c, "kind", fd, "certificate.");
  if (kind.empty() || kind == to_string(CertificateKind::kNone)) return CertificateKind::kNone;
  if (kind == to_string(CertificateKind::kSampledEllipsoid)) return CertificateKind::kSampledEllipsoid;
  if (kind == "lyapunov_ball" || kind == "output_ball")
    bad_key(fd, "certificate.kind", "\"" + kind + "\" is a retired certificate kind (no longer scored: the "
            "certificate is now a sampled-data invariant ellipsoid {x~' M x~ <= c}); expected sampled_ellipsoid|none");
  bad_key(fd, "certificate.kind", "expected sampled_ellipsoid|none, got \"" + kind + "\"");
}

const char* const kStateNames[2] = {"theta_m_err_rad", "omega_m_err_radps"};

void read_state_names(const json& c, const std::string& fd, CertificateRecord& cert) {
  const json* st = field(c, "state");
  if (!st) return;
  const bool ok = st->is_array() && st->size() == 2 && (*st)[0].is_string() && (*st)[1].is_string();
  if (!ok || (*st)[0] != kStateNames[0] || (*st)[1] != kStateNames[1])
    bad_key(fd, "certificate.state", "expected [\"theta_m_err_rad\", \"omega_m_err_radps\"] (the reporter scores M "
            "on the motor-side tracking error), got " + st->dump());
  cert.state = {kStateNames[0], kStateNames[1]};
}

// M (symmetric positive definite), c > 0, and the projections of E on the angle errors.
void read_ellipsoid(const json& c, const std::string& fd, double g, CertificateRecord& cert,
                    std::vector<std::string>& notes) {
  if (!mat2_field(c, "M", fd, cert.M, "certificate."))
    bad_key(fd, "certificate.M", "missing, but certificate.kind is sampled_ellipsoid");
  const double m11 = cert.M[0][0], m12 = cert.M[0][1], m21 = cert.M[1][0], m22 = cert.M[1][1];
  const double scale = std::max({std::fabs(m11), std::fabs(m12), std::fabs(m22)});
  if (!(std::fabs(m12 - m21) <= 1e-9 * scale))
    bad_key(fd, "certificate.M", "not symmetric (M12 = " + fmt(m12, 17) + ", M21 = " + fmt(m21, 17) + ")");
  const double det = m11 * m22 - m12 * m21;
  if (!(m11 > 0 && det > 0 && finite(det)))
    bad_key(fd, "certificate.M", "not positive definite (M11 = " + fmt(m11) + ", det = " + fmt(det) + ")");
  cert.c = num_field(c, "c", fd, "certificate.");
  if (!(finite(cert.c) && cert.c > 0))
    bad_key(fd, "certificate.c", "expected a positive number for sampled_ellipsoid, got " +
                                     (c.contains("c") ? c["c"].dump() : std::string("nothing")));
  const double computed = std::sqrt(cert.c * m22 / det) * kR2D;  // max |x~1| over E = sqrt(c (M^-1)_11)
  cert.bound_motor_deg = num_field(c, "bound_motor_deg", fd, "certificate.");
  cert.bound_fin_deg = num_field(c, "bound_fin_deg", fd, "certificate.");
  if (finite(cert.bound_motor_deg)) {
    cert.bound_source = "design.json";
    if (std::fabs(cert.bound_motor_deg - computed) > 1e-6 * computed)
      notes.push_back("design.json certificate.bound_motor_deg = " + fmt(cert.bound_motor_deg, 8) +
                      " differs from sqrt(c (M^-1)_11) = " + fmt(computed, 8) + " deg");
  } else {
    cert.bound_motor_deg = computed;
    cert.bound_source = "computed sqrt(c (M^-1)_11)";
  }
  if (!finite(cert.bound_fin_deg) && finite(g)) cert.bound_fin_deg = cert.bound_motor_deg * g;
  cert.intersample_peak_fin_deg = num_field(c, "intersample_peak_fin_deg", fd, "certificate.");
  cert.entry_time_s = num_field(c, "entry_time_s", fd, "certificate.");
}

}  // namespace

CertificateRecord certificate_from_json(const json& c, const std::string& fd, double g, std::vector<std::string>& notes) {
  CertificateRecord cert;
  if (c.is_null()) return cert;
  if (!c.is_object()) bad_key(fd, "certificate", "expected an object, got " + c.dump());
  cert.kind = read_kind(c, fd);
  cert.method = str_field(c, "method", fd, "certificate.");
  cert.origin = str_field(c, "origin", fd, "certificate.");
  if (!cert.origin.empty() && cert.origin != "derived" && cert.origin != "declared")
    bad_key(fd, "certificate.origin", "expected derived|declared, got \"" + cert.origin + "\"");
  cert.note = str_field(c, "note", fd, "certificate.");
  if (cert.kind == CertificateKind::kNone) return cert;  // PID, or a design that proved no set: nothing to score
  read_state_names(c, fd, cert);
  read_ellipsoid(c, fd, g, cert, notes);
  if (const json* full = field(c, "full")) {
    if (!full->is_object()) bad_key(fd, "certificate.full", "expected an object, got " + full->dump());
    cert.full = *full;
  }
  if (const json* ind = object_field(c, "inductance", fd, "certificate.")) cert.inductance = read_inductance(*ind, fd);
  if (const json* a = object_field(c, "assumptions", fd, "certificate.")) cert.assumptions = read_assumptions(*a, fd);
  return cert;
}

std::string design_to_json(const Design& d, int indent) {
  json j;
  j["controller"] = d.controller;
  j["control_period_s"] = d.control_period;
  j["plant"] = {{"I_eq", d.I_eq}, {"a1", d.a1}, {"b1", d.b1}, {"c1", d.c1}, {"gear", d.gear}, {"u_c_max", d.u_c_max}};
  j["A"] = mat(d.A);
  j["B"] = {d.B(0), d.B(1)};
  j["K"] = {d.K(0), d.K(1)};
  j["poles"] = cplx_list({d.poles[0], d.poles[1]});
  j["Q"] = mat(d.Q);
  j["P"] = mat(d.P);
  j["P_eig"] = {d.P_eig(0), d.P_eig(1)};
  j["lyapunov_residual"] = d.lyapunov_residual;
  const auto& out = d.output_part;
  const auto& obs = d.observer_part;
  j["epsilon"] = opt(d.full_state_part, [](const FullStatePart& f) { return f.epsilon; });
  j["gamma"] = opt(out, [](const OutputPart& o) { return o.gamma; });
  j["C1"] = opt(out, [](const OutputPart& o) { return o.C1; });
  j["C2"] = opt(out, [](const OutputPart& o) { return o.C2; });
  j["W"] = vec2(out ? out->W : Eigen::RowVector2d::Zero());
  j["G"] = obs ? json{obs->G(0), obs->G(1)} : json{0.0, 0.0};
  j["observer_poles"] = cplx_list(obs ? obs->poles : std::vector<std::complex<double>>{});
  j["rho"] = {{"min", d.rho_min},
              {"max", d.rho_max},
              {"lumping", to_string(d.lumping)},
              {"margin", d.rho_margin},
              {"extra", d.rho_extra},
              {"feedforward_max", d.feedforward_max},
              {"horizon_s", d.reference_horizon},
              {"reference", d.reference_summary}};
  j["certificate"] = certificate_to_json(d);
  j["spr"] = {{"holds", d.spr_holds}, {"detail", d.spr_detail}};
  j["uses_tachometer"] = d.uses_tachometer;
  // Additions beyond docs/records.md:
  j["params"] = d.params;
  j["C"] = {d.C(0), d.C(1)};
  if (out)
    j["output"] = {{"lambda", out->lambda}, {"gamma_min", out->gamma_min}, {"gamma_rule", to_string(out->gamma_rule)},
                   {"m1", out->m1},         {"m2", out->m2},               {"deriv_tau_s", out->deriv_tau},
                   {"m2_theta", out->m2_theta}, {"m2_omega", out->m2_omega},
                   {"gamma_lin", out->gamma_lin}, {"derivative_of", out->deriv_of_error ? "error" : "angle"},
                   {"angle_resolution_rad", out->angle_resolution}, {"output_step", out->output_step},
                   {"discrete_radius", out->discrete_radius}};
  if (obs)
    j["observer"] = {{"variant", to_string(obs->variant)}, {"placement", obs->placement},
                     {"G_discrete", {obs->G_discrete(0), obs->G_discrete(1)}}};
  if (d.pid_part) {
    const PidPart& g = *d.pid_part;
    j["pid"] = {{"kp", g.kp}, {"ki", g.ki}, {"kd", g.kd}, {"deriv_tau_s", g.deriv_tau},
                {"use_tach", g.use_tach}, {"poles", cplx_list(g.poles)}};
  }
  return j.dump(indent);
}

std::string design_to_text(const Design& d) {
  std::ostringstream os;
  os << std::setprecision(6);
  auto row = [&os](const std::string& k, const std::string& v) { os << "  " << std::left << std::setw(28) << k << v << "\n"; };
  auto n = [](double v) {
    std::ostringstream s;
    s << std::setprecision(6) << v;
    return s.str();
  };
  auto z = [&n](std::complex<double> c) { return c.imag() == 0.0 ? n(c.real()) : n(c.real()) + (c.imag() > 0 ? "+" : "") + n(c.imag()) + "j"; };
  auto m2 = [&n](const Eigen::Matrix2d& M) {
    return "[[" + n(M(0, 0)) + ", " + n(M(0, 1)) + "], [" + n(M(1, 0)) + ", " + n(M(1, 1)) + "]]";
  };
  os << "design: " << d.controller << "  (control period " << d.control_period * 1e3 << " ms)\n";
  os << "plant (eq. 16-17)\n";
  row("I_eq [kg m^2]", n(d.I_eq));
  row("a1 [1/s]", n(d.a1));
  row("b1 [rad/s^2/V]", n(d.b1));
  row("c1 [rad/s^2/(N m)]", n(d.c1));
  row("K1 K2", n(d.gear));
  row("u_c,max [V]", n(d.u_c_max));
  os << "linear part\n";
  if (d.pid_part) {
    const PidPart& g = *d.pid_part;
    row("kp [V/rad]", n(g.kp));
    row("ki [V/(rad s)]", n(g.ki));
    row("kd [V s/rad]", n(g.kd));
    row("derivative filter tau [s]", n(g.deriv_tau));
    row("tuned poles", z(g.poles[0]) + ", " + z(g.poles[1]) + ", " + z(g.poles[2]));
    row("uses tachometer", g.use_tach ? "yes" : "no (filtered derivative of the angle error)");
  } else {
    if (d.output_part) {
      const OutputPart& o = *d.output_part;
      row("W = [w1 0]", "[" + n(o.W(0)) + " 0]");
      row("C = B'P (y = C x~)", "[" + n(d.C(0)) + " " + n(d.C(1)) + "]  (lambda = " + n(o.lambda) + ")");
      row("gamma", n(o.gamma) + "  (>= gamma_min " + n(o.gamma_min) + ", rule " + to_string(o.gamma_rule) + ")");
      row("C1, C2", n(o.C1) + ", " + n(o.C2));
      row("m1 [V], m2 [V/|x~|]", n(o.m1) + ", " + n(o.m2));
      row("m2_theta, m2_omega", n(o.m2_theta) + " V/rad, " + n(o.m2_omega) + " V/(rad/s)");
      row("derivative filter tau [s]", n(o.deriv_tau) + (o.deriv_of_error ? "  (of the angle error)" : "  (of the angle)"));
      if (o.gamma_rule == GammaRule::kPointwise33) {
        row("gamma(x,t)", "gamma_lin + rho^2/(2(C2 + C1 q1 x~1^2)), gamma_lin = " + n(o.gamma_lin) +
                              ", max on reference " + n(o.gamma));
        row("angle resolution [rad]", n(o.angle_resolution) + "  (motor side; output step " + n(o.output_step) + ")");
        row("linear part K = W + gamma_lin C", "[" + n(d.K(0)) + " " + n(d.K(1)) + "]");
      } else {
        row("effective K = W + gamma C", "[" + n(d.K(0)) + " " + n(d.K(1)) + "]");
      }
      row("sampled loop radius", n(o.discrete_radius) + "  (at the largest gain; < 1 required)");
    } else {
      row("K = [k1 k2]", "[" + n(d.K(0)) + " " + n(d.K(1)) + "]");
    }
    row("closed-loop poles", z(d.poles[0]) + ", " + z(d.poles[1]));
    row(d.kind == ControllerKind::kRobustOutput ? "Q'Q" : "Q", m2(d.Q));
    row("P", m2(d.P));
    row("eig(P)", n(d.P_eig(0)) + ", " + n(d.P_eig(1)));
    row("Lyapunov residual (rel)", n(d.lyapunov_residual));
    if (d.full_state_part) row("epsilon", n(d.full_state_part->epsilon));
  }
  if (d.observer_part) {
    const ObserverPart& ob = *d.observer_part;
    os << "observer (" << to_string(ob.variant) << "-order, " << ob.placement << ")\n";
    row("G", "[" + n(ob.G(0)) + " " + n(ob.G(1)) + "]" + (ob.variant == ObserverVariant::kReducedOrder ? "  (reduced: l = G[1])" : ""));
    row("discrete gain (runs)", "[" + n(ob.G_discrete(0)) + " " + n(ob.G_discrete(1)) + "]");
    std::string ps;
    for (const auto& p : ob.poles) ps += (ps.empty() ? "" : ", ") + z(p);
    row("observer poles", ps);
  }
  os << "bounding function rho (Assumption 2)\n";
  row("lumping", std::string(to_string(d.lumping)) + "  (margin " + n(d.rho_margin) + ", extra " + n(d.rho_extra) + " V)");
  row("rho range on reference [V]", n(d.rho_min) + " .. " + n(d.rho_max));
  row("max |u_ff| [V]", n(d.feedforward_max));
  row("reference", d.reference_summary + " (horizon " + n(d.reference_horizon) + " s)");
  os << "certificate: " << to_string(d.certificate) << "\n";
  if (d.certificate == CertificateKind::kSampledEllipsoid) {
    const auto& E = d.sampled.ellipse;
    row("E = {x~'Mx~ <= c}, M", m2(E.M));
    row("c", n(E.c));
    row("|theta_m error| <= [deg]", n(d.theta_m_bound_deg));
    row("|theta_L error| <= [deg]", n(d.theta_L_bound_deg));
    row("intersample peak, fin [deg]", n(E.intersample_motor_rad * kR2D * d.gear));
    row("assumed: T, rho_max, delta [V]", n(d.sampled.loop.T) + " s, " + n(d.sampled.loop.rho_max) + ", " +
                                              n(d.sampled.loop.delta) + " (feed-forward " + n(d.sampled.delta_feedforward) +
                                              ", rho change " + n(d.sampled.delta_rho) + ")");
    row("assumed: |measurement error| <=", n(d.sampled.loop.noise(0)) + " rad, " + n(d.sampled.loop.noise(1)) + " rad/s");
    row("peak command inside E [V]", n(d.sampled.u_peak_bound) + (d.sampled.saturation_free ? " (no saturation)" : " (SATURATES)"));
    if (d.sampled.augmented) {
      std::string st;
      for (const auto& nm : d.sampled.aug.state_names) st += (st.empty() ? "" : ", ") + nm;
      row("proved on z = ", "[" + st + "] (M, c above: projection on the tracking error)");
      row("proof ratio / residual", n(d.sampled.aug.check.ratio) + " / " + n(d.sampled.aug.check.residual) +
                                        "  (spectral radius max " + n(d.sampled.aug.spectral_radius) + ")");
    }
    row("inductance (3-state)", d.sampled.inductance_exists ? n(d.sampled.inductance_bound_fin_deg) + " deg fin" : d.sampled.inductance_note);
    row("computed in [s]", n(d.sampled.compute_s));
  }
  row("note", d.certificate_note);
  os << "SPR / KYP\n";
  row("holds", d.kind == ControllerKind::kPid ? "n/a" : (d.spr_holds ? "yes" : "NO"));
  row("detail", d.spr_detail);
  row("uses tachometer", d.uses_tachometer ? "yes" : "no");
  return os.str();
}

}  // namespace finhil::controller
