// Tests of the actuator safety interlocks (hil_io/include/finhil/hil_io/interlocks.hpp). Deterministic: a
// simulated actuator produces contract frames (through the real codec) on a virtual 1 ms clock; the
// supervisor sees them through a ContractReceiver, exactly as the controller node does.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/interlocks.hpp"

namespace finhil::hil_io {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr double kDeg = 0.017453292519943295;

/// A simulated actuator: POT + TACH every 1 ms, ACT_STATUS every 10 ms, HB every 100 ms.
struct FakeActuator {
  double angle_rad = 0.0;
  double speed_radps = 0.0;  // motor speed
  ActuatorState state = ActuatorState::kDisabled;
  NmtState nmt = NmtState::kOperational;
  SensorStatus pot_status{}, tach_status{};
  bool send_pot = true, send_tach = true, send_status = true, send_hb = true;
  bool corrupt_crc = false;  // flip a payload bit after the CRC was computed
  ActuatorFaults faults{};
  AliveCounter pot_ctr, tach_ctr, st_ctr;
  std::uint16_t tick = 0;

  template <typename Sink>
  void step(std::int64_t now_ns, Sink&& sink) {
    const auto ms = now_ns / kMs;
    CanFrame f;
    if (send_pot) {
      PotentiometerFrame p;
      p.counter = pot_ctr.next();
      p.status = pot_status;
      p.tick = tick;
      p.counts = 2048;
      p.angle_rad = angle_rad;
      (void)encode(p, f);
      if (corrupt_crc) f.data[7] ^= 0x01U;
      sink(f);
    }
    if (send_tach) {
      TachometerFrame t;
      t.counter = tach_ctr.next();
      t.tick = tick;
      t.status = tach_status;
      t.speed_radps = speed_radps;
      (void)encode(t, f);
      sink(f);
    }
    if (send_status && ms % 10 == 0) {
      ActuatorStatusFrame s;
      s.counter = st_ctr.next();
      s.state = state;
      s.tick = tick;
      s.faults = faults;
      (void)encode(s, f);
      sink(f);
    }
    if (send_hb && ms % 100 == 0) {
      HeartbeatFrame h{NodeId::kActuator, nmt};
      (void)encode(h, f);
      sink(f);
    }
    ++tick;
  }
};

struct Loop {
  SafetyConfig cfg;
  FakeActuator act;
  ContractReceiver rx{0};
  SafetySupervisor sup{cfg, 0};
  std::int64_t now = 0;
  double u_request = 2.0;
  AmpOutput last{};
  std::int64_t first_disabled_after_stop = -1;
  double max_u_after_stop = 0.0;

  explicit Loop(const SafetyConfig& c = {}) : cfg(c), rx(0), sup(c, 0) {}

  void tick_once() {
    act.step(now, [&](const CanFrame& f) {
      const FrameCheck chk = rx.on_frame(f, now);
      sup.on_frame(chk, rx, now);
    });
    (void)sup.poll(now);
    last = sup.command(now, u_request);
    if (last.stopping) {
      if (!last.enable && first_disabled_after_stop < 0) first_disabled_after_stop = now;
      if (last.enable) max_u_after_stop = std::max(max_u_after_stop, std::fabs(last.u_c_V));
    }
    now += kMs;
  }
  void run_ms(int n) {
    for (int i = 0; i < n; ++i) tick_once();
  }
  /// 500 ms healthy pre-run, then arm.
  void start() {
    run_ms(500);
    const PreRunReport pr = sup.pre_run(now);
    ASSERT_TRUE(pr.ok) << format_stop(pr.first_failure);
    sup.arm(now);
    act.state = ActuatorState::kEnabled;
  }
  /// The stated bound: disable ≤ t_detect + ramp_time + one control period.
  [[nodiscard]] std::int64_t bound_ns() const {
    return sup.event().t_ns + static_cast<std::int64_t>(std::llround(cfg.ramp_time_s * 1e9)) + kMs;
  }
};

// -------------------------------------------------------------------------------------- pre-run checks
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
