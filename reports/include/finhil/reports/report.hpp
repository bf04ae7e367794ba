#pragma once
// Suite reports: JUnit XML, JSON (everything), self-contained HTML with inline SVG plots, Markdown summary.
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/reports/score.hpp"

namespace finhil::reports {

struct Formats {
  bool junit = true, json = true, html = true, md = true;
  // "junit,json,html,md" (any subset, comma-separated; "all"). Throws std::invalid_argument naming the bad one.
  static Formats parse(std::string_view list);
};

// File names inside the output directory.
inline constexpr const char* kJunitFile = "junit.xml";
inline constexpr const char* kJsonFile = "report.json";
inline constexpr const char* kHtmlFile = "report.html";
inline constexpr const char* kMarkdownFile = "summary.md";
// The shard plan `finhil bench run` writes next to its reports (docs/scale-out.md); `report merge` reads it.
inline constexpr const char* kShardPlanFile = "shard.json";

struct Summary {
  std::size_t runs = 0, pass = 0, fail = 0, error = 0, outside_certificate = 0;
  std::size_t met_expect = 0, not_met_expect = 0, bad_records = 0;
};

// Runs that ran the same conditions (same compare_key) with at least two controllers.
struct ComparisonGroup {
  std::string key;
  std::string title;
  std::vector<std::size_t> runs;   // indices into SuiteReport::runs
};

// Who made the report, where and how (report.json "metadata", the HTML header, JUnit <properties>).
struct Metadata {
  std::string finhil_version, git_revision;  // of the build that wrote the report ("…-dirty": uncommitted changes)
  std::string host, date_utc;                // ISO 8601, UTC
  std::string command_line;                  // of the process that wrote the report
  nlohmann::json dds = nlohmann::json::object();  // the bench's DDS configuration (domains, partition, profile)
  std::vector<std::string> can;              // the CAN bus URI of each slot
};
// This process's metadata (version, revision, host, now, /proc/self/cmdline); dds and can left empty.
Metadata current_metadata();
nlohmann::json to_json(const Metadata& m);

struct SuiteReport {
  std::vector<ScoredRun> runs;     // sorted by suite, scenario, run_id
  Summary summary;
  std::vector<ComparisonGroup> comparisons;
  std::vector<std::string> sources;  // run dirs / shard dirs the report was built from
  Metadata meta;                     // filled by build_report (current_metadata())

  bool all_met_expect() const { return summary.runs > 0 && summary.not_met_expect == 0; }
};

// Sort, de-duplicate (identical suite/scenario/run_id twice → std::invalid_argument), summarise, group.
SuiteReport build_report(std::vector<ScoredRun> runs);

// Convenience: find run dirs under the roots (recursively, by run.json), score each, build the report.
SuiteReport report_from_run_dirs(const std::vector<std::filesystem::path>& roots,
                                 const ScoreOptions& options = {});

// Combine shard outputs: each SHARD_DIR's report.json (or, when it has none, the run dirs under it). With the
// shards' shard.json (the plan: every run, its content ID and owner) every run of the plan must be in exactly one
// input: RecordError naming every duplicated run, every missing run (and its shard), runs outside the plan and
// shards of different plans or builds. Without shard.json, a run in two inputs is an error too.
SuiteReport merge_reports(const std::vector<std::filesystem::path>& shard_dirs);

std::string render_junit(const SuiteReport& report);
nlohmann::json render_json(const SuiteReport& report);
std::string render_html(const SuiteReport& report);
std::string render_markdown(const SuiteReport& report);

// Writes the selected formats into out_dir (created if needed), each file atomically; the JUnit file under
// `junit_name` (a shard's own name, e.g. junit-shard-2-of-4.xml). Returns the paths written.
std::vector<std::filesystem::path> write_reports(const SuiteReport& report, const std::filesystem::path& out_dir,
                                                 Formats formats = {}, const std::string& junit_name = kJunitFile);

// CLI exit code of a report: 2 no runs or malformed records, 1 some run did not meet its expect, 0 all did.
int exit_code(const SuiteReport& report);

}  // namespace finhil::reports
