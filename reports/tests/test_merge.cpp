// finhil::reports: `report merge` of shard outputs, with and without the shards' plans (shard.json).
#include "test_reports_util.hpp"

using namespace finhil_reports_test;  // and finhil::reports, fs, json (test_reports_util.hpp)

TEST(Report, JsonRoundTripAndMerge) {
  Synth A = decay_run(0.5, 0.1, 0.05);
  Synth B = decay_run(0.5, 0.1, 0.05, 1.5, 0.3);
  B.run["run_id"] = "r2";
  B.design["controller"] = "pid";
  B.plan["controller"] = {{"name", "pid"}};
  B.plan["run_id"] = "r2";
  const fs::path root = tmpdir("merge");
  A.write_to(root / "shard0/runs/unit/decay/r1");
  B.write_to(root / "shard1/runs/unit/decay/r2");
  const SuiteReport s0 = report_from_run_dirs({root / "shard0"});
  const SuiteReport s1 = report_from_run_dirs({root / "shard1"});
  ASSERT_EQ(s0.runs.size(), 1u);
  write_reports(s0, root / "shard0", Formats::parse("json"));
  write_reports(s1, root / "shard1", Formats::parse("json,junit"));
  // Round trip is lossless.
  const json j0 = to_json(s0.runs[0]);
  EXPECT_EQ(to_json(scored_run_from_json(j0)).dump(), j0.dump());
  const SuiteReport m = merge_reports({root / "shard0", root / "shard1"});
  ASSERT_EQ(m.runs.size(), 2u);
  EXPECT_EQ(m.summary.pass, 1u);
  EXPECT_EQ(m.summary.fail, 1u);
  EXPECT_EQ(exit_code(m), 1);
  // Same conditions, two controllers → one comparison group.
  ASSERT_EQ(m.comparisons.size(), 1u);
  EXPECT_EQ(m.comparisons[0].runs.size(), 2u);
  EXPECT_NE(render_html(m).find("Controller comparison on the same scenario"), std::string::npos);
  // The same run twice is an error, whether its result agrees or not.
  EXPECT_THROW(merge_reports({root / "shard0", root / "shard0"}), RecordError);
  json bad = read_json(root / "shard1" / kJsonFile);
  bad["runs"][0]["run_id"] = "r1";
  bad["runs"][0]["met_expect"] = true;
  write_file_atomic(root / "shard2" / kJsonFile, bad.dump());
  EXPECT_THROW(merge_reports({root / "shard0", root / "shard2"}), RecordError);
  EXPECT_THROW(merge_reports({root / "nonexistent"}), RecordError);
}

namespace {

// Shard outputs of one plan: run r<i> is owned by shard (i % n) + 1; every shard dir has its report.json and
// the plan (shard.json) as `finhil bench run` writes them.
struct PlannedShards {
  fs::path root;
  std::size_t n = 0, runs = 0;
  fs::path dir(std::size_t shard) const { return root / ("shard-" + std::to_string(shard)); }
};

json plan_json(std::size_t shard, std::size_t n, std::size_t runs, const std::string& plan_id,
               const std::vector<std::string>& skipped = {}) {
  json rs = json::array();
  for (std::size_t i = 0; i < runs; ++i)
    rs.push_back({{"test_id", "unit/decay/" + std::to_string(i)}, {"suite", "unit"}, {"scenario", "decay"},
                  {"run_id", "r" + std::to_string(i)}, {"content_id", "c" + std::to_string(i)}, {"shard", i % n + 1}});
  json sk = json::array();
  for (const auto& id : skipped) sk.push_back({{"run_id", id}, {"reason", "the actuator lacks load_rig"}});
  return {{"format", "finhil-shard/1"}, {"build", "test"}, {"plan_id", plan_id},
          {"shard", {{"index", shard}, {"count", n}, {"source", "option"}, {"variables", ""}}}, {"runs", rs},
          {"this_shard", {{"ran", json::array()}, {"skipped", sk}, {"not_run", json::array()}}}};
}

PlannedShards planned_shards(const std::string& tag, std::size_t n, std::size_t runs) {
  PlannedShards p{tmpdir("merge_plan_" + tag), n, runs};
  for (std::size_t k = 1; k <= n; ++k) {
    std::vector<ScoredRun> mine;
    for (std::size_t i = 0; i < runs; ++i) {
      if (i % n + 1 != k) continue;
      Synth S = decay_run(0.5, 0.1, 0.05, i % 2 ? 1.5 : -1.0, 0.3);
      S.run["run_id"] = "r" + std::to_string(i);
      S.plan["run_id"] = "r" + std::to_string(i);
      S.write_to(p.dir(k) / "unit/decay" / ("r" + std::to_string(i)));
      mine.push_back(score_run(p.dir(k) / "unit/decay" / ("r" + std::to_string(i))));
      mine.back().content_id = "c" + std::to_string(i);
    }
    write_reports(build_report(std::move(mine)), p.dir(k), Formats::parse("json"));
    write_file_atomic(p.dir(k) / kShardPlanFile, plan_json(k, n, runs, "plan-a").dump());
  }
  return p;
}

// The RecordError message of a merge ("" when it merged).
std::string merge_error(const std::vector<fs::path>& dirs) {
  try {
    (void)merge_reports(dirs);
  } catch (const RecordError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST(Merge, EveryShardOfThePlanMergesIntoEveryRun) {
  const PlannedShards p = planned_shards("all", 3, 7);
  const SuiteReport m = merge_reports({p.dir(3), p.dir(1), p.dir(2)});
  ASSERT_EQ(m.runs.size(), 7u);
  for (std::size_t i = 0; i < m.runs.size(); ++i) EXPECT_EQ(m.runs[i].run_id, "r" + std::to_string(i));
  EXPECT_EQ(m.runs[2].content_id, "c2");
  EXPECT_EQ(m.summary.fail, 3u);  // the odd runs have an excursion after settle
  EXPECT_EQ(render_json(m)["runs"][4]["content_id"], "c4");
}

TEST(Merge, AMissingShardNamesEveryMissingRun) {
  const PlannedShards p = planned_shards("missing", 3, 7);
  const std::string e = merge_error({p.dir(1), p.dir(3)});
  ASSERT_FALSE(e.empty());
  for (const char* run : {"unit/decay/r1 ", "unit/decay/r4 "})  // shard 2 of 3 owns r1 and r4
    EXPECT_NE(e.find(std::string("missing run ") + run), std::string::npos) << e;
  EXPECT_NE(e.find("shard 2/3: that shard is not among the inputs"), std::string::npos) << e;
  EXPECT_EQ(e.find("missing run unit/decay/r0"), std::string::npos) << e;
  // a run its shard skipped (with the reason in shard.json) is not missing
  write_file_atomic(p.dir(2) / kShardPlanFile, plan_json(2, 3, 7, "plan-a", {"r4"}).dump());
  json rep = read_json(p.dir(2) / kJsonFile);
  rep["runs"].erase(1);  // r4's record
  write_file_atomic(p.dir(2) / kJsonFile, rep.dump());
  EXPECT_EQ(merge_reports({p.dir(1), p.dir(2), p.dir(3)}).runs.size(), 6u);
  write_file_atomic(p.dir(2) / kShardPlanFile, plan_json(2, 3, 7, "plan-a").dump());
  const std::string e2 = merge_error({p.dir(1), p.dir(2), p.dir(3)});
  EXPECT_NE(e2.find("missing run unit/decay/r4 (test unit/decay/4, shard 2/3: the shard's output does not have it)"),
            std::string::npos) << e2;
}

TEST(Merge, ADuplicatedShardNamesEveryDuplicatedRun) {
  const PlannedShards p = planned_shards("dup", 3, 7);
  fs::copy(p.dir(2), p.root / "shard-2-again", fs::copy_options::recursive);
  const std::string e = merge_error({p.dir(1), p.dir(2), p.dir(3), p.root / "shard-2-again"});
  EXPECT_NE(e.find("shard 2/3 given twice"), std::string::npos) << e;
  for (const char* run : {"r1", "r4"})
    EXPECT_NE(e.find(std::string("duplicate run unit/decay/") + run + " (shard 2/3) in 2 inputs"), std::string::npos) << e;
  EXPECT_EQ(e.find("duplicate run unit/decay/r0"), std::string::npos) << e;
}

TEST(Merge, ShardsOfAnotherPlanOrBuildOrWithoutAPlanAreRejected) {
  const PlannedShards p = planned_shards("other", 2, 4);
  write_file_atomic(p.dir(2) / kShardPlanFile, plan_json(2, 2, 4, "plan-b").dump());
  const std::string e = merge_error({p.dir(1), p.dir(2)});
  EXPECT_NE(e.find("of plan plan-b"), std::string::npos) << e;
  // a run whose content ID is not the plan's (another build ran it)
  write_file_atomic(p.dir(2) / kShardPlanFile, plan_json(2, 2, 4, "plan-a").dump());
  json rep = read_json(p.dir(2) / kJsonFile);
  rep["runs"][0]["content_id"] = "c99";
  write_file_atomic(p.dir(2) / kJsonFile, rep.dump());
  EXPECT_NE(merge_error({p.dir(1), p.dir(2)}).find("content ID c99"), std::string::npos);
  fs::remove(p.dir(2) / kShardPlanFile);
  EXPECT_NE(merge_error({p.dir(1), p.dir(2)}).find("no shard.json"), std::string::npos);
  write_file_atomic(p.dir(2) / kShardPlanFile, "{\"format\": \"x\"}");
  EXPECT_NE(merge_error({p.dir(1), p.dir(2)}).find("not a finhil shard plan"), std::string::npos);
}
