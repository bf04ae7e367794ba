// Watchdog transitions and latency helpers (pure, time passed in).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "finhil/hil_io/rt/watchdog.hpp"

namespace rt = finhil::hil_io::rt;
constexpr std::int64_t ms = 1'000'000;

TEST(RtWatchdog, DefaultIs20msAndValidates) {
  rt::Watchdog w;
  EXPECT_EQ(w.config().timeout_ns, 20 * ms);
  EXPECT_TRUE(w.config().latching);
  EXPECT_THROW(rt::Watchdog(rt::WatchdogConfig{0, true}), std::invalid_argument);
}

TEST(RtWatchdog, DisarmedNeverTrips) {
  rt::Watchdog w;
  EXPECT_EQ(w.state(), rt::WatchdogState::kDisarmed);
  EXPECT_EQ(w.update(10'000 * ms), rt::WatchdogEvent::kNone);
  EXPECT_FALSE(w.ok());
  EXPECT_FALSE(w.tripped());
}

TEST(RtWatchdog, TripsOnlyAfterStrictlyMoreThanTimeoutOfSilence) {
  rt::Watchdog w;
  w.arm(100 * ms);
  EXPECT_TRUE(w.ok());
  // Frames every 1 ms keep it alive.
  for (std::int64_t t = 101 * ms; t <= 200 * ms; t += ms) {
    EXPECT_EQ(w.feed(t), rt::WatchdogEvent::kNone);
    EXPECT_EQ(w.update(t), rt::WatchdogEvent::kNone);
  }
  // Silence from t = 200 ms: exactly 20 ms later is still OK, 1 ns more trips — once.
  EXPECT_EQ(w.update(220 * ms), rt::WatchdogEvent::kNone);
  EXPECT_TRUE(w.ok());
  EXPECT_EQ(w.update(220 * ms + 1), rt::WatchdogEvent::kTripped);
  EXPECT_TRUE(w.tripped());
  EXPECT_FALSE(w.ok());
  EXPECT_EQ(w.last_trip_ns(), 220 * ms + 1);
  EXPECT_EQ(w.update(300 * ms), rt::WatchdogEvent::kNone);  // reported once
  EXPECT_EQ(w.trip_count(), 1U);
  EXPECT_EQ(w.silence_ns(300 * ms), 100 * ms);
}

TEST(RtWatchdog, ArmWithoutAnyInputTrips) {
  rt::Watchdog w(rt::WatchdogConfig{5 * ms, true});
  w.arm(0);
  EXPECT_EQ(w.update(5 * ms), rt::WatchdogEvent::kNone);
  EXPECT_EQ(w.update(6 * ms), rt::WatchdogEvent::kTripped);
}

TEST(RtWatchdog, LatchingHoldsUntilReset) {
  rt::Watchdog w;  // latching
  w.arm(0);
  EXPECT_EQ(w.update(21 * ms), rt::WatchdogEvent::kTripped);
  EXPECT_EQ(w.feed(22 * ms), rt::WatchdogEvent::kNone);  // input resumes: still tripped
  EXPECT_TRUE(w.tripped());
  w.reset(23 * ms);
  EXPECT_TRUE(w.ok());
  EXPECT_EQ(w.update(43 * ms), rt::WatchdogEvent::kNone);
  EXPECT_EQ(w.update(43 * ms + 1), rt::WatchdogEvent::kTripped);
  EXPECT_EQ(w.trip_count(), 2U);
}

TEST(RtWatchdog, NonLatchingRecoversOnNextValidInput) {
  rt::Watchdog w(rt::WatchdogConfig{20 * ms, false});
  w.arm(0);
  EXPECT_EQ(w.update(30 * ms), rt::WatchdogEvent::kTripped);
  EXPECT_EQ(w.feed(31 * ms), rt::WatchdogEvent::kRecovered);
  EXPECT_TRUE(w.ok());
  EXPECT_EQ(w.feed(32 * ms), rt::WatchdogEvent::kNone);
  w.disarm();
  EXPECT_EQ(w.update(1000 * ms), rt::WatchdogEvent::kNone);
  EXPECT_EQ(w.state(), rt::WatchdogState::kDisarmed);
}

TEST(RtLatency, StatsFromTimestampPairs) {
  rt::LatencyStats s;
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::int64_t> d(50'000, 400'000);
  std::vector<std::int64_t> v;
  for (int i = 0; i < 5000; ++i) {
    const std::int64_t t0 = 1'700'000'000'000'000'000LL + i * ms;  // realtime-like CAN timestamps
    const std::int64_t lat = d(rng);
    v.push_back(lat);
    s.record(t0, t0 + lat);
  }
  s.record(100, 50);  // negative: counted, not hidden
  std::sort(v.begin(), v.end());
  EXPECT_EQ(s.count(), 5001U);
  EXPECT_EQ(s.negatives(), 1U);
  EXPECT_EQ(s.max_ns(), v.back());
  // p99 over 5001 samples: rank ceil(0.99·5001) = 4951 → v[4949] (one extra 0 sorted first).
  const std::int64_t exact99 = v[4949];
  EXPECT_GE(s.p99_ns(), exact99);
  EXPECT_LE(s.p99_ns(), exact99 + exact99 / 32);
}

TEST(RtLatency, SequencedMatcherPairsByCounter) {
  rt::LatencyMatcher m;
  m.stimulus(5U, 1000);
  m.stimulus(6U, 2000);
  EXPECT_TRUE(m.response(6U, 2300));   // 300
  EXPECT_TRUE(m.response(5U, 1500));   // 500 (out of order is fine)
  EXPECT_FALSE(m.response(5U, 1600));  // already answered
  EXPECT_FALSE(m.response(7U, 1700));  // never sent
  EXPECT_EQ(m.unmatched(), 2U);
  m.stimulus(9U, 3000);
  m.stimulus(9U + 256U, 4000);         // same slot before an answer: first one unanswered
  EXPECT_FALSE(m.response(9U, 4100));  // stale counter does not match the newer stimulus
  EXPECT_TRUE(m.response(9U + 256U, 4100));
  EXPECT_EQ(m.unanswered(), 1U);
  EXPECT_EQ(m.stats().count(), 3U);
  EXPECT_EQ(m.stats().histogram().min(), 100);
  EXPECT_EQ(m.stats().max_ns(), 500);
}

TEST(RtLatency, LatestMatcherUsesNewestStimulus) {
  rt::LatencyMatcher m;
  m.stimulus(std::int64_t{1000});
  m.stimulus(std::int64_t{1200});  // supersedes
  EXPECT_TRUE(m.response(std::int64_t{1250}));
  EXPECT_FALSE(m.response(std::int64_t{1300}));  // no pending stimulus
  EXPECT_EQ(m.stats().max_ns(), 50);
  EXPECT_EQ(m.unanswered(), 1U);
  EXPECT_EQ(m.unmatched(), 1U);
  m.reset();
  EXPECT_EQ(m.stats().count(), 0U);
}
