// Scoring stage 2: design.json (its certificate through controller::certificate_from_json, docs/records.md
// §design.json) and the containment score of the run against the certified set E = { x~ᵀ M x~ ≤ c } (docs/reports.md §Score).
#include <algorithm>

#include "score_internal.hpp"

namespace finhil::reports::detail {

namespace {

// The one reader of design.json's certificate (controller library, next to its writer); its errors are this
// record's errors.
Certificate read_certificate(const json& design, const std::string& fd, double g, std::vector<std::string>& notes) {
  try {
    const bool has = design.is_object() && design.contains("certificate");
    return controller::certificate_from_json(has ? design.at("certificate") : json(nullptr), fd, g, notes);
  } catch (const controller::CertificateFormatError& e) {
    throw RecordError(e.what());
  }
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
