// The lossless JSON round trip of a ScoredRun (report.json runs[], `finhil report merge`).
#include "score_internal.hpp"

namespace finhil::reports {

using nlohmann::json;
using detail::finite;

namespace {

json num(double v) { return finite(v) ? json(v) : json(nullptr); }
json opt(const std::optional<bool>& b) { return b ? json(*b) : json(nullptr); }
double rd(const json& j, const char* k) {
  if (!j.is_object() || !j.contains(k) || j.at(k).is_null()) return kNaN;
  if (!j.at(k).is_number()) throw RecordError(std::string("report.json: key '") + k + "': expected a number");
  return j.at(k).get<double>();
}
std::optional<bool> rdopt(const json& j, const char* k) {
  if (!j.is_object() || !j.contains(k) || j.at(k).is_null()) return std::nullopt;
  return j.at(k).get<bool>();
}
json vec(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(num(x));
  return a;
}
std::vector<double> rdvec(const json& j, const char* k) {
  std::vector<double> v;
  if (!j.contains(k)) return v;
  for (const auto& x : j.at(k)) v.push_back(x.is_null() ? kNaN : x.get<double>());
  return v;
}
json mat(const double M[2][2]) { return {{num(M[0][0]), num(M[0][1])}, {num(M[1][0]), num(M[1][1])}}; }
void rdmat(const json& j, const char* k, double M[2][2]) {
  if (!j.contains(k) || j.at(k).is_null()) return;
  for (std::size_t a = 0; a < 2; ++a)
    for (std::size_t b = 0; b < 2; ++b) {
      const json& v = j.at(k)[a][b];
      M[a][b] = v.is_null() ? kNaN : v.get<double>();
    }
}
template <class E>
E enum_from(const std::string& s, std::initializer_list<E> all, const char* what) {
  for (E e : all)
    if (s == to_string(e)) return e;
  throw RecordError(std::string("report.json: unknown ") + what + " '" + s + "'");
}

json assumptions_json(const CertificateAssumptions& A) {
  if (!A.given) return nullptr;
  json box = json::object();
  for (const auto& [k, v] : A.box) box[k] = v;
  return {{"T_s", num(A.T_s)}, {"rho_max", num(A.rho_max)}, {"delta", num(A.delta)},
          {"delta_feedforward", num(A.delta_feedforward)}, {"delta_rho", num(A.delta_rho)},
          {"quantisation", {{"theta_m_rad", num(A.quant_theta_m_rad)}, {"omega_m_radps", num(A.quant_omega_m_radps)}}},
          {"noise_bound", {{"theta_m_rad", num(A.noise_theta_m_rad)}, {"omega_m_radps", num(A.noise_omega_m_radps)}}},
          {"u_c_max_V", num(A.u_c_max_V)}, {"saturation_free", opt(A.saturation_free)}, {"no_can_loss", opt(A.no_can_loss)},
          {"no_stale_samples", opt(A.no_stale_samples)}, {"box", box}};
}
CertificateAssumptions assumptions_from(const json& j) {
  CertificateAssumptions A;
  if (j.is_null()) return A;
  A.given = true;
  A.T_s = rd(j, "T_s");
  A.rho_max = rd(j, "rho_max");
  A.delta = rd(j, "delta");
  A.delta_feedforward = rd(j, "delta_feedforward");
  A.delta_rho = rd(j, "delta_rho");
  const json q = j.value("quantisation", json::object()), nb = j.value("noise_bound", json::object());
  A.quant_theta_m_rad = rd(q, "theta_m_rad");
  A.quant_omega_m_radps = rd(q, "omega_m_radps");
  A.noise_theta_m_rad = rd(nb, "theta_m_rad");
  A.noise_omega_m_radps = rd(nb, "omega_m_radps");
  A.u_c_max_V = rd(j, "u_c_max_V");
  A.saturation_free = rdopt(j, "saturation_free");
  A.no_can_loss = rdopt(j, "no_can_loss");
  A.no_stale_samples = rdopt(j, "no_stale_samples");
  const json box = j.value("box", json::object());
  for (auto it = box.begin(); it != box.end(); ++it) A.box[it.key()] = it.value().get<double>();
  return A;
}

json certificate_json(const Certificate& c) {
  const Inductance& I = c.inductance;
  return {{"kind", to_string(c.kind)}, {"method", c.method}, {"origin", c.origin}, {"declared", c.declared()},
          {"state", c.state}, {"M", mat(c.M)}, {"c", num(c.c)}, {"bound_motor_deg", num(c.bound_motor_deg)},
          {"bound_fin_deg", num(c.bound_fin_deg)}, {"bound_source", c.bound_source},
          {"intersample_peak_fin_deg", num(c.intersample_peak_fin_deg)}, {"entry_time_s", num(c.entry_time_s)},
          {"full", c.full},
          {"inductance", I.given ? json{{"exists", opt(I.exists)}, {"bound_fin_deg", num(I.bound_fin_deg)},
                                        {"bound_motor_deg", num(I.bound_motor_deg)}, {"note", I.note}}
                                 : json(nullptr)},
          {"assumptions", assumptions_json(c.assumptions)}, {"note", c.note}};
}
Certificate certificate_from(const json& c) {
  Certificate r;
  r.kind = enum_from(c.at("kind").get<std::string>(), {CertificateKind::kSampledEllipsoid, CertificateKind::kNone}, "certificate kind");
  r.method = c.value("method", "");
  r.origin = c.value("origin", "");
  r.state = c.value("state", std::vector<std::string>{});
  rdmat(c, "M", r.M);
  r.c = rd(c, "c");
  r.bound_motor_deg = rd(c, "bound_motor_deg");
  r.bound_fin_deg = rd(c, "bound_fin_deg");
  r.bound_source = c.value("bound_source", "");
  r.intersample_peak_fin_deg = rd(c, "intersample_peak_fin_deg");
  r.entry_time_s = rd(c, "entry_time_s");
  r.full = c.value("full", json(nullptr));
  if (c.contains("inductance") && c["inductance"].is_object()) {
    const json& i = c["inductance"];
    r.inductance.given = true;
    r.inductance.exists = rdopt(i, "exists");
    r.inductance.bound_fin_deg = rd(i, "bound_fin_deg");
    r.inductance.bound_motor_deg = rd(i, "bound_motor_deg");
    r.inductance.note = i.value("note", "");
  }
  r.assumptions = assumptions_from(c.value("assumptions", json(nullptr)));
  r.note = c.value("note", "");
  return r;
}

json stability_json(const Stability& s) {
  return {{"applicable", s.applicable}, {"margin", num(s.margin)}, {"sup_ratio", num(s.sup_ratio)},
          {"V_over_c_max", num(s.V_over_c_max)}, {"t_V_over_c_max", num(s.t_V_over_c_max)},
          {"first_exit_t_s", num(s.first_exit_t_s)}, {"first_exit_V_over_c", num(s.first_exit_V_over_c)},
          {"entry_time_s", num(s.entry_time_s)}, {"first_entry_time_s", num(s.first_entry_time_s)},
          {"stays_after_settle", s.stays_after_settle}, {"entry_claim_held", opt(s.entry_claim_held)},
          {"samples", s.samples}, {"samples_after_settle", s.samples_after_settle}};
}
Stability stability_from(const json& s) {
  Stability r;
  r.applicable = s.value("applicable", false);
  r.margin = rd(s, "margin");
  r.sup_ratio = rd(s, "sup_ratio");
  r.V_over_c_max = rd(s, "V_over_c_max");
  r.t_V_over_c_max = rd(s, "t_V_over_c_max");
  r.first_exit_t_s = rd(s, "first_exit_t_s");
  r.first_exit_V_over_c = rd(s, "first_exit_V_over_c");
  r.entry_time_s = rd(s, "entry_time_s");
  r.first_entry_time_s = rd(s, "first_entry_time_s");
  r.stays_after_settle = s.value("stays_after_settle", false);
  r.entry_claim_held = rdopt(s, "entry_claim_held");
  r.samples = s.value("samples", std::size_t{0});
  r.samples_after_settle = s.value("samples_after_settle", std::size_t{0});
  return r;
}

json assumption2_json(const Assumption& a) {
  return {{"status", to_string(a.status)}, {"max_ratio", num(a.max_ratio)}, {"violation_fraction", num(a.violation_fraction)},
          {"first_violation_t_s", num(a.first_violation_t_s)}, {"samples", a.samples}, {"method", a.method},
          {"detail", a.detail},
          {"telemetry_rho", {{"max_ratio", num(a.telemetry_max_ratio)}, {"exceed", a.telemetry_exceed}, {"samples", a.telemetry_samples}}}};
}
Assumption assumption2_from(const json& a) {
  Assumption r;
  r.status = enum_from(a.at("status").get<std::string>(),
                       {AssumptionStatus::held, AssumptionStatus::violated, AssumptionStatus::unavailable, AssumptionStatus::not_applicable},
                       "assumption status");
  r.max_ratio = rd(a, "max_ratio");
  r.violation_fraction = rd(a, "violation_fraction");
  r.first_violation_t_s = rd(a, "first_violation_t_s");
  r.samples = a.value("samples", std::size_t{0});
  r.detail = a.value("detail", "");
  r.method = a.value("method", "");
  if (a.contains("telemetry_rho") && a["telemetry_rho"].is_object()) {
    const json& tr = a["telemetry_rho"];
    r.telemetry_max_ratio = rd(tr, "max_ratio");
    r.telemetry_exceed = tr.value("exceed", std::size_t{0});
    r.telemetry_samples = tr.value("samples", std::size_t{0});
  }
  return r;
}

#define FINHIL_METRICS(X)                                                                                              \
  X(rms_fin_error_deg) X(peak_fin_error_deg) X(rms_motor_error_deg) X(peak_motor_error_deg) X(u_rms_V) X(u_peak_V)     \
  X(saturation_fraction) X(deadline_misses) X(lateness_p99_us) X(lateness_max_us) X(can_errors) X(e2e_errors)          \
  X(e2e_timeouts) X(watchdog_trips) X(bus_load_percent) X(bus_load_percent_max) X(observer_rms_error_deg) X(observer_peak_error_deg)    \
  X(observer_rms_speed_error_radps) X(compute_ns_max) X(loop_latency_p50_ms) X(loop_latency_p99_ms) X(loop_latency_max_ms)

json metrics_json(const Metrics& m) {
  json j;
#define X(f) j[#f] = num(m.f);
  FINHIL_METRICS(X)
#undef X
  j["saturation_source"] = m.saturation_source;
  return j;
}
Metrics metrics_from(const json& j) {
  Metrics m;
#define X(f) m.f = rd(j, #f);
  FINHIL_METRICS(X)
#undef X
  m.saturation_source = j.value("saturation_source", "");
  return m;
}

json criteria_json(const std::vector<CriterionResult>& v) {
  json cr = json::array();
  for (const auto& c : v)
    cr.push_back({{"name", c.name}, {"metric", c.metric}, {"unit", c.unit}, {"is_min", c.is_min}, {"limit", num(c.limit)},
                  {"value", num(c.value)}, {"applicable", c.applicable}, {"implicit", c.implicit}, {"passed", c.passed},
                  {"margin", num(c.margin)}, {"margin_normalized", num(c.margin_normalized)}, {"detail", c.detail}});
  return cr;
}
std::vector<CriterionResult> criteria_from(const json& j) {
  std::vector<CriterionResult> out;
  for (const auto& x : j) {
    CriterionResult cr;
    cr.name = x.at("name").get<std::string>();
    cr.metric = x.value("metric", "");
    cr.unit = x.value("unit", "");
    cr.is_min = x.value("is_min", false);
    cr.limit = rd(x, "limit");
    cr.value = rd(x, "value");
    cr.applicable = x.value("applicable", true);
    cr.implicit = x.value("implicit", false);
    cr.passed = x.at("passed").get<bool>();
    cr.margin = rd(x, "margin");
    cr.margin_normalized = rd(x, "margin_normalized");
    cr.detail = x.value("detail", "");
    out.push_back(std::move(cr));
  }
  return out;
}

json checks_json(const std::vector<AssumptionCheck>& v) {
  json a = json::array();
  for (const auto& c : v)
    a.push_back({{"name", c.name}, {"held", opt(c.held)}, {"value", num(c.value)}, {"limit", num(c.limit)}, {"detail", c.detail}});
  return a;
}
std::vector<AssumptionCheck> checks_from(const json& j) {
  std::vector<AssumptionCheck> out;
  for (const auto& x : j) out.push_back({x.at("name").get<std::string>(), rdopt(x, "held"), rd(x, "value"), rd(x, "limit"), x.value("detail", "")});
  return out;
}

#define FINHIL_PLOT(X) X(t_s) X(ref_fin_deg) X(fin_deg) X(err_fin_deg) X(u_c_V) X(V_over_c) X(e_over_rho) X(e_over_rho_tel)

}  // namespace

json to_json(const ScoredRun& r) {
  json j;
  j["run_id"] = r.run_id;
  j["suite"] = r.suite;
  j["scenario"] = r.scenario;
  j["controller"] = r.controller;
  if (!r.content_id.empty()) j["content_id"] = r.content_id;
  j["run_dir"] = r.run_dir.string();
  j["outcome"] = r.outcome;
  j["outcome_reason"] = r.outcome_reason;
  j["actuator"] = r.actuator;
  j["truth"] = r.truth;
  j["state_source"] = to_string(r.state_source);
  j["state_note"] = r.state_note;
  j["velocity_source"] = r.velocity_source;
  j["settle_time_s"] = num(r.settle_time_s);
  j["duration_s"] = num(r.duration_s);
  j["wall_s"] = num(r.wall_s);
  j["gear_ratio"] = num(r.gear_ratio);
  j["uses_tachometer"] = opt(r.uses_tachometer);
  j["rows"] = r.rows;
  j["expect"] = to_string(r.expect);
  j["verdict"] = to_string(r.verdict);
  j["criteria_passed"] = r.criteria_passed;
  j["met_expect"] = r.met_expect;
  j["bad_records"] = r.bad_records;
  j["reasons"] = r.reasons;
  j["notes"] = r.notes;
  j["certificate"] = certificate_json(r.certificate);
  j["certificate_result"] = r.certificate_result;
  j["stability"] = stability_json(r.stability);
  j["assumption"] = assumption2_json(r.assumption);
  j["assumptions"] = checks_json(r.assumptions);
  j["assumptions_status"] = to_string(r.assumptions_status);
  j["metrics"] = metrics_json(r.metrics);
  j["criteria"] = criteria_json(r.criteria);
  j["compare_key"] = r.compare_key;
  j["compare_title"] = r.compare_title;
  j["stop_reasons"] = r.stop_reasons;
  j["fault_resets"] = r.fault_resets;
  json p;
#define X(f) p[#f] = vec(r.plot.f);
  FINHIL_PLOT(X)
#undef X
  j["plot"] = p;
  return j;
}

ScoredRun scored_run_from_json(const json& j) {
  try {
    ScoredRun r;
    r.run_id = j.at("run_id").get<std::string>();
    r.suite = j.value("suite", "");
    r.scenario = j.value("scenario", "");
    r.controller = j.value("controller", "");
    r.content_id = j.value("content_id", "");
    r.run_dir = j.value("run_dir", "");
    r.outcome = j.value("outcome", "");
    r.outcome_reason = j.value("outcome_reason", "");
    r.actuator = j.value("actuator", "");
    r.truth = j.value("truth", false);
    r.state_source = enum_from(j.value("state_source", "measured"), {StateSource::truth, StateSource::measured}, "state_source");
    r.state_note = j.value("state_note", "");
    r.velocity_source = j.value("velocity_source", "");
    r.settle_time_s = rd(j, "settle_time_s");
    r.duration_s = rd(j, "duration_s");
    r.wall_s = rd(j, "wall_s");
    r.gear_ratio = rd(j, "gear_ratio");
    r.uses_tachometer = rdopt(j, "uses_tachometer");
    r.rows = j.value("rows", std::size_t{0});
    r.expect = enum_from(j.at("expect").get<std::string>(), {Expect::pass, Expect::fail, Expect::outside_certificate, Expect::error}, "expect");
    r.verdict = enum_from(j.at("verdict").get<std::string>(),
                          {Verdict::pass, Verdict::fail, Verdict::error, Verdict::outside_certificate}, "verdict");
    r.criteria_passed = j.value("criteria_passed", false);
    r.met_expect = j.at("met_expect").get<bool>();
    r.bad_records = j.value("bad_records", false);
    r.reasons = j.value("reasons", std::vector<std::string>{});
    r.notes = j.value("notes", std::vector<std::string>{});
    r.certificate = certificate_from(j.at("certificate"));
    r.certificate_result = j.value("certificate_result", "not_applicable");
    r.stability = stability_from(j.at("stability"));
    r.assumption = assumption2_from(j.at("assumption"));
    r.assumptions = checks_from(j.value("assumptions", json::array()));
    r.assumptions_status = enum_from(j.value("assumptions_status", "not_applicable"),
                                     {AssumptionStatus::held, AssumptionStatus::violated, AssumptionStatus::unavailable,
                                      AssumptionStatus::not_applicable}, "assumptions_status");
    r.metrics = metrics_from(j.at("metrics"));
    r.criteria = criteria_from(j.value("criteria", json::array()));
    r.compare_key = j.value("compare_key", "");
    r.compare_title = j.value("compare_title", "");
    r.stop_reasons = j.value("stop_reasons", json::array());
    r.fault_resets = j.value("fault_resets", json::array());
    if (j.contains("plot")) {
      const json& p = j["plot"];
#define X(f) r.plot.f = rdvec(p, #f);
      FINHIL_PLOT(X)
#undef X
    }
    return r;
  } catch (const json::exception& e) {
    throw RecordError(std::string("report.json: malformed run entry: ") + e.what());
  }
}

}  // namespace finhil::reports
