// Baseline comparison of two reports: match runs by test identity, verdict changes first, metric deltas
// against per-metric tolerances (diff.hpp).
#include "finhil/reports/diff.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "finhil/reports/records.hpp"

namespace finhil::reports {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// run_id = "<scenario>-NNN-<8 hex>" → "NNN"; otherwise empty.
std::string sweep_index(const ScoredRun& r) {
  static const std::regex re("^(.*)-([0-9]{3,})-([0-9a-f]{8})$");
  std::smatch m;
  if (std::regex_match(r.run_id, m, re) && m[1].str() == r.scenario) return m[2].str();
  return {};
}

bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

/// Numeric metrics of a run, by name: the metrics block, the certificate margin and entry time, the
/// certified bound.
std::map<std::string, double> metric_values(const ScoredRun& r) {
  std::map<std::string, double> out;
  const json j = to_json(r);
  if (j.contains("metrics") && j["metrics"].is_object())
    for (const auto& [k, v] : j["metrics"].items())
      if (v.is_number()) out[k] = v.get<double>();
  if (std::isfinite(r.stability.margin)) out["margin"] = r.stability.margin;
  if (std::isfinite(r.stability.entry_time_s)) out["entry_time_s"] = r.stability.entry_time_s;
  if (std::isfinite(r.certificate.bound_fin_deg)) out["certified_bound_fin_deg"] = r.certificate.bound_fin_deg;
  return out;
}

bool higher_is_better(const std::string& name) { return name == "margin"; }

int rank(Verdict v) {
  switch (v) {
    case Verdict::pass: return 0;
    case Verdict::outside_certificate: return 1;
    case Verdict::fail: return 2;
    case Verdict::error: return 3;
  }
  return 3;
}

std::string fmt(const std::optional<double>& v) {
  if (!v) return "—";
  std::ostringstream o;
  o << std::setprecision(6) << *v;
  return o.str();
}

std::string fmt_delta(double d) {
  std::ostringstream o;
  o << std::showpos << std::setprecision(4) << d;
  return o.str();
}

std::string tol_text(const Tolerance& t) {
  if (t.informational) return "info";
  std::ostringstream o;
  o << std::setprecision(4) << t.abs;
  if (t.rel > 0.0) o << " + " << t.rel * 100.0 << " %";
  return o.str();
}

double number_or_throw(const std::string& text, const std::string& what) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v) || v < 0.0)
    throw std::invalid_argument(what + ": got '" + text + "', expected a number >= 0");
  return v;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

std::string test_id(const ScoredRun& r) {
  const std::string idx = sweep_index(r);
  return (r.suite.empty() ? std::string("finhil") : r.suite) + "/" + r.scenario + "/" + (idx.empty() ? r.run_id : idx);
}

std::string test_name(const ScoredRun& r) {
  const std::string idx = sweep_index(r);
  return idx.empty() ? r.run_id : r.scenario + "-" + idx;
}

const char* to_string(RunChange c) noexcept {
  switch (c) {
    case RunChange::same: return "same";
    case RunChange::verdict_worse: return "worse";
    case RunChange::verdict_better: return "better";
    case RunChange::verdict_changed: return "changed";
    case RunChange::only_base: return "missing in candidate";
    case RunChange::only_candidate: return "new in candidate";
  }
  return "same";
}

Tolerance default_tolerance(const std::string& m) {
  if (contains(m, "compute_ns") || contains(m, "lateness") || m == "wall_s" || contains(m, "bus_load"))
    return {0.0, 0.0, true};
  if (m == "margin") return {0.01, 0.0, false};
  if (m == "entry_time_s") return {0.005, 0.0, false};
  if (contains(m, "errors") || contains(m, "misses") || contains(m, "trips")) return {0.0, 0.0, false};
  if (contains(m, "_deg") || contains(m, "speed_error")) return {1e-4, 0.02, false};
  if (contains(m, "_V") || m == "saturation_fraction") return {1e-3, 0.02, false};
  return {1e-9, 0.02, false};
}

void parse_tolerance(const std::string& spec, DiffOptions& into) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::invalid_argument("--tol: got '" + spec + "', expected NAME=ABS, NAME=REL%, NAME=ABS,REL% or NAME=info");
  const std::string name = spec.substr(0, eq), val = spec.substr(eq + 1);
  Tolerance t;
  if (val == "info") {
    t.informational = true;
  } else {
    std::stringstream parts(val);
    std::string p;
    bool any = false;
    while (std::getline(parts, p, ',')) {
      p = trim(p);
      if (!p.empty() && p.back() == '%') t.rel = number_or_throw(p.substr(0, p.size() - 1), "--tol " + name) / 100.0;
      else t.abs = number_or_throw(p, "--tol " + name);
      any = true;
    }
    if (!any) throw std::invalid_argument("--tol " + name + ": empty tolerance");
  }
  into.tolerances[name] = t;
}

void load_tolerances(const fs::path& file, DiffOptions& into) {
  std::ifstream in(file);
  if (!in) throw std::invalid_argument(file.string() + ": cannot open the tolerance file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') {  // JSON
    json j;
    try {
      j = json::parse(text);
    } catch (const json::parse_error& e) {
      throw std::invalid_argument(file.string() + ": " + e.what());
    }
    for (const auto& [k, v] : j.items()) {
      Tolerance t;
      if (v.is_string() && v.get<std::string>() == "info") t.informational = true;
      else if (v.is_object()) {
        for (const auto& [f, x] : v.items()) {
          if ((f != "abs" && f != "rel") || !x.is_number() || x.get<double>() < 0.0)
            throw std::invalid_argument(file.string() + ": " + k + "." + f + ": expected abs or rel, a number >= 0");
          (f == "abs" ? t.abs : t.rel) = x.get<double>();
        }
      } else {
        throw std::invalid_argument(file.string() + ": " + k + ": expected {abs: x, rel: y} or \"info\"");
      }
      into.tolerances[k] = t;
    }
    return;
  }
  // Flat YAML: "metric: {abs: x, rel: y}", "metric: info", comments with '#'.
  std::istringstream lines(text);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    line = trim(line);
    if (line.empty()) continue;
    const std::string where = file.string() + ":" + std::to_string(n);
    const auto colon = line.find(':');
    if (colon == std::string::npos) throw std::invalid_argument(where + ": expected 'metric: {abs: x, rel: y}'");
    const std::string name = trim(line.substr(0, colon));
    std::string val = trim(line.substr(colon + 1));
    Tolerance t;
    if (val == "info") {
      t.informational = true;
    } else {
      if (val.size() < 2 || val.front() != '{' || val.back() != '}')
        throw std::invalid_argument(where + ": " + name + ": got '" + val + "', expected {abs: x, rel: y} or info");
      std::stringstream fields(val.substr(1, val.size() - 2));
      std::string f;
      while (std::getline(fields, f, ',')) {
        const auto c2 = f.find(':');
        const std::string key = trim(f.substr(0, c2));
        if (c2 == std::string::npos || (key != "abs" && key != "rel"))
          throw std::invalid_argument(where + ": " + name + ": got '" + trim(f) + "', expected abs: x or rel: y");
        (key == "abs" ? t.abs : t.rel) = number_or_throw(trim(f.substr(c2 + 1)), where + ": " + name + "." + key);
      }
    }
    into.tolerances[name] = t;
  }
}

ReportDiff diff_reports(const SuiteReport& base, const SuiteReport& cand, const DiffOptions& opt) {
  std::map<std::string, const ScoredRun*> b, c;
  for (const auto& r : base.runs) b.emplace(test_id(r), &r);
  for (const auto& r : cand.runs) c.emplace(test_id(r), &r);
  std::set<std::string> ids;
  for (const auto& [k, _] : b) ids.insert(k);
  for (const auto& [k, _] : c) ids.insert(k);
  ReportDiff out;
  for (const std::string& id : ids) {
    RunDiff d;
    d.test_id = id;
    const auto ib = b.find(id), ic = c.find(id);
    const ScoredRun* rb = ib == b.end() ? nullptr : ib->second;
    const ScoredRun* rc = ic == c.end() ? nullptr : ic->second;
    if (rb) {
      d.base_run_id = rb->run_id;
      d.base_verdict = rb->verdict;
      d.base_met = rb->met_expect;
      d.controller = rb->controller;
    }
    if (rc) {
      d.candidate_run_id = rc->run_id;
      d.candidate_verdict = rc->verdict;
      d.candidate_met = rc->met_expect;
      d.controller = rc->controller;
    }
    if (!rc) {
      d.change = RunChange::only_base;
      ++out.only_base;
    } else if (!rb) {
      d.change = RunChange::only_candidate;
      ++out.only_candidate;
    } else {
      ++out.matched;
      if (d.base_met && !d.candidate_met) d.change = RunChange::verdict_worse;
      else if (!d.base_met && d.candidate_met) d.change = RunChange::verdict_better;
      else if (rb->verdict != rc->verdict)
        d.change = (!d.base_met && rank(rc->verdict) > rank(rb->verdict)) ? RunChange::verdict_worse
                                                                          : RunChange::verdict_changed;
      if (d.change == RunChange::verdict_worse) ++out.verdict_worse;
      if (d.change == RunChange::verdict_better) ++out.verdict_better;
      if (d.change == RunChange::verdict_changed) ++out.verdict_changed;
    }
    const auto mb = rb ? metric_values(*rb) : std::map<std::string, double>{};
    const auto mc = rc ? metric_values(*rc) : std::map<std::string, double>{};
    std::set<std::string> names;
    for (const auto& [k, _] : mb) names.insert(k);
    for (const auto& [k, _] : mc) names.insert(k);
    for (const std::string& n : names) {
      MetricDelta m;
      m.name = n;
      if (auto it = mb.find(n); it != mb.end()) m.base = it->second;
      if (auto it = mc.find(n); it != mc.end()) m.candidate = it->second;
      m.higher_is_better = higher_is_better(n);
      const auto t = opt.tolerances.find(n);
      m.tolerance = t != opt.tolerances.end() ? t->second : default_tolerance(n);
      if (m.base && m.candidate) {
        m.delta = *m.candidate - *m.base;
        const double worse = m.higher_is_better ? -m.delta : m.delta;
        const double allowed = m.tolerance.abs + m.tolerance.rel * std::abs(*m.base);
        m.regressed = !m.tolerance.informational && worse > allowed;
        m.improved = -worse > allowed;
      }
      if (m.regressed) ++d.regressions;
      d.metrics.push_back(m);
    }
    out.metric_regressions += d.regressions;
    out.runs.push_back(std::move(d));
  }
  // Verdict changes first (worse, missing, better, changed), then regressions, then the rest by identity.
  auto order = [](const RunDiff& d) {
    switch (d.change) {
      case RunChange::verdict_worse: return 0;
      case RunChange::only_base: return 1;
      case RunChange::verdict_better: return 2;
      case RunChange::verdict_changed: return 3;
      case RunChange::only_candidate: return 4;
      case RunChange::same: return d.regressions > 0 ? 5 : 6;
    }
    return 6;
  };
  std::stable_sort(out.runs.begin(), out.runs.end(),
                   [&](const RunDiff& x, const RunDiff& y) { return order(x) < order(y); });
  return out;
}

SuiteReport load_report_any(const fs::path& p) {
  if (fs::is_regular_file(p)) {
    if (p.filename() != kJsonFile)
      throw std::invalid_argument(p.string() + ": expected a report.json, a directory holding one, or a records tree");
    return merge_reports({p.parent_path()});
  }
  if (!fs::is_directory(p)) throw std::invalid_argument(p.string() + ": no such file or directory");
  if (fs::exists(p / kJsonFile)) return merge_reports({p});
  return report_from_run_dirs({p});
}

std::string render_diff_markdown(const ReportDiff& d) {
  std::ostringstream o;
  o << "# Baseline diff\n\n"
    << d.matched << " matched runs: " << d.verdict_worse << " worse, " << d.verdict_better << " better, "
    << d.verdict_changed << " changed verdicts; " << d.metric_regressions << " metric regressions; "
    << d.only_base << " missing in candidate, " << d.only_candidate << " new. **"
    << (d.worse() ? "WORSE" : "not worse") << "**\n\n";
  o << "| test | change | base | candidate | regressions |\n|---|---|---|---|---|\n";
  for (const RunDiff& r : d.runs) {
    if (r.change == RunChange::same && r.regressions == 0) continue;
    o << "| " << r.test_id << " | " << to_string(r.change) << " | "
      << (r.base_verdict ? std::string(to_string(*r.base_verdict)) + (r.base_met ? "" : " (not met)") : "—") << " | "
      << (r.candidate_verdict ? std::string(to_string(*r.candidate_verdict)) + (r.candidate_met ? "" : " (not met)")
                              : "—")
      << " | " << r.regressions << " |\n";
  }
  o << "\n## Metrics\n\n| test | metric | base | candidate | delta | tolerance | |\n|---|---|---|---|---|---|---|\n";
  for (const RunDiff& r : d.runs)
    for (const MetricDelta& m : r.metrics) {
      if (!m.base || !m.candidate) continue;
      if (m.delta == 0.0 && !m.regressed) continue;
      o << "| " << r.test_id << " | " << m.name << " | " << fmt(m.base) << " | " << fmt(m.candidate) << " | "
        << fmt_delta(m.delta) << " | " << tol_text(m.tolerance) << " | "
        << (m.regressed ? "**regressed**" : m.improved ? "improved" : "") << " |\n";
    }
  return o.str();
}

json render_diff_json(const ReportDiff& d) {
  json runs = json::array();
  for (const RunDiff& r : d.runs) {
    json ms = json::array();
    for (const MetricDelta& m : r.metrics)
      ms.push_back({{"name", m.name},
                    {"base", m.base ? json(*m.base) : json(nullptr)},
                    {"candidate", m.candidate ? json(*m.candidate) : json(nullptr)},
                    {"delta", m.delta},
                    {"higher_is_better", m.higher_is_better},
                    {"tolerance", {{"abs", m.tolerance.abs}, {"rel", m.tolerance.rel},
                                   {"informational", m.tolerance.informational}}},
                    {"regressed", m.regressed},
                    {"improved", m.improved}});
    runs.push_back({{"test_id", r.test_id},
                    {"change", to_string(r.change)},
                    {"controller", r.controller},
                    {"base", {{"run_id", r.base_run_id},
                              {"verdict", r.base_verdict ? json(to_string(*r.base_verdict)) : json(nullptr)},
                              {"met_expect", r.base_met}}},
                    {"candidate", {{"run_id", r.candidate_run_id},
                                   {"verdict", r.candidate_verdict ? json(to_string(*r.candidate_verdict)) : json(nullptr)},
                                   {"met_expect", r.candidate_met}}},
                    {"regressions", r.regressions},
                    {"metrics", ms}});
  }
  return {{"format", "finhil-diff/1"},
          {"summary", {{"matched", d.matched}, {"verdict_worse", d.verdict_worse}, {"verdict_better", d.verdict_better},
                       {"verdict_changed", d.verdict_changed}, {"metric_regressions", d.metric_regressions},
                       {"only_base", d.only_base}, {"only_candidate", d.only_candidate}, {"worse", d.worse()}}},
          {"runs", runs}};
}

std::string render_diff_html_section(const ReportDiff& d) {
  auto esc = [](const std::string& s) {
    std::string o;
    for (char ch : s) {
      switch (ch) {
        case '&': o += "&amp;"; break;
        case '<': o += "&lt;"; break;
        case '>': o += "&gt;"; break;
        case '"': o += "&quot;"; break;
        default: o += ch;
      }
    }
    return o;
  };
  std::ostringstream o;
  o << "<section id=\"baseline-diff\"><h2>Baseline comparison</h2>\n<p>" << d.matched << " matched runs: "
    << d.verdict_worse << " worse, " << d.verdict_better << " better, " << d.verdict_changed << " changed verdicts; "
    << d.metric_regressions << " metric regressions; " << d.only_base << " missing in candidate, " << d.only_candidate
    << " new. <b>" << (d.worse() ? "WORSE" : "not worse") << "</b></p>\n";
  o << "<table><tr><th>test</th><th>change</th><th>base</th><th>candidate</th><th>regressed metrics</th></tr>\n";
  for (const RunDiff& r : d.runs) {
    if (r.change == RunChange::same && r.regressions == 0) continue;
    std::string reg;
    for (const MetricDelta& m : r.metrics)
      if (m.regressed) reg += (reg.empty() ? "" : ", ") + m.name + " " + fmt(m.base) + " → " + fmt(m.candidate);
    o << "<tr><td>" << esc(r.test_id) << "</td><td>" << esc(to_string(r.change)) << "</td><td>"
      << (r.base_verdict ? to_string(*r.base_verdict) : "—") << "</td><td>"
      << (r.candidate_verdict ? to_string(*r.candidate_verdict) : "—") << "</td><td>" << esc(reg) << "</td></tr>\n";
  }
  o << "</table></section>\n";
  return o.str();
}

}  // namespace finhil::reports
