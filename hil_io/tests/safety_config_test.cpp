// Tests of the safety configuration, contract vectors, ramp-down, stop reasons, sensor plausibility, pre-run
// frame names, fault reset and declared calibration (hil_io/include/finhil/hil_io/interlocks.hpp), on the same
// simulated actuator as safety_interlocks_test.cpp.
#include "safety_test_support.hpp"

namespace finhil::hil_io {
namespace {
using namespace safety_test;

// -------------------------------------------------------------------------------------- contract vectors
// The worked examples of docs/actuator-contract.md §E2E (computed there by the independent Python stand-in):
// the C++ codec must produce the same bytes, so the vendor document cannot drift from the implementation.
std::string hex(const CanFrame& f) {
  std::string s;
  char b[4];
  for (std::size_t i = 0; i < f.dlc; ++i) {
    std::snprintf(b, sizeof b, i ? " %02X" : "%02X", f.data[i]);
    s += b;
  }
  return s;
}

TEST(SafetyContractVectors, DocumentedFramesMatchTheCodec) {
  CanFrame f;
  AmplifierCommand a;
  a.counter = 3;
  a.enable = true;
  a.tick = 0x1234;
  a.u_c_V = 1.5;
  ASSERT_EQ(encode(a, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "34 13 34 12 DC 05");
  a = {};
  a.counter = 14;
  a.fault_reset = true;
  ASSERT_EQ(encode(a, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "00 2E 00 00 00 00");
  PotentiometerFrame p;
  p.tick = 1;
  p.counts = 2048;
  p.angle_rad = 0.1;
  ASSERT_EQ(encode(p, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "10 00 01 00 00 08 D0 07");
  TachometerFrame t;
  // −100 rad/s of the motor through the shipped tachometer (3 V/krpm, ±10 V, 12 bit signed) is −586 counts
  t.tick = 1;
  t.counts = -586;
  t.speed_radps = -100.0;
  SafetyConfig tach_cal;
  tach_cal.tach_range_radps = 10.0 / 3.0 * 1000.0 * 2.0 * M_PI / 60.0;  // 3 V/krpm at ±10 V
  EXPECT_NEAR(tach_counts_to_speed(tach_cal, t.counts), t.speed_radps, 0.5 * tach_cal.tach_range_radps / 2047.0);
  ASSERT_EQ(encode(t, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "58 00 01 00 B6 FD 78 EC");
  t.tick = 0x1234;
  ASSERT_EQ(encode(t, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "1D 00 34 12 B6 FD 78 EC");
  ActuatorStatusFrame st;
  st.counter = 5;
  st.state = ActuatorState::kFault;
  st.tick = 7;
  st.faults.watchdog_tripped = true;
  st.faults.safe_state = true;
  st.e2e_error_count = 2;
  ASSERT_EQ(encode(st, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "0A 35 07 00 24 02 00 00");
  st = {};
  st.state = ActuatorState::kDisabled;
  ASSERT_EQ(encode(st, f), EncodeStatus::kOk);
  EXPECT_EQ(hex(f), "99 10 00 00 00 00 00 00");
}

// -------------------------------------------------------------------------------------- pieces
TEST(SafetyRampDown, LinearAndBlocked) {
  RampDown r(0.1);
  EXPECT_FALSE(r.command(0).enable);
  r.start(1000 * kMs, 4.0);
  EXPECT_NEAR(r.command(1000 * kMs).u_c_V, 4.0, 1e-12);
  EXPECT_NEAR(r.command(1025 * kMs).u_c_V, 3.0, 1e-12);
  EXPECT_NEAR(r.command(1075 * kMs).u_c_V, 1.0, 1e-12);
  EXPECT_TRUE(r.command(1099 * kMs).enable);
  EXPECT_FALSE(r.command(1100 * kMs).enable);
  EXPECT_EQ(r.disable_at_ns(), 1100 * kMs);
  RampDown b(0.1);
  b.start(0, -4.0, -1);
  EXPECT_FALSE(b.command(0).enable) << "−4 V drives into the violated −limit: off at once";
  RampDown c(0.1);
  c.start(0, -4.0, +1);
  EXPECT_TRUE(c.command(kMs).enable);
}

TEST(SafetyConfigCheck, ValidateNamesTheProblem) {
  EXPECT_EQ(validate(SafetyConfig{}), "");
  SafetyConfig c;
  c.angle_max_rad = -1.0;
  EXPECT_NE(validate(c).find("angle_min_rad"), std::string::npos);
  c = {};
  c.angle_max_rad = 0.7;  // beyond the pot range
  EXPECT_NE(validate(c).find("potentiometer range"), std::string::npos);
  c = {};
  c.e2e_burst_errors = 0;
  EXPECT_NE(validate(c).find("e2e_burst_errors"), std::string::npos);
  c = {};
  c.ramp_time_s = -0.1;
  EXPECT_NE(validate(c).find("ramp_time_s"), std::string::npos);
  c = {};
  c.sensor_timeout_s = 0.0;
  EXPECT_NE(validate(c).find("sensor_timeout_s"), std::string::npos);
}

TEST(SafetyConfigCheck, KeyValueRoundTrip) {
  SafetyConfig c;
  c.angle_min_rad = -0.3;
  c.angle_max_rad = 0.1 + 0.2;  // not exactly 0.3: %.17g must round-trip
  c.use_tachometer = false;
  c.e2e_burst_errors = 7;
  c.limit_debounce_samples = 2;
  SafetyConfig d;
  ASSERT_EQ(parse_kv(to_kv(c), d), "");
  EXPECT_EQ(d.angle_max_rad, c.angle_max_rad);
  EXPECT_EQ(d.angle_min_rad, -0.3);
  EXPECT_FALSE(d.use_tachometer);
  EXPECT_EQ(d.e2e_burst_errors, 7U);
  EXPECT_EQ(d.limit_debounce_samples, 2);
  EXPECT_EQ(to_kv(d), to_kv(c));
  SafetyConfig e;
  EXPECT_NE(parse_kv("bogus=1", e).find("unknown key 'bogus'"), std::string::npos);
  EXPECT_NE(parse_kv("ramp_time_s=abc", e).find("expected a number"), std::string::npos);
  EXPECT_NE(parse_kv("use_tachometer=2", e).find("0 or 1"), std::string::npos);
  EXPECT_NE(parse_kv("angle_max_rad=-1", e).find("angle_min_rad"), std::string::npos) << "validated";
  EXPECT_EQ(to_kv(e), to_kv(SafetyConfig{})) << "a failed parse leaves the config unchanged";
  EXPECT_EQ(parse_kv("ramp_time_s=0.2", e), "");
  EXPECT_EQ(e.ramp_time_s, 0.2);
}

TEST(SafetyReasons, NamesRoundTripAndAreUnique) {
  for (std::size_t i = 0; i < kStopReasonCount; ++i) {
    const auto r = static_cast<StopReason>(i);
    StopReason back = StopReason::kNone;
    ASSERT_TRUE(stop_reason_from_string(to_string(r), back)) << to_string(r);
    EXPECT_EQ(back, r);
    EXPECT_STRNE(describe(r), "unknown stop reason");
    for (std::size_t j = 0; j < i; ++j) EXPECT_STRNE(to_string(r), to_string(static_cast<StopReason>(j)));
  }
  StopReason x;
  EXPECT_FALSE(stop_reason_from_string("no_such_reason", x));
  EXPECT_TRUE(is_pre_run(StopReason::kPreRunE2eErrors));
  EXPECT_FALSE(is_pre_run(StopReason::kSoftLimitAngle));
  const std::string s = format_stop(StopEvent{StopReason::kSoftLimitAngle, 1'500'000'000, 0.5, 0.4887, MessageId::kPotentiometer});
  EXPECT_NE(s.find("28.00 deg"), std::string::npos) << s;
  EXPECT_NE(s.find("t=1.500000 s"), std::string::npos) << s;
}

// -------------------------------------------------------------------------------------- sensor plausibility
TEST(SafetyPlausibility, ConsistentPotAndTachDoNotTrip) {
  Loop L;
  L.start();
  for (int i = 0; i < 1000; ++i) {  // 1 s of a 2 Hz sine, 5 deg at the fin: POT and TACH agree
    const double t = static_cast<double>(i) * 1e-3, w = 2.0 * M_PI * 2.0;
    L.act.angle_rad = 5.0 * kDeg * std::sin(w * t);
    L.act.speed_radps = 5.0 * kDeg * w * std::cos(w * t) / L.cfg.gear_ratio;
    L.tick_once();
  }
  EXPECT_FALSE(L.sup.tripped()) << format_stop(L.sup.event());
}

TEST(SafetyPlausibility, StuckPotWhileTachSaysTheFinMoves) {
  Loop L;
  L.start();
  L.act.speed_radps = 100.0;  // motor: 1 rad/s at the fin; POT stays at 0
  L.run_ms(40);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSensorStuck);
  EXPECT_EQ(L.sup.event().message, MessageId::kPotentiometer);
  EXPECT_LE(L.sup.event().t_ns, 500 * kMs + 20 * kMs) << "1 deg of TACH motion takes 17.5 ms";
  const std::string text = format_stop(L.sup.event());
  EXPECT_NE(text.find("sensor_stuck"), std::string::npos) << text;
  EXPECT_NE(text.find("POT within 1 LSB while TACH"), std::string::npos) << text;
  L.run_ms(100);
  ASSERT_GE(L.first_disabled_after_stop, 0);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
}

TEST(SafetyPlausibility, StuckPotUnderASaturatedCommandWithoutTach) {
  SafetyConfig c;
  c.use_tachometer = false;
  Loop M(c);
  M.act.send_tach = false;
  M.start();
  M.u_request = 2.0;  // a moderate command on a still pot is no evidence (the fin may be held by its load)
  M.run_ms(1000);
  EXPECT_FALSE(M.sup.tripped()) << format_stop(M.sup.event());
  M.u_request = 10.0;
  M.run_ms(199);
  EXPECT_FALSE(M.sup.tripped());
  M.run_ms(3);
  ASSERT_TRUE(M.sup.tripped());
  EXPECT_EQ(M.sup.event().reason, StopReason::kSensorStuck);
  EXPECT_NE(format_stop(M.sup.event()).find("under a command"), std::string::npos);
}

TEST(SafetyPlausibility, PotTachDisagreementNamesTach) {
  Loop L;
  L.start();
  for (int i = 0; i < 100 && !L.sup.tripped(); ++i) {
    L.act.angle_rad += 2e-3;     // POT: 2 rad/s at the fin
    L.act.speed_radps = 50.0;    // TACH × gear: 0.5 rad/s
    L.tick_once();
  }
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSensorDisagreement);
  EXPECT_EQ(L.sup.event().message, MessageId::kTachometer);
  // (2 − 0.5) rad/s · t exceeds the 0.035 rad bound after ~24 ms: the first sample beyond it trips
  EXPECT_GT(L.sup.event().value, 0.035);
  EXPECT_LT(L.sup.event().value, 0.035 + 1.6e-3);
}

TEST(SafetyPlausibility, EndStopFlagStops) {
  Loop L;
  L.start();
  L.act.faults.end_stop_pos = true;
  L.run_ms(11);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kEndStop);
  EXPECT_NE(format_stop(L.sup.event()).find("ACT_STATUS St_EndStopPos"), std::string::npos);
  SafetyConfig off;
  off.end_stop_stops = false;
  Loop M(off);
  M.start();
  M.act.faults.end_stop_neg = true;
  M.run_ms(50);
  EXPECT_FALSE(M.sup.tripped());
}

// -------------------------------------------------------------------------------------- frame names
TEST(SafetyPreRunNames, TachProblemsNameTach) {
  SafetyConfig c;
  Loop L(c);
  L.act.tach_status.clip_high = true;
  L.run_ms(500);
  PreRunReport r = L.sup.pre_run(L.now);
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.first_failure.reason, StopReason::kPreRunSensorFault);
  EXPECT_EQ(r.first_failure.message, MessageId::kTachometer);
  EXPECT_NE(format_stop(r.first_failure).find("TACH flags 0x4"), std::string::npos) << format_stop(r.first_failure);

  c.prerun_min_sensor_frames = 10;
  Loop M(c);
  M.act.send_tach = false;
  M.run_ms(500);
  r = M.sup.pre_run(M.now);
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.first_failure.reason, StopReason::kPreRunNoSensor);
  EXPECT_NE(format_stop(r.first_failure).find("0 usable TACH frames, need 10"), std::string::npos)
      << format_stop(r.first_failure);
}

// -------------------------------------------------------------------------------------- fault reset
TEST(SafetyFaultReset, LatchedFaultIsResetWhenTheProfileAllowsIt) {
  for (const bool allowed : {false, true}) {
    SafetyConfig c;
    c.fault_reset = allowed;
    Loop L(c);
    L.act.state = ActuatorState::kFault;
    std::uint32_t resets = 0;
    for (int i = 0; i < 500; ++i) {
      L.tick_once();
      EXPECT_FALSE(L.last.enable);
      if (L.last.fault_reset) {
        ++resets;
        L.act.state = ActuatorState::kDisabled;  // the actuator honours Amp_Enable = 0 + Amp_FaultReset = 1
      }
    }
    const PreRunReport r = L.sup.pre_run(L.now);
    EXPECT_EQ(r.ok, allowed) << format_stop(r.first_failure);
    EXPECT_EQ(L.sup.fault_reset_done(), allowed);
    EXPECT_EQ(resets > 0, allowed);
    EXPECT_EQ(L.sup.fault_resets_sent(), resets);
    if (!allowed) {
      EXPECT_EQ(r.first_failure.reason, StopReason::kPreRunActuatorFault);
    }
  }
}

// -------------------------------------------------------------------------------------- calibration
TEST(SafetyCalibration, CountsToSiFollowTheDeclaredAdc) {
  SafetyConfig c;  // 12 bit over ±35°
  EXPECT_NEAR(pot_counts_to_angle(c, 0), -35.0 * kDeg, 1e-12);
  EXPECT_NEAR(pot_counts_to_angle(c, 4095), 35.0 * kDeg, 1e-12);
  EXPECT_NEAR(pot_lsb_rad(c), 70.0 * kDeg / 4095.0, 1e-15);
  c.pot_adc_bits = 14;
  c.pot_offset_rad = -2.0 * kDeg;
  EXPECT_NEAR(pot_counts_to_angle(c, 16383), 33.0 * kDeg, 1e-12);
  EXPECT_NEAR(pot_counts_to_angle(c, 8192), (-35.0 + 70.0 * 8192.0 / 16383.0 - 2.0) * kDeg, 1e-12);
  c.tach_adc_bits = 12;
  c.tach_range_radps = 349.0;
  c.tach_gain = 0.5;
  EXPECT_NEAR(tach_counts_to_speed(c, -2047), -174.5, 1e-9);
  SafetyConfig d;
  ASSERT_EQ(parse_kv(to_kv(c), d), "");
  EXPECT_EQ(to_kv(d), to_kv(c));
  EXPECT_EQ(d.pot_adc_bits, 14U);
  EXPECT_NE(parse_kv("pot_adc_bits=17", d).find("pot_adc_bits"), std::string::npos);
  EXPECT_NE(parse_kv("pot_gain=0", d).find("pot_gain"), std::string::npos);
}

}  // namespace
}  // namespace finhil::hil_io
