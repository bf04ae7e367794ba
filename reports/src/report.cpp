#include "finhil/reports/report.hpp"
#include "finhil/reports/diff.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <cmath>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "finhil/reports/atomic_file.hpp"
#include "finhil/reports/records.hpp"

namespace finhil::reports {

namespace fs = std::filesystem;
using nlohmann::json;

Formats Formats::parse(std::string_view list) {
  Formats f{false, false, false, false};
  std::string s(list);
  std::stringstream ss(s);
  std::string item;
  bool any = false;
  while (std::getline(ss, item, ',')) {
    while (!item.empty() && item.front() == ' ') item.erase(item.begin());
    while (!item.empty() && item.back() == ' ') item.pop_back();
    if (item.empty()) continue;
    any = true;
    if (item == "junit") f.junit = true;
    else if (item == "json") f.json = true;
    else if (item == "html") f.html = true;
    else if (item == "md" || item == "markdown") f.md = true;
    else if (item == "all") f = Formats{};
    else throw std::invalid_argument("unknown report format '" + item + "' (expected junit, json, html, md, all)");
  }
  if (!any) throw std::invalid_argument("empty report format list (expected junit, json, html, md, all)");
  return f;
}

SuiteReport build_report(std::vector<ScoredRun> runs) {
  SuiteReport rep;
  rep.meta = current_metadata();
  std::sort(runs.begin(), runs.end(), [](const ScoredRun& a, const ScoredRun& b) {
    return std::tie(a.suite, a.scenario, a.run_id) < std::tie(b.suite, b.scenario, b.run_id);
  });
  for (std::size_t i = 1; i < runs.size(); ++i)
    if (runs[i].suite == runs[i - 1].suite && runs[i].scenario == runs[i - 1].scenario && runs[i].run_id == runs[i - 1].run_id)
      throw std::invalid_argument("run " + runs[i].suite + "/" + runs[i].scenario + "/" + runs[i].run_id +
                                  " appears twice (" + runs[i - 1].run_dir.string() + ", " + runs[i].run_dir.string() +
                                  "); to compare the same run from two trees use `finhil report diff BASE CANDIDATE`");
  rep.runs = std::move(runs);
  Summary& s = rep.summary;
  for (const auto& r : rep.runs) {
    ++s.runs;
    switch (r.verdict) {
      case Verdict::pass: ++s.pass; break;
      case Verdict::fail: ++s.fail; break;
      case Verdict::error: ++s.error; break;
      case Verdict::outside_certificate: ++s.outside_certificate; break;
    }
    if (r.met_expect) ++s.met_expect;
    else ++s.not_met_expect;
    if (r.bad_records) ++s.bad_records;
  }
  std::map<std::string, std::vector<std::size_t>> groups;
  for (std::size_t i = 0; i < rep.runs.size(); ++i)
    if (!rep.runs[i].compare_key.empty() && !rep.runs[i].plot.t_s.empty() && rep.runs[i].verdict != Verdict::error) groups[rep.runs[i].compare_key].push_back(i);
  for (auto& [key, idx] : groups) {
    std::set<std::string> ctrls;
    for (auto i : idx) ctrls.insert(rep.runs[i].controller);
    if (idx.size() < 2 || ctrls.size() < 2) continue;
    ComparisonGroup g;
    g.key = key;
    std::set<std::string> names;
    for (auto i : idx) names.insert(rep.runs[i].compare_title.empty() ? rep.runs[i].scenario : rep.runs[i].compare_title);
    for (const auto& n : names) g.title += (g.title.empty() ? "" : " / ") + n;
    g.runs = idx;
    rep.comparisons.push_back(std::move(g));
  }
  return rep;
}

SuiteReport report_from_run_dirs(const std::vector<fs::path>& roots, const ScoreOptions& options) {
  std::vector<ScoredRun> runs;
  for (const auto& d : find_run_dirs(roots)) runs.push_back(score_run(d, options));
  SuiteReport rep = build_report(std::move(runs));
  for (const auto& r : roots) rep.sources.push_back(r.string());
  return rep;
}

// ---------------------------------------------------------------- JSON
json render_json(const SuiteReport& rep) {
  json j;
  j["format"] = "finhil-report/1";
  const Summary& s = rep.summary;
  j["summary"] = {{"runs", s.runs}, {"pass", s.pass}, {"fail", s.fail}, {"error", s.error},
                  {"outside_certificate", s.outside_certificate}, {"met_expect", s.met_expect},
                  {"not_met_expect", s.not_met_expect}, {"bad_records", s.bad_records},
                  {"all_met_expect", rep.all_met_expect()}};
  j["sources"] = rep.sources;
  j["metadata"] = to_json(rep.meta);
  j["runs"] = json::array();
  for (const auto& r : rep.runs) j["runs"].push_back(to_json(r));
  j["comparisons"] = json::array();
  for (const auto& g : rep.comparisons) {
    json ids = json::array();
    for (auto i : g.runs) ids.push_back(rep.runs[i].suite + "/" + rep.runs[i].scenario + "/" + rep.runs[i].run_id);
    j["comparisons"].push_back({{"key", g.key}, {"title", g.title}, {"runs", ids}});
  }
  return j;
}

// ---------------------------------------------------------------- JUnit
namespace {

std::string xml_escape(std::string_view s) {
  std::string o;
  o.reserve(s.size());
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default:
        if (c < 0x20 && ch != '\n' && ch != '\t' && ch != '\r') o += ' ';
        else o += ch;
    }
  }
  return o;
}

std::string f4(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "n/a" : (v > 0 ? "inf" : "-inf");
  std::ostringstream o;
  o << std::setprecision(4) << v;
  return o.str();
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string o;
  for (const auto& s : v) o += (o.empty() ? "" : sep) + s;
  return o;
}

std::string run_summary_text(const ScoredRun& r) {
  std::ostringstream o;
  o << "test " << test_id(r) << ", run " << r.run_id << "\n"
    << "verdict " << to_string(r.verdict) << ", expect " << to_string(r.expect) << (r.met_expect ? " (met)" : " (NOT met)")
    << "\ncontroller " << r.controller << ", state " << r.state_note << "\ncertificate " << to_string(r.certificate.kind)
    << (r.certificate.declared() ? " (declared, not derived)" : "") << " → " << r.certificate_result << ", margin "
    << f4(r.stability.margin) << ", entry time " << f4(r.stability.entry_time_s) << " s, fin bound "
    << f4(r.certificate.bound_fin_deg) << " deg\nrms/peak fin error " << f4(r.metrics.rms_fin_error_deg) << "/"
    << f4(r.metrics.peak_fin_error_deg) << " deg, u_rms " << f4(r.metrics.u_rms_V) << " V, saturation "
    << f4(r.metrics.saturation_fraction) << "\nassumption 2: " << to_string(r.assumption.status) << " — " << r.assumption.detail
    << "\ncertificate assumptions: " << to_string(r.assumptions_status) << "\n";
  for (const auto& a : r.assumptions)
    o << "assumption " << a.name << ": " << (a.held ? (*a.held ? "held" : "VIOLATED") : "unavailable") << " — " << a.detail << "\n";
  for (const auto& c : r.criteria)
    o << "criterion " << c.name << ": " << (c.applicable ? (c.passed ? "pass" : "FAIL") : "n/a") << " — " << c.detail
      << (std::isfinite(c.margin) ? " (margin " + f4(c.margin) + ")" : "") << "\n";
  for (const auto& n : r.notes) o << "note: " << n << "\n";
  return o.str();
}

}  // namespace

std::string render_junit(const SuiteReport& rep) {
  // timestamp (ISO 8601, UTC, no zone: the XSD's xs:dateTime without offset) and hostname of the report.
  char stamp[32] = "1970-01-01T00:00:00";
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  if (gmtime_r(&now, &utc) != nullptr) std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &utc);
  char hostbuf[256] = "localhost";
  if (gethostname(hostbuf, sizeof hostbuf - 1) != 0) std::snprintf(hostbuf, sizeof hostbuf, "localhost");
  const std::string host = hostbuf;
  std::map<std::string, std::vector<const ScoredRun*>> by_suite;
  for (const auto& r : rep.runs) by_suite[r.suite.empty() ? "finhil" : r.suite].push_back(&r);
  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  std::size_t fails = 0, errs = 0;
  double total_t = 0;
  for (const auto& r : rep.runs) {  // an ERROR that was expected (`expect: error`) is a passing testcase
    if (r.met_expect) {
    } else if (r.verdict == Verdict::error) ++errs;
    else ++fails;
    if (std::isfinite(r.wall_s)) total_t += r.wall_s;
  }
  o << "<testsuites name=\"finhil\" tests=\"" << rep.runs.size() << "\" failures=\"" << fails << "\" errors=\"" << errs
    << "\" time=\"" << total_t << "\">\n";
  for (const auto& [suite, runs] : by_suite) {
    std::size_t sf = 0, se = 0;
    double st = 0;
    for (const auto* r : runs) {
      if (r->met_expect) {
      } else if (r->verdict == Verdict::error) ++se;
      else ++sf;
      if (std::isfinite(r->wall_s)) st += r->wall_s;
    }
    o << "  <testsuite name=\"" << xml_escape(suite) << "\" tests=\"" << runs.size() << "\" failures=\"" << sf
      << "\" errors=\"" << se << "\" skipped=\"0\" time=\"" << st << "\" timestamp=\"" << stamp << "\" hostname=\""
      << xml_escape(host) << "\">\n";
    // the suite-level <properties> (the only place the XSD allows them): what made the report
    o << "    <properties>\n";
    auto meta_prop = [&](const char* n, const std::string& v) {
      o << "      <property name=\"" << n << "\" value=\"" << xml_escape(v) << "\"/>\n";
    };
    meta_prop("finhil_version", rep.meta.finhil_version);
    meta_prop("git_revision", rep.meta.git_revision);
    meta_prop("command_line", rep.meta.command_line);
    meta_prop("dds", rep.meta.dds.dump());
    meta_prop("can", join(rep.meta.can, " "));
    o << "    </properties>\n";
    for (const auto* r : runs) {
      // The testcase name is the stable test identity (scenario + sweep index), not the run_id, whose plan hash
      // changes with every threshold: CI test history survives a criterion change.
      o << "    <testcase classname=\"" << xml_escape(suite + "." + r->scenario) << "\" name=\"" << xml_escape(test_name(*r))
        << "\" time=\"" << (std::isfinite(r->wall_s) ? r->wall_s : 0.0) << "\">\n";
      // The JUnit XSD (Jenkins/xunit) allows <properties> only on <testsuite>: the run's key facts open its
      // <system-out> as "name: value" lines instead.
      std::string props;
      auto prop = [&](const char* n, const std::string& v) { props += std::string(n) + ": " + v + "\n"; };
      prop("controller", r->controller);
      if (!r->content_id.empty()) prop("content_id", r->content_id);
      prop("verdict", to_string(r->verdict));
      prop("expect", to_string(r->expect));
      prop("state_source", r->state_note);
      prop("margin", f4(r->stability.margin));
      prop("entry_time_s", f4(r->stability.entry_time_s));
      prop("assumption", to_string(r->assumption.status));
      prop("assumptions", to_string(r->assumptions_status));
      prop("certificate", std::string(to_string(r->certificate.kind)) + (r->certificate.declared() ? " (declared, not derived)" : ""));
      const std::string reason = r->reasons.empty() ? std::string("no reason recorded") : join(r->reasons, "; ");
      if (r->verdict == Verdict::error && !r->met_expect) {
        o << "      <error type=\"ERROR\" message=\"" << xml_escape(reason) << "\">" << xml_escape(run_summary_text(*r))
          << "</error>\n";
      } else if (!r->met_expect) {
        std::string msg = std::string("verdict ") + to_string(r->verdict) + ", expected " + to_string(r->expect) +
                          (r->reasons.empty() ? std::string() : ": " + reason);
        o << "      <failure type=\"" << to_string(r->verdict) << "\" message=\"" << xml_escape(msg) << "\">"
          << xml_escape(run_summary_text(*r)) << "</failure>\n";
      }
      o << "      <system-out>" << xml_escape(props + run_summary_text(*r)) << "</system-out>\n";
      o << "    </testcase>\n";
    }
    o << "  </testsuite>\n";
  }
  o << "</testsuites>\n";
  return o.str();
}

// ---------------------------------------------------------------- Markdown
namespace {

std::string md_cell(std::string v) {
  for (auto& ch : v)
    if (ch == '|' || ch == '\n') ch = ' ';
  return v;
}

// One row per certified run, one column per assumption: ✅ held, ❌ violated (with the value), – unavailable.
void markdown_assumptions(std::ostringstream& o, const SuiteReport& rep) {
  std::vector<std::string> names;
  for (const auto& r : rep.runs)
    for (const auto& a : r.assumptions)
      if (std::find(names.begin(), names.end(), a.name) == names.end()) names.push_back(a.name);
  if (names.empty()) return;
  o << "\n### Certificate assumptions (✅ held, ❌ violated, – unavailable)\n\n| run | certificate |";
  for (const auto& n : names) o << " " << n << " |";
  o << "\n|---|---|";
  for (std::size_t i = 0; i < names.size(); ++i) o << ":-:|";
  o << "\n";
  for (const auto& r : rep.runs) {
    if (r.assumptions.empty()) continue;
    o << "| " << md_cell(r.suite + "/" + r.scenario + "/" + r.run_id) << " | " << md_cell(r.certificate_result)
      << (r.certificate.declared() ? " (declared, not derived)" : "") << " |";
    for (const auto& n : names) {
      const auto it = std::find_if(r.assumptions.begin(), r.assumptions.end(), [&](const AssumptionCheck& a) { return a.name == n; });
      if (it == r.assumptions.end()) o << "  |";
      else if (!it->held) o << " – |";
      else if (*it->held) o << " ✅ |";
      else o << " ❌ " << f4(it->value) << " > " << f4(it->limit) << " |";
    }
    o << "\n";
  }
}

// Loop latency and fault resets of the runs that have them.
void markdown_actuator_timing(std::ostringstream& o, const SuiteReport& rep) {
  bool any = false;
  for (const auto& r : rep.runs) {
    const std::string l = loop_latency_text(r);
    const auto resets = fault_reset_texts(r);
    if (l.empty() && resets.empty()) continue;
    if (!any) o << "\n### Actuator loop latency and fault resets\n\n| run | loop latency | fault reset |\n|---|---|---|\n";
    any = true;
    o << "| " << md_cell(r.suite + "/" + r.scenario + "/" + r.run_id) << " | " << md_cell(l.empty() ? "–" : l) << " | "
      << md_cell(resets.empty() ? "–" : join(resets, "; ")) << " |\n";
  }
}

}  // namespace

std::string render_markdown(const SuiteReport& rep) {
  const Summary& s = rep.summary;
  std::ostringstream o;
  o << "## finhil report — " << (rep.all_met_expect() ? "all runs met their expect" : "SOME RUNS DID NOT MEET THEIR EXPECT")
    << "\n\n";
  o << "| runs | PASS | FAIL | OUTSIDE_CERTIFICATE | ERROR | met expect | not met |\n|---:|---:|---:|---:|---:|---:|---:|\n";
  o << "| " << s.runs << " | " << s.pass << " | " << s.fail << " | " << s.outside_certificate << " | " << s.error << " | "
    << s.met_expect << " | " << s.not_met_expect << " |\n\n";
  o << "| run | controller | verdict | expect | met | margin | entry s | rms fin ° | peak fin ° | state | reason |\n";
  o << "|---|---|---|---|:-:|---:|---:|---:|---:|---|---|\n";
  auto cell = [](std::string v) {
    for (auto& ch : v)
      if (ch == '|' || ch == '\n') ch = ' ';
    return v;
  };
  for (const auto& r : rep.runs) {
    o << "| " << cell(r.suite + "/" + r.scenario + "/" + r.run_id) << " | " << cell(r.controller) << " | **"
      << to_string(r.verdict) << "** | " << to_string(r.expect) << " | " << (r.met_expect ? "✅" : "❌") << " | "
      << f4(r.stability.margin) << " | " << f4(r.stability.entry_time_s) << " | " << f4(r.metrics.rms_fin_error_deg)
      << " | " << f4(r.metrics.peak_fin_error_deg) << " | " << cell(r.state_note) << " | "
      << cell(r.reasons.empty() ? "" : join(r.reasons, "; ")) << " |\n";
  }
  markdown_assumptions(o, rep);
  markdown_actuator_timing(o, rep);
  bool measured = std::any_of(rep.runs.begin(), rep.runs.end(), [](const ScoredRun& r) { return r.state_source == StateSource::measured && r.rows > 0; });
  if (measured)
    o << "\nRuns marked *measured, not true state* were scored from sensor data (no ground truth); their assumption check is unavailable.\n";
  return o.str();
}

// ---------------------------------------------------------------- writing
std::vector<fs::path> write_reports(const SuiteReport& rep, const fs::path& out, Formats f, const std::string& junit_name) {
  std::vector<fs::path> written;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw std::runtime_error(out.string() + ": cannot create output directory: " + ec.message());
  if (f.json) {
    write_file_atomic(out / kJsonFile, render_json(rep).dump(1) + "\n");
    written.push_back(out / kJsonFile);
  }
  if (f.junit) {
    write_file_atomic(out / junit_name, render_junit(rep));
    written.push_back(out / junit_name);
  }
  if (f.html) {
    write_file_atomic(out / kHtmlFile, render_html(rep));
    written.push_back(out / kHtmlFile);
  }
  if (f.md) {
    write_file_atomic(out / kMarkdownFile, render_markdown(rep));
    written.push_back(out / kMarkdownFile);
  }
  return written;
}

int exit_code(const SuiteReport& rep) {
  if (rep.summary.runs == 0 || rep.summary.bad_records > 0) return 2;
  return rep.all_met_expect() ? 0 : 1;
}

}  // namespace finhil::reports
