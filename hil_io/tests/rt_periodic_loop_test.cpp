// PeriodicLoop on an injected ManualClock (deterministic; no wall-clock timing) and in lockstep.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <deque>
#include <stdexcept>
#include <vector>

#include "finhil/hil_io/rt/periodic_loop.hpp"

namespace rt = finhil::hil_io::rt;
using rt::kNsPerMs;
using rt::kNsPerUs;

namespace {
constexpr std::int64_t T = kNsPerMs;

struct Seen {
  std::uint64_t tick;
  std::int64_t t_ns;
  std::int64_t deadline_ns;
  std::int64_t lateness_ns;
  std::uint64_t skipped_before;
};

rt::LoopConfig cfg(std::int64_t start_ns, std::uint64_t max_cycles, rt::OverrunPolicy p = rt::OverrunPolicy::kSkip) {
  rt::LoopConfig c;
  c.period_ns = T;
  c.start_ns = start_ns;
  c.max_cycles = max_cycles;
  c.overrun = p;
  return c;
}
}  // namespace

TEST(RtPeriodicLoop, ConfigValidationNamesTheField) {
  rt::ManualClock clk;
  rt::LoopConfig c;
  c.period_ns = 0;
  try {
    rt::PeriodicLoop loop(c, clk);
    FAIL() << "expected throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("period_ns"), std::string::npos);
  }
  c.period_ns = T;
  c.lockstep_timeout_ns = 0;
  EXPECT_THROW(rt::PeriodicLoop(c, clk), std::invalid_argument);
}

TEST(RtPeriodicLoop, NominalScheduleOnAbsoluteDeadlines) {
  rt::ManualClock clk(5 * kNsPerMs);
  rt::PeriodicLoop loop(cfg(10 * kNsPerMs, 5), clk);
  std::vector<Seen> seen;
  const rt::RunResult r = loop.run([&](const rt::CycleInfo& c) {
    seen.push_back({c.tick, c.t_ns, c.deadline_ns, c.lateness_ns, c.skipped_before});
    EXPECT_EQ(c.mode, rt::TimeMode::kRealTime);
    clk.advance_ns(100 * kNsPerUs);  // the body's compute time
    return rt::CycleAction::kContinue;
  });
  EXPECT_EQ(r, rt::RunResult::kMaxCycles);
  ASSERT_EQ(seen.size(), 5U);
  for (std::uint64_t k = 0; k < 5; ++k) {
    EXPECT_EQ(seen[k].tick, k);
    EXPECT_EQ(seen[k].t_ns, static_cast<std::int64_t>(k) * T);
    EXPECT_EQ(seen[k].deadline_ns, 10 * kNsPerMs + static_cast<std::int64_t>(k) * T);
    EXPECT_EQ(seen[k].lateness_ns, 0);
  }
  const auto& s = loop.stats();
  EXPECT_EQ(s.cycles, 5U);
  EXPECT_EQ(s.deadline_misses, 0U);
  EXPECT_EQ(s.skipped_ticks, 0U);
  EXPECT_EQ(s.compute.min(), 100 * kNsPerUs);
  EXPECT_EQ(s.compute.max(), 100 * kNsPerUs);
  EXPECT_EQ(clk.waits(), 5U);  // slept to every deadline (absolute, not relative)
}

TEST(RtPeriodicLoop, DefaultStartIsOnePeriodAfterFirstStep) {
  rt::ManualClock clk(777);
  rt::PeriodicLoop loop(cfg(0, 1), clk);
  std::int64_t d0 = 0;
  loop.run([&](const rt::CycleInfo& c) {
    d0 = c.deadline_ns;
    return rt::CycleAction::kContinue;
  });
  EXPECT_EQ(d0, 777 + T);
}

TEST(RtPeriodicLoop, LatenessRecordedAndLateWakeupsCounted) {
  // Scripted wake-up latency per cycle; threshold default = T/2 = 500 µs (strictly greater is late).
  const std::vector<std::int64_t> lat = {0, 10'000, 20'000, 500'000, 500'001, 30'000, 900'000, 0};
  rt::ManualClock clk(0);
  clk.set_wake_delay_ns(lat[0]);
  rt::PeriodicLoop loop(cfg(T, lat.size()), clk);
  EXPECT_EQ(loop.miss_threshold_ns(), T / 2);
  std::size_t i = 0;
  loop.run([&](const rt::CycleInfo& c) {
    EXPECT_EQ(c.lateness_ns, lat[i]) << "cycle " << i;
    ++i;
    if (i < lat.size()) clk.set_wake_delay_ns(lat[i]);
    clk.advance_ns(50 * kNsPerUs);
    return rt::CycleAction::kContinue;
  });
  const auto& s = loop.stats();
  EXPECT_EQ(s.cycles, lat.size());
  EXPECT_EQ(s.lateness.max(), 900'000);
  EXPECT_EQ(s.lateness.min(), 0);
  EXPECT_EQ(s.late_wakeups, 2U);  // 500 001 and 900 000
  EXPECT_EQ(s.overruns, 0U);      // 900 µs + 50 µs still ends before the next deadline
  EXPECT_EQ(s.deadline_misses, 2U);
  // p50 of {0,0,10k,20k,30k,500k,500k+1,900k}: rank 4 → 20 000 (bucket upper edge ≤ +1/32).
  EXPECT_GE(s.lateness.percentile(0.5), 20'000);
  EXPECT_LE(s.lateness.percentile(0.5), 20'000 + 20'000 / 32);
  const rt::CycleStatsSummary sum = loop.summary();
  EXPECT_EQ(sum.lateness.max_ns, 900'000);
  EXPECT_EQ(sum.deadline_misses, 2U);
}

TEST(RtPeriodicLoop, OverrunWithSkipPolicyDropsStaleTicksAndStaysOnGrid) {
  rt::ManualClock clk(0);
  rt::PeriodicLoop loop(cfg(T, 6, rt::OverrunPolicy::kSkip), clk);
  std::vector<Seen> seen;
  loop.run([&](const rt::CycleInfo& c) {
    seen.push_back({c.tick, c.t_ns, c.deadline_ns, c.lateness_ns, c.skipped_before});
    clk.advance_ns(c.tick == 2 ? 2 * T + 300 * kNsPerUs : 100 * kNsPerUs);  // tick 2 overruns 2.3 periods
    return rt::CycleAction::kContinue;
  });
  // Ticks 0,1,2 on time; tick 2 ends at d2 + 2.3T = d4 + 0.3T → tick 3 skipped, tick 4 runs at once 0.3T late.
  ASSERT_EQ(seen.size(), 6U);
  const std::vector<std::uint64_t> ticks = {0, 1, 2, 4, 5, 6};
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    EXPECT_EQ(seen[i].tick, ticks[i]);
    EXPECT_EQ(seen[i].deadline_ns, T + static_cast<std::int64_t>(ticks[i]) * T);  // d_k = start + kT
    EXPECT_EQ(seen[i].t_ns, static_cast<std::int64_t>(ticks[i]) * T);
  }
  EXPECT_EQ(seen[3].lateness_ns, 300 * kNsPerUs);
  EXPECT_EQ(seen[3].skipped_before, 1U);
  EXPECT_EQ(seen[4].lateness_ns, 0);  // back on schedule
  const auto& s = loop.stats();
  EXPECT_EQ(s.overruns, 1U);
  EXPECT_EQ(s.skipped_ticks, 1U);
  EXPECT_EQ(s.late_wakeups, 0U);
  EXPECT_EQ(s.deadline_misses, 1U);
}

TEST(RtPeriodicLoop, OverrunWithCatchUpPolicyRunsEveryTickLate) {
  rt::ManualClock clk(0);
  rt::PeriodicLoop loop(cfg(T, 7, rt::OverrunPolicy::kCatchUp), clk);
  std::vector<Seen> seen;
  loop.run([&](const rt::CycleInfo& c) {
    seen.push_back({c.tick, c.t_ns, c.deadline_ns, c.lateness_ns, c.skipped_before});
    clk.advance_ns(c.tick == 2 ? 2 * T + 300 * kNsPerUs : 100 * kNsPerUs);
    return rt::CycleAction::kContinue;
  });
  ASSERT_EQ(seen.size(), 7U);
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i].tick, i);
  // tick 2 ends at d2+2.3T; tick 3 runs at once (1.3T late) and ends at d2+2.4T = d4+0.4T; tick 4 0.4T late,
  // ends at d4+0.5T; tick 5 is on time again.
  EXPECT_EQ(seen[3].lateness_ns, T + 300 * kNsPerUs);
  EXPECT_EQ(seen[4].lateness_ns, 400 * kNsPerUs);
  EXPECT_EQ(seen[5].lateness_ns, 0);
  const auto& s = loop.stats();
  EXPECT_EQ(s.skipped_ticks, 0U);
  EXPECT_EQ(s.overruns, 2U);      // tick 2 (ends d3+1.3T) and tick 3 (ends d3+1.4T)
  EXPECT_EQ(s.late_wakeups, 1U);  // tick 3 (1.3T > T/2); tick 4's 0.4T is under the threshold
  EXPECT_EQ(s.deadline_misses, 2U);
}

TEST(RtPeriodicLoop, EndingExactlyAtNextDeadlineIsNotAnOverrun) {
  rt::ManualClock clk(0);
  rt::PeriodicLoop loop(cfg(T, 3), clk);
  loop.run([&](const rt::CycleInfo&) {
    clk.advance_ns(T);
    return rt::CycleAction::kContinue;
  });
  EXPECT_EQ(loop.stats().overruns, 0U);
  EXPECT_EQ(loop.stats().skipped_ticks, 0U);
  EXPECT_EQ(loop.stats().lateness.max(), 0);
}

TEST(RtPeriodicLoop, CustomMissThreshold) {
  rt::ManualClock clk(0);
  rt::LoopConfig c = cfg(T, 3);
  c.miss_threshold_ns = 100 * kNsPerUs;
  clk.set_wake_delay_ns(150 * kNsPerUs);
  rt::PeriodicLoop loop(c, clk);
  loop.run([&](const rt::CycleInfo&) { return rt::CycleAction::kContinue; });
  EXPECT_EQ(loop.stats().late_wakeups, 3U);
  EXPECT_EQ(loop.stats().deadline_misses, 3U);
}

TEST(RtPeriodicLoop, StopsOnBodyRequestAndOnFlag) {
  rt::ManualClock clk(0);
  rt::PeriodicLoop a(cfg(T, 0), clk);
  EXPECT_EQ(a.run([](const rt::CycleInfo& c) { return c.tick == 3 ? rt::CycleAction::kStop : rt::CycleAction::kContinue; }),
            rt::RunResult::kBodyStopped);
  EXPECT_EQ(a.stats().cycles, 4U);

  std::atomic<bool> stop{false};
  rt::ManualClock clk_b(0);
  rt::PeriodicLoop b(cfg(T, 0), clk_b);
  EXPECT_EQ(b.run(
                [&](const rt::CycleInfo& c) {
                  if (c.tick == 6) stop.store(true);
                  return rt::CycleAction::kContinue;
                },
                &stop),
            rt::RunResult::kStopRequested);
  EXPECT_EQ(b.stats().cycles, 7U);
}

namespace {
// Scripted external events (stands in for "SYNC(k) frame arrived").
class ScriptedTicks final : public rt::TickSource {
 public:
  explicit ScriptedTicks(std::deque<rt::TickEvent> ev) : ev_(std::move(ev)) {}
  rt::TickEvent wait_tick(std::int64_t timeout_ns) noexcept override {
    last_timeout = timeout_ns;
    if (ev_.empty()) return {rt::TickEvent::Status::kStop, 0};
    const rt::TickEvent e = ev_.front();
    ev_.pop_front();
    return e;
  }
  std::int64_t last_timeout = 0;

 private:
  std::deque<rt::TickEvent> ev_;
};
using S = rt::TickEvent::Status;
}  // namespace

TEST(RtPeriodicLoop, LockstepFollowsEventsCountsGapsStaleAndTimeout) {
  ScriptedTicks src({{S::kTick, 0}, {S::kTick, 1}, {S::kTick, 2}, {S::kTick, 1}, {S::kTick, 4}, {S::kTimeout, 0},
                     {S::kTick, 5}});
  rt::ManualClock clk(0);
  rt::LoopConfig c = cfg(0, 0);
  c.lockstep_timeout_ns = 50 * kNsPerMs;
  rt::PeriodicLoop loop(c, src, &clk);
  EXPECT_EQ(loop.mode(), rt::TimeMode::kLockstep);
  std::vector<Seen> seen;
  const rt::RunResult r = loop.run([&](const rt::CycleInfo& ci) {
    seen.push_back({ci.tick, ci.t_ns, ci.deadline_ns, ci.lateness_ns, ci.skipped_before});
    EXPECT_EQ(ci.mode, rt::TimeMode::kLockstep);
    clk.advance_ns(7 * kNsPerUs);
    return rt::CycleAction::kContinue;
  });
  EXPECT_EQ(r, rt::RunResult::kTimeout);  // a recorded fault, not a hang
  EXPECT_EQ(src.last_timeout, 50 * kNsPerMs);
  ASSERT_EQ(seen.size(), 4U);
  EXPECT_EQ(seen[2].tick, 2U);
  EXPECT_EQ(seen[3].tick, 4U);
  EXPECT_EQ(seen[3].t_ns, 4 * T);  // virtual time = k · period
  EXPECT_EQ(seen[3].skipped_before, 1U);
  const auto& s = loop.stats();
  EXPECT_EQ(s.stale_ticks, 1U);
  EXPECT_EQ(s.skipped_ticks, 1U);
  EXPECT_EQ(s.timeouts, 1U);
  EXPECT_EQ(s.lateness.count(), 0U);
  EXPECT_EQ(s.compute.count(), 4U);
  EXPECT_EQ(s.compute.max(), 7 * kNsPerUs);
}

TEST(RtPeriodicLoop, LockstepCanKeepWaitingAfterTimeout) {
  ScriptedTicks src({{S::kTick, 0}, {S::kTimeout, 0}, {S::kTimeout, 0}, {S::kTick, 1}});
  rt::LoopConfig c = cfg(0, 0);
  c.stop_on_timeout = false;
  rt::PeriodicLoop loop(c, src);
  int n = 0;
  EXPECT_EQ(loop.run([&](const rt::CycleInfo&) {
    ++n;
    return rt::CycleAction::kContinue;
  }),
            rt::RunResult::kSourceStopped);
  EXPECT_EQ(n, 2);
  EXPECT_EQ(loop.stats().timeouts, 2U);
}

// The same cycle body in both modes yields the same result series (mode independence).
TEST(RtPeriodicLoop, SameBodyInRealTimeAndLockstep) {
  struct Integrator {
    double x = 0.0;
    std::vector<double> out;
    rt::CycleAction operator()(const rt::CycleInfo& c) {
      const double t = static_cast<double>(c.t_ns) * 1e-9;
      x += (1.0 - x + t) * static_cast<double>(c.period_ns) * 1e-9 * 50.0;
      out.push_back(x);
      return c.tick + 1 >= 20 ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
    }
  };
  Integrator a, b;
  rt::ManualClock clk(0);
  rt::PeriodicLoop rtl(cfg(T, 0), clk);
  rt::FreeRunningTickSource free_run;
  rt::PeriodicLoop lsl(cfg(0, 0), free_run);
  EXPECT_EQ(rtl.run([&](const rt::CycleInfo& c) { return a(c); }), rt::RunResult::kBodyStopped);
  EXPECT_EQ(lsl.run([&](const rt::CycleInfo& c) { return b(c); }), rt::RunResult::kBodyStopped);
  ASSERT_EQ(a.out.size(), 20U);
  EXPECT_EQ(a.out, b.out);  // bit-identical
}

TEST(RtPeriodicLoop, BeginEndHalvesMatchStep) {
  rt::ManualClock clk(0);
  rt::PeriodicLoop loop(cfg(T, 0), clk);
  rt::CycleInfo info;
  ASSERT_EQ(loop.begin_cycle(info), rt::StepResult::kRan);
  EXPECT_EQ(info.deadline_ns, T);
  clk.advance_ns(3 * T);  // overrun
  loop.end_cycle(info);
  ASSERT_EQ(loop.begin_cycle(info), rt::StepResult::kRan);
  EXPECT_EQ(info.tick, 3U);  // ended at d3 exactly → ticks 1,2 dropped, tick 3 due now
  EXPECT_EQ(info.skipped_before, 2U);
  loop.end_cycle(info);
  EXPECT_EQ(loop.stats().cycles, 2U);
}
