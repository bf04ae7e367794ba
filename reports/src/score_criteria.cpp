// Scoring stage 5: the scenario's pass criteria (docs/reports.md §Pass criteria), the verdict and the expect.
#include <algorithm>
#include <functional>

#include "score_internal.hpp"

namespace finhil::reports {

using nlohmann::json;

namespace {

struct CriterionDef {
  const char* name;
  const char* metric;
  const char* unit;
  bool is_min;
  std::function<double(const ScoredRun&)> value;
};

double certified_bound(const ScoredRun& r) {
  return r.certificate.kind == CertificateKind::kSampledEllipsoid ? r.certificate.bound_fin_deg : kNaN;
}

const std::vector<CriterionDef>& criterion_defs() {
  static const std::vector<CriterionDef> defs = {
      {"margin_min", "margin", "1", true, [](const ScoredRun& r) { return r.stability.margin; }},
      {"entry_time_s_max", "entry_time_s", "s", false, [](const ScoredRun& r) { return r.stability.entry_time_s; }},
      // bool: true ⇒ the error enters the certified set and stays for every t ≥ T_settle; false ⇒ it must not.
      {"entered_certificate", "entered_certificate", "bool", false, [](const ScoredRun& r) {
         return r.stability.applicable && r.stability.samples_after_settle > 0 ? (r.stability.stays_after_settle ? 1.0 : 0.0) : kNaN;
       }},
      // A requirement on the design: the fin-angle bound its certificate proves (no certificate: fails).
      {"certified_bound_deg_max", "certified_bound_fin_deg", "deg", false, certified_bound},
      {"rms_fin_error_deg_max", "rms_fin_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.rms_fin_error_deg; }},
      {"peak_fin_error_deg_max", "peak_fin_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.peak_fin_error_deg; }},
      {"rms_motor_error_deg_max", "rms_motor_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.rms_motor_error_deg; }},
      {"peak_motor_error_deg_max", "peak_motor_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.peak_motor_error_deg; }},
      {"u_rms_V_max", "u_rms_V", "V", false, [](const ScoredRun& r) { return r.metrics.u_rms_V; }},
      {"u_peak_V_max", "u_peak_V", "V", false, [](const ScoredRun& r) { return r.metrics.u_peak_V; }},
      {"saturation_fraction_max", "saturation_fraction", "1", false, [](const ScoredRun& r) { return r.metrics.saturation_fraction; }},
      {"deadline_misses_max", "deadline_misses", "count", false, [](const ScoredRun& r) { return r.metrics.deadline_misses; }},
      {"lateness_p99_us_max", "lateness_p99_us", "us", false, [](const ScoredRun& r) { return r.metrics.lateness_p99_us; }},
      {"lateness_max_us_max", "lateness_max_us", "us", false, [](const ScoredRun& r) { return r.metrics.lateness_max_us; }},
      {"can_errors_max", "can_errors", "count", false, [](const ScoredRun& r) { return r.metrics.can_errors; }},
      {"e2e_errors_max", "e2e_errors", "count", false, [](const ScoredRun& r) { return r.metrics.e2e_errors; }},
      {"e2e_timeouts_max", "e2e_timeouts", "count", false, [](const ScoredRun& r) { return r.metrics.e2e_timeouts; }},
      {"watchdog_trips_max", "watchdog_trips", "count", false, [](const ScoredRun& r) { return r.metrics.watchdog_trips; }},
      {"bus_load_percent_max", "bus_load_percent", "%", false, [](const ScoredRun& r) { return r.metrics.bus_load_percent; }},
      // The run's 99th percentile (its max is reported too); implicit at one control period when the actuator echoes.
      {"loop_latency_ms_max", "loop_latency_p99_ms", "ms", false, [](const ScoredRun& r) { return r.metrics.loop_latency_p99_ms; }},
      {"observer_rms_error_deg_max", "observer_rms_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.observer_rms_error_deg; }},
      {"observer_peak_error_deg_max", "observer_peak_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.observer_peak_error_deg; }},
  };
  return defs;
}

using detail::finite;
using detail::fmt;

// Where the error left E after T_settle (the FAIL reason of a run that kept every assumption).
std::string exit_text(const Stability& s) {
  if (finite(s.first_exit_t_s))
    return "; left the certified set E after T_settle: first at t = " + fmt(s.first_exit_t_s, 6) + " s with V/c = " +
           fmt(s.first_exit_V_over_c) + ", max V/c = " + fmt(s.V_over_c_max) + " at t = " + fmt(s.t_V_over_c_max, 6) + " s";
  return finite(s.V_over_c_max) ? "; stayed in E (max V/c = " + fmt(s.V_over_c_max) + " at t = " + fmt(s.t_V_over_c_max, 6) + " s)" : "";
}

void validate_criteria(const json& criteria, const std::string& fp) {
  const auto& defs = criterion_defs();
  for (auto it = criteria.begin(); it != criteria.end(); ++it) {
    const bool known = std::any_of(defs.begin(), defs.end(), [&](const CriterionDef& d) { return it.key() == d.name; });
    if (!known) {
      std::string list;
      for (const auto& d : defs) list += (list.empty() ? "" : ", ") + std::string(d.name);
      throw RecordError(fp + ": key 'criteria." + it.key() + "': unknown criterion (supported: " + list + ")");
    }
    if (it.key() == "entered_certificate") {
      if (!it.value().is_null() && !it.value().is_boolean())
        throw RecordError(fp + ": key 'criteria.entered_certificate': expected true|false or null, got " + it.value().dump());
    } else if (!it.value().is_null() && !it.value().is_number()) {
      throw RecordError(fp + ": key 'criteria." + it.key() + "': expected a number or null, got " + it.value().dump());
    }
  }
}

void judge_bool(CriterionResult& c, const ScoredRun& r) {
  const bool want = c.limit != 0.0;
  if (!r.stability.applicable) {
    c.applicable = false;
    c.passed = true;
    c.detail = "not applicable: the controller has no certificate";
    return;
  }
  if (!finite(c.value)) {
    c.passed = false;
    c.detail = "no sample with available x~ after the settle time: never counted as passed";
    return;
  }
  const bool got = c.value != 0.0;
  c.passed = got == want;
  c.margin = want ? r.stability.margin : -r.stability.margin;  // > 0 when the criterion holds
  c.margin_normalized = c.margin;
  c.detail = std::string(got ? "entered the certified set (entry t = " + fmt(r.stability.entry_time_s) + " s) and stayed for t >= T_settle"
                             : "not inside the certified set for all t >= T_settle (sup sqrt(V/c) = " + fmt(r.stability.sup_ratio) + ")") +
             (want ? ", required: entered and stays" : ", required: must NOT stay") + (c.passed ? ": holds" : ": violated") +
             (got ? "" : exit_text(r.stability));
}

void judge_number(CriterionResult& c, const ScoredRun& r) {
  const bool cert = r.stability.applicable;
  if (c.name == "certified_bound_deg_max" && r.certificate.kind != CertificateKind::kSampledEllipsoid) {
    c.passed = false;
    c.detail = "no certificate proves a bound (certificate kind " + std::string(to_string(r.certificate.kind)) + ")";
  } else if ((c.name == "margin_min" || c.name == "entry_time_s_max") && !cert) {
    c.applicable = false;
    c.passed = true;
    c.detail = c.name == "margin_min" ? "not applicable: the controller has no certificate (scored by the other criteria only)"
                                      : "not applicable: the controller has no certificate";
  } else if (!finite(c.value)) {
    c.passed = false;
    c.detail = c.name == "entry_time_s_max" && cert ? "the error never entered the certified set for good"
                                                    : "metric " + c.metric + " unavailable for this run: never counted as passed";
  } else {
    c.margin = c.is_min ? c.value - c.limit : c.limit - c.value;
    c.margin_normalized = c.limit != 0.0 ? c.margin / std::fabs(c.limit) : c.margin;
    c.passed = c.name == "margin_min" ? c.value > c.limit : (c.is_min ? c.value >= c.limit : c.value <= c.limit);
    c.detail = c.metric + " = " + fmt(c.value) + " " + c.unit + (c.is_min ? (c.name == "margin_min" ? " > " : " >= ") : " <= ") +
               fmt(c.limit) + (c.passed ? " holds" : " violated");
    if (c.name == "margin_min") c.detail += exit_text(r.stability);
    if (c.name == "certified_bound_deg_max" && r.certificate.declared()) c.detail += " (declared, not derived)";
  }
}

}  // namespace

const std::vector<std::string>& supported_criteria() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& d : criterion_defs()) v.emplace_back(d.name);
    return v;
  }();
  return names;
}

namespace detail {

void evaluate_criteria(ScoredRun& r, Scoring& s) {
  if (!s.series_ok || !s.has_plan) return;
  try {
    validate_criteria(s.criteria, s.f_plan);
    for (const auto& d : criterion_defs()) {
      const bool given = s.criteria.contains(d.name);
      const bool latency = std::string(d.name) == "loop_latency_ms_max";
      const bool implicit = !given && ((std::string(d.name) == "margin_min" && r.stability.applicable) ||
                                       (latency && finite(r.metrics.loop_latency_p99_ms) && finite(s.control_period_s)));
      if (!given && !implicit) continue;
      if (given && s.criteria[d.name].is_null()) continue;  // explicitly disabled
      CriterionResult c;
      c.name = d.name;
      c.metric = d.metric;
      c.unit = d.unit;
      c.is_min = d.is_min;
      c.implicit = implicit;
      const bool is_bool = c.name == "entered_certificate";
      c.limit = implicit ? (latency ? s.control_period_s * 1e3 : 0.0) : (is_bool ? (s.criteria[d.name].get<bool>() ? 1.0 : 0.0) : s.criteria[d.name].get<double>());
      c.value = d.value(r);
      if (is_bool) judge_bool(c, r);
      else judge_number(c, r);
      r.criteria.push_back(std::move(c));
    }
  } catch (const RecordError& e) {
    s.bad(r, e.what());
  }
}

namespace {

std::string violated_assumptions(const ScoredRun& r) {
  std::string o;
  for (const auto& a : r.assumptions)
    if (a.held == false) o += (o.empty() ? "" : "; ") + a.name + " (" + a.detail + ")";
  return o;
}

bool expect_met(Expect e, Verdict v, bool criteria_passed) {
  switch (e) {
    case Expect::pass: return v == Verdict::pass;
    case Expect::fail: return v == Verdict::fail || (v == Verdict::outside_certificate && !criteria_passed);
    case Expect::outside_certificate: return v == Verdict::outside_certificate;
    case Expect::error: return v == Verdict::error;
  }
  return false;
}

}  // namespace

void decide_verdict(ScoredRun& r, const Scoring& s) {
  r.criteria_passed = std::all_of(r.criteria.begin(), r.criteria.end(), [](const CriterionResult& c) { return c.passed; });
  const Stability& st = r.stability;
  if (s.incomplete || r.bad_records || !s.series_ok) {
    r.verdict = Verdict::error;
    r.criteria_passed = false;
    r.certificate_result = st.applicable ? "unavailable" : "not_applicable";
  } else {
    std::vector<std::string> why;
    for (const auto& c : r.criteria)
      if (!c.passed) why.push_back(c.name + ": " + c.detail);
    // An actuator that applies commands later than the loop latency bound is outside its contract: a FAIL of
    // the actuator, even when that delay also broke an assumption of the controller's certificate.
    const bool late_actuator = std::any_of(r.criteria.begin(), r.criteria.end(), [](const CriterionResult& c) {
      return c.name == "loop_latency_ms_max" && !c.passed;
    });
    if (st.applicable && r.assumptions_status == AssumptionStatus::violated && !late_actuator) {
      // Outside the certificate's scope: neither a certificate PASS nor a FAIL.
      r.verdict = Verdict::outside_certificate;
      r.certificate_result = "outside_assumptions";
      r.reasons.push_back("outside certificate (assumption violated, not a controller failure): " + violated_assumptions(r));
      for (auto& w : why) r.reasons.push_back("criteria (" + w + ")");
    } else {
      if (st.applicable)
        r.certificate_result = st.samples_after_settle == 0 ? "unavailable" : (st.stays_after_settle ? "contained" : "left_set");
      if (st.applicable && st.entry_claim_held == false)
        why.push_back("certificate entry time: the error is outside E after the certificate's entry_time_s = " +
                      fmt(r.certificate.entry_time_s) + " s (entry at " + fmt(st.entry_time_s) + " s)");
      r.verdict = why.empty() ? Verdict::pass : Verdict::fail;
      for (auto& w : why) r.reasons.push_back(w);
      if (late_actuator && st.applicable && r.assumptions_status == AssumptionStatus::violated) {
        r.certificate_result = "outside_assumptions";
        r.notes.push_back("certificate assumptions violated too: " + violated_assumptions(r));
      }
    }
    if (r.verdict == Verdict::fail && r.assumptions_status == AssumptionStatus::unavailable && st.applicable)
      r.notes.push_back("some certificate assumptions could not be checked on these records (listed as unavailable)");
  }
  r.met_expect = expect_met(r.expect, r.verdict, r.criteria_passed);
}

}  // namespace detail

}  // namespace finhil::reports
