#pragma once
// Baseline comparison of two reports (`finhil report diff BASE CANDIDATE`, docs/reports.md "Baseline diff").
// Runs are matched by their test identity (suite/scenario/sweep index), not by run_id, whose plan hash
// changes with every threshold. Verdict changes come first; each metric gets a delta and a tolerance.
#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/reports/report.hpp"

namespace finhil::reports {

/// The stable identity of a run: "suite/scenario/NNN" with NNN the sweep index of the run_id
/// "<scenario>-NNN-<plan hash>"; a run_id of another form is used whole ("suite/scenario/<run_id>").
[[nodiscard]] std::string test_id(const ScoredRun& run);
/// The JUnit testcase name: "<scenario>-NNN" (the test identity without the suite, which is the classname).
[[nodiscard]] std::string test_name(const ScoredRun& run);

/// A metric regresses when it moves in its worse direction by more than abs + rel·|base|.
struct Tolerance {
  double abs = 0.0;
  double rel = 0.0;
  bool informational = false;  ///< reported, never a regression (timing figures by default)
};

struct DiffOptions {
  /// Per-metric tolerances by name (e.g. "rms_fin_error_deg", "margin"); others get default_tolerance(name).
  std::map<std::string, Tolerance> tolerances;
};

/// Built-in tolerance of a metric: 2 % + 1e-4 deg for error angles, 0.01 for the certificate margin,
/// 0 for counts (errors, misses, trips), informational for timing (compute_ns_max, lateness_*, wall_s).
[[nodiscard]] Tolerance default_tolerance(const std::string& metric);

/// Parses "NAME=ABS", "NAME=REL%", "NAME=ABS,REL%" or "NAME=info"; throws std::invalid_argument naming it.
void parse_tolerance(const std::string& spec, DiffOptions& into);
/// Reads a tolerance file: a JSON or flat YAML mapping `metric: {abs: x, rel: y}` / `metric: info`
/// (rel as a fraction). Throws std::invalid_argument with file:line.
void load_tolerances(const std::filesystem::path& file, DiffOptions& into);

struct MetricDelta {
  std::string name;
  std::optional<double> base, candidate;
  double delta = 0.0;           ///< candidate − base (0 when either is missing)
  bool higher_is_better = false;
  Tolerance tolerance;
  bool regressed = false, improved = false;
};

enum class RunChange { same, verdict_worse, verdict_better, verdict_changed, only_base, only_candidate };
[[nodiscard]] const char* to_string(RunChange c) noexcept;

struct RunDiff {
  std::string test_id;
  std::string base_run_id, candidate_run_id, controller;
  std::optional<Verdict> base_verdict, candidate_verdict;
  bool base_met = false, candidate_met = false;
  RunChange change = RunChange::same;
  std::vector<MetricDelta> metrics;  ///< every metric present in either run
  std::size_t regressions = 0;
};

struct ReportDiff {
  std::vector<RunDiff> runs;  ///< verdict changes first, then by test identity
  std::size_t matched = 0, verdict_worse = 0, verdict_better = 0, verdict_changed = 0;
  std::size_t only_base = 0, only_candidate = 0, metric_regressions = 0;
  /// Exit 1 of `finhil report diff`: a verdict worsened, a metric regressed, or a base run is missing.
  [[nodiscard]] bool worse() const noexcept { return verdict_worse > 0 || metric_regressions > 0 || only_base > 0; }
};

[[nodiscard]] ReportDiff diff_reports(const SuiteReport& base, const SuiteReport& candidate, const DiffOptions& options = {});

/// A report from a report.json file, a directory holding one, or a tree of run directories (scored anew).
[[nodiscard]] SuiteReport load_report_any(const std::filesystem::path& path);

[[nodiscard]] std::string render_diff_markdown(const ReportDiff& d);
[[nodiscard]] nlohmann::json render_diff_json(const ReportDiff& d);
/// An HTML section (no <html> wrapper) for the candidate's report page.
[[nodiscard]] std::string render_diff_html_section(const ReportDiff& d);

}  // namespace finhil::reports
