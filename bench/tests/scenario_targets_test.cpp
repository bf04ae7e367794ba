// Criteria per target (`criteria_by_target:`, docs/scenarios.md "Criteria per target"): how the blocks merge with
// `criteria:`, which set a target gets, the loader's file:line:col errors, and the shipped suites' two sets.
#include <gtest/gtest.h>

#include <algorithm>

#include "finhil/bench/scenario.hpp"
#include "scenario_test_util.hpp"

namespace finhil::bench::test {
namespace {

const std::string kHead = R"(suite: targets
defaults:
  plant: {card: card.yaml}
  controller: {name: pid}
  duration_s: 2.0
  reference: {kind: sine, amplitude_deg: 5, frequency_hz: 3}
  criteria: {rms_fin_error_deg_max: 0.04, deadline_misses_max: 0, e2e_errors_max: 0}
)";

Suite load_text(const TempSuiteDir& tmp, const std::string& text) {
  Suite s;
  EXPECT_NO_THROW(s = load_suite(tmp.write("suite.yaml", text)));  // gtest prints what() when it throws
  return s;
}

const RunSpec* run_named(const Suite& s, const std::string& scenario) {
  for (const auto& r : s.runs)
    if (r.plan.scenario == scenario) return &r;
  return nullptr;
}

TEST(CriteriaByTarget, TargetLinesBeatLinesForEveryTargetKeyByKey) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kHead + R"(  criteria_by_target:
    external: {deadline_misses_max: 50, peak_fin_error_deg_max: 0.3}
scenarios:
  - name: a
    criteria: {rms_fin_error_deg_max: 0.05, peak_fin_error_deg_max: 0.1, u_peak_V_max: 8}
    criteria_by_target:
      external: {rms_fin_error_deg_max: 0.07, u_peak_V_max: null}
      emulator: {saturation_fraction_max: 0.25}
  - name: b
)");
  ASSERT_EQ(s.runs.size(), 2u);
  const RunSpec& a = *run_named(s, "a");
  ASSERT_EQ(a.criteria_by_target.size(), 2u);
  // the emulator's set is the run's criteria as loaded (the default target)
  const Criteria& emu = a.criteria_by_target.at("emulator");
  EXPECT_EQ(a.criteria, emu);
  EXPECT_DOUBLE_EQ(*emu.rms_fin_error_deg_max, 0.05);
  EXPECT_DOUBLE_EQ(*emu.peak_fin_error_deg_max, 0.1);
  EXPECT_EQ(*emu.deadline_misses_max, 0u);
  EXPECT_DOUBLE_EQ(*emu.saturation_fraction_max, 0.25);
  EXPECT_DOUBLE_EQ(emu.more.at("u_peak_V_max"), 8.0);
  // external: every `criteria:` layer, then every external block (the defaults' one beats the scenario's
  // criteria for peak, the scenario's external block beats both; null drops an inherited criterion)
  const Criteria& ext = a.criteria_by_target.at("external");
  EXPECT_DOUBLE_EQ(*ext.rms_fin_error_deg_max, 0.07);
  EXPECT_DOUBLE_EQ(*ext.peak_fin_error_deg_max, 0.3);
  EXPECT_EQ(*ext.deadline_misses_max, 50u);
  EXPECT_EQ(*ext.e2e_errors_max, 0u);
  EXPECT_FALSE(ext.saturation_fraction_max.has_value());
  EXPECT_EQ(ext.more.count("u_peak_V_max"), 0u);
  // b inherits only the defaults' external block
  const RunSpec& b = *run_named(s, "b");
  EXPECT_EQ(*b.criteria_by_target.at("external").deadline_misses_max, 50u);
  EXPECT_EQ(*b.criteria.deadline_misses_max, 0u);
}

TEST(CriteriaByTarget, ApplySelectsTheTargetsSet) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kHead + R"(scenarios:
  - name: a
    criteria_by_target: {external: {rms_fin_error_deg_max: 0.07}}
  - name: plain
)");
  RunSpec a = *run_named(s, "a");
  EXPECT_TRUE(apply_target_criteria(a, "external"));
  EXPECT_DOUBLE_EQ(*a.criteria.rms_fin_error_deg_max, 0.07);
  EXPECT_TRUE(apply_target_criteria(a, "emulator"));
  EXPECT_DOUBLE_EQ(*a.criteria.rms_fin_error_deg_max, 0.04);
  // a suite that states no criteria per target: every target gets `criteria:`
  RunSpec plain = *run_named(s, "plain");
  EXPECT_TRUE(plain.criteria_by_target.empty());
  EXPECT_FALSE(apply_target_criteria(plain, "external"));
  EXPECT_DOUBLE_EQ(*plain.criteria.rms_fin_error_deg_max, 0.04);
  EXPECT_EQ(known_criteria_targets(), (std::vector<std::string>{"emulator", "external"}));
}

struct BadTarget {
  std::string name, body, needle, key, expect;
};
void PrintTo(const BadTarget& c, std::ostream* os) { *os << c.name; }
class CriteriaByTargetBad : public ::testing::TestWithParam<BadTarget> {};

TEST_P(CriteriaByTargetBad, RejectedWithPosition) {
  const BadTarget& c = GetParam();
  TempSuiteDir tmp;
  const std::string text = kHead + "scenarios:\n  - name: a\n" + c.body;
  const std::string path = tmp.write("suite.yaml", text);
  const auto [line, col] = pos_of(text, c.needle);
  ASSERT_GT(line, 0) << c.needle;
  try {
    const Suite s = load_suite(path);
    FAIL() << "accepted, " << s.runs.size() << " runs";
  } catch (const ScenarioError& e) {
    const std::string pos = path + ":" + std::to_string(line) + ":" + std::to_string(col) + ":";
    const auto& d = e.diagnostics();
    const bool found = std::any_of(d.begin(), d.end(), [&](const Diagnostic& x) {
      return x.message().rfind(pos, 0) == 0 && x.key.find(c.key) != std::string::npos &&
             x.message().find(c.expect) != std::string::npos;
    });
    EXPECT_TRUE(found) << "wanted " << pos << " key~" << c.key << " text~" << c.expect << "; got:\n" << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CriteriaByTargetBad,
    ::testing::Values(
        BadTarget{"unknown_target", "    criteria_by_target: {externl: {rms_fin_error_deg_max: 0.1}}\n", "externl",
                  "criteria_by_target.externl", "did you mean 'external'?"},
        BadTarget{"profile_name_is_no_target", "    criteria_by_target: {standin: {rms_fin_error_deg_max: 0.1}}\n",
                  "standin", "criteria_by_target.standin", "a known key: emulator, external"},
        BadTarget{"unknown_criterion", "    criteria_by_target: {external: {rms_fin_eror_deg_max: 0.1}}\n",
                  "rms_fin_eror_deg_max", "criteria_by_target.external.rms_fin_eror_deg_max",
                  "did you mean 'rms_fin_error_deg_max'?"},
        BadTarget{"bad_value", "    criteria_by_target:\n      external:\n        deadline_misses_max: -3\n", "-3",
                  "criteria_by_target.external.deadline_misses_max", "a non-negative integer"},
        BadTarget{"target_not_a_map", "    criteria_by_target: {external: 0.1}\n", "0.1",
                  "criteria_by_target.external", "a mapping"},
        BadTarget{"block_not_a_map", "    criteria_by_target: [external]\n", "[external]", "criteria_by_target",
                  "a mapping"},
        BadTarget{"duplicate_target",
                  "    criteria_by_target:\n      external: {}\n      external: {e2e_errors_max: 1}\n", "external: {e2e",
                  "criteria_by_target.external", "duplicate key"}),
    [](const ::testing::TestParamInfo<BadTarget>& i) { return i.param.name; });

// The shipped suites state what an external actuator must meet, and their emulator criteria are the lockstep
// suite's (docs/scenarios.md): an external block never loosens the emulator's set.
TEST(CriteriaByTarget, ShippedSuitesKeepTheEmulatorsCriteria) {
  const std::string root = FINHIL_SOURCE_DIR;
  const Suite paper = load_suite(root + "/scenarios/paper.yaml");
  ASSERT_EQ(paper.runs.size(), 4u);
  for (const auto& r : paper.runs) {
    SCOPED_TRACE(r.plan.scenario);
    EXPECT_FALSE(r.time_mode_pinned);  // follows the target
    EXPECT_EQ(std::count(r.requires_caps.begin(), r.requires_caps.end(), "lockstep"), 0);
    ASSERT_EQ(r.criteria_by_target.count("external"), 1u);
    const Criteria& emu = r.criteria;
    EXPECT_EQ(emu, r.criteria_by_target.at("emulator"));
    EXPECT_EQ(*emu.deadline_misses_max, 0u);
    EXPECT_EQ(*emu.e2e_errors_max, 0u);
    const double rms_max = r.plan.scenario == "paper_pid" ? 0.08 : 0.04;
    EXPECT_LE(*emu.rms_fin_error_deg_max, rms_max);
    const Criteria& ext = r.criteria_by_target.at("external");
    EXPECT_EQ(*ext.e2e_errors_max, 0u);
    EXPECT_GE(*ext.rms_fin_error_deg_max, *emu.rms_fin_error_deg_max);
    // the robust controllers' external limit stays below the PID's error on the stand-in (0.065 deg)
    if (r.plan.scenario != "paper_pid") {
      EXPECT_LT(*ext.rms_fin_error_deg_max, 0.065);
    }
  }
  const Suite rob = load_suite(root + "/scenarios/robustness.yaml");
  for (const auto& r : rob.runs) {
    SCOPED_TRACE(r.plan.run_id);
    EXPECT_FALSE(r.time_mode_pinned);
    EXPECT_EQ(*r.criteria.deadline_misses_max, 0u);
    EXPECT_EQ(*r.criteria_by_target.at("external").deadline_misses_max, 50u);
  }
}

}  // namespace
}  // namespace finhil::bench::test
