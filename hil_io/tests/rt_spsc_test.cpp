// SpscRing: single-thread semantics and two-thread sequence integrity.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include "finhil/hil_io/rt/spsc_ring.hpp"

namespace rt = finhil::hil_io::rt;

namespace {
struct Sample {
  std::uint64_t seq = 0;
  std::uint64_t check = 0;  // f(seq): detects torn/mixed copies
  std::array<double, 6> payload{};
};
constexpr std::uint64_t mix(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33;
  return x;
}
Sample make(std::uint64_t seq) {
  Sample s;
  s.seq = seq;
  s.check = mix(seq);
  for (std::size_t i = 0; i < s.payload.size(); ++i) s.payload[i] = static_cast<double>(seq) + static_cast<double>(i);
  return s;
}
bool valid(const Sample& s) {
  if (s.check != mix(s.seq)) return false;
  for (std::size_t i = 0; i < s.payload.size(); ++i)
    if (s.payload[i] != static_cast<double>(s.seq) + static_cast<double>(i)) return false;
  return true;
}
}  // namespace

TEST(RtSpsc, RejectsNonPowerOfTwo) {
  EXPECT_THROW(rt::SpscRing<int>(0), std::invalid_argument);
  EXPECT_THROW(rt::SpscRing<int>(1), std::invalid_argument);
  EXPECT_THROW(rt::SpscRing<int>(6), std::invalid_argument);
  EXPECT_NO_THROW(rt::SpscRing<int>(8));
}

TEST(RtSpsc, FifoFullEmptyAndDropCount) {
  rt::SpscRing<int> r(4);
  int out = -1;
  EXPECT_FALSE(r.pop(out));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.push(i));
  EXPECT_EQ(r.size_approx(), 4U);
  EXPECT_FALSE(r.push(99));  // full: dropped, nothing overwritten
  EXPECT_FALSE(r.push(100));
  EXPECT_EQ(r.dropped(), 2U);
  EXPECT_EQ(r.pushed(), 4U);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(r.pop(out));
  // Wrap around many times.
  for (int k = 0; k < 1000; ++k) {
    ASSERT_TRUE(r.push(k));
    ASSERT_TRUE(r.push(k + 1));
    ASSERT_TRUE(r.pop(out));
    ASSERT_EQ(out, k);
    ASSERT_TRUE(r.pop(out));
    ASSERT_EQ(out, k + 1);
  }
}

TEST(RtSpsc, PopBatch) {
  rt::SpscRing<int> r(8);
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(r.push(i));
  std::array<int, 4> buf{};
  EXPECT_EQ(r.pop_batch(buf.data(), buf.size()), 4U);
  EXPECT_EQ(buf, (std::array<int, 4>{0, 1, 2, 3}));
  for (int i = 6; i < 10; ++i) ASSERT_TRUE(r.push(i));  // wraps
  EXPECT_EQ(r.pop_batch(buf.data(), buf.size()), 4U);
  EXPECT_EQ(buf, (std::array<int, 4>{4, 5, 6, 7}));
  EXPECT_EQ(r.pop_batch(buf.data(), buf.size()), 2U);
  EXPECT_EQ(buf[0], 8);
  EXPECT_EQ(buf[1], 9);
  EXPECT_EQ(r.pop_batch(buf.data(), buf.size()), 0U);
}

// Two threads, millions of items, seeded random bursts and batch sizes on both sides: every item must arrive
// exactly once, in order, intact; dropped + received == produced.
class RtSpscThreads : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(RtSpscThreads, SequenceIntegrityUnderContention) {
  const std::uint64_t seed = GetParam();
  constexpr std::uint64_t kItems = 2'000'000;
  rt::SpscRing<Sample> ring(1024);
  std::atomic<bool> producer_done{false};
  std::uint64_t failed_pushes = 0;  // written by the producer, read after join

  std::thread producer([&] {
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int> burst(1, 64);
    std::uint64_t seq = 0;
    while (seq < kItems) {
      const int b = burst(rng);
      for (int i = 0; i < b && seq < kItems; ++i) {
        // Lossless mode: spin until there is room (the test checks ordering, not drops).
        while (!ring.push(make(seq))) {
          ++failed_pushes;
          std::this_thread::yield();
        }
        ++seq;
      }
      if ((rng() & 7U) == 0) std::this_thread::yield();
    }
    producer_done.store(true, std::memory_order_release);
  });

  std::mt19937_64 rng(seed ^ 0xabcdefULL);
  std::uniform_int_distribution<std::size_t> bs(1, 96);
  std::vector<Sample> buf(96);
  std::uint64_t expected = 0;
  bool ok = true;
  while (expected < kItems && ok) {
    std::size_t n = 0;
    if (rng() & 1U) {
      n = ring.pop_batch(buf.data(), bs(rng));
    } else if (ring.pop(buf[0])) {
      n = 1;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (buf[i].seq != expected || !valid(buf[i])) {
        ok = false;
        ADD_FAILURE() << "at item " << expected << ": got seq " << buf[i].seq << (valid(buf[i]) ? "" : " (torn)");
        break;
      }
      ++expected;
    }
    if (n == 0) {
      if (producer_done.load(std::memory_order_acquire) && ring.size_approx() == 0) break;
      std::this_thread::yield();  // 2 shared cores: let the producer run
    }
  }
  producer.join();
  EXPECT_EQ(expected, kItems);
  EXPECT_EQ(ring.dropped(), failed_pushes);  // every refused push is counted, nothing else
  EXPECT_EQ(ring.pushed(), kItems);
  Sample extra;
  EXPECT_FALSE(ring.pop(extra));
}

// Lossy producer (never waits, as the real-time cycle): received items are a strictly increasing
// subsequence and dropped() accounts for every missing one.
TEST_P(RtSpscThreads, LossyProducerAccountsForEveryDrop) {
  const std::uint64_t seed = GetParam();
  constexpr std::uint64_t kItems = 1'000'000;
  rt::SpscRing<Sample> ring(64);
  std::atomic<bool> done{false};
  std::thread producer([&] {
    std::mt19937_64 rng(seed);
    for (std::uint64_t seq = 0; seq < kItems; ++seq) {
      ring.push(make(seq));
      if ((rng() & 255U) == 0) std::this_thread::yield();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t received = 0;
  std::int64_t last = -1;
  Sample s;
  for (;;) {
    if (ring.pop(s)) {
      ASSERT_TRUE(valid(s));
      ASSERT_GT(static_cast<std::int64_t>(s.seq), last);
      last = static_cast<std::int64_t>(s.seq);
      ++received;
    } else if (done.load(std::memory_order_acquire) && ring.size_approx() == 0) {
      break;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  while (ring.pop(s)) ++received;
  EXPECT_EQ(received + ring.dropped(), kItems);
  EXPECT_EQ(ring.pushed(), received);
}

INSTANTIATE_TEST_SUITE_P(Seeds, RtSpscThreads, ::testing::Values(1U, 20261213U));
