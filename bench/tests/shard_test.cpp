// Shards from every scheduler's variables (--shard auto), conflicts and malformed values, Bazel's status file,
// content IDs and the shard plan (docs/scale-out.md).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "finhil/bench/scenario.hpp"
#include "finhil/bench/shard.hpp"

namespace fs = std::filesystem;
namespace fb = finhil::bench;

namespace {

// An environment for shard_from_env: only the given variables are set.
struct Env {
  std::map<std::string, std::string> vars;
  fb::GetEnv fn() const {
    return [this](const char* k) -> const char* {
      auto it = vars.find(k);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  }
};

fb::Shard auto_shard(const std::map<std::string, std::string>& vars) {
  const Env e{vars};
  const auto s = fb::shard_from_env(e.fn(), fb::ShardEnv::kAuto);
  if (!s) throw std::runtime_error("no shard");
  return *s;
}

// The message of the std::invalid_argument shard_from_env throws for these variables ("" when none).
std::string auto_error(const std::map<std::string, std::string>& vars) {
  const Env e{vars};
  try {
    (void)fb::shard_from_env(e.fn(), fb::ShardEnv::kAuto);
  } catch (const std::invalid_argument& x) {
    return x.what();
  }
  return {};
}

fb::Suite paper() { return fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/scenarios/paper.yaml"); }

}  // namespace

TEST(Shard, EverySchedulerGivesItsShard) {
  struct Case {
    std::map<std::string, std::string> vars;
    std::size_t index, count;
    const char* source;
  };
  const std::vector<Case> cases{
      {{{"CI_NODE_INDEX", "2"}, {"CI_NODE_TOTAL", "4"}}, 2, 4, "gitlab"},
      {{{"FINHIL_SHARD_INDEX", "3"}, {"FINHIL_SHARD_TOTAL", "4"}}, 3, 4, "github"},
      {{{"JOB_COMPLETION_INDEX", "0"}, {"FINHIL_SHARD_TOTAL", "4"}}, 1, 4, "kubernetes"},
      {{{"JOB_COMPLETION_INDEX", "3"}, {"FINHIL_SHARD_TOTAL", "4"}}, 4, 4, "kubernetes"},
      {{{"SLURM_ARRAY_TASK_ID", "7"}, {"SLURM_ARRAY_TASK_MIN", "5"}, {"SLURM_ARRAY_TASK_MAX", "8"}}, 3, 4, "slurm"},
      {{{"SLURM_ARRAY_TASK_ID", "0"}, {"SLURM_ARRAY_TASK_COUNT", "2"}}, 1, 2, "slurm"},
      {{{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_MIN", "0"}, {"SLURM_ARRAY_TASK_MAX", "3"},
        {"SLURM_ARRAY_TASK_COUNT", "4"}, {"SLURM_ARRAY_TASK_STEP", "1"}}, 2, 4, "slurm"},
      {{{"TEST_SHARD_INDEX", "0"}, {"TEST_TOTAL_SHARDS", "3"}}, 1, 3, "bazel"},
  };
  for (const auto& c : cases) {
    const fb::Shard s = auto_shard(c.vars);
    EXPECT_EQ(s.index, c.index) << c.source;
    EXPECT_EQ(s.count, c.count) << c.source;
    EXPECT_EQ(s.source, c.source);
    EXPECT_NE(s.variables.find(c.vars.begin()->first), std::string::npos) << s.variables;
  }
  // Two schedulers that agree are one shard.
  const fb::Shard both = auto_shard({{"CI_NODE_INDEX", "2"}, {"CI_NODE_TOTAL", "3"}, {"TEST_SHARD_INDEX", "1"},
                                     {"TEST_TOTAL_SHARDS", "3"}});
  EXPECT_EQ(both.index, 2u);
  EXPECT_EQ(both.source, "gitlab+bazel");
}

TEST(Shard, WithoutAutoOnlyGitlabAndSlurmCount) {
  const Env e{{{"FINHIL_SHARD_INDEX", "2"}, {"FINHIL_SHARD_TOTAL", "4"}, {"JOB_COMPLETION_INDEX", "1"},
               {"TEST_SHARD_INDEX", "1"}, {"TEST_TOTAL_SHARDS", "2"}}};
  EXPECT_FALSE(fb::shard_from_env(e.fn()).has_value());
  EXPECT_FALSE(fb::shard_from_env(Env{}.fn(), fb::ShardEnv::kAuto).has_value());
  const Env g{{{"CI_NODE_INDEX", "1"}, {"CI_NODE_TOTAL", "2"}}};
  EXPECT_EQ(fb::shard_from_env(g.fn())->index, 1u);
}

TEST(Shard, ConflictingOrMalformedVariablesAreNamedWithTheirValue) {
  struct Bad {
    std::map<std::string, std::string> vars;
    std::vector<std::string> named;  // must all appear in the message
  };
  const std::vector<Bad> bad{
      {{{"CI_NODE_INDEX", "1"}, {"CI_NODE_TOTAL", "4"}, {"FINHIL_SHARD_INDEX", "2"}, {"FINHIL_SHARD_TOTAL", "4"}},
       {"conflicting", "CI_NODE_INDEX=1", "FINHIL_SHARD_INDEX=2"}},
      {{{"TEST_SHARD_INDEX", "0"}, {"TEST_TOTAL_SHARDS", "2"}, {"SLURM_ARRAY_TASK_ID", "0"}, {"SLURM_ARRAY_TASK_COUNT", "3"}},
       {"conflicting", "TEST_TOTAL_SHARDS=2", "SLURM_ARRAY_TASK_COUNT=3"}},
      {{{"CI_NODE_INDEX", "x"}, {"CI_NODE_TOTAL", "2"}}, {"CI_NODE_INDEX='x'"}},
      {{{"CI_NODE_INDEX", "3"}, {"CI_NODE_TOTAL", "2"}}, {"CI_NODE_INDEX='3'", "outside"}},
      {{{"CI_NODE_INDEX", "1"}}, {"CI_NODE_INDEX='1'", "CI_NODE_TOTAL"}},
      {{{"FINHIL_SHARD_INDEX", "-1"}, {"FINHIL_SHARD_TOTAL", "4"}}, {"FINHIL_SHARD_INDEX='-1'"}},
      {{{"JOB_COMPLETION_INDEX", "2"}}, {"JOB_COMPLETION_INDEX='2'", "FINHIL_SHARD_TOTAL"}},
      {{{"JOB_COMPLETION_INDEX", "4"}, {"FINHIL_SHARD_TOTAL", "4"}}, {"JOB_COMPLETION_INDEX='4'", "outside"}},
      {{{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_MAX", "9"},
        {"SLURM_ARRAY_TASK_COUNT", "5"}}, {"SLURM_ARRAY_TASK_COUNT='5'", "non-contiguous"}},
      {{{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_COUNT", "2"}, {"SLURM_ARRAY_TASK_STEP", "2"}},
       {"SLURM_ARRAY_TASK_STEP='2'"}},
      {{{"SLURM_ARRAY_TASK_ID", "2"}}, {"SLURM_ARRAY_TASK_ID='2'", "SLURM_ARRAY_TASK_COUNT"}},
      {{{"TEST_SHARD_INDEX", "2"}, {"TEST_TOTAL_SHARDS", "2"}}, {"TEST_SHARD_INDEX='2'"}},
      {{{"TEST_TOTAL_SHARDS", "2"}}, {"TEST_TOTAL_SHARDS='2'", "TEST_SHARD_INDEX"}},
  };
  for (const auto& b : bad) {
    const std::string msg = auto_error(b.vars);
    ASSERT_FALSE(msg.empty()) << b.named.front();
    for (const auto& n : b.named) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

TEST(Shard, BazelStatusFileIsTouchedOnlyForBazel) {
  const fs::path f = fs::temp_directory_path() / ("finhil_shard_status_" + std::to_string(::getpid()));
  fs::remove(f);
  const Env e{{{"TEST_SHARD_STATUS_FILE", f.string()}}};
  EXPECT_EQ(fb::acknowledge_shard(fb::Shard(1, 2, "gitlab"), e.fn()), "");
  EXPECT_FALSE(fs::exists(f));
  EXPECT_EQ(fb::acknowledge_shard(fb::Shard(1, 2, "bazel"), e.fn()), f.string());
  EXPECT_TRUE(fs::exists(f));
  fs::remove(f);
  const Env bad{{{"TEST_SHARD_STATUS_FILE", "/nonexistent-dir/status"}}};
  EXPECT_THROW((void)fb::acknowledge_shard(fb::Shard(1, 2, "bazel"), bad.fn()), std::runtime_error);
}

TEST(Shard, ContentIdsFollowThePlanAndTheBuildAndThePlanCoversEveryRunOnce) {
  const fb::Suite s = paper();
  ASSERT_GE(s.runs.size(), 2u);
  const fb::RunSpec& a = s.runs[0];
  fb::RunSpec moved = a;
  moved.plan.can_uri = "udp://239.74.163.2:45999?iface=127.0.0.1";  // the slot's bus is not the experiment
  EXPECT_EQ(fb::content_id(a, "b1"), fb::content_id(moved, "b1"));
  EXPECT_NE(fb::content_id(a, "b1"), fb::content_id(a, "b2"));
  fb::RunSpec other = a;
  other.plan.duration_s += 0.001;
  EXPECT_NE(fb::content_id(a, "b1"), fb::content_id(other, "b1"));
  EXPECT_EQ(fb::content_id(a, "b1").size(), 16u);

  const std::vector<fb::Suite> suites{s};
  const auto plan = fb::shard_plan(suites, 3, "b1");
  ASSERT_EQ(plan.size(), s.runs.size());
  std::set<std::string> ids;
  for (std::size_t i = 0; i < plan.size(); ++i) {
    EXPECT_EQ(plan[i].run_id, s.runs[i].plan.run_id);
    EXPECT_GE(plan[i].shard, 1u);
    EXPECT_LE(plan[i].shard, 3u);
    ids.insert(plan[i].content_id);
    // the owner in the plan is the shard that selects the run
    const auto mine = fb::select_shard(suites, fb::all_runs(suites), fb::Shard(plan[i].shard, 3));
    EXPECT_TRUE(std::any_of(mine.begin(), mine.end(), [&](const fb::RunRef& r) { return r.run == i; })) << i;
  }
  EXPECT_EQ(ids.size(), plan.size());
  EXPECT_EQ(fb::plan_id(plan, 3, "b1"), fb::plan_id(fb::shard_plan(suites, 3, "b1"), 3, "b1"));
  EXPECT_NE(fb::plan_id(plan, 3, "b1"), fb::plan_id(fb::shard_plan(suites, 3, "b2"), 3, "b2"));
  EXPECT_NE(fb::plan_id(plan, 3, "b1"), fb::plan_id(fb::shard_plan(suites, 2, "b1"), 2, "b1"));

  const auto j = fb::shard_json(plan, fb::Shard(2, 3, "github", "FINHIL_SHARD_INDEX=2 FINHIL_SHARD_TOTAL=3"), "b1",
                                {{plan[0].run_id}, {{plan[1].run_id, "the actuator lacks load_rig"}}, {}});
  EXPECT_EQ(j["format"], "finhil-shard/1");
  EXPECT_EQ(j["shard"]["index"], 2);
  EXPECT_EQ(j["shard"]["source"], "github");
  EXPECT_EQ(j["runs"].size(), plan.size());
  EXPECT_EQ(j["runs"][0]["content_id"], plan[0].content_id);
  EXPECT_EQ(j["this_shard"]["skipped"][0]["reason"], "the actuator lacks load_rig");
  EXPECT_EQ(j["plan_id"], fb::plan_id(plan, 3, "b1"));
}
