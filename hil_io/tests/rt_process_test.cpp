// Process helpers: RSS, stop signals, clocks, realtime configuration report.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <thread>
#include <cstdint>
#include <vector>

#include "finhil/hil_io/rt/clock.hpp"
#include "finhil/hil_io/rt/process.hpp"
#include "finhil/hil_io/rt/realtime_setup.hpp"

namespace rt = finhil::hil_io::rt;

TEST(RtProcess, RssGrowsWhenMemoryIsTouched) {
  const std::int64_t before = rt::rss_bytes();
  ASSERT_GT(before, 0);
  std::vector<unsigned char> big(64U << 20);  // 64 MiB, value-initialised → touched
  for (std::size_t i = 0; i < big.size(); i += 4096) big[i] = static_cast<unsigned char>(i);
  const std::int64_t after = rt::rss_bytes();
  EXPECT_GT(after - before, 48LL << 20);
  EXPECT_NEAR(rt::rss_mib(), static_cast<double>(rt::rss_bytes()) / (1024.0 * 1024.0), 8.0);
  EXPECT_GE(rt::peak_rss_bytes(), after - (4LL << 20));
  EXPECT_EQ(big[4096], static_cast<unsigned char>(4096));
}

TEST(RtProcess, SigtermSetsStopFlagOnce) {
  rt::clear_stop();
  const std::atomic<bool>& flag = rt::install_stop_signal_handlers();
  EXPECT_EQ(&flag, &rt::stop_flag());
  EXPECT_FALSE(flag.load());
  ASSERT_EQ(::raise(SIGTERM), 0);  // handler runs synchronously for a raise() in this thread
  EXPECT_TRUE(flag.load());
  EXPECT_EQ(rt::last_stop_signal(), SIGTERM);
  rt::clear_stop();
  EXPECT_FALSE(flag.load());
  ASSERT_EQ(::raise(SIGINT), 0);
  EXPECT_TRUE(flag.load());
  EXPECT_EQ(rt::last_stop_signal(), SIGINT);
  rt::clear_stop();
  rt::request_stop();
  EXPECT_TRUE(rt::stop_flag().load());
  EXPECT_EQ(rt::last_stop_signal(), 0);
  rt::clear_stop();
  // Restore defaults so later tests are unaffected.
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

TEST(RtProcess, SecondSignalKillsTheProcess) {
  // Death test: the first SIGTERM sets the flag, the second restores SIG_DFL and re-raises.
  EXPECT_EXIT(
      {
        rt::install_stop_signal_handlers();
        ::raise(SIGTERM);
        if (!rt::stop_flag().load()) ::_exit(3);
        ::raise(SIGTERM);
        ::_exit(4);  // not reached
      },
      ::testing::KilledBySignal(SIGTERM), "");
}

TEST(RtClock, TimespecRoundTripAndClockRelations) {
  for (std::int64_t v : {std::int64_t{0}, std::int64_t{1}, std::int64_t{999'999'999}, std::int64_t{1'000'000'000},
                         std::int64_t{-1}, std::int64_t{-1'500'000'000}, std::int64_t{1'765'000'000'123'456'789}}) {
    const timespec ts = rt::to_timespec(v);
    EXPECT_GE(ts.tv_nsec, 0);
    EXPECT_LT(ts.tv_nsec, 1'000'000'000);
    EXPECT_EQ(rt::from_timespec(ts), v);
  }
  const std::int64_t m0 = rt::monotonic_ns();
  const std::int64_t m1 = rt::monotonic_ns();
  EXPECT_GE(m1, m0);
  EXPECT_GT(rt::realtime_ns(), 1'600'000'000LL * rt::kNsPerS);  // after 2020
  // Round trip through the offset is consistent to well under a millisecond.
  const std::int64_t r = rt::monotonic_to_realtime_ns(m1);
  EXPECT_LT(std::llabs(rt::realtime_to_monotonic_ns(r) - m1), rt::kNsPerMs);
  // A past deadline returns immediately (no wall-timing assertion: just that it returns and time moved on).
  rt::sleep_until_monotonic_ns(m0);
  EXPECT_GE(rt::monotonic_ns(), m1);
}

TEST(RtRealtimeSetup, NothingRequestedSkipsEverything) {
  const rt::RealtimeReport rep = rt::configure_realtime(rt::RealtimeOptions{});
  EXPECT_TRUE(rep.all_applied());
  for (const char* n : {"sched_fifo", "affinity", "mlockall", "prefault_stack", "malloc_tuning", "timer_slack"}) {
    const auto* s = rep.find(n);
    ASSERT_NE(s, nullptr) << n;
    EXPECT_EQ(s->status, rt::StepStatus::kSkipped) << n;
  }
  EXPECT_NE(rep.to_json().find("\"sched_fifo\": {\"status\": \"skipped\""), std::string::npos) << rep.to_json();
}

TEST(RtRealtimeSetup, InvalidRequestsFailGracefullyWithReasons) {
  rt::RealtimeOptions o;
  o.fifo_priority = 1000;            // out of range
  o.cpus = {4096};                   // no such CPU
  o.prefault_stack_bytes = 1ULL << 40;  // beyond any stack limit
  o.warn_to_stderr = false;
  const rt::ThreadSchedInfo before = rt::current_thread_sched();
  const rt::RealtimeReport rep = rt::configure_realtime(o);
  EXPECT_FALSE(rep.all_applied());
  for (const char* n : {"sched_fifo", "affinity", "prefault_stack"}) {
    const auto* s = rep.find(n);
    ASSERT_NE(s, nullptr);
    EXPECT_EQ(s->status, rt::StepStatus::kFailed) << n;
    EXPECT_EQ(s->error, EINVAL) << n;
    EXPECT_FALSE(s->detail.empty());
  }
  EXPECT_NE(rep.find("sched_fifo")->detail.find("1000"), std::string::npos);
  // The thread is unchanged.
  const rt::ThreadSchedInfo after = rt::current_thread_sched();
  EXPECT_EQ(after.policy, before.policy);
  EXPECT_EQ(after.cpus, before.cpus);
  EXPECT_NE(rep.to_string().find("FAILED"), std::string::npos);
  // refused(): the failed steps with their reasons, for NodeStatus.realtime.
  const std::string refused = rep.refused();
  EXPECT_NE(refused.find("sched_fifo: EINVAL"), std::string::npos) << refused;
  EXPECT_NE(refused.find("; affinity: "), std::string::npos) << refused;
  EXPECT_EQ(refused.find("timer_slack"), std::string::npos) << "skipped steps are not refused: " << refused;
  EXPECT_EQ(rt::configure_realtime(rt::RealtimeOptions{}).refused(), "");
}

TEST(RtRealtimeSetup, NodeDefaultsRequestFifo80AndMlockUnlessTurnedOff) {
  const rt::RealtimeOptions d = rt::node_realtime_options(0, {}, false, true);
  EXPECT_EQ(d.fifo_priority, 80);
  EXPECT_TRUE(d.lock_memory);
  EXPECT_EQ(d.prefault_stack_bytes, 256U * 1024U);
  EXPECT_EQ(d.timer_slack_ns, 1U);
  const rt::RealtimeOptions explicit_prio = rt::node_realtime_options(42, {1}, false, true);
  EXPECT_EQ(explicit_prio.fifo_priority, 42) << "a configured priority wins over the default";
  EXPECT_EQ(explicit_prio.cpus, std::vector<int>{1});
  const rt::RealtimeOptions off = rt::node_realtime_options(0, {}, false, false);
  EXPECT_EQ(off.fifo_priority, 0);
  EXPECT_FALSE(off.lock_memory);
  EXPECT_EQ(off.prefault_stack_bytes, 0U);
  const rt::RealtimeOptions off_but_asked = rt::node_realtime_options(70, {}, true, false);
  EXPECT_EQ(off_but_asked.fifo_priority, 70);
  EXPECT_TRUE(off_but_asked.lock_memory);
}

TEST(RtRealtimeSetup, AppliesWhatIsPermittedOnAWorkerThread) {
  // Runs on its own thread so the test process' main thread keeps its scheduling; memory locking is
  // process-wide and is undone afterwards.
  rt::RealtimeReport rep;
  rt::ThreadSchedInfo inside;
  std::thread th([&] {
    rt::RealtimeOptions o;
    o.fifo_priority = 10;
    o.cpus = {0};
    o.lock_memory = true;
    o.tune_malloc = false;
    o.prefault_stack_bytes = 256 * 1024;
    o.timer_slack_ns = 1;
    o.warn_to_stderr = false;
    rep = rt::configure_realtime(o);
    inside = rt::current_thread_sched();
  });
  th.join();
  ::munlockall();
  // Whatever was refused here (no CAP_SYS_NICE in a container, …) must be reported, not thrown/aborted.
  for (const auto& s : rep.steps) {
    if (s.name == "malloc_tuning") continue;  // not requested (tune_malloc = false)
    EXPECT_NE(s.status, rt::StepStatus::kSkipped) << s.name << " was requested";
    if (s.status == rt::StepStatus::kFailed) {
      EXPECT_NE(s.error, 0) << s.name;
      EXPECT_FALSE(s.detail.empty());
    }
  }
  const auto* fifo = rep.find("sched_fifo");
  ASSERT_NE(fifo, nullptr);
  if (fifo->status == rt::StepStatus::kApplied) {
    EXPECT_EQ(inside.policy, "SCHED_FIFO");
    EXPECT_EQ(inside.priority, 10);
  } else {
    EXPECT_EQ(inside.policy, "SCHED_OTHER");
  }
  const auto* slack = rep.find("timer_slack");
  ASSERT_NE(slack, nullptr);
  EXPECT_EQ(slack->status, rt::StepStatus::kApplied);  // prctl on the own thread is always permitted
  const auto* aff = rep.find("affinity");
  ASSERT_NE(aff, nullptr);
  if (aff->status == rt::StepStatus::kApplied) {
    EXPECT_EQ(inside.cpus, (std::vector<int>{0}));
  }
}
