// No allocation in the real-time path: push/pop, histogram record, loop cycle, watchdog, latency matcher.
// The global operator new of this test binary is replaced (tests/support/alloc_guard.cpp) and counts this thread's
// allocations while an AllocGuard lives. The first test proves the counter itself works.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "finhil/hil_io/rt/histogram.hpp"
#include "finhil/hil_io/rt/periodic_loop.hpp"
#include "finhil/hil_io/rt/spsc_ring.hpp"
#include "finhil/hil_io/rt/watchdog.hpp"
#include "finhil/test/alloc_guard.hpp"

namespace rt = finhil::hil_io::rt;
using finhil::test::AllocGuard;

namespace {
struct Sample {
  std::uint64_t seq;
  std::array<double, 8> x;
};
}  // namespace

TEST(RtNoAlloc, GuardCountsAllocations) {
  AllocGuard g;
  auto p = std::make_unique<int>(3);
  std::vector<int> v(100);
  EXPECT_EQ(g.count(), 2U);
  EXPECT_EQ(*p + v[0], 3);
}

TEST(RtNoAlloc, SpscPushPopAndBatch) {
  rt::SpscRing<Sample> ring(256);
  std::array<Sample, 64> buf{};
  Sample out{};
  AllocGuard g;
  for (std::uint64_t i = 0; i < 100'000; ++i) {
    ring.push(Sample{i, {}});  // includes full-ring drops
    if (i % 3 == 0) ring.pop(out);
    if (i % 500 == 0) ring.pop_batch(buf.data(), buf.size());
  }
  EXPECT_EQ(g.count(), 0U);
  EXPECT_GT(ring.dropped(), 0U);
}

TEST(RtNoAlloc, HistogramRecordMergePercentile) {
  auto h = std::make_unique<rt::LogLinearHistogram>();
  auto h2 = std::make_unique<rt::LogLinearHistogram>();
  AllocGuard g;
  for (std::int64_t i = 0; i < 100'000; ++i) h->record((i * 7919) % 3'000'000);
  h2->merge(*h);
  const rt::HistogramSummary s = rt::summarize(*h2);
  EXPECT_EQ(g.count(), 0U);
  EXPECT_EQ(s.count, 100'000U);
}

TEST(RtNoAlloc, PeriodicLoopCyclesRealTimeAndLockstep) {
  rt::ManualClock clk(0);
  rt::LoopConfig c;
  c.period_ns = rt::kNsPerMs;
  c.max_cycles = 10'000;
  rt::PeriodicLoop loop(c, clk);
  rt::FreeRunningTickSource src;
  rt::PeriodicLoop ls(c, src, &clk);
  rt::SpscRing<Sample> ring(1024);
  std::uint64_t sum = 0;
  AllocGuard g;
  auto body = [&](const rt::CycleInfo& ci) {
    clk.advance_ns(ci.tick % 97 == 0 ? 3 * rt::kNsPerMs : 10'000);  // includes overruns/skips
    ring.push(Sample{ci.tick, {}});
    Sample s{};
    ring.pop(s);
    sum += s.seq;
    return rt::CycleAction::kContinue;
  };
  EXPECT_EQ(loop.run(body), rt::RunResult::kMaxCycles);
  EXPECT_EQ(ls.run(body), rt::RunResult::kMaxCycles);
  const rt::CycleStatsSummary s = loop.summary();
  EXPECT_EQ(g.count(), 0U);
  EXPECT_GT(s.skipped_ticks, 0U);
  EXPECT_GT(sum, 0U);
}

TEST(RtNoAlloc, WatchdogAndLatency) {
  rt::Watchdog w;
  auto m = std::make_unique<rt::LatencyMatcher>();
  AllocGuard g;
  w.arm(0);
  for (std::int64_t t = 0; t < 1'000'000'000; t += 1'000'000) {
    if ((t / 1'000'000) % 50 != 49) w.feed(t);
    w.update(t);
    m->stimulus(static_cast<std::uint32_t>(t / 1'000'000), t);
    m->response(static_cast<std::uint32_t>(t / 1'000'000), t + 120'000);
  }
  EXPECT_EQ(g.count(), 0U);
  EXPECT_EQ(m->stats().count(), 1000U);
}
