// Publisher: draining several rings on a worker thread, batching, final drain on stop, drop counting.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <span>
#include <stdexcept>
#include <thread>
#include <vector>

#include "finhil/hil_io/rt/publisher.hpp"

namespace rt = finhil::hil_io::rt;
using namespace std::chrono_literals;

namespace {
struct Telemetry {
  std::uint64_t seq;
  double u_c;
};
struct Truth {
  std::uint32_t tick;
  float theta;
};
}  // namespace

TEST(RtPublisher, ValidatesArguments) {
  EXPECT_THROW(rt::Publisher(0ns), std::invalid_argument);
  rt::Publisher p(1ms);
  rt::SpscRing<int> r(8);
  EXPECT_THROW(p.add_channel<int>("x", r, {}, 4), std::invalid_argument);
  EXPECT_THROW(p.add_channel<int>("x", r, [](std::span<const int>) {}, 0), std::invalid_argument);
  p.add_channel<int>("x", r, [](std::span<const int>) {}, 4);
  p.start();
  EXPECT_THROW(p.add_channel<int>("y", r, [](std::span<const int>) {}, 4), std::logic_error);
  EXPECT_THROW(p.start(), std::logic_error);
  EXPECT_THROW(p.drain_now(), std::logic_error);
  p.stop();
  p.stop();  // idempotent
  EXPECT_FALSE(p.running());
}

TEST(RtPublisher, DrainsTwoRingsInOrderAndDeliversEverythingOnStop) {
  rt::SpscRing<Telemetry> tel(1024);
  rt::SpscRing<Truth> truth(256);
  std::vector<std::uint64_t> got_tel;  // callbacks run on the worker thread only
  std::vector<std::uint32_t> got_truth;
  std::size_t max_batch_seen = 0;
  rt::Publisher pub(2ms, "test-pub");
  pub.add_channel<Telemetry>(
      "telemetry", tel,
      [&](std::span<const Telemetry> b) {
        max_batch_seen = std::max(max_batch_seen, b.size());
        for (const auto& s : b) got_tel.push_back(s.seq);
      },
      64);
  pub.add_channel<Truth>("truth", truth, [&](std::span<const Truth> b) {
    for (const auto& s : b) got_truth.push_back(s.tick);
  });
  EXPECT_EQ(pub.channel_count(), 2U);
  pub.start();
  // Producer pushes at ~"1 kHz" in bursts; it never blocks (lossy), so count what it could not push.
  std::uint64_t tel_ok = 0;
  std::uint32_t truth_ok = 0;
  for (std::uint32_t k = 0; k < 3000; ++k) {
    if (tel.push(Telemetry{k, 0.5 * k})) ++tel_ok;
    if (truth.push(Truth{k, static_cast<float>(k)})) ++truth_ok;
    if (k % 100 == 99) std::this_thread::sleep_for(200us);
  }
  pub.stop();  // final drain: everything pushed above is delivered
  ASSERT_EQ(got_tel.size(), tel_ok);
  ASSERT_EQ(got_truth.size(), truth_ok);
  EXPECT_EQ(tel_ok + tel.dropped(), 3000U);
  EXPECT_EQ(truth_ok + truth.dropped(), 3000U);
  EXPECT_EQ(pub.dropped(), tel.dropped() + truth.dropped());
  for (std::size_t i = 1; i < got_tel.size(); ++i) ASSERT_LT(got_tel[i - 1], got_tel[i]);
  for (std::size_t i = 1; i < got_truth.size(); ++i) ASSERT_LT(got_truth[i - 1], got_truth[i]);
  EXPECT_LE(max_batch_seen, 64U);
  const auto st = pub.stats();
  ASSERT_EQ(st.size(), 2U);
  EXPECT_EQ(st[0].name, "telemetry");
  EXPECT_EQ(st[0].delivered, tel_ok);
  EXPECT_EQ(st[1].delivered, truth_ok);
  EXPECT_GE(st[0].batches, (tel_ok + 63) / 64);
  EXPECT_GE(pub.wakeups(), 1U);
}

TEST(RtPublisher, FullRingCountsDropsAndCallbackErrorsDoNotKillTheWorker) {
  rt::SpscRing<int> r(8);
  int calls = 0;
  std::vector<int> got;
  rt::Publisher pub(1h);  // never wakes by itself in this test: drain_now() drives it
  pub.add_channel<int>(
      "ints", r,
      [&](std::span<const int> b) {
        ++calls;
        if (calls == 1) throw std::runtime_error("DDS write failed");
        got.insert(got.end(), b.begin(), b.end());
      },
      4);
  for (int i = 0; i < 12; ++i) r.push(i);  // 8 fit, 4 dropped
  EXPECT_EQ(pub.dropped(), 4U);
  EXPECT_EQ(pub.drain_now(), 8U);  // batches {0..3} (throws) and {4..7}
  EXPECT_EQ(got, (std::vector<int>{4, 5, 6, 7}));
  const auto st = pub.stats();
  EXPECT_EQ(st[0].callback_errors, 1U);
  EXPECT_EQ(st[0].batches, 2U);
  EXPECT_EQ(st[0].max_backlog, 8U);
  EXPECT_EQ(st[0].dropped, 4U);
  // A 1 h period does not delay shutdown: stop() wakes the worker at once and drains (if it did not, the
  // test would hang into its CTest timeout instead of passing — no wall-clock assertion needed).
  pub.start();
  r.push(42);
  pub.stop();
  EXPECT_EQ(got.back(), 42);
}
