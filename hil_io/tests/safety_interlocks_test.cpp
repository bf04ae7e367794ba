// Tests of the actuator safety interlocks (hil_io/include/finhil/hil_io/interlocks.hpp). Deterministic: a
// simulated actuator produces contract frames (through the real codec) on a virtual 1 ms clock; the
// supervisor sees them through a ContractReceiver, exactly as the controller node does.
#include "safety_test_support.hpp"

namespace finhil::hil_io {
namespace {
using namespace safety_test;

TEST(SafetyPreRun, HealthyDisabledActuatorPassesEveryCheck) {
  Loop L;
  L.run_ms(500);
  const PreRunReport r = L.sup.pre_run(L.now);
  EXPECT_TRUE(r.ok);
  for (std::size_t i = 0; i < kPreRunCheckCount; ++i)
    EXPECT_TRUE(r.checks[i].passed) << to_string(static_cast<PreRunCheck>(i));
  EXPECT_EQ(r.first_failure.reason, StopReason::kNone);
  EXPECT_EQ(r.pot_frames, 500U);
  EXPECT_EQ(r.heartbeats, 5U);
  EXPECT_EQ(r.state, ActuatorState::kDisabled);
}

TEST(SafetyPreRun, AmplifierIsNeverEnabledBeforeArm) {
  Loop L;
  for (int i = 0; i < 300; ++i) {
    L.tick_once();
    EXPECT_FALSE(L.last.enable);
    EXPECT_EQ(L.last.u_c_V, 0.0);
  }
  EXPECT_EQ(L.sup.phase(), SafetySupervisor::Phase::kPreRun);
}

struct PreRunCase {
  const char* name;
  void (*setup)(FakeActuator&, SafetyConfig&);
  StopReason expected;
  PreRunCheck check;
};

class SafetyPreRunFailure : public ::testing::TestWithParam<PreRunCase> {};

TEST_P(SafetyPreRunFailure, RefusesWithTheReason) {
  const auto& c = GetParam();
  SafetyConfig cfg;
  FakeActuator a;
  c.setup(a, cfg);
  Loop L(cfg);
  L.act = a;
  L.run_ms(500);
  const PreRunReport r = L.sup.pre_run(L.now);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_failure.reason, c.expected) << format_stop(r.first_failure);
  EXPECT_FALSE(r.checks[static_cast<std::size_t>(c.check)].passed);
  EXPECT_EQ(r.checks[static_cast<std::size_t>(c.check)].failure, c.expected);
  EXPECT_TRUE(is_pre_run(r.first_failure.reason));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, SafetyPreRunFailure,
    ::testing::Values(
        PreRunCase{"BusSilent",
                   [](FakeActuator& a, SafetyConfig&) { a.send_pot = a.send_tach = a.send_status = a.send_hb = false; },
                   StopReason::kPreRunBusSilent, PreRunCheck::kBusAlive},
        PreRunCase{"NoHeartbeat", [](FakeActuator& a, SafetyConfig&) { a.send_hb = false; },
                   StopReason::kPreRunNoHeartbeat, PreRunCheck::kHeartbeat},
        PreRunCase{"HeartbeatNotOperational", [](FakeActuator& a, SafetyConfig&) { a.nmt = NmtState::kStopped; },
                   StopReason::kPreRunNoHeartbeat, PreRunCheck::kHeartbeat},
        PreRunCase{"NoStatus", [](FakeActuator& a, SafetyConfig&) { a.send_status = false; },
                   StopReason::kPreRunNoStatus, PreRunCheck::kStatus},
        PreRunCase{"NoTachometerButRequired", [](FakeActuator& a, SafetyConfig&) { a.send_tach = false; },
                   StopReason::kPreRunNoSensor, PreRunCheck::kSensors},
        PreRunCase{"PotFault", [](FakeActuator& a, SafetyConfig&) { a.pot_status.fault = true; },
                   StopReason::kPreRunSensorFault, PreRunCheck::kSensorFlags},
        PreRunCase{"PotClipped", [](FakeActuator& a, SafetyConfig&) { a.pot_status.clip_high = true; },
                   StopReason::kPreRunSensorFault, PreRunCheck::kSensorFlags},
        PreRunCase{"AngleImplausible", [](FakeActuator& a, SafetyConfig&) { a.angle_rad = 1.2; },
                   StopReason::kPreRunImplausible, PreRunCheck::kPlausible},
        PreRunCase{"TachImplausible", [](FakeActuator& a, SafetyConfig&) { a.speed_radps = 500.0; },
                   StopReason::kPreRunImplausible, PreRunCheck::kPlausible},
        PreRunCase{"OutsideSoftLimits", [](FakeActuator& a, SafetyConfig&) { a.angle_rad = 30.0 * kDeg; },
                   StopReason::kPreRunOutOfRange, PreRunCheck::kInSoftLimits},
        PreRunCase{"AmplifierAlreadyEnabled", [](FakeActuator& a, SafetyConfig&) { a.state = ActuatorState::kEnabled; },
                   StopReason::kPreRunAmplifierEnabled, PreRunCheck::kAmplifierDisabled},
        PreRunCase{"ActuatorInFault", [](FakeActuator& a, SafetyConfig&) { a.state = ActuatorState::kFault; },
                   StopReason::kPreRunActuatorFault, PreRunCheck::kAmplifierDisabled},
        PreRunCase{"E2eErrors", [](FakeActuator& a, SafetyConfig&) { a.corrupt_crc = true; },
                   // every POT fails its CRC: no usable POT either, so the sensors check fails first
                   StopReason::kPreRunNoSensor, PreRunCheck::kSensors}),
    [](const ::testing::TestParamInfo<PreRunCase>& i) { return std::string(i.param.name); });

TEST(SafetyPreRun, E2eErrorsAloneAreReported) {
  Loop L;
  L.run_ms(300);
  L.act.corrupt_crc = true;
  L.run_ms(2);  // two bad POT frames (the next good one is OK_SOME_LOST), the rest healthy
  L.act.corrupt_crc = false;
  L.run_ms(100);
  const PreRunReport r = L.sup.pre_run(L.now);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.first_failure.reason, StopReason::kPreRunE2eErrors);
  EXPECT_EQ(r.checks[static_cast<std::size_t>(PreRunCheck::kE2eClean)].value, 2.0);
  L.sup.restart_pre_run(L.now);
  L.run_ms(300);
  EXPECT_TRUE(L.sup.pre_run(L.now).ok) << "a fresh window forgets the old errors";
}

TEST(SafetyPreRun, LockstepModeWithoutSensorsBeforeStart) {
  SafetyConfig cfg;
  cfg.prerun_require_sensors = false;
  Loop L(cfg);
  L.act.send_pot = L.act.send_tach = false;
  L.run_ms(300);
  EXPECT_TRUE(L.sup.pre_run(L.now).ok);
}

// -------------------------------------------------------------------------------------- soft limits
TEST(SafetySoftLimit, AngleBeyondLimitStopsAndDisablesWithinBound) {
  Loop L;
  L.start();
  L.run_ms(100);
  ASSERT_FALSE(L.sup.tripped());
  EXPECT_TRUE(L.last.enable);
  EXPECT_EQ(L.last.u_c_V, 2.0);
  // the fin drifts towards +28° and beyond, 0.05°/ms
  std::int64_t t_cross = -1;
  L.act.speed_radps = 0.05 * kDeg / 1e-3 / L.cfg.gear_ratio;  // the tachometer agrees with the drift
  for (int i = 0; i < 1000 && !L.sup.tripped(); ++i) {
    L.act.angle_rad += 0.05 * kDeg;
    const double on_wire = std::round(L.act.angle_rad / 5e-5) * 5e-5;  // Pot_Angle resolution
    if (t_cross < 0 && on_wire > L.cfg.angle_max_rad) t_cross = L.now;
    L.tick_once();
  }
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSoftLimitAngle);
  EXPECT_EQ(L.sup.event().t_ns, t_cross) << "trips on the first sample beyond the limit";
  EXPECT_GT(L.sup.event().value, L.cfg.angle_max_rad);
  EXPECT_DOUBLE_EQ(L.sup.event().limit, L.cfg.angle_max_rad);
  L.run_ms(200);
  // u_c = +2 V drives further into the +limit: zeroed at once, no ramp
  EXPECT_EQ(L.max_u_after_stop, 0.0);
  ASSERT_GE(L.first_disabled_after_stop, 0);
  EXPECT_LE(L.first_disabled_after_stop, L.sup.event().t_ns + kMs);
  EXPECT_FALSE(L.last.enable);
  EXPECT_NE(format_stop(L.sup.event()).find("soft_limit_angle"), std::string::npos);
}

TEST(SafetySoftLimit, CommandAwayFromTheLimitIsRampedDown) {
  Loop L;
  L.u_request = -3.0;  // pulling back from the +limit
  L.start();
  L.run_ms(5);
  L.act.angle_rad = 29.0 * kDeg;
  L.tick_once();
  ASSERT_EQ(L.sup.event().reason, StopReason::kSoftLimitAngle);
  const std::int64_t t0 = L.sup.event().t_ns;
  // mid-ramp: |u| = 3 V × (1 − 25/50)
  while (L.now < t0 + 25 * kMs) L.tick_once();
  L.tick_once();
  EXPECT_TRUE(L.last.enable);
  EXPECT_NEAR(L.last.u_c_V, -1.5, 1e-12);
  L.run_ms(100);
  ASSERT_GE(L.first_disabled_after_stop, 0);
  EXPECT_EQ(L.first_disabled_after_stop, t0 + 50 * kMs);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
}

TEST(SafetySoftLimit, DebounceNeedsConsecutiveSamples) {
  SafetyConfig cfg;
  cfg.limit_debounce_samples = 3;
  cfg.pot_tach_disagree_rad = 0.0;  // POT jumps while TACH reads 0: only the debounce is under test
  Loop L(cfg);
  L.start();
  L.act.angle_rad = 29.0 * kDeg;
  L.run_ms(2);
  L.act.angle_rad = 0.0;
  L.run_ms(5);
  EXPECT_FALSE(L.sup.tripped()) << "two violating samples < debounce 3";
  L.act.angle_rad = -29.0 * kDeg;
  L.run_ms(3);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSoftLimitAngle);
  EXPECT_DOUBLE_EQ(L.sup.event().limit, cfg.angle_min_rad);
}

TEST(SafetySoftLimit, RateFromTachometer) {
  SafetyConfig still_pot;  // TACH turns while POT stays: only the rate limit is under test
  still_pot.stuck_pot_motion_rad = still_pot.pot_tach_disagree_rad = 0.0;
  Loop L(still_pot);
  L.start();
  L.act.speed_radps = 300.0;  // fin 3 rad/s < 5.24 rad/s
  L.run_ms(20);
  EXPECT_FALSE(L.sup.tripped());
  EXPECT_NEAR(L.sup.fin_rate_radps(), 3.0, 0.02);
  SafetyConfig strict;
  strict.rate_max_radps = 3.2;
  Loop S(strict);
  S.start();
  S.act.speed_radps = -340.0;
  S.tick_once();
  ASSERT_TRUE(S.sup.tripped());
  EXPECT_EQ(S.sup.event().reason, StopReason::kSoftLimitRate);
  EXPECT_NEAR(S.sup.event().value, -3.4, 0.01);
  EXPECT_DOUBLE_EQ(S.sup.event().limit, -3.2);
  S.run_ms(100);
  EXPECT_LE(S.first_disabled_after_stop, S.bound_ns());
}

TEST(SafetySoftLimit, RateFromPotentiometerWithoutTachometer) {
  SafetyConfig cfg;
  cfg.use_tachometer = false;
  cfg.rate_max_radps = 2.0;
  Loop L(cfg);
  L.act.send_tach = false;
  L.start();
  // 1.5 rad/s at the fin: 1.5e-3 rad per 1 ms sample
  for (int i = 0; i < 50; ++i) {
    L.act.angle_rad += 1.5e-3;
    L.tick_once();
  }
  EXPECT_FALSE(L.sup.tripped());
  EXPECT_NEAR(L.sup.fin_rate_radps(), 1.5, 0.02);
  for (int i = 0; i < 50 && !L.sup.tripped(); ++i) {
    L.act.angle_rad -= 2.5e-3;  // −2.5 rad/s
    L.tick_once();
  }
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSoftLimitRate);
  EXPECT_LT(L.sup.event().value, -2.0);
}

TEST(SafetySensors, AngleOutsidePotRangeIsImplausible) {
  Loop L;
  L.start();
  L.act.angle_rad = 1.3;  // beyond the ±35° potentiometer
  L.tick_once();
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSensorOutOfRange);
  EXPECT_EQ(L.sup.event().message, MessageId::kPotentiometer);
  L.run_ms(100);
  ASSERT_GE(L.first_disabled_after_stop, 0);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
}

TEST(SafetySensors, TachometerLossFallsBackToThePotentiometer) {
  Loop L;
  L.start();
  L.act.speed_radps = 100.0;
  L.run_ms(5);
  L.act.send_tach = false;  // the tachometer is lost: no stop by default, the rate now comes from the POT
  L.run_ms(200);
  EXPECT_FALSE(L.sup.tripped()) << format_stop(L.sup.event());
  for (int i = 0; i < 50 && !L.sup.tripped(); ++i) {
    L.act.angle_rad += 6e-3;  // 6 rad/s at the fin > 5.24 rad/s
    L.tick_once();
  }
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSoftLimitRate);
  EXPECT_EQ(L.sup.event().message, MessageId::kPotentiometer) << "rate from the potentiometer";

  SafetyConfig strict;
  strict.tach_loss_stops = true;
  Loop S(strict);
  S.start();
  S.act.send_tach = false;
  S.run_ms(100);
  ASSERT_TRUE(S.sup.tripped());
  EXPECT_EQ(S.sup.event().reason, StopReason::kSensorStale);
  EXPECT_EQ(S.sup.event().message, MessageId::kTachometer);
}

TEST(SafetyRunResolution, CardLockstepAndTachometer) {
  SafetyConfig base;
  base.angle_max_rad = 0.5;
  RunSafetyInputs in;
  in.gear_ratio = 0.02;
  in.sensors_from_card = true;
  in.card_pot_min_rad = -0.3;
  in.card_pot_max_rad = 0.4;
  in.card_tach_present = true;
  in.controller_uses_tachometer = false;
  in.lockstep = true;
  in.control_period_s = 0.002;
  const SafetyConfig s = resolve_for_run(base, in);
  EXPECT_EQ(s.gear_ratio, 0.02);
  EXPECT_EQ(s.pot_range_min_rad, -0.3);
  EXPECT_EQ(s.angle_max_rad, 0.4) << "soft limit clamped into the card's potentiometer range";
  EXPECT_EQ(s.angle_min_rad, -0.3);
  EXPECT_FALSE(s.use_tachometer) << "the controller does not read TACH (the node filters it out)";
  EXPECT_EQ(s.pot_rate_hz, 500.0) << "lockstep: Pot_Tick counts control ticks";
  EXPECT_FALSE(s.prerun_require_sensors);
  EXPECT_EQ(s.prerun_min_sensor_frames, 1U);
  EXPECT_EQ(validate(s), "");
  in.sensors_from_card = false;
  in.lockstep = false;
  const SafetyConfig e = resolve_for_run(base, in);
  EXPECT_EQ(e.pot_range_max_rad, base.pot_range_max_rad) << "declared sensors stay";
  EXPECT_EQ(e.pot_rate_hz, base.pot_rate_hz);
  EXPECT_TRUE(e.prerun_require_sensors);
}

TEST(SafetySensors, FaultFlagStops) {
  Loop L;
  L.start();
  L.act.pot_status.fault = true;
  L.tick_once();
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSensorFault);
  EXPECT_EQ(L.sup.event().value, 1.0);
}

// -------------------------------------------------------------------------------------- E2E burst
TEST(SafetyE2e, BurstOfBadCrcStops) {
  Loop L;
  L.start();
  // 4 bad POT frames (< 5) spread out: no trip
  for (int i = 0; i < 4; ++i) {
    L.act.corrupt_crc = true;
    L.tick_once();
    L.act.corrupt_crc = false;
    L.run_ms(200);
  }
  EXPECT_FALSE(L.sup.tripped()) << format_stop(L.sup.event());
  L.act.corrupt_crc = true;
  std::int64_t t_fifth = -1;
  for (int i = 0; i < 5; ++i) {
    t_fifth = L.now;
    L.tick_once();
  }
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kE2eBurst);
  EXPECT_EQ(L.sup.event().t_ns, t_fifth) << "trips on the N-th error in the window";
  L.run_ms(100);
  ASSERT_GE(L.first_disabled_after_stop, 0);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
  EXPECT_EQ(L.sup.e2e_errors(), 4U + 5U + 100U) << "every bad frame counted (the actuator keeps corrupting)";
}

TEST(SafetyE2e, BurstDetectorWindowEdges) {
  BurstDetector b(3, 10 * kMs);
  EXPECT_FALSE(b.on_error(0));
  EXPECT_FALSE(b.on_error(5 * kMs));
  EXPECT_TRUE(b.on_error(10 * kMs)) << "3 within 10 ms (inclusive)";
  EXPECT_FALSE(b.on_error(21 * kMs)) << "5, 10, 21: span 16 ms";
  EXPECT_EQ(b.in_window(21 * kMs), 1U) << "10 is 11 ms before 21";
  EXPECT_FALSE(b.on_error(22 * kMs)) << "10, 21, 22: span 12 ms";
  EXPECT_TRUE(b.on_error(25 * kMs)) << "21, 22, 25: span 4 ms";
}

TEST(SafetyE2e, BurstDetectorSingleError) {
  BurstDetector b(1, kMs);
  EXPECT_TRUE(b.on_error(7));
  EXPECT_EQ(b.total(), 1U);
}

// -------------------------------------------------------------------------------------- node loss
TEST(SafetyNodeLoss, SensorFramesStopTripAfterTimeout) {
  Loop L;
  L.start();
  L.run_ms(10);
  const std::int64_t t_last = L.now - kMs;  // the last POT was sent in the previous tick
  L.act.send_pot = L.act.send_tach = false;
  L.run_ms(200);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kSensorStale);
  const auto timeout = static_cast<std::int64_t>(L.cfg.sensor_timeout_s * 1e9);
  EXPECT_GT(L.sup.event().t_ns, t_last + timeout);
  EXPECT_LE(L.sup.event().t_ns, t_last + timeout + kMs) << "detected within one poll period of the timeout";
  ASSERT_GE(L.first_disabled_after_stop, 0);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
  EXPECT_LE(L.first_disabled_after_stop, t_last + timeout + 50 * kMs + 2 * kMs);
}

TEST(SafetyNodeLoss, HeartbeatLossTrips) {
  Loop L;
  L.start();
  L.act.send_hb = false;
  L.run_ms(500);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kActuatorHeartbeatLost);
  EXPECT_GT(L.sup.event().value, L.cfg.heartbeat_timeout_s);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
}

TEST(SafetyNodeLoss, HeartbeatStoppedStateTrips) {
  Loop L;
  L.start();
  L.act.nmt = NmtState::kStopped;
  L.run_ms(150);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kActuatorHeartbeatLost);
  EXPECT_EQ(L.sup.event().value, static_cast<double>(NmtState::kStopped));
}

TEST(SafetyNodeLoss, StatusStaleTrips) {
  Loop L;
  L.start();
  L.act.send_status = false;
  L.run_ms(200);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kStatusStale);
}

TEST(SafetyNodeLoss, ActuatorFaultStateTrips) {
  Loop L;
  L.start();
  L.run_ms(30);
  L.act.state = ActuatorState::kFault;
  L.act.faults.watchdog_tripped = true;
  L.act.faults.safe_state = true;
  L.run_ms(20);
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kActuatorFault);
  EXPECT_EQ(L.sup.event().value, 3.0);
}

// -------------------------------------------------------------------------------------- external stops
TEST(SafetyAbort, OperatorAbortRampsThenDisables) {
  Loop L;
  L.start();
  L.run_ms(10);
  const std::int64_t t0 = L.now;
  L.sup.request_stop(StopReason::kOperatorAbort, t0);
  L.run_ms(100);
  EXPECT_EQ(L.sup.event().reason, StopReason::kOperatorAbort);
  EXPECT_EQ(L.sup.event().t_ns, t0);
  EXPECT_NEAR(L.max_u_after_stop, 2.0, 1e-12) << "starts from the last command";
  EXPECT_EQ(L.first_disabled_after_stop, t0 + 50 * kMs);
  EXPECT_FALSE(L.last.enable);
  EXPECT_EQ(L.last.u_c_V, 0.0);
  // first stop wins
  L.sup.request_stop(StopReason::kNodeLost, L.now);
  EXPECT_EQ(L.sup.event().reason, StopReason::kOperatorAbort);
}

TEST(SafetySoftLimit, TripBeforeAnyCommandDisablesAtOnce) {
  Loop L;
  L.u_request = -3.0;
  L.start();
  L.act.angle_rad = 29.0 * kDeg;  // already beyond the limit in the first running cycle
  L.tick_once();
  ASSERT_EQ(L.sup.event().reason, StopReason::kSoftLimitAngle);
  EXPECT_EQ(L.first_disabled_after_stop, L.sup.event().t_ns) << "nothing was commanded yet: nothing to ramp";
}

TEST(SafetyAbort, StopBeforeArmNeverEnables) {
  Loop L;
  L.run_ms(100);
  L.sup.request_stop(StopReason::kBenchAbort, L.now);
  L.run_ms(100);
  EXPECT_EQ(L.max_u_after_stop, 0.0);
  EXPECT_EQ(L.first_disabled_after_stop, L.sup.event().t_ns);
}

TEST(SafetyAbort, NonFiniteCommandIsAnInternalError) {
  Loop L;
  L.start();
  L.run_ms(5);
  L.u_request = std::nan("");
  L.tick_once();
  ASSERT_TRUE(L.sup.tripped());
  EXPECT_EQ(L.sup.event().reason, StopReason::kInternalError);
  EXPECT_FALSE(L.last.enable && !std::isfinite(L.last.u_c_V));
  L.run_ms(60);
  EXPECT_LE(L.first_disabled_after_stop, L.bound_ns());
}

}  // namespace
}  // namespace finhil::hil_io
