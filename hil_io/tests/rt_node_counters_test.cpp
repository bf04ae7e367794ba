// NodeCounters: what the status thread publishes in NodeStatus, and its reset when a new run is armed (the
// previous run's cycles, CAN counts and lateness must not show in ARMED).
#include <gtest/gtest.h>

#include "finhil/hil_io/rt/node_counters.hpp"

namespace rt = finhil::hil_io::rt;

namespace {

rt::CycleStatsSummary summary_with_p99(std::int64_t p99_ns) {
  rt::CycleStatsSummary s;
  s.lateness.p50_ns = p99_ns / 2;
  s.lateness.p99_ns = p99_ns;
  s.lateness.max_ns = 2 * p99_ns;
  return s;
}

TEST(RtNodeCounters, ReadShowsTheCountersAndTheNewestSummary) {
  rt::NodeCounters c;
  c.cycles.store(1500);
  c.can_tx.store(1503);
  c.e2e_timeouts.store(2);
  c.push_summary(summary_with_p99(40'000));
  c.push_summary(summary_with_p99(90'000));
  const rt::NodeCounterValues v = c.read();
  EXPECT_EQ(v.cycles, 1500U);
  EXPECT_EQ(v.can_tx, 1503U);
  EXPECT_EQ(v.e2e_timeouts, 2U);
  EXPECT_DOUBLE_EQ(v.lateness_p99_us, 90.0);
  // No new summary: the last one stays.
  EXPECT_DOUBLE_EQ(c.read().lateness_p99_us, 90.0);
}

TEST(RtNodeCounters, ResetClearsThePreviousRun) {
  rt::NodeCounters c;
  c.cycles.store(2000);
  c.deadline_misses.store(7);
  c.can_tx.store(2003);
  c.can_rx.store(4000);
  c.can_errors.store(1);
  c.e2e_errors.store(3);
  c.e2e_timeouts.store(4);
  c.watchdog_trips.store(1);
  c.push_summary(summary_with_p99(120'000));
  (void)c.read();                             // the status thread saw the previous run
  c.push_summary(summary_with_p99(500'000));  // and a summary it has not read yet
  c.reset();                                  // ARM of the next run
  const rt::NodeCounterValues v = c.read();
  EXPECT_EQ(v.cycles, 0U);
  EXPECT_EQ(v.deadline_misses, 0U);
  EXPECT_EQ(v.can_tx, 0U);
  EXPECT_EQ(v.can_rx, 0U);
  EXPECT_EQ(v.can_errors, 0U);
  EXPECT_EQ(v.e2e_errors, 0U);
  EXPECT_EQ(v.e2e_timeouts, 0U);
  EXPECT_EQ(v.watchdog_trips, 0U);
  EXPECT_DOUBLE_EQ(v.lateness_p99_us, 0.0);
  EXPECT_DOUBLE_EQ(v.lateness_max_us, 0.0);
  // The new run's first summary shows up as usual.
  c.push_summary(summary_with_p99(30'000));
  EXPECT_DOUBLE_EQ(c.read().lateness_p99_us, 30.0);
}

}  // namespace
