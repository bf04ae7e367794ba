// Tests of actuator profiles: loading/validation of the shipped and bad profiles, and capability
// negotiation against real suites (scenarios/*.yaml) and small inline ones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "finhil/bench/actuator_profile.hpp"
#include "finhil/bench/scenario.hpp"

namespace finhil::bench {
namespace {

namespace fs = std::filesystem;
const std::string kSrc = FINHIL_SOURCE_DIR;
constexpr double kDeg = 0.017453292519943295;

std::string profile(const std::string& name) { return kSrc + "/config/actuators/" + name + ".yaml"; }

/// Write a one-scenario suite next to the reference card and load it.
Suite suite_from(const std::string& scenario_yaml, const std::string& defaults_extra = "") {
  const fs::path dir = fs::temp_directory_path() / ("finhil_actuator_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / "s.yaml";
  std::ofstream(f) << "suite: t\ndefaults:\n  plant: {card: " << kSrc << "/config/plant/reference_fin.yaml}\n"
                   << "  time_mode: realtime\n  duration_s: 1.0\n  controller: {name: robust_observer}\n"
                   << "  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}\n"
                   << defaults_extra << "scenarios:\n"
                   << scenario_yaml;
  return load_suite(f.string());
}

std::string error_of(const std::string& yaml) {
  try {
    (void)parse_actuator_profile(yaml, "bad.yaml");
  } catch (const ProfileError& e) {
    return e.what();
  }
  return "";
}

// -------------------------------------------------------------------------------------- loading
TEST(ActuatorProfile, ShippedProfilesLoad) {
  const ActuatorProfile emu = load_actuator_profile(profile("emulator"));
  EXPECT_EQ(emu.name, "emulator");
  EXPECT_EQ(emu.kind, ActuatorKind::kEmulator);
  EXPECT_TRUE(emu.from_card);
  EXPECT_TRUE(emu.lockstep && emu.ground_truth && emu.sensor_faults && emu.load_rig);
  EXPECT_NEAR(emu.safety.angle_max_rad, 28 * kDeg, 1e-12);
  EXPECT_NEAR(emu.safety.rate_max_radps, 300 * kDeg, 1e-12);

  const ActuatorProfile st = load_actuator_profile(profile("standin"));
  EXPECT_EQ(st.kind, ActuatorKind::kExternal);
  EXPECT_EQ(st.bus, "udp://239.74.163.2:43113?iface=127.0.0.1");
  EXPECT_TRUE(st.tachometer);
  EXPECT_FALSE(st.load_rig || st.lockstep || st.ground_truth || st.sensor_faults);
  EXPECT_NEAR(st.pot_range_max_rad, 35 * kDeg, 1e-12);
  EXPECT_EQ(st.safety.sensor_timeout_s, 0.1);
  EXPECT_EQ(st.safety.pot_range_max_rad, st.pot_range_max_rad);
  EXPECT_TRUE(st.safety.use_tachometer);

  const ActuatorProfile sc = load_actuator_profile(profile("external-socketcan"));
  EXPECT_EQ(sc.bus, "socketcan:can0");
  EXPECT_TRUE(sc.load_rig_topic.empty()) << "no load rig declared: no topic";
  EXPECT_NE(describe(sc).find("socketcan:can0"), std::string::npos);
}

TEST(ActuatorProfile, ResolveByNameOrPath) {
  EXPECT_EQ(resolve_actuator_profile("standin", kSrc + "/config").name, "standin");
  EXPECT_EQ(resolve_actuator_profile(profile("standin")).kind, ActuatorKind::kExternal);
  EXPECT_EQ(resolve_actuator_profile("emulator", "/nonexistent").name, "emulator") << "built-in default";
  EXPECT_THROW((void)resolve_actuator_profile("no_such_actuator", kSrc + "/config"), ProfileError);
}

struct BadCase {
  const char* name;
  const char* yaml;
  const char* expect_in_message;
};
class ActuatorProfileBad : public ::testing::TestWithParam<BadCase> {};

TEST_P(ActuatorProfileBad, ErrorNamesTheProblem) {
  const std::string msg = error_of(GetParam().yaml);
  ASSERT_FALSE(msg.empty()) << "accepted a bad profile";
  EXPECT_NE(msg.find(GetParam().expect_in_message), std::string::npos) << msg;
  EXPECT_NE(msg.find("bad.yaml"), std::string::npos) << msg;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ActuatorProfileBad,
    ::testing::Values(
        BadCase{"YamlSyntax", "kind: external\nbus: [unclosed\n", "YAML syntax error"},
        BadCase{"NotAMap", "- a\n- b\n", "a map of profile keys"},
        BadCase{"MissingKind", "bus: socketcan:can0\n", "kind"},
        BadCase{"UnknownKind", "kind: hydraulic\n", "emulator or external"},
        BadCase{"UnknownKey", "kind: external\nbus: socketcan:can0\nbitrate: 500000\n", "bitrate"},
        BadCase{"UnknownBusScheme", "kind: external\nbus: \"canbus://foo\"\n", "a known CAN bus URI"},
        BadCase{"BusNotMulticast", "kind: external\nbus: \"udp://10.0.0.1:43113\"\n", "a known CAN bus URI"},
        BadCase{"InprocBus", "kind: external\nbus: \"inproc://x\"\n", "inproc"},
        BadCase{"ExternalWithoutBus", "kind: external\n", "the CAN URI"},
        BadCase{"EmulatorOtherBus", "kind: emulator\nbus: socketcan:can0\n", "'slot'"},
        BadCase{"ExternalLockstep", "kind: external\nbus: socketcan:can0\ncapabilities: {lockstep: true}\n",
                "emulator-only"},
        BadCase{"ExternalTruth", "kind: external\nbus: socketcan:can0\ncapabilities: {ground_truth: true}\n",
                "true state"},
        BadCase{"NodeId", "kind: external\nbus: socketcan:can0\nnode_id: 5\n", "node_id"},
        BadCase{"SoftLimitBeyondPot",
                "kind: external\nbus: socketcan:can0\npotentiometer: {range_min_deg: -20, range_max_deg: 20}\n"
                "safety: {soft_limit_deg: 25}\n",
                "potentiometer range"},
        BadCase{"PotRangeInverted",
                "kind: external\nbus: socketcan:can0\npotentiometer: {range_min_deg: 20, range_max_deg: -20}\n",
                "range_min_deg < range_max_deg"},
        BadCase{"SensorTimeoutTooShort",
                "kind: external\nbus: socketcan:can0\npotentiometer: {rate_hz: 100}\nsafety: {sensor_timeout_s: 0.01}\n",
                "2 POT periods"},
        BadCase{"NegativeRamp", "kind: external\nbus: socketcan:can0\nsafety: {ramp_time_s: -1}\n", "ramp_time_s"},
        BadCase{"NotANumber", "kind: external\nbus: socketcan:can0\nsafety: {rate_limit_deg_s: fast}\n",
                "rate_limit_deg_s"},
        BadCase{"FractionalBurst", "kind: external\nbus: socketcan:can0\nsafety: {e2e_burst_errors: 2.5}\n",
                "an integer"},
        BadCase{"EmulatorDeclaresSensors", "kind: emulator\npotentiometer: {rate_hz: 100}\n", "plant card"},
        BadCase{"TachSectionWithoutTach",
                "kind: external\nbus: socketcan:can0\ncapabilities: {tachometer: false}\ntachometer: {rate_hz: 10}\n",
                "capabilities.tachometer is false"},
        BadCase{"AdcBitsOutOfRange", "kind: external\nbus: socketcan:can0\npotentiometer: {adc_bits: 20}\n",
                "potentiometer.adc_bits"},
        BadCase{"AdcBitsFractional", "kind: external\nbus: socketcan:can0\ntachometer: {adc_bits: 12.5}\n",
                "an integer"},
        BadCase{"UnknownSensorSource", "kind: external\nbus: socketcan:can0\nsensor_source: volts\n",
                "angle (Pot_Angle/Tach_Speed) or counts"},
        BadCase{"EmulatorSensorSource", "kind: emulator\nsensor_source: counts\n", "node option"},
        BadCase{"PotGainZero", "kind: external\nbus: socketcan:can0\npotentiometer: {gain: 0}\n",
                "potentiometer.gain"},
        BadCase{"WrongSchema", "schema: finhil.actuator/9\nkind: emulator\n", "finhil.actuator/1"}),
    [](const ::testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(ActuatorProfile, ErrorsCarryLineAndColumn) {
  const std::string msg = error_of("kind: external\nbus: socketcan:can0\nsafety:\n  ramp_time_s: 9\n");
  EXPECT_NE(msg.find("bad.yaml:4:16: safety.ramp_time_s: got '9'"), std::string::npos) << msg;
}

TEST(ActuatorProfile, EveryProblemIsListed) {
  const std::string msg = error_of("kind: external\nbus: \"nope\"\nnode_id: 3\nbogus: 1\n");
  EXPECT_NE(msg.find("bus"), std::string::npos);
  EXPECT_NE(msg.find("node_id"), std::string::npos);
  EXPECT_NE(msg.find("bogus"), std::string::npos);
  EXPECT_GE(std::count(msg.begin(), msg.end(), '\n'), 2) << msg;
}

// -------------------------------------------------------------------------------------- negotiation
TEST(ActuatorNegotiation, EmulatorRunsTheShippedSuites) {
  const ActuatorProfile emu = load_actuator_profile(profile("emulator"));
  for (const char* s : {"/scenarios/paper.yaml", "/scenarios/robustness.yaml", "/scenarios/actuator_swap.yaml"}) {
    const Suite suite = load_suite(kSrc + s);
    for (const auto& run : suite.runs) {
      const Negotiation n = negotiate(emu, run);
      EXPECT_EQ(n.decision, Decision::kRun) << run.plan.run_id << ": " << n.reason;
      EXPECT_TRUE(n.start_plant);
      EXPECT_TRUE(n.truth);
      EXPECT_EQ(n.can_uri, run.plan.can_uri);
      EXPECT_NEAR(n.safety.gear_ratio, 0.01, 1e-15);
      EXPECT_NEAR(n.safety.pot_range_max_rad, 35 * kDeg, 1e-12) << "from the card";
    }
  }
}

TEST(ActuatorNegotiation, StandinSkipsLockstepAndLoadRigRunsWithReasons) {
  const ActuatorProfile st = load_actuator_profile(profile("standin"));
  // certificate.yaml pins lockstep (emulator-only); paper.yaml follows the target (runs, in real time).
  const Suite cert = load_suite(kSrc + "/scenarios/certificate.yaml");
  ASSERT_FALSE(cert.runs.empty());
  for (const auto& run : cert.runs) {
    const Negotiation n = negotiate(st, run);
    EXPECT_EQ(n.decision, Decision::kSkip) << run.plan.run_id;
    EXPECT_NE(n.reason.find("lockstep"), std::string::npos) << n.reason;
    EXPECT_NE(n.reason.find("emulator-only"), std::string::npos) << n.reason;
  }
  const Suite paper = load_suite(kSrc + "/scenarios/paper.yaml");
  for (const auto& run : paper.runs) EXPECT_EQ(negotiate(st, run).decision, Decision::kRun) << run.plan.run_id;
  const Suite swap = load_suite(kSrc + "/scenarios/actuator_swap.yaml");
  int ran = 0, skipped = 0;
  for (const auto& run : swap.runs) {
    const Negotiation n = negotiate(st, run);
    if (run.plan.scenario == "load_step_needs_rig") {
      EXPECT_EQ(n.decision, Decision::kSkip);
      EXPECT_NE(n.reason.find("load_rig"), std::string::npos) << n.reason;
      ASSERT_EQ(n.missing.size(), 1U);
      EXPECT_EQ(n.missing[0], "load_rig");
      ++skipped;
    } else {
      EXPECT_EQ(n.decision, Decision::kRun) << run.plan.run_id << ": " << n.reason;
      EXPECT_FALSE(n.start_plant);
      EXPECT_FALSE(n.truth);
      EXPECT_EQ(n.can_uri, st.bus);
      EXPECT_NEAR(n.safety.gear_ratio, 0.01, 1e-15);
      EXPECT_EQ(n.safety.sensor_timeout_s, 0.1);
      EXPECT_TRUE(n.safety.prerun_require_sensors);
      ++ran;
    }
  }
  EXPECT_EQ(ran, 2);
  EXPECT_EQ(skipped, 1);
}

TEST(ActuatorNegotiation, NoTachometerSkipsFullStateButRunsObserver) {
  const ActuatorProfile p = load_actuator_profile(kSrc + "/bench/tests/actuator_profiles/no_tach.yaml");
  EXPECT_EQ(p.name, "no_tach") << "name defaults to the file stem";
  const Suite s = suite_from(
      "  - name: fs\n    controller: {name: robust_full_state}\n"
      "  - name: obs\n");
  const Negotiation fs_n = negotiate(p, s.runs[0]);
  EXPECT_EQ(fs_n.decision, Decision::kSkip);
  EXPECT_NE(fs_n.reason.find("tachometer"), std::string::npos) << fs_n.reason;
  const Negotiation obs = negotiate(p, s.runs[1]);
  EXPECT_EQ(obs.decision, Decision::kRun) << obs.reason;
  EXPECT_FALSE(obs.safety.use_tachometer) << "fin rate from the potentiometer";
  EXPECT_NEAR(obs.safety.angle_max_rad, 25 * kDeg, 1e-12);
  EXPECT_NEAR(obs.safety.pot_range_min_rad, -30 * kDeg, 1e-12);
}

TEST(ActuatorNegotiation, EmulatorWithoutTachOnTheCardLacksTachometer) {
  const ActuatorProfile emu = load_actuator_profile(profile("emulator"));
  const Suite s = suite_from("  - name: fs\n    controller: {name: robust_full_state}\n    plant: {overrides: {tach.present: false}}\n");
  ASSERT_EQ(s.runs.size(), 1U);
  const Negotiation n = negotiate(emu, s.runs[0]);
  EXPECT_EQ(n.decision, Decision::kSkip) << n.reason;
  EXPECT_NE(n.reason.find("tachometer"), std::string::npos) << n.reason;
}

TEST(ActuatorNegotiation, SlowPotentiometerIsSkipped) {
  const ActuatorProfile p = load_actuator_profile(kSrc + "/bench/tests/actuator_profiles/slow_pot.yaml");
  const Suite s = suite_from("  - name: fast\n");
  const Negotiation n = negotiate(p, s.runs[0]);
  EXPECT_EQ(n.decision, Decision::kSkip);
  EXPECT_NE(n.reason.find("500 Hz"), std::string::npos) << n.reason;
}

TEST(ActuatorNegotiation, ReferenceBeyondSoftLimitIsAContradiction) {
  const ActuatorProfile st = load_actuator_profile(profile("standin"));
  const Suite s = suite_from("  - name: big\n    reference: {kind: sine, axis: fin, amplitude_deg: 20, offset_deg: 9, frequency_hz: 1}\n");
  const Negotiation n = negotiate(st, s.runs[0]);
  EXPECT_EQ(n.decision, Decision::kError);
  EXPECT_NE(n.reason.find("29 deg"), std::string::npos) << n.reason;
  EXPECT_NE(n.reason.find("soft limit 28 deg"), std::string::npos) << n.reason;
  // the emulator has the same soft limits: also a contradiction there
  EXPECT_EQ(negotiate(load_actuator_profile(profile("emulator")), s.runs[0]).decision, Decision::kError);
}

TEST(ActuatorNegotiation, PinnedBusContradictsExternalProfile) {
  const ActuatorProfile st = load_actuator_profile(profile("standin"));
  Suite s = suite_from("  - name: pinned\n");
  RunSpec r = s.runs[0];
  r.plan.can_uri = "udp://239.74.163.2:43200?iface=127.0.0.1";
  const Negotiation n = negotiate(st, r);
  EXPECT_EQ(n.decision, Decision::kError);
  EXPECT_NE(n.reason.find("pins can_uri"), std::string::npos) << n.reason;
  r.plan.can_uri = st.bus;
  EXPECT_EQ(negotiate(st, r).decision, Decision::kRun);
}

TEST(ActuatorNegotiation, BrokenCardIsAnError) {
  const ActuatorProfile st = load_actuator_profile(profile("standin"));
  Suite s = suite_from("  - name: x\n");
  RunSpec r = s.runs[0];
  r.plan.plant_card_yaml = "R_c: [not, a, number]\n";
  const Negotiation n = negotiate(st, r);
  EXPECT_EQ(n.decision, Decision::kError);
  EXPECT_NE(n.reason.find("plant card"), std::string::npos) << n.reason;
}

TEST(ActuatorNegotiation, LockstepRunsGetLockstepSafetySettings) {
  const ActuatorProfile emu = load_actuator_profile(profile("emulator"));
  const Suite paper = load_suite(kSrc + "/scenarios/paper.yaml");
  const Negotiation n = negotiate(emu, paper.runs[0]);
  ASSERT_EQ(n.decision, Decision::kRun);
  EXPECT_FALSE(n.safety.prerun_require_sensors) << "the emulator streams only after START in lockstep";
  EXPECT_EQ(n.safety.pot_rate_hz, 1.0 / paper.runs[0].plan.control_period_s);
  // the safety config survives the trip through the controller's command line
  hil_io::SafetyConfig back;
  ASSERT_EQ(hil_io::parse_kv(hil_io::to_kv(n.safety), back), "");
  EXPECT_EQ(hil_io::to_kv(back), hil_io::to_kv(n.safety));
}

// -------------------------------------------------------------------------------------- calibration
TEST(ActuatorProfile, CalibrationKeysReachTheControllersSafetyConfig) {
  const ActuatorProfile p = parse_actuator_profile(
      "kind: external\nbus: socketcan:can0\nsensor_source: counts\n"
      "potentiometer: {range_min_deg: -35, range_max_deg: 35, adc_bits: 14, offset_deg: -2, gain: 1.01}\n"
      "tachometer: {range_radps: 349, adc_bits: 16, offset_radps: 0.5, gain: 0.98}\n"
      "safety: {fault_reset: true, stuck_pot_motion_deg: 2, pot_tach_disagree_deg: 3, end_stop_stops: false}\n",
      "cal.yaml");
  const hil_io::SafetyConfig& s = p.safety;
  EXPECT_TRUE(s.pot_source_counts);
  EXPECT_EQ(s.pot_adc_bits, 14U);
  EXPECT_NEAR(s.pot_offset_rad, -2 * kDeg, 1e-12);
  EXPECT_EQ(s.pot_gain, 1.01);
  EXPECT_EQ(s.tach_adc_bits, 16U);
  EXPECT_EQ(s.tach_offset_radps, 0.5);
  EXPECT_EQ(s.tach_gain, 0.98);
  EXPECT_TRUE(s.fault_reset);
  EXPECT_FALSE(s.end_stop_stops);
  EXPECT_NEAR(s.stuck_pot_motion_rad, 2 * kDeg, 1e-12);
  EXPECT_NEAR(s.pot_tach_disagree_rad, 3 * kDeg, 1e-12);
  // what the bench hands the controller node (--safety KV) carries the calibration
  hil_io::SafetyConfig back;
  ASSERT_EQ(hil_io::parse_kv(hil_io::to_kv(s), back), "");
  EXPECT_EQ(back.pot_adc_bits, 14U);
  EXPECT_TRUE(back.pot_source_counts);
  EXPECT_NEAR(hil_io::pot_counts_to_angle(back, 16383), 1.01 * 35 * kDeg - 2 * kDeg, 1e-12);
  EXPECT_NE(describe(p).find("POT 14-bit"), std::string::npos) << describe(p);
  EXPECT_NE(describe(p).find("controller reads Pot_Counts/Tach_Counts"), std::string::npos);

  const ActuatorProfile d = load_actuator_profile(profile("standin"));
  EXPECT_FALSE(d.safety.pot_source_counts) << "Pot_Angle is the default source";
  EXPECT_EQ(d.safety.pot_adc_bits, 12U);
  const Suite suite = suite_from("  - name: a\n");
  const Negotiation n = negotiate(p, suite.runs.at(0));
  ASSERT_EQ(n.decision, Decision::kRun) << n.reason;
  EXPECT_EQ(n.safety.pot_adc_bits, 14U) << "declared sensors keep their calibration through negotiation";
  EXPECT_TRUE(n.safety.pot_source_counts);
}

// -------------------------------------------------------------------------------------- time mode
TEST(ActuatorNegotiation, UnpinnedTimeModeFollowsTheTarget) {
  const fs::path dir = fs::temp_directory_path() / ("finhil_actuator_tm_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / "s.yaml";
  std::ofstream(f) << "suite: t\ndefaults:\n  plant: {card: " << kSrc << "/config/plant/reference_fin.yaml}\n"
                   << "  duration_s: 1.0\n  controller: {name: robust_observer}\n"
                   << "  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}\n"
                   << "scenarios:\n  - name: follows\n  - name: pinned\n    time_mode: lockstep\n";
  const Suite s = load_suite(f.string());
  ASSERT_EQ(s.runs.size(), 2U);
  const RunSpec& follows = s.runs[0];
  const RunSpec& pinned = s.runs[1];
  EXPECT_FALSE(follows.time_mode_pinned);
  EXPECT_TRUE(pinned.time_mode_pinned);
  EXPECT_EQ(std::count(follows.requires_caps.begin(), follows.requires_caps.end(), "lockstep"), 0)
      << "an unpinned run does not require lockstep";
  const ActuatorProfile emu = load_actuator_profile(profile("emulator"));
  const ActuatorProfile st = load_actuator_profile(profile("standin"));
  EXPECT_EQ(effective_time_mode(emu, follows), TimeMode::kLockstep);
  EXPECT_EQ(effective_time_mode(st, follows), TimeMode::kRealtime);
  const Negotiation ne = negotiate(emu, follows), ns = negotiate(st, follows), np = negotiate(st, pinned);
  EXPECT_EQ(ne.decision, Decision::kRun);
  EXPECT_EQ(ne.time_mode, TimeMode::kLockstep);
  EXPECT_FALSE(ne.safety.prerun_require_sensors) << "lockstep safety settings on the emulator";
  ASSERT_EQ(ns.decision, Decision::kRun) << ns.reason;
  EXPECT_EQ(ns.time_mode, TimeMode::kRealtime);
  EXPECT_TRUE(ns.safety.prerun_require_sensors) << "real-time safety settings on the stand-in";
  EXPECT_EQ(np.decision, Decision::kSkip) << "a pinned lockstep run stays emulator-only";
  EXPECT_NE(np.reason.find("lacks lockstep"), std::string::npos) << np.reason;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace finhil::bench
