// Shards: parse, read the scheduler's variables, split the run list, content addresses and the shard plan
// (docs/scale-out.md).
#include "finhil/bench/shard.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "finhil/reports/diff.hpp"
#include "finhil/reports/report.hpp"

namespace finhil::bench {

namespace {

// "NAME='value': why" — the message of every malformed variable.
std::invalid_argument bad_var(const std::string& name, const std::string& value, const std::string& why) {
  return std::invalid_argument(name + "='" + value + "': " + why);
}

std::string hex16(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

class EnvReader {
 public:
  explicit EnvReader(const GetEnv& g) : get_(g) {}
  std::optional<std::string> get(const char* name) const {
    const char* v = get_ ? get_(name) : std::getenv(name);
    if (!v || !*v) return std::nullopt;
    return std::string(v);
  }
  // A non-negative decimal integer, or throws naming the variable.
  std::optional<long> num(const char* name) const {
    const auto v = get(name);
    if (!v) return std::nullopt;
    std::size_t p = 0;
    long x = -1;
    try {
      x = std::stol(*v, &p);
    } catch (const std::exception&) {
      p = 0;
    }
    if (p != v->size() || (*v)[0] == '-' || (*v)[0] == '+' || x < 0)
      throw bad_var(name, *v, "not a non-negative integer");
    return x;
  }
  std::string show(std::initializer_list<const char*> names) const {
    std::string s;
    for (const char* n : names)
      if (const auto v = get(n)) s += (s.empty() ? "" : " ") + std::string(n) + "=" + *v;
    return s;
  }

 private:
  const GetEnv& get_;
};

// index/total as read (index already 1-based): checked against each other, naming the variables.
Shard make_shard(const char* source, long index, long total, const char* index_var, const std::string& index_text,
                 const std::string& shown) {
  if (total < 1) throw std::invalid_argument(shown + ": the total must be at least 1");
  if (index < 1 || index > total)
    throw bad_var(index_var, index_text, "outside the " + std::to_string(total) + " shards (" + shown + ")");
  return Shard{static_cast<std::size_t>(index), static_cast<std::size_t>(total), source, shown};
}

// An index variable without its total (or the reverse) is an error: the run list would silently not be split.
void need_both(const EnvReader& e, const char* a, const char* b) {
  if (e.get(a).has_value() != e.get(b).has_value()) {
    const char* have = e.get(a) ? a : b;
    const char* lack = e.get(a) ? b : a;
    throw bad_var(have, *e.get(have), std::string("set without ") + lack);
  }
}

std::optional<Shard> gitlab(const EnvReader& e) {
  need_both(e, "CI_NODE_INDEX", "CI_NODE_TOTAL");
  const auto i = e.num("CI_NODE_INDEX"), n = e.num("CI_NODE_TOTAL");
  if (!i) return std::nullopt;
  return make_shard("gitlab", *i, *n, "CI_NODE_INDEX", *e.get("CI_NODE_INDEX"), e.show({"CI_NODE_INDEX", "CI_NODE_TOTAL"}));
}

std::optional<Shard> github(const EnvReader& e) {
  if (!e.get("FINHIL_SHARD_INDEX")) return std::nullopt;
  need_both(e, "FINHIL_SHARD_INDEX", "FINHIL_SHARD_TOTAL");
  return make_shard("github", *e.num("FINHIL_SHARD_INDEX"), *e.num("FINHIL_SHARD_TOTAL"), "FINHIL_SHARD_INDEX",
                    *e.get("FINHIL_SHARD_INDEX"), e.show({"FINHIL_SHARD_INDEX", "FINHIL_SHARD_TOTAL"}));
}

std::optional<Shard> kubernetes(const EnvReader& e) {
  if (!e.get("JOB_COMPLETION_INDEX")) return std::nullopt;
  if (!e.get("FINHIL_SHARD_TOTAL"))
    throw bad_var("JOB_COMPLETION_INDEX", *e.get("JOB_COMPLETION_INDEX"),
                  "set without FINHIL_SHARD_TOTAL (define it in the Job's env as its completions)");
  return make_shard("kubernetes", *e.num("JOB_COMPLETION_INDEX") + 1, *e.num("FINHIL_SHARD_TOTAL"),
                    "JOB_COMPLETION_INDEX", *e.get("JOB_COMPLETION_INDEX"),
                    e.show({"JOB_COMPLETION_INDEX", "FINHIL_SHARD_TOTAL"}));
}

std::optional<Shard> slurm(const EnvReader& e) {
  const auto id = e.num("SLURM_ARRAY_TASK_ID");
  if (!id) return std::nullopt;
  const std::string shown = e.show({"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX",
                                    "SLURM_ARRAY_TASK_COUNT", "SLURM_ARRAY_TASK_STEP"});
  const long mn = e.num("SLURM_ARRAY_TASK_MIN").value_or(0);
  const auto mx = e.num("SLURM_ARRAY_TASK_MAX"), cnt = e.num("SLURM_ARRAY_TASK_COUNT");
  if (const auto step = e.num("SLURM_ARRAY_TASK_STEP"); step && *step != 1)
    throw bad_var("SLURM_ARRAY_TASK_STEP", *e.get("SLURM_ARRAY_TASK_STEP"),
                  "the array must be contiguous (--array=0-" + std::to_string(cnt.value_or(2) - 1) + ")");
  if (!mx && !cnt)
    throw bad_var("SLURM_ARRAY_TASK_ID", *e.get("SLURM_ARRAY_TASK_ID"),
                  "set without SLURM_ARRAY_TASK_COUNT or SLURM_ARRAY_TASK_MAX");
  if (mx && *mx < mn)
    throw bad_var("SLURM_ARRAY_TASK_MAX", *e.get("SLURM_ARRAY_TASK_MAX"), "below SLURM_ARRAY_TASK_MIN (" + shown + ")");
  const long total = cnt ? *cnt : *mx - mn + 1;
  if (cnt && mx && *cnt != *mx - mn + 1)
    throw bad_var("SLURM_ARRAY_TASK_COUNT", *e.get("SLURM_ARRAY_TASK_COUNT"),
                  "a non-contiguous array (MAX - MIN + 1 = " + std::to_string(*mx - mn + 1) + "; " + shown +
                      "): use a contiguous one, e.g. --array=0-" + std::to_string(*cnt - 1));
  if (*id < mn)
    throw bad_var("SLURM_ARRAY_TASK_ID", *e.get("SLURM_ARRAY_TASK_ID"), "below SLURM_ARRAY_TASK_MIN (" + shown + ")");
  return make_shard("slurm", *id - mn + 1, total, "SLURM_ARRAY_TASK_ID", *e.get("SLURM_ARRAY_TASK_ID"), shown);
}

std::optional<Shard> bazel(const EnvReader& e) {
  need_both(e, "TEST_SHARD_INDEX", "TEST_TOTAL_SHARDS");
  const auto i = e.num("TEST_SHARD_INDEX"), n = e.num("TEST_TOTAL_SHARDS");
  if (!i) return std::nullopt;
  return make_shard("bazel", *i + 1, *n, "TEST_SHARD_INDEX", *e.get("TEST_SHARD_INDEX"),
                    e.show({"TEST_SHARD_INDEX", "TEST_TOTAL_SHARDS"}));
}

}  // namespace

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&](const std::string& why) {
    return std::invalid_argument("--shard '" + text + "': " + why + " (expected I/N with 1 <= I <= N, e.g. 2/4, or auto)");
  };
  if (slash == std::string::npos) throw bad("no '/'");
  std::size_t i = 0, n = 0;
  try {
    std::size_t p1 = 0, p2 = 0;
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    i = std::stoul(a, &p1);
    n = std::stoul(b, &p2);
    if (p1 != a.size() || p2 != b.size() || a.empty() || b.empty() || a[0] == '-' || b[0] == '-') throw bad("not integers");
  } catch (const std::invalid_argument&) {
    throw bad("not integers");
  } catch (const std::out_of_range&) {
    throw bad("out of range");
  }
  if (n < 1 || i < 1 || i > n) throw bad("index out of range");
  return Shard{i, n, "option", ""};
}

std::optional<Shard> shard_from_env(const GetEnv& getenv_fn, ShardEnv which) {
  const EnvReader e(getenv_fn);
  std::vector<Shard> found;
  auto add = [&](std::optional<Shard> s) {
    if (s) found.push_back(std::move(*s));
  };
  add(gitlab(e));
  add(slurm(e));
  if (which == ShardEnv::kAuto) {
    add(github(e));
    add(kubernetes(e));
    add(bazel(e));
  }
  if (found.empty()) return std::nullopt;
  for (const auto& s : found)
    if (s.index != found.front().index || s.count != found.front().count)
      throw std::invalid_argument("conflicting shard variables: " + found.front().source + " says shard " +
                                  std::to_string(found.front().index) + "/" + std::to_string(found.front().count) +
                                  " (" + found.front().variables + "), " + s.source + " says " +
                                  std::to_string(s.index) + "/" + std::to_string(s.count) + " (" + s.variables + ")");
  Shard s = found.front();
  for (std::size_t k = 1; k < found.size(); ++k) {
    s.source += "+" + found[k].source;
    s.variables += " " + found[k].variables;
  }
  return s;
}

std::string acknowledge_shard(const Shard& shard, const GetEnv& getenv_fn) {
  if (shard.source.find("bazel") == std::string::npos) return {};
  const auto file = EnvReader(getenv_fn).get("TEST_SHARD_STATUS_FILE");
  if (!file) return {};
  std::ofstream f(*file, std::ios::app);
  if (!f) throw std::runtime_error("TEST_SHARD_STATUS_FILE='" + *file + "': cannot be written");
  return *file;
}

std::vector<RunRef> all_runs(const std::vector<Suite>& suites) {
  std::vector<RunRef> r;
  for (std::size_t s = 0; s < suites.size(); ++s)
    for (std::size_t i = 0; i < suites[s].runs.size(); ++i) r.push_back({s, i});
  return r;
}

std::vector<std::size_t> shard_owners(const std::vector<Suite>& suites, const std::vector<RunRef>& runs,
                                      std::size_t count) {
  std::vector<std::size_t> owner(runs.size(), 0);
  if (count <= 1) return owner;
  constexpr double kPerRunCost = 0.5;  // [s] start-up and records per run, besides the simulated time
  std::vector<std::size_t> order(runs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto cost = [&](std::size_t i) {
    const auto& p = suites[runs[i].suite].runs[runs[i].run].plan;
    return p.duration_s + p.start_delay_s + kPerRunCost;
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost(a) > cost(b); });
  std::vector<double> load(count, 0.0);
  for (std::size_t i : order) {
    const auto best = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    owner[i] = best;
    load[best] += cost(i);
  }
  return owner;
}

std::vector<RunRef> select_shard(const std::vector<Suite>& suites, const std::vector<RunRef>& runs, const Shard& shard) {
  if (shard.count <= 1) return runs;
  const auto owner = shard_owners(suites, runs, shard.count);
  std::vector<RunRef> out;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (owner[i] == shard.index - 1) out.push_back(runs[i]);
  return out;
}

std::string build_id() {
  const reports::Metadata m = reports::current_metadata();
  return m.finhil_version + "+" + m.git_revision;
}

std::string content_id(const RunSpec& run, const std::string& build) {
  nlohmann::json j = to_json(run);
  j.erase("can_uri");  // the slot's bus: where the run went, not what it is
  return hex16(fnv1a64(build + "\n" + j.dump()));
}

std::vector<PlannedRun> shard_plan(const std::vector<Suite>& suites, std::size_t count, const std::string& build) {
  const auto runs = all_runs(suites);
  const auto owner = shard_owners(suites, runs, count);
  std::vector<PlannedRun> plan;
  plan.reserve(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const RunSpec& spec = suites[runs[i].suite].runs[runs[i].run];
    reports::ScoredRun id;  // the reporter's test identity of this run
    id.suite = spec.plan.suite;
    id.scenario = spec.plan.scenario;
    id.run_id = spec.plan.run_id;
    plan.push_back({reports::test_id(id), spec.plan.suite, spec.plan.scenario, spec.plan.run_id,
                    content_id(spec, build), owner[i] + 1});
  }
  return plan;
}

std::string plan_id(const std::vector<PlannedRun>& plan, std::size_t count, const std::string& build) {
  std::string text = build + "\n" + std::to_string(count) + "\n";
  for (const auto& r : plan) text += r.content_id + "\n";
  return hex16(fnv1a64(text));
}

nlohmann::json shard_json(const std::vector<PlannedRun>& plan, const Shard& shard, const std::string& build,
                          const ShardOutcome& outcome) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& r : plan)
    runs.push_back({{"test_id", r.test_id}, {"suite", r.suite}, {"scenario", r.scenario}, {"run_id", r.run_id},
                    {"content_id", r.content_id}, {"shard", r.shard}});
  nlohmann::json skipped = nlohmann::json::array();
  for (const auto& [id, why] : outcome.skipped) skipped.push_back({{"run_id", id}, {"reason", why}});
  return {{"format", "finhil-shard/1"},
          {"build", build},
          {"plan_id", plan_id(plan, shard.count, build)},
          {"shard", {{"index", shard.index}, {"count", shard.count}, {"source", shard.source},
                     {"variables", shard.variables}}},
          {"runs", runs},
          {"this_shard", {{"ran", outcome.ran}, {"skipped", skipped}, {"not_run", outcome.not_run}}}};
}

}  // namespace finhil::bench
