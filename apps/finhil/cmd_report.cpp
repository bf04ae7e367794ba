// `finhil report RUN_DIR… [--out DIR] [--format junit,json,html,md]` — regenerate reports from run records alone.
// `finhil report merge SHARD_DIR… --out DIR [--format …]` — combine shard results into one report.
// Exit: 0 every run met its expect, 1 some did not, 2 bad input (no runs, malformed records, bad options).
#include <iomanip>
#include <iostream>
#include <memory>

#include "finhil/reports/records.hpp"
#include "finhil/reports/report.hpp"
#include "subcommand.hpp"

namespace {

namespace fs = std::filesystem;
namespace rp = finhil::reports;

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
      CLI::App* merge = sub.add_subcommand("merge", "Combine shard outputs (their report.json, else their run dirs) into one report");
      merge->add_option("SHARD_DIR", m->inputs, "shard output directories")->required();
      merge->add_option("--out,-o", m->out, "output directory")->required();
      merge->add_option("--format,-f", m->formats, "comma-separated: junit,json,html,md (or all)")->capture_default_str();
      merge->add_flag("--quiet,-q", m->quiet, "print nothing but errors");
      return [o, m, merge, &sub]() -> int {
        (void)sub;
        try {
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
