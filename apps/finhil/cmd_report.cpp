// `finhil report RUN_DIR… [--out DIR] [--format junit,json,html,md]` — regenerate reports from run records alone.
// `finhil report merge SHARD_DIR… --out DIR [--format …]` — combine shard results into one report (checked against
// the shards' plan: every missing and duplicated run named, exit 2).
// `finhil report diff BASE CANDIDATE [--tol NAME=ABS[,REL%]] [--tolerances FILE] [--out DIR]` — baseline comparison.
// Exit: 0 every run met its expect, 1 some did not, 2 bad input (no runs, malformed records, bad options).
// diff: 0 nothing worse, 1 a verdict worsened, a metric regressed beyond its tolerance or a base run is missing.
#include <iomanip>
#include <iostream>
#include <memory>

#include "finhil/reports/atomic_file.hpp"
#include "finhil/reports/diff.hpp"
#include "finhil/reports/records.hpp"
#include "finhil/reports/report.hpp"
#include "subcommand.hpp"

namespace {

namespace fs = std::filesystem;
namespace rp = finhil::reports;

struct DiffOpts {
  std::string base, candidate, out, tolerance_file;
  std::vector<std::string> tolerances;
  bool json = false;
};

int run_diff(const DiffOpts& d) {
  rp::DiffOptions opt;
  if (!d.tolerance_file.empty()) rp::load_tolerances(d.tolerance_file, opt);
  for (const auto& t : d.tolerances) rp::parse_tolerance(t, opt);
  const rp::SuiteReport base = rp::load_report_any(d.base), cand = rp::load_report_any(d.candidate);
  if (base.runs.empty() || cand.runs.empty()) {
    std::cerr << "finhil report diff: no runs in " << (base.runs.empty() ? d.base : d.candidate) << "\n";
    return 2;
  }
  const rp::ReportDiff diff = rp::diff_reports(base, cand, opt);
  if (d.json) std::cout << rp::render_diff_json(diff).dump(2) << "\n";
  else std::cout << rp::render_diff_markdown(diff);
  if (!d.out.empty()) {
    const fs::path out(d.out);
    fs::create_directories(out);
    rp::write_file_atomic(out / "diff.md", rp::render_diff_markdown(diff));
    rp::write_file_atomic(out / "diff.json", rp::render_diff_json(diff).dump(2) + "\n");
    // The candidate's HTML report with the comparison as its first section.
    std::string html = rp::render_html(cand);
    const std::string section = rp::render_diff_html_section(diff);
    const auto at = html.find("<h2");
    html.insert(at == std::string::npos ? html.size() : at, section);
    rp::write_file_atomic(out / "report.html", html);
    std::cerr << "wrote " << (out / "diff.md").string() << ", " << (out / "diff.json").string() << ", "
              << (out / "report.html").string() << "\n";
  }
  return diff.worse() ? 1 : 0;
}

struct ReportOpts {
  std::vector<std::string> inputs;
  std::string out;
  std::string formats = "junit,json,html,md";
  bool quiet = false;
};

void print_summary(const rp::SuiteReport& rep, const std::vector<fs::path>& written) {
  for (const auto& r : rep.runs) {
    std::cout << std::left << std::setw(22) << rp::to_string(r.verdict) << std::setw(10)
              << (r.met_expect ? "met" : "NOT MET") << r.suite << "/" << r.scenario << "/" << r.run_id << " ["
              << r.controller << "]";
    if (!r.reasons.empty()) std::cout << " — " << r.reasons.front();
    std::cout << "\n";
  }
  const auto& s = rep.summary;
  std::cout << s.runs << " runs: " << s.pass << " PASS, " << s.fail << " FAIL, " << s.outside_certificate
            << " OUTSIDE_CERTIFICATE, " << s.error << " ERROR; " << s.met_expect << " met expect, " << s.not_met_expect
            << " not\n";
  for (const auto& w : written) std::cout << "wrote " << w.string() << "\n";
}

int finish(const rp::SuiteReport& rep, const ReportOpts& o, const fs::path& out) {
  const rp::Formats f = rp::Formats::parse(o.formats);
  const auto written = rp::write_reports(rep, out, f);
  if (!o.quiet) print_summary(rep, written);
  if (rep.summary.runs == 0) std::cerr << "finhil report: no runs found\n";
  for (const auto& r : rep.runs)
    if (r.bad_records)
      for (const auto& why : r.reasons) std::cerr << "finhil report: " << why << "\n";
  return rp::exit_code(rep);
}

const finhil::cli::Registrar reg{
    "report", "Score run records and write JUnit/JSON/HTML/Markdown reports (no nodes needed)",
    [](CLI::App& sub) -> finhil::cli::RunFn {
      auto o = std::make_shared<ReportOpts>();
      auto m = std::make_shared<ReportOpts>();
      sub.add_option("RUN_DIR", o->inputs, "run directories or suite output dirs (searched recursively for run.json)");
      sub.add_option("--out,-o", o->out, "output directory (default: the RUN_DIR when exactly one is given, else ./finhil-report)");
      sub.add_option("--format,-f", o->formats, "comma-separated: junit,json,html,md (or all)")->capture_default_str();
      sub.add_flag("--quiet,-q", o->quiet, "print nothing but errors");
      CLI::App* merge = sub.add_subcommand(
          "merge", "Combine shard outputs (their report.json, else their run dirs) into one report; with the shards' "
                   "shard.json every planned run must be in exactly one input: exit 2 naming every missing and every "
                   "duplicated run (docs/scale-out.md)");
      merge->add_option("SHARD_DIR", m->inputs, "shard output directories")->required();
      merge->add_option("--out,-o", m->out, "output directory")->required();
      merge->add_option("--format,-f", m->formats, "comma-separated: junit,json,html,md (or all)")->capture_default_str();
      merge->add_flag("--quiet,-q", m->quiet, "print nothing but errors");
      auto df = std::make_shared<DiffOpts>();
      CLI::App* diff = sub.add_subcommand(
          "diff", "Compare a candidate with a baseline (report.json, a dir holding one, or a records tree): "
                  "verdict changes first, metric deltas against tolerances; exit 1 when anything got worse");
      diff->add_option("BASE", df->base, "baseline report.json / output dir / records tree")->required();
      diff->add_option("CANDIDATE", df->candidate, "candidate report.json / output dir / records tree")->required();
      diff->add_option("--tol", df->tolerances, "per-metric tolerance NAME=ABS, NAME=REL%, NAME=ABS,REL% or NAME=info (repeatable)");
      diff->add_option("--tolerances", df->tolerance_file, "tolerance file: `metric: {abs: x, rel: y}` lines (YAML) or JSON");
      diff->add_option("--out,-o", df->out, "also write diff.md, diff.json and report.html (candidate + comparison) here");
      diff->add_flag("--json", df->json, "print JSON instead of Markdown");
      return [o, m, merge, diff, df, &sub]() -> int {
        (void)sub;
        try {
          if (diff->parsed()) return run_diff(*df);
          if (merge->parsed()) {
            std::vector<fs::path> dirs(m->inputs.begin(), m->inputs.end());
            (void)rp::Formats::parse(m->formats);
            const rp::SuiteReport rep = rp::merge_reports(dirs);
            return finish(rep, *m, m->out);
          }
          if (o->inputs.empty()) {
            std::cerr << "finhil report: give at least one RUN_DIR (or `finhil report merge SHARD_DIR… --out DIR`)\n";
            return 2;
          }
          (void)rp::Formats::parse(o->formats);
          std::vector<fs::path> roots(o->inputs.begin(), o->inputs.end());
          const fs::path out = !o->out.empty() ? fs::path(o->out) : (roots.size() == 1 ? roots.front() : fs::path("finhil-report"));
          const rp::SuiteReport rep = rp::report_from_run_dirs(roots);
          return finish(rep, *o, out);
        } catch (const rp::RecordError& e) {
          std::cerr << "finhil report: " << e.what() << "\n";
          return 2;
        } catch (const std::invalid_argument& e) {
          std::cerr << "finhil report: " << e.what() << "\n";
          return 2;
        }
      };
    }};

}  // namespace
