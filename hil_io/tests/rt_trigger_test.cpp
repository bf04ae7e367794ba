// Triggered real-time cycles (PeriodicLoop with a CycleTrigger) on a ManualClock: a cycle starts when its
// tick's trigger arrives, or on the clock at d_k + trigger_timeout_ns (counted). Deterministic, no wall clock.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <vector>

#include "finhil/hil_io/rt/periodic_loop.hpp"

namespace rt = finhil::hil_io::rt;
using rt::kNsPerMs;
using rt::kNsPerUs;

namespace {
constexpr std::int64_t T = kNsPerMs;

/// A scripted trigger: tick k's trigger arrives at arrival[k] on the ManualClock (absent → never).
class ScriptedTrigger final : public rt::CycleTrigger {
 public:
  explicit ScriptedTrigger(rt::ManualClock& clk) : clk_(clk) {}
  std::map<std::uint64_t, std::int64_t> arrival;
  std::uint64_t stop_at = UINT64_MAX;
  std::vector<std::int64_t> untils;

  rt::TriggerWait wait_trigger(std::uint64_t tick, std::int64_t until_ns) noexcept override {
    untils.push_back(until_ns);
    if (tick >= stop_at) return rt::TriggerWait::kStop;
    // The first trigger of a tick >= `tick` (a later tick's trigger also releases a lagging cycle).
    std::int64_t first = INT64_MAX;
    for (auto it = arrival.lower_bound(tick); it != arrival.end(); ++it) first = std::min(first, it->second);
    if (first <= std::max(until_ns, clk_.now_ns())) {  // already here, or arrives before the timeout
      if (first > clk_.now_ns()) clk_.set_ns(first);
      return rt::TriggerWait::kTriggered;
    }
    if (until_ns > clk_.now_ns()) clk_.set_ns(until_ns);
    return rt::TriggerWait::kTimeout;
  }

 private:
  rt::ManualClock& clk_;
};

rt::LoopConfig cfg(std::uint64_t cycles, std::int64_t timeout_ns = -1) {
  rt::LoopConfig c;
  c.period_ns = T;
  c.start_ns = 10 * T;
  c.max_cycles = cycles;
  c.overrun = rt::OverrunPolicy::kCatchUp;
  c.trigger_timeout_ns = timeout_ns;
  return c;
}

struct Seen {
  std::uint64_t tick;
  std::int64_t wake_ns, lateness_ns;
};
}  // namespace

TEST(RtTriggeredLoop, TriggerArrivalStartsTheCycle) {
  rt::ManualClock clk(0);
  ScriptedTrigger trig(clk);
  for (std::uint64_t k = 0; k < 5; ++k)  // the sensor frame of tick k arrives 70 µs after d_k
    trig.arrival[k] = 10 * T + static_cast<std::int64_t>(k) * T + 70 * kNsPerUs;
  rt::PeriodicLoop loop(cfg(5), clk, trig);
  EXPECT_TRUE(loop.triggered());
  std::vector<Seen> seen;
  EXPECT_EQ(loop.run([&](const rt::CycleInfo& c) {
    seen.push_back({c.tick, c.wake_ns, c.lateness_ns});
    clk.advance_ns(20 * kNsPerUs);  // compute
    return rt::CycleAction::kContinue;
  }),
            rt::RunResult::kMaxCycles);
  ASSERT_EQ(seen.size(), 5U);
  for (std::uint64_t k = 0; k < 5; ++k) {
    EXPECT_EQ(seen[k].tick, k);
    EXPECT_EQ(seen[k].wake_ns, trig.arrival[k]) << "cycle " << k << " starts on its trigger, not on the clock";
    EXPECT_EQ(seen[k].lateness_ns, 70 * kNsPerUs);
    EXPECT_EQ(trig.untils[k], 10 * T + static_cast<std::int64_t>(k) * T + T / 2) << "default timeout T/2";
  }
  EXPECT_EQ(loop.stats().triggered, 5U);
  EXPECT_EQ(loop.stats().trigger_timeouts, 0U);
  EXPECT_EQ(loop.stats().deadline_misses, 0U);
}

TEST(RtTriggeredLoop, MissingTriggerRunsOnTheClockAndIsCounted) {
  rt::ManualClock clk(0);
  ScriptedTrigger trig(clk);
  const std::int64_t timeout = 300 * kNsPerUs;
  for (std::uint64_t k : {0U, 1U, 3U, 5U}) trig.arrival[k] = 10 * T + static_cast<std::int64_t>(k) * T + 50 * kNsPerUs;
  rt::PeriodicLoop loop(cfg(6, timeout), clk, trig);
  std::vector<Seen> seen;
  (void)loop.run([&](const rt::CycleInfo& c) {
    seen.push_back({c.tick, c.wake_ns, c.lateness_ns});
    return rt::CycleAction::kContinue;
  });
  ASSERT_EQ(seen.size(), 6U);
  // Ticks 2 and 4 have no trigger: they run at d_k + timeout, on the clock.
  EXPECT_EQ(seen[2].wake_ns, 12 * T + timeout);
  EXPECT_EQ(seen[4].wake_ns, 14 * T + timeout);
  EXPECT_EQ(seen[3].wake_ns, 13 * T + 50 * kNsPerUs);
  EXPECT_EQ(loop.stats().trigger_timeouts, 2U);
  EXPECT_EQ(loop.stats().triggered, 4U);
  EXPECT_EQ(loop.summary().trigger_timeouts, 2U);
  EXPECT_EQ(loop.stats().late_wakeups, 0U) << "300 µs < the T/2 miss threshold";
}

TEST(RtTriggeredLoop, TimeoutBeyondMissThresholdIsADeadlineMiss) {
  rt::ManualClock clk(0);
  ScriptedTrigger trig(clk);  // no trigger at all
  rt::PeriodicLoop loop(cfg(3, 600 * kNsPerUs), clk, trig);
  (void)loop.run([&](const rt::CycleInfo&) { return rt::CycleAction::kContinue; });
  EXPECT_EQ(loop.stats().trigger_timeouts, 3U);
  EXPECT_EQ(loop.stats().late_wakeups, 3U);
  EXPECT_EQ(loop.stats().deadline_misses, 3U);
}

TEST(RtTriggeredLoop, LaterTickTriggerReleasesALaggingCycleAndStopEnds) {
  rt::ManualClock clk(0);
  ScriptedTrigger trig(clk);
  trig.arrival[0] = 10 * T + 10 * kNsPerUs;
  trig.arrival[2] = 12 * T + 10 * kNsPerUs;
  trig.stop_at = 4;
  rt::PeriodicLoop loop(cfg(0, 400 * kNsPerUs), clk, trig);
  std::vector<Seen> seen;
  const rt::RunResult r = loop.run([&](const rt::CycleInfo& c) {
    seen.push_back({c.tick, c.wake_ns, c.lateness_ns});
    if (c.tick == 0) clk.set_ns(12 * T + 20 * kNsPerUs);  // a long stall: tick 2's frame is already here
    return rt::CycleAction::kContinue;
  });
  EXPECT_EQ(r, rt::RunResult::kSourceStopped);
  ASSERT_EQ(seen.size(), 4U);
  EXPECT_EQ(seen[1].tick, 1U);
  EXPECT_EQ(seen[1].wake_ns, 12 * T + 20 * kNsPerUs) << "catch-up: tick 1 at once (tick 2's trigger is in)";
  EXPECT_EQ(seen[2].wake_ns, 12 * T + 20 * kNsPerUs);
  EXPECT_EQ(seen[3].wake_ns, 13 * T + 400 * kNsPerUs);
  EXPECT_EQ(loop.stats().trigger_timeouts, 1U);
}

TEST(RtTriggeredLoop, UnwrapTick16) {
  EXPECT_EQ(rt::unwrap_tick16(0, 0), 0U);
  EXPECT_EQ(rt::unwrap_tick16(65535, 0), 65536U);
  EXPECT_EQ(rt::unwrap_tick16(65536 + 3, 65535), 65535U);
  EXPECT_EQ(rt::unwrap_tick16(1000, 1001), 1001U);
  EXPECT_EQ(rt::unwrap_tick16(2, 65534), 0U) << "never below 0";
  EXPECT_EQ(rt::unwrap_tick16(131072 + 5, 7), 131072U + 7U);
}
