// `finhil report merge`: shard outputs → one report. With the shards' shard.json (the plan every shard of one
// `finhil bench run` writes) the merge knows the expected run list: every run must be in exactly one input, so
// a duplicated shard and a missing one are both named run by run (docs/scale-out.md).
#include <map>
#include <optional>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include "finhil/reports/records.hpp"
#include "finhil/reports/report.hpp"

namespace finhil::reports {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct ShardInput {
  fs::path dir;
  std::vector<ScoredRun> runs;
  std::optional<json> plan;  // shard.json
};

std::string key_of(const std::string& suite, const std::string& scenario, const std::string& run_id) {
  return suite + "/" + scenario + "/" + run_id;
}

std::vector<ScoredRun> load_runs(const fs::path& dir) {
  std::vector<ScoredRun> runs;
  std::error_code ec;
  const fs::path rj = dir / kJsonFile;
  if (fs::is_regular_file(rj, ec)) {
    const json j = read_json(rj);
    if (!j.is_object() || !j.contains("runs") || !j["runs"].is_array())
      throw RecordError(rj.string() + ":1:1: not a finhil report (no 'runs' array)");
    for (const auto& x : j["runs"]) {
      try {
        runs.push_back(scored_run_from_json(x));
      } catch (const RecordError& e) {
        throw RecordError(rj.string() + ": " + e.what());
      }
    }
    return runs;
  }
  const auto dirs = find_run_dirs({dir});
  if (dirs.empty()) throw RecordError(dir.string() + ": no report.json and no run directories (run.json) under it");
  for (const auto& d : dirs) runs.push_back(score_run(d));
  return runs;
}

std::optional<json> load_plan(const fs::path& dir) {
  std::error_code ec;
  const fs::path f = dir / kShardPlanFile;
  if (!fs::is_regular_file(f, ec)) return std::nullopt;
  json j = read_json(f);
  if (!j.is_object() || j.value("format", "") != "finhil-shard/1" || !j.contains("runs") || !j["runs"].is_array() ||
      !j.contains("shard") || !j["shard"].is_object())
    throw RecordError(f.string() + ":1:1: not a finhil shard plan (format finhil-shard/1 with 'shard' and 'runs')");
  return j;
}

std::string shard_name(const json& plan) {
  return std::to_string(plan["shard"].value("index", 0)) + "/" + std::to_string(plan["shard"].value("count", 0));
}

// The checks against the plan: same plan and build everywhere, each shard once, each planned run exactly once
// (or skipped by its shard, with the reason), nothing outside the plan. Every problem is collected.
void check_against_plan(const std::vector<ShardInput>& in, std::vector<std::string>& problems) {
  const ShardInput* ref = nullptr;
  for (const auto& s : in) {
    if (!s.plan) problems.push_back(s.dir.string() + ": no " + std::string(kShardPlanFile) +
                                    " (not a `finhil bench run` output; every input of a shard merge needs one)");
    else if (!ref) ref = &s;
  }
  if (!ref) return;
  const json& rp = *ref->plan;
  std::map<std::size_t, const ShardInput*> by_index;
  std::map<std::string, std::string> skipped;  // run key → why (from its owner's shard.json)
  for (const auto& s : in) {
    if (!s.plan) continue;
    const json& p = *s.plan;
    if (p.value("plan_id", "") != rp.value("plan_id", "") || p["shard"].value("count", 0) != rp["shard"].value("count", 0))
      problems.push_back(s.dir.string() + ": shard " + shard_name(p) + " of plan " + p.value("plan_id", "?") +
                         " (build " + p.value("build", "?") + ") is not of the plan of " + ref->dir.string() + ": " +
                         shard_name(rp) + " of plan " + rp.value("plan_id", "?") + " (build " + rp.value("build", "?") +
                         ") — other suites, options or build");
    const std::size_t idx = p["shard"].value("index", std::size_t{0});
    if (auto [it, fresh] = by_index.emplace(idx, &s); !fresh)
      problems.push_back("shard " + shard_name(p) + " given twice: " + it->second->dir.string() + " and " + s.dir.string());
    if (p.contains("this_shard") && p["this_shard"].contains("skipped"))
      for (const auto& k : p["this_shard"]["skipped"]) {
        const std::string id = k.value("run_id", "");
        for (const auto& r : p["runs"])
          if (r.value("run_id", "") == id)
            skipped[key_of(r.value("suite", ""), r.value("scenario", ""), id)] = k.value("reason", "");
      }
  }
  std::map<std::string, std::vector<const ShardInput*>> where;  // run key → inputs that have it
  std::map<std::string, const ScoredRun*> first;
  for (const auto& s : in)
    for (const auto& r : s.runs) {
      const std::string k = key_of(r.suite, r.scenario, r.run_id);
      where[k].push_back(&s);
      first.emplace(k, &r);
    }
  std::set<std::string> planned;
  for (const auto& r : rp["runs"]) {
    const std::string k = key_of(r.value("suite", ""), r.value("scenario", ""), r.value("run_id", ""));
    planned.insert(k);
    const std::string owner = std::to_string(r.value("shard", 0)) + "/" + std::to_string(rp["shard"].value("count", 0));
    auto w = where.find(k);
    if (w == where.end()) {
      if (skipped.count(k)) continue;  // the shard ran and skipped it (the actuator cannot): in its report's notes
      const bool shard_given = by_index.count(r.value("shard", std::size_t{0})) > 0;
      problems.push_back("missing run " + k + " (test " + r.value("test_id", "") + ", shard " + owner +
                         (shard_given ? ": the shard's output does not have it)" : ": that shard is not among the inputs)"));
      continue;
    }
    if (w->second.size() > 1) {
      std::string dirs;
      for (const auto* s : w->second) dirs += (dirs.empty() ? "" : ", ") + s->dir.string();
      problems.push_back("duplicate run " + k + " (shard " + owner + ") in " + std::to_string(w->second.size()) +
                         " inputs: " + dirs);
    }
    const std::string want = r.value("content_id", "");
    const std::string have = first[k]->content_id;
    if (!have.empty() && !want.empty() && have != want)
      problems.push_back("run " + k + ": content ID " + have + " in " + w->second.front()->dir.string() +
                         ", the plan has " + want + " (another build or plan)");
  }
  for (const auto& [k, ins] : where)
    if (!planned.count(k)) problems.push_back(ins.front()->dir.string() + ": run " + k + " is not in the shard plan");
}

}  // namespace

SuiteReport merge_reports(const std::vector<fs::path>& shard_dirs) {
  std::vector<ShardInput> in;
  for (const auto& dir : shard_dirs) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) throw RecordError(dir.string() + ": not a directory");
    in.push_back({dir, load_runs(dir), load_plan(dir)});
  }
  std::vector<std::string> problems;
  bool any_plan = false;
  for (const auto& s : in) any_plan = any_plan || s.plan.has_value();
  if (any_plan) {
    check_against_plan(in, problems);
  } else {  // no plans: at least no run twice
    std::map<std::string, std::string> seen;
    for (const auto& s : in)
      for (const auto& r : s.runs)
        if (auto [it, fresh] = seen.emplace(key_of(r.suite, r.scenario, r.run_id), s.dir.string()); !fresh)
          problems.push_back("duplicate run " + it->first + " in " + it->second + " and " + s.dir.string());
  }
  if (!problems.empty()) {
    std::string msg = "cannot merge " + std::to_string(shard_dirs.size()) + " shard output(s), " +
                      std::to_string(problems.size()) + " problem(s):";
    for (const auto& p : problems) msg += "\n  " + p;
    throw RecordError(msg);
  }
  std::vector<ScoredRun> runs;
  std::vector<std::string> sources;
  for (auto& s : in) {
    for (auto& r : s.runs) runs.push_back(std::move(r));
    sources.push_back(s.dir.string());
  }
  SuiteReport rep = build_report(std::move(runs));
  rep.sources = sources;
  return rep;
}

}  // namespace finhil::reports
