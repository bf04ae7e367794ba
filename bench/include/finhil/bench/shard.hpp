#pragma once
// finhil::bench — shards of the expanded run list (docs/scale-out.md): which shard this process is (given, or
// read from the scheduler's variables), which runs it owns, and the shard plan every shard writes (shard.json:
// the whole expanded run list with each run's content address and owner) so that `finhil report merge` can
// name every missing and every duplicated run.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

/// Shard I of N, 1-based (GitLab's CI_NODE_INDEX convention): runs are split deterministically.
struct Shard {
  Shard() = default;
  Shard(std::size_t i, std::size_t n, std::string src = "option", std::string vars = {})
      : index(i), count(n), source(std::move(src)), variables(std::move(vars)) {}
  std::size_t index = 1;
  std::size_t count = 1;
  std::string source = "option";  ///< option | gitlab | github | kubernetes | slurm | bazel
  std::string variables;          ///< the variables it came from, "NAME=value NAME=value" ("" for --shard I/N)
};
/// "I/N" with 1 ≤ I ≤ N. Throws std::invalid_argument naming the text.
[[nodiscard]] Shard parse_shard(const std::string& text);

/// Reads an environment variable (nullptr: unset); injectable for tests.
using GetEnv = std::function<const char*(const char*)>;

/// Which schedulers' variables count. kImplicit (no --shard given): GitLab CI_NODE_INDEX/CI_NODE_TOTAL and Slurm
/// arrays only, as before `--shard auto` existed. kAuto (`--shard auto`): every scheduler below.
enum class ShardEnv { kImplicit, kAuto };

/// The shard from the scheduler's variables (docs/scale-out.md):
///  - gitlab:     CI_NODE_INDEX (1-based) / CI_NODE_TOTAL (`parallel: N`);
///  - github:     FINHIL_SHARD_INDEX (1-based) / FINHIL_SHARD_TOTAL, set from `matrix.shard` in the workflow;
///  - kubernetes: JOB_COMPLETION_INDEX (0-based, Indexed Job) / FINHIL_SHARD_TOTAL (= the Job's completions);
///  - slurm:      SLURM_ARRAY_TASK_ID relative to SLURM_ARRAY_TASK_MIN (default 0), total SLURM_ARRAY_TASK_COUNT
///                or SLURM_ARRAY_TASK_MAX − MIN + 1 (a contiguous array, step 1);
///  - bazel:      TEST_SHARD_INDEX (0-based) / TEST_TOTAL_SHARDS.
/// Every scheduler whose variables are set must name the same shard. nullopt when none is set. Throws
/// std::invalid_argument naming the variable and its value when one is malformed, incomplete (an index without
/// its total) or when two schedulers disagree.
[[nodiscard]] std::optional<Shard> shard_from_env(const GetEnv& getenv_fn = nullptr,
                                                  ShardEnv which = ShardEnv::kImplicit);

/// Bazel's sharding protocol: a test that shards touches TEST_SHARD_STATUS_FILE (when that is set). Returns the
/// path touched ("" when none); throws std::runtime_error naming the file when it cannot be written.
std::string acknowledge_shard(const Shard& shard, const GetEnv& getenv_fn = nullptr);

/// A run's place in the expanded list of every suite.
struct RunRef {
  std::size_t suite = 0;
  std::size_t run = 0;
};
/// All runs of the suites in file order.
[[nodiscard]] std::vector<RunRef> all_runs(const std::vector<Suite>& suites);
/// The shard (0-based) that owns each run when the list is split into `count` shards: greedy
/// longest-processing-time assignment by simulated duration (+ a fixed per-run cost), ties by list order;
/// deterministic, every run in exactly one shard.
[[nodiscard]] std::vector<std::size_t> shard_owners(const std::vector<Suite>& suites, const std::vector<RunRef>& runs,
                                                    std::size_t count);
/// The runs of shard I/N (shard_owners), in list order.
[[nodiscard]] std::vector<RunRef> select_shard(const std::vector<Suite>& suites, const std::vector<RunRef>& runs,
                                               const Shard& shard);

/// The build the runs come from: "<finhil version>+<git revision>" (reports/build_info.cmake).
[[nodiscard]] std::string build_id();
/// A run's content address: 16 hex digits of FNV-1a 64 over the resolved plan (plan.json without the slot's CAN
/// URI) and the build ID. Two runs with the same content ID are the same experiment on the same build.
[[nodiscard]] std::string content_id(const RunSpec& run, const std::string& build);

/// One run of the shard plan.
struct PlannedRun {
  std::string test_id;     ///< suite/scenario/NNN (the stable test identity)
  std::string suite, scenario, run_id;
  std::string content_id;
  std::size_t shard = 1;   ///< the owner, 1-based
};
/// The shard plan: every run of every suite, in list order, with its owner among `count` shards.
[[nodiscard]] std::vector<PlannedRun> shard_plan(const std::vector<Suite>& suites, std::size_t count,
                                                 const std::string& build);
/// The plan's identity: FNV-1a 64 over the build, the shard count and every run's content ID, in order.
[[nodiscard]] std::string plan_id(const std::vector<PlannedRun>& plan, std::size_t count, const std::string& build);

/// What this shard did with its runs (shard.json "this_shard").
struct ShardOutcome {
  std::vector<std::string> ran;                                ///< run_ids with records
  std::vector<std::pair<std::string, std::string>> skipped;    ///< run_id, why (the actuator cannot)
  std::vector<std::string> not_run;                            ///< owned but not run (interrupted)
};
/// shard.json (format "finhil-shard/1", docs/scale-out.md).
[[nodiscard]] nlohmann::json shard_json(const std::vector<PlannedRun>& plan, const Shard& shard,
                                        const std::string& build, const ShardOutcome& outcome);

}  // namespace finhil::bench
