// Loop latency and fault resets from CAN frames (bench/src/bus_timing.cpp): matching by (Amp_Tick,
// Amp_Counter), Ap_Age subtracted, only the first echo counted, no echo → not measured; a Fault reset with
// its fault, frame count and time to Disabled.
#include <gtest/gtest.h>

#include <cmath>

#include "finhil/bench/bus_timing.hpp"
#include "finhil/hil_io/codec.hpp"

namespace finhil::bench {
namespace {

constexpr std::int64_t kMs = 1'000'000;

hil_io::CanFrame amp(std::int64_t t_ns, std::uint16_t tick, std::uint8_t ctr, bool enable = true, bool reset = false) {
  hil_io::CanFrame f;
  EXPECT_EQ(hil_io::encode(hil_io::AmplifierCommand{ctr, enable, reset, tick, 1.0}, f), hil_io::EncodeStatus::kOk);
  f.timestamp_ns = t_ns;
  return f;
}

hil_io::CanFrame echo(std::int64_t t_ns, std::uint16_t cmd_tick, std::uint8_t cmd_ctr, double age_s, bool valid = true) {
  hil_io::AppliedCommandFrame a;
  a.valid = valid;
  a.enable = true;
  a.cmd_tick = cmd_tick;
  a.cmd_counter = cmd_ctr;
  a.age_s = age_s;
  hil_io::CanFrame f;
  EXPECT_EQ(hil_io::encode(a, f), hil_io::EncodeStatus::kOk);
  f.timestamp_ns = t_ns;
  return f;
}

hil_io::CanFrame status(std::int64_t t_ns, hil_io::ActuatorState s, bool watchdog = false) {
  hil_io::ActuatorStatusFrame st;
  st.state = s;
  st.faults.watchdog_tripped = watchdog;
  st.faults.safe_state = s == hil_io::ActuatorState::kFault;
  hil_io::CanFrame f;
  EXPECT_EQ(hil_io::encode(st, f), hil_io::EncodeStatus::kOk);
  f.timestamp_ns = t_ns;
  return f;
}

// A drive that applies each command `delay` after it is on the bus and echoes it in its next 1 kHz frame.
std::vector<hil_io::CanFrame> drive(std::int64_t delay_ns, int ticks) {
  std::vector<hil_io::CanFrame> v;
  for (int k = 0; k < ticks; ++k) {
    const std::int64_t t_cmd = k * kMs + 300'000;  // 0.3 ms after the sample of tick k
    v.push_back(amp(t_cmd, static_cast<std::uint16_t>(k), static_cast<std::uint8_t>(k % 15)));
  }
  std::vector<hil_io::CanFrame> out;
  std::size_t next = 0;
  int last_applied = -1;
  for (int j = 0; j < ticks + 10; ++j) {  // the actuator's frames at j ms (+ 20 us on the bus)
    const std::int64_t t_frame = j * kMs;
    while (next < v.size() && v[next].timestamp_ns < t_frame) out.push_back(v[next++]);
    for (int k = last_applied + 1; k < ticks && k * kMs + 300'000 + delay_ns <= t_frame; ++k) last_applied = k;
    if (last_applied >= 0) {
      const std::int64_t applied_at = last_applied * kMs + 300'000 + delay_ns;
      out.push_back(echo(t_frame + 20'000, static_cast<std::uint16_t>(last_applied),
                         static_cast<std::uint8_t>(last_applied % 15), static_cast<double>(t_frame - applied_at) * 1e-9));
    }
  }
  return out;
}

TEST(BusTiming, LoopLatencyIsTheEchoedApplicationOnTheBusClock) {
  const BusTiming t = bus_timing(drive(100'000, 200));  // applied 0.1 ms after the command
  EXPECT_EQ(t.latency.commands, 200U);
  EXPECT_EQ(t.latency.echoed, 200U);
  EXPECT_NEAR(t.latency.p50_ms, 0.12, 1e-6);  // + the echo frame's 20 us on the bus
  EXPECT_NEAR(t.latency.max_ms, 0.12, 1e-6);
}

TEST(BusTiming, FiveMillisecondsLateApplicationIsMeasured) {
  const BusTiming t = bus_timing(drive(5 * kMs, 200));
  EXPECT_EQ(t.latency.echoed, 200U);
  EXPECT_NEAR(t.latency.p50_ms, 5.02, 1e-6);
  EXPECT_NEAR(t.latency.p99_ms, 5.02, 1e-6);
}

TEST(BusTiming, OnlyTheFirstEchoOfAValidCommandCounts) {
  std::vector<hil_io::CanFrame> v{amp(0, 7, 3), echo(1 * kMs, 7, 3, 0.0005), echo(2 * kMs, 7, 3, 0.0015),
                                  echo(3 * kMs, 8, 4, 0.0),        // a command the listener never saw
                                  amp(3 * kMs, 9, 5), echo(4 * kMs, 9, 5, 0.0, false)};  // Ap_Valid = 0
  const BusTiming t = bus_timing(v);
  EXPECT_EQ(t.latency.commands, 2U);
  EXPECT_EQ(t.latency.echo_frames, 4U);
  EXPECT_EQ(t.latency.echoed, 1U);
  EXPECT_NEAR(t.latency.max_ms, 0.5, 1e-9);
}

TEST(BusTiming, NoEchoFrameMeansNotMeasured) {
  std::vector<hil_io::CanFrame> v{amp(0, 1, 1), amp(kMs, 2, 2)};
  const BusTiming t = bus_timing(v);
  EXPECT_FALSE(t.latency.measured());
  EXPECT_TRUE(std::isnan(t.latency.p50_ms));
  EXPECT_EQ(loop_latency_json(t.latency)["p50_ms"], nullptr);
  EXPECT_EQ(loop_latency_json(t.latency)["source"], "not measured: no ACT_APPLIED frame on the bus");
}

TEST(BusTiming, FaultResetNamesTheFaultAndTheTimeToDisabled) {
  using S = hil_io::ActuatorState;
  std::vector<hil_io::CanFrame> v{status(0, S::kFault, true),
                                  amp(10 * kMs, 0, 0, false, false),  // Amp_Enable = 0 alone resets nothing
                                  amp(20 * kMs, 0, 1, false, true), amp(21 * kMs, 0, 2, false, true),
                                  status(23 * kMs, S::kDisabled), amp(24 * kMs, 0, 3, false, true),
                                  amp(520 * kMs, 1, 4, true, false)};
  const BusTiming t = bus_timing(v);
  ASSERT_EQ(t.fault_resets.size(), 1U);
  const FaultReset& r = t.fault_resets[0];
  EXPECT_EQ(r.t_ns, 20 * kMs);
  EXPECT_EQ(r.fault, "St_State Fault (St_WatchdogTripped, St_SafeState)");
  EXPECT_EQ(r.reset_frames, 2U);  // the one after Disabled is not part of the episode
  EXPECT_NEAR(r.disabled_after_ms, 3.0, 1e-9);
  EXPECT_NEAR(r.enable_after_s, 0.5, 1e-9);
  const nlohmann::json j = fault_resets_json(t.fault_resets);
  EXPECT_EQ(j[0]["at"], "1970-01-01T00:00:00.020Z");
  EXPECT_EQ(j[0]["disabled_after_ms"], 3.0);
}

TEST(BusTiming, NoResetWithoutAFaultAndAResetThatNeverEnds) {
  using S = hil_io::ActuatorState;
  EXPECT_TRUE(bus_timing({status(0, S::kDisabled), amp(kMs, 0, 0, false, true)}).fault_resets.empty());
  const BusTiming t = bus_timing({status(0, S::kFault), amp(kMs, 0, 0, false, true), status(2 * kMs, S::kFault)});
  ASSERT_EQ(t.fault_resets.size(), 1U);
  EXPECT_TRUE(std::isnan(t.fault_resets[0].disabled_after_ms));
  EXPECT_EQ(fault_resets_json(t.fault_resets)[0]["disabled_after_ms"], nullptr);
}

}  // namespace
}  // namespace finhil::bench
