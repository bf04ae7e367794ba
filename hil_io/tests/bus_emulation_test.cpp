// finhil::hil_io — frame bit counts, bit stuffing, arbitration, bus-load meter (virtual time: no wall clock).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>
#include <vector>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_emulation.hpp"

using namespace finhil::hil_io;

namespace {
CanFrame frame8(std::uint32_t id, std::uint8_t fill) {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data.fill(fill);
  return f;
}
}  // namespace

TEST(FrameBits, UnstuffedAndWorstCaseFormulas) {
  CanFrame f = frame8(0x123, 0x55);
  EXPECT_EQ(frame_bits_unstuffed(f), 111U);
  EXPECT_EQ(frame_bits_worst_case(f), 135U);
  f.dlc = 0;
  EXPECT_EQ(frame_bits_unstuffed(f), 47U);
  EXPECT_EQ(frame_bits_worst_case(f), 47U + 8U);  // (34-1)/4 = 8
  CanFrame e = frame8(0x1ABCDEF, 0);
  e.extended = true;
  EXPECT_EQ(frame_bits_unstuffed(e), 131U);         // 54 + 64 + 13
  EXPECT_EQ(frame_bits_worst_case(e), 131U + 29U);  // (118-1)/4 = 29
}

TEST(FrameBits, Crc15KnownValue) {
  // CRC-15/CAN check value: CRC of the ASCII bytes "123456789" is 0x059E.
  std::vector<std::uint8_t> bits;
  for (char c : std::string("123456789")) {
    for (int i = 7; i >= 0; --i) bits.push_back(static_cast<std::uint8_t>((static_cast<unsigned>(c) >> i) & 1U));
  }
  EXPECT_EQ(can_crc15(bits), 0x059E);
}

TEST(FrameBits, StuffBitCounting) {
  const std::vector<std::uint8_t> five0 = {0, 0, 0, 0, 0};
  EXPECT_EQ(count_stuff_bits(five0), 1U);
  const std::vector<std::uint8_t> four0 = {0, 0, 0, 0, 1, 1, 1, 1};
  EXPECT_EQ(count_stuff_bits(four0), 0U);
  // 00000 (stuff 1) 1111 → the stuff bit starts the run of ones: 1+1111 = 5 → another stuff bit
  const std::vector<std::uint8_t> chain = {0, 0, 0, 0, 0, 1, 1, 1, 1};
  EXPECT_EQ(count_stuff_bits(chain), 2U);
  // 13 zeros: stuff after 5, then the stuff bit (1) breaks, 4 more zeros... 0×5|s|0×5|s|0×3 → 2
  const std::vector<std::uint8_t> zeros13(13, 0);
  EXPECT_EQ(count_stuff_bits(zeros13), 2U);
  // worst case pattern 00000 1111 0000 1111 … : 1 + floor((n-5)/4)
  std::vector<std::uint8_t> worst = {0, 0, 0, 0, 0};
  for (int k = 0; k < 10; ++k) {
    for (int j = 0; j < 4; ++j) worst.push_back(static_cast<std::uint8_t>((k % 2 == 0) ? 1 : 0));
  }
  EXPECT_EQ(count_stuff_bits(worst), 11U);
  EXPECT_EQ(count_stuff_bits(worst), (worst.size() - 1) / 4);
}

TEST(FrameBits, ExactCountLiesBetweenBoundsForRandomFrames) {
  std::mt19937 rng(42);
  std::uint32_t min_seen = 1000, max_seen = 0;
  for (int i = 0; i < 20000; ++i) {
    CanFrame f;
    f.extended = (rng() % 4) == 0;
    f.id = f.extended ? (rng() & 0x1FFFFFFF) : (rng() & 0x7FF);
    f.dlc = static_cast<std::uint8_t>(rng() % 9);
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    const auto exact = frame_bits_exact(f);
    EXPECT_GE(exact, frame_bits_unstuffed(f));
    EXPECT_LE(exact, frame_bits_worst_case(f));
    if (!f.extended && f.dlc == 8) {
      min_seen = std::min(min_seen, exact);
      max_seen = std::max(max_seen, exact);
    }
  }
  EXPECT_GT(max_seen, min_seen);  // content matters
  // all-zero payload stuffs heavily, 0x55 (alternating) barely
  EXPECT_GT(frame_bits_exact(frame8(0x000, 0x00)), frame_bits_exact(frame8(0x2AA, 0x55)));
}

// Must-hold: 1000 back-to-back 8-byte frames on an emulated 1 Mbit/s bus take between the unstuffed and the
// worst-stuffed frame time each (111–135 µs), asserted on the scheduler's virtual schedule.
TEST(BusScheduler, ThousandBackToBackFramesAt1Mbit) {
  BusScheduler s(BusTiming{1000000, 0, false}, 1024);
  std::mt19937 rng(7);
  for (int i = 0; i < 1000; ++i) {
    CanFrame f;
    f.id = rng() & 0x7FF;
    f.dlc = 8;
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    ASSERT_TRUE(s.submit(f, 0));
  }
  std::int64_t prev_end = 0;
  std::int64_t first_start = -1;
  int n = 0;
  while (auto sf = s.commit(INT64_MAX)) {
    if (first_start < 0) first_start = sf->start_ns;
    EXPECT_EQ(sf->start_ns, prev_end);  // back to back
    const std::int64_t dt = sf->end_ns - sf->start_ns;
    EXPECT_GE(dt, 111000);
    EXPECT_LE(dt, 135000);
    EXPECT_EQ(dt, static_cast<std::int64_t>(sf->bits) * 1000);
    prev_end = sf->end_ns;
    ++n;
  }
  EXPECT_EQ(n, 1000);
  EXPECT_GE(prev_end - first_start, 1000 * 111000LL);
  EXPECT_LE(prev_end - first_start, 1000 * 135000LL);
  // worst-case timing mode: exactly 135 µs each
  BusScheduler w(BusTiming{1000000, 0, true}, 8);
  ASSERT_TRUE(w.submit(frame8(0x10, 0x55), 0));
  EXPECT_EQ(w.commit(INT64_MAX)->end_ns, 135000);
  // 125 kbit/s: 8 µs per bit
  BusScheduler slow(BusTiming{125000, 0, true}, 8);
  ASSERT_TRUE(slow.submit(frame8(0x10, 0x55), 0));
  EXPECT_EQ(slow.commit(INT64_MAX)->end_ns, 135 * 8000);
}

TEST(BusScheduler, ArbitrationByIdentifier) {
  BusScheduler s(BusTiming{500000, 0, false}, 64);
  const std::vector<std::uint32_t> ids = {0x381, 0x181, 0x700, 0x080, 0x101, 0x281, 0x702};
  for (auto id : ids) ASSERT_TRUE(s.submit(frame8(id, 0x11), 1000));
  std::vector<std::uint32_t> order;
  while (auto f = s.commit(INT64_MAX)) order.push_back(f->frame.id);
  std::vector<std::uint32_t> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(order, sorted);

  // A high-priority frame arriving while a frame is on the bus waits for it, then beats the pending ones.
  BusScheduler t(BusTiming{1000000, 0, false}, 64);
  ASSERT_TRUE(t.submit(frame8(0x700, 0), 0));
  auto first = t.commit(0);
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->frame.id, 0x700U);
  ASSERT_TRUE(t.submit(frame8(0x381, 0), 10000));  // during 0x700
  ASSERT_TRUE(t.submit(frame8(0x080, 0), 20000));  // during 0x700, higher priority
  EXPECT_FALSE(t.commit(first->end_ns - 1).has_value());  // premature: bus still busy
  auto second = t.commit(first->end_ns);
  ASSERT_TRUE(second.has_value());
  EXPECT_EQ(second->frame.id, 0x080U);
  EXPECT_EQ(second->start_ns, first->end_ns);
  EXPECT_EQ(t.commit(INT64_MAX)->frame.id, 0x381U);

  // Standard beats extended with the same base id; data beats remote.
  CanFrame std_f = frame8(0x123, 0);
  CanFrame ext_f = frame8(0x123U << 18, 0);
  ext_f.extended = true;
  CanFrame rtr = std_f;
  rtr.remote = true;
  EXPECT_LT(arbitration_key(std_f), arbitration_key(ext_f));
  EXPECT_LT(arbitration_key(std_f), arbitration_key(rtr));
  EXPECT_LT(arbitration_key(rtr), arbitration_key(ext_f));
  // Equal ids: submit order
  BusScheduler u(BusTiming{1000000, 0, false}, 8);
  CanFrame a = frame8(0x200, 1), b = frame8(0x200, 2);
  ASSERT_TRUE(u.submit(a, 0));
  ASSERT_TRUE(u.submit(b, 0));
  EXPECT_EQ(u.commit(INT64_MAX)->frame.data[0], 1);
  EXPECT_EQ(u.commit(INT64_MAX)->frame.data[0], 2);
}

TEST(BusScheduler, IdleBusStartsAtReadyTimeAndCapacityIsBounded) {
  BusScheduler s(BusTiming{1000000, 0, false}, 2);
  ASSERT_TRUE(s.submit(frame8(1, 0), 5000000));
  ASSERT_TRUE(s.submit(frame8(2, 0), 5000000));
  EXPECT_FALSE(s.submit(frame8(3, 0), 5000000));
  EXPECT_EQ(*s.next_start(), 5000000);
  EXPECT_FALSE(s.commit(4999999).has_value());
  EXPECT_EQ(s.commit(5000000)->start_ns, 5000000);
}

TEST(BusLoadMeter, PercentAndFramesPerSecond) {
  BusLoadMeter m(1.0, 1000000);
  // 4000 frames of 125 bits each spread over 2 s → 2000 frames/s, 25 % load
  for (int i = 0; i < 4000; ++i) m.record(static_cast<std::int64_t>(i) * 500000, 125);
  const BusLoad l = m.load(2000000000LL);
  EXPECT_NEAR(l.frames_per_s, 2000.0, 1.0);
  EXPECT_NEAR(l.percent, 25.0, 0.1);
  EXPECT_NEAR(l.window_s, 0.95, 1e-9);
  // after 10 s of silence the load is zero
  EXPECT_EQ(m.load(12000000000LL).frames_per_s, 0.0);
}
