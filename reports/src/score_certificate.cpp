// Scoring stage 2: design.json — the certificate reader (docs/records.md §design.json) — and the containment
// score of the run against the certified set E = { x~ᵀ M x~ ≤ c } (docs/reports.md §Score).
#include <algorithm>

#include "score_internal.hpp"

namespace finhil::reports::detail {

namespace {

const char* const kStateNames[2] = {"theta_m_err_rad", "omega_m_err_radps"};

double read_nonneg(const json& j, const char* key, const std::string& fd, const std::string& path) {
  const double v = get_num(j, key, fd, path);
  if (finite(v) && v < 0) throw RecordError(fd + ": key '" + path + key + "': expected a number >= 0, got " + j.at(key).dump());
  return v;
}

const json* sub_object(const json& j, const char* key, const std::string& fd, const std::string& path) {
  if (!j.contains(key) || j.at(key).is_null()) return nullptr;
  if (!j.at(key).is_object()) throw RecordError(fd + ": key '" + path + key + "': expected an object, got " + j.at(key).dump());
  return &j.at(key);
}

CertificateAssumptions read_assumptions(const json& a, const std::string& fd) {
  const std::string p = "certificate.assumptions.";
  CertificateAssumptions A;
  A.given = true;
  A.T_s = get_num(a, "T_s", fd, p);
  if (finite(A.T_s) && !(A.T_s > 0)) throw RecordError(fd + ": key '" + p + "T_s': expected a positive number, got " + fmt(A.T_s));
  A.rho_max = get_num(a, "rho_max", fd, p);
  A.delta = get_num(a, "delta", fd, p);
  A.delta_feedforward = get_num(a, "delta_feedforward", fd, p);
  A.delta_rho = get_num(a, "delta_rho", fd, p);
  if (const json* q = sub_object(a, "quantisation", fd, p)) {
    A.quant_theta_m_rad = read_nonneg(*q, "theta_m_rad", fd, p + "quantisation.");
    A.quant_omega_m_radps = read_nonneg(*q, "omega_m_radps", fd, p + "quantisation.");
  }
  if (const json* nb = sub_object(a, "noise_bound", fd, p)) {
    A.noise_theta_m_rad = read_nonneg(*nb, "theta_m_rad", fd, p + "noise_bound.");
    A.noise_omega_m_radps = read_nonneg(*nb, "omega_m_radps", fd, p + "noise_bound.");
  }
  A.u_c_max_V = get_num(a, "u_c_max_V", fd, p);
  A.saturation_free = get_bool(a, "saturation_free", fd, p);
  A.no_can_loss = get_bool(a, "no_can_loss", fd, p);
  A.no_stale_samples = get_bool(a, "no_stale_samples", fd, p);
  if (const json* box = sub_object(a, "box", fd, p))
    for (auto it = box->begin(); it != box->end(); ++it) {
      const double v = get_num(*box, it.key().c_str(), fd, p + "box.");
      if (finite(v)) A.box[it.key()] = v;
    }
  return A;
}

Inductance read_inductance(const json& j, const std::string& fd) {
  const std::string p = "certificate.inductance.";
  Inductance I;
  I.given = true;
  I.exists = get_bool(j, "exists", fd, p);
  I.bound_fin_deg = get_num(j, "bound_fin_deg", fd, p);
  I.bound_motor_deg = get_num(j, "bound_motor_deg", fd, p);
  I.note = get_str(j, "note", fd, p);
  return I;
}

CertificateKind read_kind(const json& c, const std::string& fd) {
  const std::string kind = get_str(c, "kind", fd, "certificate.");
  if (kind.empty() || kind == "none") return CertificateKind::kNone;
  if (kind == "sampled_ellipsoid") return CertificateKind::kSampledEllipsoid;
  if (kind == "lyapunov_ball" || kind == "output_ball")
    throw RecordError(fd + ": key 'certificate.kind': \"" + kind +
                      "\" is a retired certificate kind (no longer scored: the certificate is now a sampled-data "
                      "invariant ellipsoid {x~' M x~ <= c}); expected sampled_ellipsoid|none");
  throw RecordError(fd + ": key 'certificate.kind': expected sampled_ellipsoid|none, got \"" + kind + "\"");
}

void read_state_names(const json& c, const std::string& fd, Certificate& cert) {
  if (!c.contains("state") || c["state"].is_null()) return;
  const json& st = c["state"];
  const bool ok = st.is_array() && st.size() == 2 && st[0].is_string() && st[1].is_string();
  if (!ok || st[0] != kStateNames[0] || st[1] != kStateNames[1])
    throw RecordError(fd + ": key 'certificate.state': expected [\"theta_m_err_rad\", \"omega_m_err_radps\"] (the "
                      "reporter scores M on the motor-side tracking error), got " + st.dump());
  cert.state = {kStateNames[0], kStateNames[1]};
}

// M (symmetric positive definite), c > 0, and the projections of E on the angle errors.
void read_ellipsoid(const json& c, const std::string& fd, double g, Certificate& cert, std::vector<std::string>& notes) {
  if (!get_mat2(c, "M", fd, cert.M, "certificate."))
    throw RecordError(fd + ": key 'certificate.M': missing, but certificate.kind is sampled_ellipsoid");
  const double m11 = cert.M[0][0], m12 = cert.M[0][1], m21 = cert.M[1][0], m22 = cert.M[1][1];
  const double scale = std::max({std::fabs(m11), std::fabs(m12), std::fabs(m22)});
  if (!(std::fabs(m12 - m21) <= 1e-9 * scale))
    throw RecordError(fd + ": key 'certificate.M': not symmetric (M12 = " + fmt(m12, 17) + ", M21 = " + fmt(m21, 17) + ")");
  const double det = m11 * m22 - m12 * m21;
  if (!(m11 > 0 && det > 0 && finite(det)))
    throw RecordError(fd + ": key 'certificate.M': not positive definite (M11 = " + fmt(m11) + ", det = " + fmt(det) + ")");
  cert.c = get_num(c, "c", fd, "certificate.");
  if (!(finite(cert.c) && cert.c > 0))
    throw RecordError(fd + ": key 'certificate.c': expected a positive number for sampled_ellipsoid, got " +
                      (c.contains("c") ? c["c"].dump() : std::string("nothing")));
  const double computed = std::sqrt(cert.c * m22 / det) * kRad2Deg;  // max |x~1| over E = sqrt(c (M^-1)_11)
  cert.bound_motor_deg = get_num(c, "bound_motor_deg", fd, "certificate.");
  cert.bound_fin_deg = get_num(c, "bound_fin_deg", fd, "certificate.");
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
  cert.intersample_peak_fin_deg = get_num(c, "intersample_peak_fin_deg", fd, "certificate.");
  cert.entry_time_s = get_num(c, "entry_time_s", fd, "certificate.");
}

Certificate read_certificate(const json& design, const std::string& fd, double g, std::vector<std::string>& notes) {
  Certificate cert;
  if (!design.contains("certificate") || design["certificate"].is_null()) return cert;
  const json& c = design["certificate"];
  if (!c.is_object()) throw RecordError(fd + ": key 'certificate': expected an object, got " + c.dump());
  cert.kind = read_kind(c, fd);
  cert.method = get_str(c, "method", fd, "certificate.");
  cert.origin = get_str(c, "origin", fd, "certificate.");
  if (!cert.origin.empty() && cert.origin != "derived" && cert.origin != "declared")
    throw RecordError(fd + ": key 'certificate.origin': expected derived|declared, got \"" + cert.origin + "\"");
  cert.note = get_str(c, "note", fd, "certificate.");
  if (cert.kind == CertificateKind::kNone) return cert;  // PID, or a design that proved no set: nothing to score
  read_state_names(c, fd, cert);
  read_ellipsoid(c, fd, g, cert, notes);
  if (c.contains("full") && !c["full"].is_null()) {
    if (!c["full"].is_object()) throw RecordError(fd + ": key 'certificate.full': expected an object, got " + c["full"].dump());
    cert.full = c["full"];
  }
  if (const json* ind = sub_object(c, "inductance", fd, "certificate.")) cert.inductance = read_inductance(*ind, fd);
  if (const json* a = sub_object(c, "assumptions", fd, "certificate.")) cert.assumptions = read_assumptions(*a, fd);
  return cert;
}

// θ_L / θ_m = K1 K2: plant.gear_ratio, plant.gear (`finhil design --json`), K1·K2, else −c1·I_eq (eq. 17).
double read_gear(const json& plant, const std::string& fd) {
  double g = get_num(plant, "gear_ratio", fd, "plant.");
  if (!finite(g)) g = get_num(plant, "gear", fd, "plant.");
  if (!finite(g)) {
    const double k1 = get_num(plant, "K1", fd, "plant."), k2 = get_num(plant, "K2", fd, "plant.");
    if (finite(k1) && finite(k2)) g = k1 * k2;
  }
  if (!finite(g)) {
    const double c1 = get_num(plant, "c1", fd, "plant."), ieq = get_num(plant, "I_eq", fd, "plant.");
    if (finite(c1) && finite(ieq)) g = -c1 * ieq;
  }
  return g;
}

}  // namespace

void read_design(ScoredRun& r, Scoring& s) {
  if (!s.has_design) return;
  const std::string& fd = s.f_design;
  try {
    const json& d = s.design;
    if (r.controller.empty()) r.controller = get_str(d, "controller", fd);
    const json plant = d.value("plant", json::object());
    double g = read_gear(plant, fd);
    if (!finite(s.u_c_max)) s.u_c_max = get_num(plant, "u_c_max_V", fd, "plant.");
    if (!finite(s.u_c_max)) s.u_c_max = get_num(plant, "u_c_max", fd, "plant.");
    if (d.contains("rho") && d["rho"].is_object()) {
      const json& rj = d["rho"];
      s.rho_lumping = get_str(rj, "lumping", fd, "rho.");
      s.rho_margin = get_num(rj, "margin", fd, "rho.");
      s.rho_extra = get_num(rj, "extra", fd, "rho.");
      if (!s.rho_lumping.empty() && s.rho_lumping != "paper" && s.rho_lumping != "feedforward")
        throw RecordError(fd + ": key 'rho.lumping': expected paper|feedforward, got \"" + s.rho_lumping + "\"");
    }
    r.uses_tachometer = get_bool(d, "uses_tachometer", fd);
    r.certificate = read_certificate(d, fd, g, r.notes);
    Certificate& c = r.certificate;
    if (!finite(g) && finite(c.bound_motor_deg) && finite(c.bound_fin_deg) && c.bound_motor_deg > 0)
      g = c.bound_fin_deg / c.bound_motor_deg;
    r.gear_ratio = g;
    if (c.kind == CertificateKind::kSampledEllipsoid && !finite(s.u_c_max)) s.u_c_max = c.assumptions.u_c_max_V;
  } catch (const RecordError& e) {
    r.certificate = Certificate{};
    s.bad(r, e.what());
  }
  if (!finite(r.gear_ratio))
    r.notes.push_back("design.json gives no gear ratio (plant.gear_ratio, K1·K2 or c1·I_eq): fin-angle metrics unavailable");
}

void score_containment(ScoredRun& r, Scoring& s) {
  const Certificate& c = r.certificate;
  const std::size_t n = s.t.size();
  s.V_over_c.assign(n, kNaN);
  if (c.kind != CertificateKind::kSampledEllipsoid) return;
  Stability& st = r.stability;
  st.applicable = true;
  const double m11 = c.M[0][0], m22 = c.M[1][1], m12 = 0.5 * (c.M[0][1] + c.M[1][0]);
  const double Ts = r.settle_time_s, Te = c.entry_time_s;
  std::ptrdiff_t last_out = -1, first_scored = -1, last_scored = -1;
  std::vector<std::size_t> scored;
  double qmax = -1.0;
  std::size_t after_claim = 0, out_after_claim = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double x1 = s.x1[k], x2 = s.x2[k];
    const double q = (m11 * x1 * x1 + 2.0 * m12 * x1 * x2 + m22 * x2 * x2) / c.c;
    s.V_over_c[k] = q;
    if (!finite(q)) continue;
    ++st.samples;
    const auto kk = static_cast<std::ptrdiff_t>(k);
    if (first_scored < 0) first_scored = kk;
    last_scored = kk;
    const bool inside = q <= 1.0;
    if (inside && !finite(st.first_entry_time_s)) st.first_entry_time_s = s.t[k];
    if (!inside) last_out = kk;
    scored.push_back(k);
    if (finite(Te) && s.t[k] >= Te) {
      ++after_claim;
      if (!inside) ++out_after_claim;
    }
    if (s.t[k] < Ts) continue;
    ++st.samples_after_settle;
    if (q > qmax) {
      qmax = q;
      st.t_V_over_c_max = s.t[k];
    }
    if (!inside && !finite(st.first_exit_t_s)) {
      st.first_exit_t_s = s.t[k];
      st.first_exit_V_over_c = q;
    }
  }
  if (first_scored >= 0) {
    if (last_out < 0) {
      st.entry_time_s = s.t[static_cast<std::size_t>(first_scored)];
    } else if (last_out < last_scored) {
      const auto it = std::upper_bound(scored.begin(), scored.end(), static_cast<std::size_t>(last_out));
      st.entry_time_s = s.t[*it];
    }
  }
  if (after_claim > 0) st.entry_claim_held = out_after_claim == 0;
  if (st.samples_after_settle > 0) {
    st.V_over_c_max = qmax;
    st.sup_ratio = std::sqrt(std::max(0.0, qmax));
    st.margin = 1.0 - st.sup_ratio;
    st.stays_after_settle = qmax <= 1.0;
  } else {
    r.notes.push_back("no sample with available x~ after the settle time: margin unavailable");
  }
}

}  // namespace finhil::reports::detail
