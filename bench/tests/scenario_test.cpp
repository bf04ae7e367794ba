// Good suites: defaults inheritance, includes, deg→rad, schedules, sweeps (counts, determinism), JSON.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <numbers>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "finhil/plant/plant_card.hpp"
#include "scenario_test_util.hpp"

namespace finhil::bench::test {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const std::string kDefaults = R"(suite: good
description: test suite
defaults:
  plant: {card: card.yaml, overrides: {R_c: 0.31}}
  controller: {name: pid}
  duration_s: 2.0
  time_mode: lockstep
  reference: {kind: sine, axis: motor, amplitude_deg: 5, frequency_hz: 3}
  criteria: {rms_fin_error_deg_max: 1.0, saturation_fraction_max: 0.2}
)";

Suite load_text(const TempSuiteDir& tmp, const std::string& text) {
  const std::string p = tmp.write("suite.yaml", text);
  try {
    return load_suite(p);
  } catch (const ScenarioError& e) {
    ADD_FAILURE() << e.what();
    throw;
  }
}

TEST(ScenarioGood, DefaultsAreInheritedAndOverridden) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: plain
  - name: own
    duration_s: 1.5
    settle_time_s: 0.75
    time_mode: realtime
    controller: {name: robust_output, params: {gamma: 100, C1: 0.2, C2: 10}}
    plant: {overrides: {L: 0}}
    criteria: {rms_fin_error_deg_max: 0.5, entered_certificate: true}
)");
  ASSERT_EQ(s.runs.size(), 2u);
  EXPECT_EQ(s.name, "good");
  EXPECT_EQ(s.description, "test suite");
  const RunSpec& a = s.runs[0];
  const RunSpec& b = s.runs[1];
  EXPECT_EQ(a.plan.scenario, "plain");
  EXPECT_EQ(a.plan.suite, "good");
  EXPECT_DOUBLE_EQ(a.plan.duration_s, 2.0);
  EXPECT_DOUBLE_EQ(a.plan.settle_time_s, 1.0);  // default: half the duration
  EXPECT_DOUBLE_EQ(a.plan.control_period_s, 1e-3);
  EXPECT_EQ(a.plan.time_mode, TimeMode::kLockstep);
  EXPECT_EQ(a.plan.controller.name, "pid");
  ASSERT_EQ(a.plan.plant_overrides.size(), 1u);
  EXPECT_EQ(a.plan.plant_overrides[0], (KeyValue{"R_c", "0.31"}));
  EXPECT_EQ(a.criteria.rms_fin_error_deg_max, 1.0);
  EXPECT_FALSE(a.criteria.entered_certificate.has_value());
  EXPECT_EQ(a.expect, Expect::kPass);
  EXPECT_FALSE(a.plan.plant_card_yaml.empty());
  EXPECT_NE(a.plan.plant_card_yaml.find("R_c:"), std::string::npos);

  EXPECT_DOUBLE_EQ(b.plan.duration_s, 1.5);
  EXPECT_DOUBLE_EQ(b.plan.settle_time_s, 0.75);
  EXPECT_EQ(b.plan.time_mode, TimeMode::kRealtime);
  EXPECT_EQ(b.plan.controller.name, "robust_output");
  ASSERT_EQ(b.plan.controller.params.size(), 3u);  // sorted by key
  EXPECT_EQ(b.plan.controller.params[0], (KeyValue{"C1", "0.2"}));
  EXPECT_EQ(b.plan.controller.params[1], (KeyValue{"C2", "10"}));
  EXPECT_EQ(b.plan.controller.params[2], (KeyValue{"gamma", "100"}));
  // plant overrides and criteria merge key by key; the card is inherited
  ASSERT_EQ(b.plan.plant_overrides.size(), 2u);
  EXPECT_EQ(b.plan.plant_overrides[0], (KeyValue{"L", "0"}));
  EXPECT_EQ(b.plan.plant_overrides[1], (KeyValue{"R_c", "0.31"}));
  EXPECT_EQ(b.criteria.rms_fin_error_deg_max, 0.5);
  EXPECT_EQ(b.criteria.saturation_fraction_max, 0.2);
  EXPECT_EQ(b.criteria.entered_certificate, true);
  // implied capabilities
  EXPECT_EQ(a.requires_caps, (std::vector<std::string>{"lockstep"}));
  EXPECT_TRUE(b.requires_caps.empty());
}

TEST(ScenarioGood, DegreesAreConvertedToRadians) {
  TempSuiteDir tmp;
  tmp.write("data/ref.csv", "# a comment\nt_s,value_deg\n0,0\n0.5,2\n1.0,-3.5\n");
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: sine
    reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3, offset_deg: 1.5, phase_deg: 90}
  - name: table
    reference: {kind: piecewise, file: data/ref.csv, offset_deg: 0.5}
  - name: faults
    sensor_faults:
      - {kind: pot_stuck, t_start_s: 1.0, value_deg: 2}
      - {kind: pot_noise_burst, t_start_s: 0.5, t_end_s: 0.7, sigma_deg: 0.1}
      - {kind: tach_stuck, t_start_s: 0.2, value_radps: 3}
)");
  ASSERT_EQ(s.runs.size(), 3u);
  const Reference& r = s.runs[0].plan.reference;
  EXPECT_EQ(r.kind, RefKind::kSine);
  EXPECT_EQ(r.axis, RefAxis::kFin);
  EXPECT_DOUBLE_EQ(r.amplitude_rad, 5.0 * kDeg);
  EXPECT_DOUBLE_EQ(r.offset_rad, 1.5 * kDeg);
  EXPECT_DOUBLE_EQ(r.phase_rad, 0.5 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(r.frequency_hz, 3.0);
  const Reference& t = s.runs[1].plan.reference;
  EXPECT_EQ(t.kind, RefKind::kTable);
  EXPECT_EQ(t.axis, RefAxis::kFin);  // a scenario's reference replaces the default one entirely
  ASSERT_EQ(t.table_t_s, (std::vector<double>{0.0, 0.5, 1.0}));
  ASSERT_EQ(t.table_value_rad.size(), 3u);
  EXPECT_DOUBLE_EQ(t.table_value_rad[1], 2.0 * kDeg);
  EXPECT_DOUBLE_EQ(t.table_value_rad[2], -3.5 * kDeg);
  EXPECT_DOUBLE_EQ(t.offset_rad, 0.5 * kDeg);
  const auto& f = s.runs[2].plan.sensor_faults;
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].kind, SensorFaultKind::kPotStuck);
  EXPECT_DOUBLE_EQ(f[0].value, 2.0 * kDeg);
  EXPECT_DOUBLE_EQ(f[0].t_end_s, -1.0);
  EXPECT_DOUBLE_EQ(f[1].value, 0.1 * kDeg);
  EXPECT_DOUBLE_EQ(f[1].t_end_s, 0.7);
  EXPECT_DOUBLE_EQ(f[2].value, 3.0);
  EXPECT_NE(std::find(s.runs[2].requires_caps.begin(), s.runs[2].requires_caps.end(), "tachometer"),
            s.runs[2].requires_caps.end());
  EXPECT_NE(std::find(s.runs[2].requires_caps.begin(), s.runs[2].requires_caps.end(), "sensor_faults"),
            s.runs[2].requires_caps.end());
}

TEST(ScenarioGood, ReferenceKindDefaultsToFinAxisWhenNotGiven) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: step
    reference: {kind: step, amplitude_deg: 10, t_start_s: 0.1}
  - name: trap
    reference: {kind: trapezoid, amplitude_deg: 10, ramp_s: 0.2, hold_s: 0.5, t_start_s: 0.1}
  - name: chirp
    reference: {kind: chirp, amplitude_deg: 2, frequency_hz: 0.5, frequency_end_hz: 10, sweep_s: 1.5}
  - name: square
    reference: {kind: square, amplitude_deg: 3, frequency_hz: 2, ramp_s: 0.01}
)");
  ASSERT_EQ(s.runs.size(), 4u);
  for (const auto& r : s.runs) EXPECT_EQ(r.plan.reference.axis, RefAxis::kFin) << r.plan.scenario;
  EXPECT_EQ(s.runs[1].plan.reference.kind, RefKind::kTrapezoid);
  EXPECT_DOUBLE_EQ(s.runs[1].plan.reference.hold_s, 0.5);
  EXPECT_DOUBLE_EQ(s.runs[2].plan.reference.frequency_end_hz, 10.0);
  EXPECT_DOUBLE_EQ(s.runs[3].plan.reference.ramp_s, 0.01);
}

TEST(ScenarioGood, NominalLoadAndFlowComeFromThePlantCard) {
  TempSuiteDir tmp;
  const auto card = plant::load_plant_card((tmp.dir() / "card.yaml").string());
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: nominal
  - name: schedule
    disturbance:
      load:
        - {t_start_s: 0.5, d1: 0.1}
        - {t_start_s: 1.0, extra_torque_nm: 0.8}
      flow:
        - {t_start_s: 0.8, u_mps: 18, ramp_s: 0.2}
)");
  const Plan& n = s.runs[0].plan;
  ASSERT_EQ(n.load.size(), 1u);
  EXPECT_EQ(n.load[0].d, card.load.d);
  EXPECT_EQ(n.load[0].model, LoadModelKind::kEq14);
  ASSERT_EQ(n.flow.size(), 1u);
  EXPECT_DOUBLE_EQ(n.flow[0].u_mps, card.load.U);
  const Plan& p = s.runs[1].plan;
  ASSERT_EQ(p.load.size(), 3u);  // nominal segment at 0 inserted
  EXPECT_DOUBLE_EQ(p.load[0].t_start_s, 0.0);
  EXPECT_DOUBLE_EQ(p.load[0].d[0], card.load.d[0]);
  EXPECT_DOUBLE_EQ(p.load[1].d[0], 0.1);
  EXPECT_DOUBLE_EQ(p.load[2].d[0], 0.1);  // carried over from the previous segment
  EXPECT_DOUBLE_EQ(p.load[2].d[1], card.load.d[1]);
  EXPECT_DOUBLE_EQ(p.load[2].extra_torque_nm, 0.8);
  ASSERT_EQ(p.flow.size(), 2u);
  EXPECT_DOUBLE_EQ(p.flow[0].u_mps, card.load.U);
  EXPECT_DOUBLE_EQ(p.flow[1].u_mps, 18.0);
  EXPECT_DOUBLE_EQ(p.flow[1].ramp_s, 0.2);
  EXPECT_TRUE(s.runs[1].outside_box.empty());
}

TEST(ScenarioGood, OutsideBoxIsReported) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: beyond
    expect: outside_certificate
    disturbance:
      load: [{d1: 0.2}]
      flow: [{u_mps: 25}]
)");
  const RunSpec& r = s.runs[0];
  ASSERT_EQ(r.outside_box.size(), 2u);
  EXPECT_NE(r.outside_box[0].find("d1=0.2"), std::string::npos);
  EXPECT_NE(r.outside_box[1].find("U=25"), std::string::npos);
  EXPECT_EQ(r.expect, Expect::kOutsideCertificate);
  EXPECT_NE(std::find(r.requires_caps.begin(), r.requires_caps.end(), "ground_truth"), r.requires_caps.end());
}

TEST(ScenarioGood, IncludeOrderAndDefaults) {
  TempSuiteDir tmp;
  tmp.write("sub/part.yaml", R"(defaults:
  duration_s: 1.0
scenarios:
  - name: inc1
  - name: inc2
    controller: {name: robust_observer}
)");
  tmp.write("sub/part2.yaml", "scenarios:\n  - name: inc3\n    duration_s: 0.5\n");
  const Suite s = load_text(tmp, kDefaults + R"(include: [sub/part.yaml]
scenarios:
  - name: own
  - include: sub/part2.yaml
)");
  ASSERT_EQ(s.runs.size(), 4u);
  EXPECT_EQ(s.runs[0].plan.scenario, "inc1");
  EXPECT_DOUBLE_EQ(s.runs[0].plan.duration_s, 1.0);
  EXPECT_EQ(s.runs[0].plan.controller.name, "pid");  // outer default
  EXPECT_EQ(s.runs[1].plan.controller.name, "robust_observer");
  EXPECT_EQ(s.runs[2].plan.scenario, "own");
  EXPECT_DOUBLE_EQ(s.runs[2].plan.duration_s, 2.0);
  EXPECT_EQ(s.runs[3].plan.scenario, "inc3");
  EXPECT_DOUBLE_EQ(s.runs[3].plan.duration_s, 0.5);
  EXPECT_EQ(s.runs[0].plan.suite, "good");
  EXPECT_NE(s.runs[0].source_file.find("part.yaml"), std::string::npos);
  EXPECT_EQ(s.runs[0].source_line, 4);
  EXPECT_DOUBLE_EQ(s.total_simulated_s(), 1.0 + 1.0 + 2.0 + 0.5);
}

TEST(ScenarioGood, GridSweepExpandsTheCartesianProduct) {
  TempSuiteDir tmp;
  const auto card = plant::load_plant_card((tmp.dir() / "card.yaml").string());
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: grid
    controller: {name: robust_output, params: {gamma: 100}}
    sweep:
      grid:
        d1: [box_min, box_max]
        U: [box_min, 15, box_max]
        controller.gamma: [50, 200]
  - name: after
)");
  ASSERT_EQ(s.runs.size(), 2u * 3u * 2u + 1u);
  std::set<std::string> ids;
  for (std::size_t i = 0; i < 12; ++i) {
    const RunSpec& r = s.runs[i];
    EXPECT_EQ(r.index, i);
    EXPECT_EQ(r.runs_in_scenario, 12u);
    ids.insert(r.plan.run_id);
    ASSERT_EQ(r.sweep_values.size(), 3u);
  }
  EXPECT_EQ(ids.size(), 12u);
  // last key varies fastest
  EXPECT_DOUBLE_EQ(s.runs[0].plan.load[0].d[0], card.box.d_min[0]);
  EXPECT_DOUBLE_EQ(s.runs[0].plan.flow[0].u_mps, card.box.U_min);
  EXPECT_EQ(s.runs[0].plan.controller.params[0], (KeyValue{"gamma", "50"}));
  EXPECT_EQ(s.runs[1].plan.controller.params[0], (KeyValue{"gamma", "200"}));
  EXPECT_DOUBLE_EQ(s.runs[2].plan.flow[0].u_mps, 15.0);
  EXPECT_DOUBLE_EQ(s.runs[11].plan.load[0].d[0], card.box.d_max[0]);
  EXPECT_DOUBLE_EQ(s.runs[11].plan.flow[0].u_mps, card.box.U_max);
  EXPECT_EQ(s.runs[12].plan.scenario, "after");
  EXPECT_EQ(s.runs[12].runs_in_scenario, 1u);
  // box corners are inside the box
  for (std::size_t i = 0; i < 12; ++i) EXPECT_TRUE(s.runs[i].outside_box.empty()) << i;
}

TEST(ScenarioGood, MonteCarloIsDeterministicAndInsideItsRanges) {
  TempSuiteDir tmp;
  const auto card = plant::load_plant_card((tmp.dir() / "card.yaml").string());
  const std::string text = kDefaults + R"(scenarios:
  - name: mc
    sweep:
      monte_carlo:
        samples: 16
        seed: 42
        vary: {d1: box, U: {uniform: [11, 19]}, pot_noise: {uniform: [0, 0.001]}}
)";
  const Suite a = load_text(tmp, text);
  const Suite b = load_text(tmp, text);
  ASSERT_EQ(a.runs.size(), 16u);
  std::set<std::string> ids;
  std::set<std::uint64_t> seeds;
  std::set<double> d1s;
  for (std::size_t i = 0; i < 16; ++i) {
    const RunSpec& r = a.runs[i];
    EXPECT_EQ(r.plan.run_id, b.runs[i].plan.run_id);
    EXPECT_EQ(r.plan.seed, b.runs[i].plan.seed);
    EXPECT_EQ(to_json(r), to_json(b.runs[i]));
    ids.insert(r.plan.run_id);
    seeds.insert(r.plan.seed);
    const double d1 = r.plan.load[0].d[0];
    d1s.insert(d1);
    EXPECT_GE(d1, card.box.d_min[0]);
    EXPECT_LE(d1, card.box.d_max[0]);
    EXPECT_GE(r.plan.flow[0].u_mps, 11.0);
    EXPECT_LE(r.plan.flow[0].u_mps, 19.0);
    bool has_noise = false;
    for (const auto& kv : r.plan.plant_overrides)
      if (kv.key == "pot.noise_sigma") {
        has_noise = true;
        const double v = std::stod(kv.value);
        EXPECT_GE(v, 0.0);
        EXPECT_LE(v, 0.001);
      }
    EXPECT_TRUE(has_noise);
    EXPECT_TRUE(std::regex_match(r.plan.run_id, std::regex("mc-0[0-9]{2}-[0-9a-f]{8}"))) << r.plan.run_id;
  }
  EXPECT_EQ(ids.size(), 16u);
  EXPECT_EQ(seeds.size(), 16u);
  EXPECT_EQ(d1s.size(), 16u);
  // another MC seed gives other samples
  std::string other = text;
  other.replace(other.find("seed: 42"), 8, "seed: 43");
  const Suite c = load_text(tmp, other);
  EXPECT_NE(c.runs[0].plan.load[0].d[0], a.runs[0].plan.load[0].d[0]);
  EXPECT_NE(c.runs[0].plan.run_id, a.runs[0].plan.run_id);
}

TEST(ScenarioGood, RunIdsAreStableAcrossEditsElsewhere) {
  TempSuiteDir tmp;
  const std::string text = kDefaults + "scenarios:\n  - name: a\n  - name: b\n    duration_s: 1\n";
  const Suite s1 = load_text(tmp, text);
  // an unrelated edit: a comment and another scenario before; ids and seeds of a and b stay the same
  const Suite s2 = load_text(tmp, "# comment\n" + kDefaults + "scenarios:\n  - name: z\n  - name: a\n  - name: b\n    duration_s: 1\n");
  EXPECT_EQ(s1.runs[0].plan.run_id, s2.runs[1].plan.run_id);
  EXPECT_EQ(s1.runs[1].plan.run_id, s2.runs[2].plan.run_id);
  EXPECT_EQ(s1.runs[0].plan.seed, s2.runs[1].plan.seed);
  EXPECT_NE(s1.runs[0].plan.seed, s1.runs[1].plan.seed);
  // a change to the run itself changes its id
  const Suite s3 = load_text(tmp, kDefaults + "scenarios:\n  - name: a\n    duration_s: 1.9\n");
  EXPECT_NE(s1.runs[0].plan.run_id, s3.runs[0].plan.run_id);
  EXPECT_EQ(s1.runs[0].plan.run_id.substr(0, 6), "a-000-");
}

TEST(ScenarioGood, ExplicitSeedIsUsed) {
  TempSuiteDir tmp;
  const Suite s1 = load_text(tmp, kDefaults + "scenarios:\n  - name: a\n    seed: 7\n");
  const Suite s2 = load_text(tmp, kDefaults + "scenarios:\n  - name: a\n    seed: 8\n");
  EXPECT_NE(s1.runs[0].plan.seed, s2.runs[0].plan.seed);
}

TEST(ScenarioGood, CanFaultsParse) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: can
    can_faults:
      - {kind: drop, probability: 0.05}
      - {kind: delay, id: 0x181, delay_s: 0.002, jitter_s: 0.001, t_start_s: 0.5, t_end_s: 1.0}
      - {kind: bus_off, node: 2, t_start_s: 1.2, t_end_s: 1.3}
      - {kind: stuck, id: 385}
    criteria: {e2e_errors_max: 10, deadline_misses_max: 0}
)");
  const auto& c = s.runs[0].plan.can_faults;
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0].kind, CanFaultKind::kDrop);
  EXPECT_EQ(c[0].can_id, kAnyCanId);
  EXPECT_DOUBLE_EQ(c[0].probability, 0.05);
  EXPECT_EQ(c[1].can_id, 0x181u);
  EXPECT_DOUBLE_EQ(c[1].delay_s, 0.002);
  EXPECT_DOUBLE_EQ(c[1].t_end_s, 1.0);
  EXPECT_EQ(c[2].node_id, 2);
  EXPECT_EQ(c[3].can_id, 385u);
  EXPECT_EQ(s.runs[0].criteria.e2e_errors_max, 10u);
  EXPECT_EQ(s.runs[0].criteria.deadline_misses_max, 0u);
}

TEST(ScenarioJson, HasEveryPlanFieldAndRoundTrips) {
  TempSuiteDir tmp;
  tmp.write("data/ref.csv", "t_s,value_rad\n0,0\n1,0.01\n");
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: full
    description: everything
    controller: {name: robust_full_state, params: {epsilon: 0.01}}
    reference: {kind: piecewise, axis: fin, file: data/ref.csv}
    disturbance: {load: [{t_start_s: 0, model: eq15, d3: 0.001}], flow: [{u_mps: 12}]}
    sensor_faults: [{kind: tach_loss, t_start_s: 1.0}]
    can_faults: [{kind: repeat, probability: 0.1, node: 3}]
    criteria: {margin_min: 0.0, entered_certificate: true, peak_fin_error_deg_max: 2, entry_time_s_max: 0.8,
               can_errors_max: 3}
    compare_group: g1
    expect: fail
    requires: [load_rig]
    start_delay_s: 0.25
    watchdog_s: 0.05
    can_uri: "udp://239.74.163.2:43113?iface=127.0.0.1"
    sweep: {grid: {tach_noise: [0.01]}}
)");
  const RunSpec& r = s.runs[0];
  const nlohmann::json j = to_json(r);
  for (const char* k : {"run_id", "suite", "scenario", "seed", "time_mode", "duration_s", "settle_time_s",
                        "control_period_s", "start_delay_s", "plant_card_yaml", "plant_overrides", "controller",
                        "reference", "load", "flow", "sensor_faults", "can_faults", "can_uri", "watchdog_s",
                        "criteria", "expect", "requires"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["expect"], "fail");
  EXPECT_EQ(j["criteria"]["entered_certificate"], true);
  EXPECT_EQ(j["criteria"]["margin_min"], 0.0);
  EXPECT_EQ(j["requires"], nlohmann::json({"load_rig", "lockstep", "sensor_faults", "tachometer"}));
  EXPECT_EQ(j["reference"]["kind"], "piecewise");
  EXPECT_EQ(j["load"][0]["model"], "eq15");
  EXPECT_EQ(j["sensor_faults"][0]["kind"], "tach_loss");
  EXPECT_EQ(j["can_faults"][0]["node_id"], 3);
  EXPECT_EQ(j["sweep"]["values"]["tach_noise"], 0.01);
  EXPECT_EQ(j["criteria"]["entry_time_s_max"], 0.8);
  EXPECT_EQ(j["criteria"]["can_errors_max"], 3.0);
  EXPECT_EQ(j["compare_group"], "g1");
  EXPECT_DOUBLE_EQ(j["u_c_max_V"].get<double>(), 10.0);
  const RunSpec back = run_spec_from_json(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(to_json(back), j);
  EXPECT_EQ(back.criteria, r.criteria);
  EXPECT_EQ(back.plan.reference.table_value_rad, r.plan.reference.table_value_rad);
  EXPECT_EQ(back.plan.seed, r.plan.seed);
  // the embedded plant card text parses with the plant library and the overrides apply
  auto pp = plant::parse_plant_card(back.plan.plant_card_yaml, "plan.json");
  std::map<std::string, std::string> ov;
  for (const auto& kv : back.plan.plant_overrides) ov[kv.key] = kv.value;
  plant::apply_overrides(pp, ov, "plan.json");
  EXPECT_DOUBLE_EQ(pp.R_c, 0.31);
  EXPECT_DOUBLE_EQ(pp.tach.noise_sigma, 0.01);
}

TEST(ScenarioJson, MarginNullSwitchesTheImplicitMarginOff) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: off
    criteria: {margin_min: null}
  - name: on
    criteria: {margin_min: 0.1}
)");
  ASSERT_EQ(s.runs.size(), 2u);
  EXPECT_TRUE(s.runs[0].criteria.margin_disabled);
  EXPECT_FALSE(s.runs[0].criteria.margin_min.has_value());
  const nlohmann::json j = to_json(s.runs[0]);
  ASSERT_TRUE(j["criteria"].contains("margin_min"));
  EXPECT_TRUE(j["criteria"]["margin_min"].is_null());
  EXPECT_EQ(run_spec_from_json(j).criteria, s.runs[0].criteria);
  EXPECT_FALSE(s.runs[1].criteria.margin_disabled);
  EXPECT_EQ(s.runs[1].criteria.margin_min, 0.1);
  EXPECT_EQ(s.runs[1].criteria.rms_fin_error_deg_max, 1.0);  // merged from defaults
}

TEST(ScenarioJson, BadDocumentThrows) {
  EXPECT_THROW((void)run_spec_from_json(nlohmann::json::object()), std::runtime_error);
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + "scenarios:\n  - name: a\n");
  nlohmann::json j = to_json(s.runs[0]);
  j["time_mode"] = "sometimes";
  EXPECT_THROW((void)run_spec_from_json(j), std::runtime_error);
}

// The shipped suites load, meet the budget, and encode the intended expectations.
TEST(ShippedSuites, PaperSuite) {
  const Suite s = load_suite(std::string(FINHIL_SOURCE_DIR) + "/scenarios/paper.yaml");
  ASSERT_EQ(s.runs.size(), 4u);
  std::set<std::string> ctrls;
  for (const auto& r : s.runs) {
    ctrls.insert(r.plan.controller.name);
    EXPECT_EQ(r.plan.time_mode, TimeMode::kLockstep);
    EXPECT_DOUBLE_EQ(r.plan.duration_s, 2.0);
    EXPECT_EQ(r.plan.reference.kind, RefKind::kSine);
    EXPECT_EQ(r.plan.reference.axis, RefAxis::kFin);  // the comparison the paper makes, on the fin (docs/scenarios.md)
    EXPECT_DOUBLE_EQ(r.plan.reference.amplitude_rad, 5.0 * kDeg);
    EXPECT_DOUBLE_EQ(r.plan.reference.frequency_hz, 3.0);
    EXPECT_EQ(r.expect, Expect::kPass);
    ASSERT_TRUE(r.criteria.rms_fin_error_deg_max.has_value());
  }
  EXPECT_EQ(ctrls, (std::set<std::string>{"pid", "robust_full_state", "robust_output", "robust_observer"}));
  const auto crit = [&](const std::string& c) {
    for (const auto& r : s.runs)
      if (r.plan.controller.name == c) return *r.criteria.rms_fin_error_deg_max;
    return 0.0;
  };
  EXPECT_GT(crit("pid"), crit("robust_output"));  // the PID's criteria are the loose ones
  EXPECT_GT(crit("pid"), crit("robust_full_state"));
}

TEST(ShippedSuites, RobustnessSuiteAndBudget) {
  const auto suites = load_suites({std::string(FINHIL_SOURCE_DIR) + "/scenarios/paper.yaml",
                                   std::string(FINHIL_SOURCE_DIR) + "/scenarios/robustness.yaml"});
  const Suite& r = suites[1];
  const double total = suites[0].total_simulated_s() + r.total_simulated_s();
  EXPECT_LE(total, 40.0);
  bool outside = false, tach_loss = false, can_loss = false, mc = false, flow_step = false, expect_fail = false;
  for (const auto& run : r.runs) {
    outside = outside || (!run.outside_box.empty() && run.expect != Expect::kPass);
    for (const auto& f : run.plan.sensor_faults) tach_loss = tach_loss || f.kind == SensorFaultKind::kTachLoss;
    for (const auto& c : run.plan.can_faults)
      can_loss = can_loss || (c.kind == CanFaultKind::kDrop && std::abs(c.probability - 0.05) < 1e-12);
    mc = mc || run.runs_in_scenario > 1;
    flow_step = flow_step || run.plan.flow.size() > 1;
    expect_fail = expect_fail || run.expect == Expect::kFail;
  }
  EXPECT_TRUE(outside);
  EXPECT_TRUE(tach_loss);
  EXPECT_TRUE(can_loss);
  EXPECT_TRUE(mc);
  EXPECT_TRUE(flow_step);
  EXPECT_TRUE(expect_fail);
}

// The bench takes the controller names and the tachometer rule from the controller library (adding a controller
// touches only controller/): full state reads it, the PID only with use_tach, the others never.
TEST(ScenarioGood, TachometerCapabilityFollowsTheControllerLibrary) {
  TempSuiteDir tmp;
  const Suite s = load_text(tmp, kDefaults + R"(scenarios:
  - name: pid_angle
  - name: pid_tach
    controller: {name: pid, params: {use_tach: 1}}
  - name: full_state
    controller: {name: robust_full_state}
  - name: observer
    controller: {name: robust_observer}
)");
  ASSERT_EQ(s.runs.size(), 4u);
  auto tach = [](const RunSpec& r) {
    return std::find(r.requires_caps.begin(), r.requires_caps.end(), "tachometer") != r.requires_caps.end();
  };
  EXPECT_FALSE(tach(s.runs[0]));
  EXPECT_TRUE(tach(s.runs[1]));
  EXPECT_TRUE(tach(s.runs[2]));
  EXPECT_FALSE(tach(s.runs[3]));
}

// docs/scenario-schema.json lists the same controller names as the loader (the controller library's + plugin).
TEST(ShippedSuites, SchemaControllerNamesAreTheLoadersNames) {
  std::ifstream in(std::string(FINHIL_SOURCE_DIR) + "/docs/scenario-schema.json");
  ASSERT_TRUE(in.good());
  const nlohmann::json schema = nlohmann::json::parse(in);
  std::vector<std::string> names;
  std::function<void(const nlohmann::json&)> find = [&](const nlohmann::json& j) {
    if (j.is_object()) {
      if (j.contains("properties") && j["properties"].contains("name") && j["properties"].contains("params") &&
          j["properties"]["name"].contains("enum"))
        names = j["properties"]["name"]["enum"].get<std::vector<std::string>>();
      for (const auto& [k, v] : j.items()) find(v);
    } else if (j.is_array()) {
      for (const auto& v : j) find(v);
    }
  };
  find(schema);
  EXPECT_EQ(names, known_controllers());
  EXPECT_EQ(known_controllers().back(), "plugin");
}

}  // namespace
}  // namespace finhil::bench::test
