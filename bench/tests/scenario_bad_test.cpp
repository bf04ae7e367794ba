// Bad suites: every case must be rejected (nothing expanded) with file:line:col, the key path and the value.
#include <gtest/gtest.h>

#include "finhil/bench/scenario.hpp"
#include "scenario_test_util.hpp"

namespace finhil::bench::test {
namespace {

// A valid suite; each case edits one piece of it.
const std::string kHead = R"(suite: bad
defaults:
  plant: {card: card.yaml}
  controller: {name: pid}
  duration_s: 2.0
  time_mode: lockstep
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
scenarios:
)";

struct BadCase {
  std::string name;
  std::string body;     // appended to kHead (or the whole file if whole == true)
  std::string needle;   // text whose position the error must point at
  std::string key;      // substring of the key path
  std::string expect;   // substring of the message (value or expectation)
  bool whole = false;
  int nth = 0;          // which occurrence of needle
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadSuite : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadSuite, RejectedWithPosition) {
  const BadCase& c = GetParam();
  TempSuiteDir tmp;
  tmp.write("data/ok.csv", "t_s,value_deg\n0,0\n1,2\n");
  tmp.write("data/bad.csv", "t_s,value_deg\n0,0\n0.5,1\n0.5,2\n");
  const std::string text = c.whole ? c.body : kHead + c.body;
  const std::string path = tmp.write("suite.yaml", text);
  const auto [line, col] = pos_of(text, c.needle, c.nth);
  ASSERT_GT(line, 0) << "needle '" << c.needle << "' not in the test text";
  try {
    const Suite s = load_suite(path);
    FAIL() << "suite was accepted, " << s.runs.size() << " runs";
  } catch (const ScenarioError& e) {
    const std::string want_pos = path + ":" + std::to_string(line) + ":" + std::to_string(col) + ":";
    bool found = false;
    for (const auto& d : e.diagnostics()) {
      const std::string m = d.message();
      if (m.rfind(want_pos, 0) == 0 && d.key.find(c.key) != std::string::npos &&
          m.find(c.expect) != std::string::npos)
        found = true;
    }
    EXPECT_TRUE(found) << "wanted a diagnostic at " << want_pos << " key~'" << c.key << "' text~'" << c.expect
                       << "'; got:\n"
                       << e.what();
    EXPECT_NE(std::string(e.what()).find(want_pos), std::string::npos);
  }
}

const BadCase kCases[] = {
    {"syntax_error", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5\n", "", "(syntax)", "valid YAML", false},
    {"unknown_top_key", R"(suite: x
scenarioz: []
)", "scenarioz", "scenarioz", "did you mean 'scenarios'", true},
    {"unknown_scenario_key", "  - name: a\n    duraton_s: 3\n", "duraton_s", "duraton_s", "did you mean 'duration_s'"},
    {"wrong_type_duration", "  - name: a\n    duration_s: long\n", "long", "duration_s", "got 'long', expected a number"},
    {"quoted_number", "  - name: a\n    duration_s: \"2.0\"\n", "\"2.0\"", "duration_s", "expected a number"},
    {"negative_duration", "  - name: a\n    duration_s: -1\n", "-1", "duration_s", "a duration in (0, 86400] s"},
    {"zero_duration", "  - name: a\n    duration_s: 0\n", "0\n", "duration_s", "a duration in (0, 86400] s", false, 1},
    {"unknown_controller", "  - name: a\n    controller: {name: pdi}\n", "pdi", "controller.name", "did you mean 'pid'"},
    {"missing_plant_card", "  - name: a\n    plant: {card: nowhere/card.yaml}\n", "nowhere/card.yaml", "plant.card",
     "existing, readable plant card"},
    {"missing_csv", "  - name: a\n    reference: {kind: piecewise, file: data/none.csv}\n", "data/none.csv",
     "reference.file", "existing, readable CSV"},
    {"missing_include", "  - include: other.yaml\n", "other.yaml", "include", "existing, readable file"},
    {"include_cycle", "  - include: suite.yaml\n", "suite.yaml", "include", "include cycle"},
    {"bad_time_mode", "  - name: a\n    time_mode: fast\n", "fast", "time_mode", "one of: lockstep | realtime"},
    {"bad_reference_kind", "  - name: a\n    reference: {kind: sinus, amplitude_deg: 5, frequency_hz: 3}\n", "sinus",
     "reference.kind", "did you mean 'sine'"},
    {"key_not_for_kind", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 3, hold_s: 1}\n",
     "hold_s", "reference.hold_s", "a key of reference kind 'sine'"},
    {"missing_required_ref_key", "  - name: a\n    reference: {kind: sine, amplitude_deg: 5}\n",
     "reference: {kind: sine, amplitude_deg: 5}", "reference", "'frequency_hz' (required"},
    {"settle_ge_duration", "  - name: a\n    settle_time_s: 2.0\n", "2.0\n", "settle_time_s", "a settle time < duration_s",
     false, 1},
    {"control_period_gt_duration", "  - name: a\n    duration_s: 0.01\n    control_period_s: 0.05\n", "0.05\n",
     "control_period_s", "control period <= duration_s"},
    {"sensor_fault_outside_run",
     "  - name: a\n    sensor_faults:\n      - {kind: tach_loss, t_start_s: 2.5}\n", "2.5", "sensor_faults[0].t_start_s",
     "a time within the run"},
    {"sensor_fault_bad_kind", "  - name: a\n    sensor_faults:\n      - {kind: tach_lost, t_start_s: 1}\n", "tach_lost",
     "sensor_faults[0].kind", "did you mean 'tach_loss'"},
    {"sensor_fault_end_before_start",
     "  - name: a\n    sensor_faults:\n      - {kind: pot_noise_burst, t_start_s: 1, t_end_s: 0.5, sigma_deg: 0.1}\n",
     "0.5", "sensor_faults[0].t_end_s", "an end time after t_start_s"},
    {"can_probability_above_one", "  - name: a\n    can_faults:\n      - {kind: drop, probability: 1.5}\n", "1.5",
     "can_faults[0].probability", "a probability in (0, 1]"},
    {"can_bad_kind", "  - name: a\n    can_faults:\n      - {kind: dropp, probability: 0.1}\n", "dropp",
     "can_faults[0].kind", "did you mean 'drop'"},
    {"can_bus_off_without_node", "  - name: a\n    can_faults:\n      - {kind: bus_off, t_start_s: 0.5}\n", "{kind: bus_off",
     "can_faults[0]", "a 'node:' in 1..255"},
    {"can_id_too_large", "  - name: a\n    can_faults:\n      - {kind: drop, id: 0x20000000, probability: 0.1}\n",
     "0x20000000", "can_faults[0].id", "an integer <= "},
    {"sweep_unknown_key", "  - name: a\n    sweep: {grid: {d9: [1, 2]}}\n", "d9", "sweep.grid.d9", "a sweep key"},
    {"sweep_empty_values", "  - name: a\n    sweep: {grid: {d1: []}}\n", "[]", "sweep.grid.d1", "non-empty list"},
    {"sweep_uniform_reversed", "  - name: a\n    sweep: {monte_carlo: {samples: 4, vary: {d1: {uniform: [0.2, 0.1]}}}}\n",
     "[0.2, 0.1]", "uniform", "lo <= hi"},
    {"sweep_zero_samples", "  - name: a\n    sweep: {monte_carlo: {samples: 0, vary: {U: box}}}\n", "0, vary",
     "monte_carlo.samples", "a sample count >= 1"},
    {"sweep_grid_and_mc", "  - name: a\n    sweep: {grid: {d1: [0.1]}, monte_carlo: {samples: 2, vary: {U: box}}}\n",
     "{grid", "sweep", "exactly one of 'grid' or 'monte_carlo'"},
    {"sweep_box_token_on_noise", "  - name: a\n    sweep: {grid: {pot_noise: [box_max]}}\n", "box_max",
     "sweep.grid.pot_noise[0]", "box_min/box_max only for d1..d5 and U"},
    {"duplicate_scenario_name", "  - name: a\n  - name: a\n", "a\n", "name", "a unique scenario name", false, 1},
    {"duplicate_key", "  - name: a\n    duration_s: 1\n    duration_s: 2\n", "duration_s", "duration_s",
     "each key once", false, 2},
    {"criteria_bool_wrong", "  - name: a\n    criteria: {entered_certificate: yes}\n", "yes",
     "criteria.entered_certificate", "true or false"},
    {"criteria_unknown_name", "  - name: a\n    criteria: {rms_fin_err_deg_max: 1}\n", "rms_fin_err_deg_max",
     "criteria.rms_fin_err_deg_max", "did you mean 'rms_fin_error_deg_max'"},
    {"criteria_fraction_range", "  - name: a\n    criteria: {saturation_fraction_max: 1.5}\n", "1.5",
     "criteria.saturation_fraction_max", "a fraction in [0, 1]"},
    {"criteria_negative_limit", "  - name: a\n    criteria: {u_peak_V_max: -1}\n", "-1", "criteria.u_peak_V_max",
     "a number >= 0"},
    {"bad_expect", "  - name: a\n    expect: maybe\n", "maybe", "expect", "one of: pass | fail | outside_certificate | error"},
    {"unknown_capability", "  - name: a\n    requires: [tachometer, dynamometer]\n", "dynamometer", "requires[1]",
     "one of: tachometer"},
    {"amplitude_beyond_limit", "  - name: a\n    reference: {kind: sine, axis: fin, amplitude_deg: 40, frequency_hz: 1}\n",
     "{kind: sine, axis: fin", "reference", "stays within the plant's theta_L_max"},
    {"csv_not_increasing", "  - name: a\n    reference: {kind: piecewise, file: data/bad.csv}\n", "", "t_s",
     "strictly increasing", false},
    {"plant_override_unknown", "  - name: a\n    plant: {card: card.yaml, overrides: {R_cc: 0.3}}\n", "0.3",
     "plant.overrides.R_cc", "unknown key"},
    {"load_segments_not_increasing",
     "  - name: a\n    disturbance:\n      load:\n        - {t_start_s: 1.0, extra_torque_nm: 0.5}\n        - {t_start_s: 0.5, "
     "extra_torque_nm: 0}\n",
     "0.5, extra_torque_nm: 0}", "disturbance.load[1].t_start_s", "a start time after the previous segment"},
    {"d3_with_eq14", "  - name: a\n    disturbance:\n      load:\n        - {d3: 0.001}\n", "d3", "disturbance.load[0].d3",
     "only d1, d2 with load model eq14"},
    {"flow_ramp_past_end", "  - name: a\n    disturbance:\n      flow:\n        - {t_start_s: 1.5, u_mps: 12, ramp_s: 1.0}\n",
     "1.0}", "disturbance.flow[0].ramp_s", "a ramp that ends within the run"},
    {"missing_name", "  - duration_s: 1\n", "duration_s", "scenarios[0]", "a 'name:' key", false, 1},
    {"scenarios_not_list", R"(suite: x
scenarios: {name: a}
)", "{name: a}", "scenarios", "a list of scenarios", true},
    {"empty_file", "", "", "(document)", "the file is empty", true},
};

// The CSV case points into the CSV file, not the suite: handled separately below; skip it here.
std::vector<BadCase> suite_cases() {
  std::vector<BadCase> v;
  for (const auto& c : kCases)
    if (c.name != "csv_not_increasing" && c.name != "syntax_error" && c.name != "empty_file") v.push_back(c);
  return v;
}

INSTANTIATE_TEST_SUITE_P(Cases, BadSuite, ::testing::ValuesIn(suite_cases()),
                         [](const auto& tp) { return tp.param.name; });

// Errors that point into another file, or at a position yaml-cpp computes (syntax).
Diagnostic only_error(const std::string& path) {
  try {
    (void)load_suite(path);
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.diagnostics().size(), 1u) << e.what();
    return e.diagnostics().at(0);
  }
  ADD_FAILURE() << "accepted";
  return {};
}

TEST(BadSuiteSpecial, SyntaxErrorHasYamlMark) {
  TempSuiteDir tmp;
  const std::string text = kHead + "  - name: a\n    reference: {kind: sine, amplitude_deg: 5\n";
  const std::string path = tmp.write("suite.yaml", text);
  const Diagnostic d = only_error(path);
  EXPECT_EQ(d.file, path);
  EXPECT_EQ(d.key, "(syntax)");
  EXPECT_GE(d.line, 10);  // the flow map opened on line 10 is never closed
  EXPECT_GT(d.column, 0);
  EXPECT_NE(d.message().find(path + ":" + std::to_string(d.line) + ":" + std::to_string(d.column) + ":"),
            std::string::npos);
}

TEST(BadSuiteSpecial, CsvErrorPointsIntoTheCsv) {
  TempSuiteDir tmp;
  const std::string csv = tmp.write("data/bad.csv", "t_s,value_deg\n0,0\n0.5,1\n0.5,2\n");
  const std::string path = tmp.write("suite.yaml", kHead + "  - name: a\n    reference: {kind: piecewise, file: data/bad.csv}\n");
  const Diagnostic d = only_error(path);
  EXPECT_EQ(d.file, csv);
  EXPECT_EQ(d.line, 4);
  EXPECT_EQ(d.column, 1);
  EXPECT_EQ(d.key, "t_s");
  EXPECT_EQ(d.value, "0.5");
}

TEST(BadSuiteSpecial, EmptyFile) {
  TempSuiteDir tmp;
  const std::string path = tmp.write("suite.yaml", "");
  const Diagnostic d = only_error(path);
  EXPECT_EQ(d.line, 1);
  EXPECT_EQ(d.column, 1);
  EXPECT_NE(d.message().find("empty"), std::string::npos);
}

TEST(BadSuiteSpecial, MissingSuiteFile) {
  try {
    (void)load_suite("/nonexistent/finhil/suite.yaml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/finhil/suite.yaml"), std::string::npos);
  }
}

TEST(BadSuiteSpecial, AllErrorsAreReportedNotJustTheFirst) {
  TempSuiteDir tmp;
  const std::string text = kHead +
                           "  - name: a\n    duration_s: -2\n"
                           "  - name: b\n    time_mode: fast\n"
                           "  - name: c\n    controller: {name: lqr}\n    expect: maybe\n"
                           "  - name: d\n";
  const std::string path = tmp.write("suite.yaml", text);
  try {
    (void)load_suite(path);
    FAIL();
  } catch (const ScenarioError& e) {
    ASSERT_EQ(e.diagnostics().size(), 4u) << e.what();
    EXPECT_EQ(e.diagnostics()[0].key, "scenarios[0](a).duration_s");
    EXPECT_EQ(e.diagnostics()[1].key, "scenarios[1](b).time_mode");
    EXPECT_EQ(e.diagnostics()[2].key, "scenarios[2](c).controller.name");
    EXPECT_EQ(e.diagnostics()[3].key, "scenarios[2](c).expect");
    EXPECT_EQ(e.diagnostics()[2].value, "lqr");
  }
}

TEST(BadSuiteSpecial, ErrorInDefaultsPointsAtTheDefaultsBlock) {
  TempSuiteDir tmp;
  const std::string text = "defaults:\n  plant: {card: card.yaml}\n  controller: {name: pid}\n  duration_s: 2\n"
                           "  reference: {kind: step, amplitude_deg: 2}\n  time_mode: lockstpe\n"
                           "scenarios:\n  - name: a\n";
  const std::string path = tmp.write("suite.yaml", text);
  const Diagnostic d = only_error(path);
  EXPECT_EQ(d.line, 6);
  EXPECT_EQ(d.column, 14);
  EXPECT_EQ(d.key, "defaults.time_mode");
  EXPECT_NE(d.message().find("did you mean 'lockstep'"), std::string::npos);
}

TEST(BadSuiteSpecial, ErrorInIncludedFileNamesThatFile) {
  TempSuiteDir tmp;
  const std::string inner = tmp.write("sub/more.yaml", "scenarios:\n  - name: x\n    duration_s: -5\n");
  const std::string path = tmp.write("suite.yaml", kHead + "  - include: sub/more.yaml\n");
  const Diagnostic d = only_error(path);
  EXPECT_EQ(d.file, inner);
  EXPECT_EQ(d.line, 3);
  EXPECT_EQ(d.column, 17);
}

TEST(BadSuiteSpecial, SeveralSuitesCollectEveryFilesErrors) {
  TempSuiteDir tmp;
  const std::string a = tmp.write("a.yaml", kHead + "  - name: a\n    duration_s: -1\n");
  const std::string b = tmp.write("b.yaml", kHead + "  - name: b\n    time_mode: x\n");
  try {
    (void)load_suites({a, b});
    FAIL();
  } catch (const ScenarioError& e) {
    ASSERT_EQ(e.diagnostics().size(), 2u);
    EXPECT_EQ(e.diagnostics()[0].file, a);
    EXPECT_EQ(e.diagnostics()[1].file, b);
  }
}

}  // namespace
}  // namespace finhil::bench::test
