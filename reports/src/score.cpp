// score_run: the orchestration of the scoring stages (score_internal.hpp) and the shared helpers.
#include "finhil/reports/score.hpp"

#include <iomanip>
#include <sstream>

#include "score_internal.hpp"

namespace finhil::reports {

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::pass: return "PASS";
    case Verdict::fail: return "FAIL";
    case Verdict::error: return "ERROR";
    case Verdict::outside_certificate: return "OUTSIDE_CERTIFICATE";
  }
  return "ERROR";
}
const char* to_string(Expect e) {
  switch (e) {
    case Expect::pass: return "pass";
    case Expect::fail: return "fail";
    case Expect::outside_certificate: return "outside_certificate";
    case Expect::error: return "error";
  }
  return "pass";
}
const char* to_string(StateSource s) { return s == StateSource::truth ? "truth" : "measured"; }
const char* to_string(AssumptionStatus s) {
  switch (s) {
    case AssumptionStatus::held: return "held";
    case AssumptionStatus::violated: return "violated";
    case AssumptionStatus::unavailable: return "unavailable";
    case AssumptionStatus::not_applicable: return "not_applicable";
  }
  return "unavailable";
}

namespace detail {

double get_num(const json& j, const char* key, const std::string& file, const std::string& path) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return kNaN;
  const json& v = j.at(key);
  if (v.is_number()) return v.get<double>();
  throw RecordError(file + ": key '" + path + key + "': expected a number, got " + v.dump());
}

std::string get_str(const json& j, const char* key, const std::string& file, const std::string& path) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return {};
  const json& v = j.at(key);
  if (v.is_string()) return v.get<std::string>();
  throw RecordError(file + ": key '" + path + key + "': expected a string, got " + v.dump());
}

std::optional<bool> get_bool(const json& j, const char* key, const std::string& file, const std::string& path) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return std::nullopt;
  const json& v = j.at(key);
  if (v.is_boolean()) return v.get<bool>();
  throw RecordError(file + ": key '" + path + key + "': expected true|false, got " + v.dump());
}

bool get_mat2(const json& j, const char* key, const std::string& file, double out[2][2], const std::string& path) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return false;
  const json& m = j.at(key);
  auto bad = [&] { return RecordError(file + ": key '" + path + key + "': expected a 2x2 matrix, got " + m.dump()); };
  if (!m.is_array()) throw bad();
  if (m.size() == 4) {
    for (std::size_t i = 0; i < 4; ++i) {
      if (!m[i].is_number()) throw bad();
      out[i / 2][i % 2] = m[i].get<double>();
    }
    return true;
  }
  if (m.size() != 2) throw bad();
  for (std::size_t r = 0; r < 2; ++r) {
    if (!m[r].is_array() || m[r].size() != 2) throw bad();
    for (std::size_t c = 0; c < 2; ++c) {
      if (!m[r][c].is_number()) throw bad();
      out[r][c] = m[r][c].get<double>();
    }
  }
  return true;
}

std::string fmt(double v, int prec) {
  if (!finite(v)) return std::isnan(v) ? "n/a" : (v > 0 ? "inf" : "-inf");
  std::ostringstream o;
  o << std::setprecision(prec) << v;
  return o.str();
}

}  // namespace detail

// The stages in order; each records its problems in r.reasons (bad_records for malformed records) and the
// later stages skip what an earlier one could not provide.
ScoredRun score_run(const std::filesystem::path& run_dir, const ScoreOptions& opt) {
  ScoredRun r;
  detail::Scoring s;
  detail::load_records(run_dir, r, s);       // the files, run.json, plan.json, status.json
  detail::read_design(r, s);                 // design.json: the certificate, gear ratio, rho, tachometer
  detail::read_time_series(r, s, opt);       // x~ (true or measured), fin-angle error
  if (s.series_ok) {
    detail::score_containment(r, s);         // V/c, margin, entry time
    detail::check_assumptions(r, s);         // the certificate's assumptions on this run
    detail::compute_metrics(r, s);
    detail::compute_plot(r, s, opt);
  }
  detail::evaluate_criteria(r, s);
  detail::decide_verdict(r, s);
  return r;
}

}  // namespace finhil::reports
