// The generic DBC signal packer/unpacker (Intel and Motorola), scaling, rounding and clamping.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "finhil/hil_io/codec.hpp"

namespace finhil::hil_io {
namespace {

constexpr SignalSpec intel(std::uint16_t start, std::uint8_t len, bool sgn, double scale = 1, double offset = 0,
                           double mn = 0, double mx = 0) {
  return {"s", start, len, ByteOrder::kLittleEndian, sgn, scale, offset, mn, mx, ""};
}
constexpr SignalSpec motorola(std::uint16_t start, std::uint8_t len, bool sgn, double scale = 1, double offset = 0,
                              double mn = 0, double mx = 0) {
  return {"s", start, len, ByteOrder::kBigEndian, sgn, scale, offset, mn, mx, ""};
}

TEST(SignalPacker, IntelUnaligned12BitKnownBytes) {
  std::array<std::uint8_t, 8> p{};
  const auto s = intel(4, 12, false);
  ASSERT_EQ(write_raw(p, s, 0xABC), DecodeStatus::kOk);
  EXPECT_EQ(p[0], 0xC0);
  EXPECT_EQ(p[1], 0xAB);
  std::int64_t r = 0;
  ASSERT_EQ(read_raw(p, s, r), DecodeStatus::kOk);
  EXPECT_EQ(r, 0xABC);
}

TEST(SignalPacker, MotorolaKnownBytes) {
  // DBC big-endian: start bit 7 = MSB of byte 0; a 16-bit signal fills byte 0 (high) then byte 1 (low).
  std::array<std::uint8_t, 8> p{};
  ASSERT_EQ(write_raw(p, motorola(7, 16, false), 0x1234), DecodeStatus::kOk);
  EXPECT_EQ(p[0], 0x12);
  EXPECT_EQ(p[1], 0x34);
  // 12-bit starting at bit 3 (MSB = byte 0 bit 3): bits 3..0 of byte 0 then byte 1.
  std::array<std::uint8_t, 8> q{};
  ASSERT_EQ(write_raw(q, motorola(3, 12, false), 0xABC), DecodeStatus::kOk);
  EXPECT_EQ(q[0], 0x0A);
  EXPECT_EQ(q[1], 0xBC);
  std::int64_t r = 0;
  ASSERT_EQ(read_raw(q, motorola(3, 12, false), r), DecodeStatus::kOk);
  EXPECT_EQ(r, 0xABC);
}

TEST(SignalPacker, SignExtension) {
  std::array<std::uint8_t, 8> p{};
  ASSERT_EQ(write_raw(p, intel(8, 16, true), -2), DecodeStatus::kOk);
  EXPECT_EQ(p[1], 0xFE);
  EXPECT_EQ(p[2], 0xFF);
  std::int64_t r = 0;
  ASSERT_EQ(read_raw(p, intel(8, 16, true), r), DecodeStatus::kOk);
  EXPECT_EQ(r, -2);
  ASSERT_EQ(read_raw(p, intel(8, 16, false), r), DecodeStatus::kOk);
  EXPECT_EQ(r, 0xFFFE);
  ASSERT_EQ(write_raw(p, motorola(23, 5, true), -16), DecodeStatus::kOk);
  ASSERT_EQ(read_raw(p, motorola(23, 5, true), r), DecodeStatus::kOk);
  EXPECT_EQ(r, -16);
}

TEST(SignalPacker, WriteLeavesOtherBitsUntouched) {
  std::array<std::uint8_t, 8> p{};
  p.fill(0xFF);
  ASSERT_EQ(write_raw(p, intel(13, 7, false), 0), DecodeStatus::kOk);
  EXPECT_EQ(p[1], 0x1F);
  EXPECT_EQ(p[2], 0xF0);
  for (std::size_t i : {0U, 3U, 4U, 5U, 6U, 7U}) EXPECT_EQ(p[i], 0xFF);
}

TEST(SignalPacker, RandomRoundTripBothOrdersAllLengths) {
  std::mt19937_64 rng(1234);
  for (int n = 0; n < 5000; ++n) {
    const auto len = static_cast<std::uint8_t>(1 + rng() % 64);
    const bool sgn = (rng() & 1U) != 0U;
    const bool big = (rng() & 1U) != 0U;
    SignalSpec s = big ? motorola(0, len, sgn) : intel(0, len, sgn);
    s.start_bit = static_cast<std::uint16_t>(rng() % 64);
    std::array<std::uint8_t, 8> p{};
    std::int64_t v = static_cast<std::int64_t>(rng());
    if (len < 64) {
      v &= static_cast<std::int64_t>((std::uint64_t{1} << len) - 1U);
      if (sgn && ((v >> (len - 1)) & 1) != 0) v |= static_cast<std::int64_t>(~std::uint64_t{0} << len);
    }
    if (!signal_fits(s, 8)) {
      EXPECT_EQ(write_raw(p, s, v), DecodeStatus::kOutOfFrame);
      continue;
    }
    ASSERT_EQ(write_raw(p, s, v), DecodeStatus::kOk);
    std::int64_t r = 0;
    ASSERT_EQ(read_raw(p, s, r), DecodeStatus::kOk);
    EXPECT_EQ(r, v) << "len " << int(len) << " start " << s.start_bit << " big " << big;
  }
}

TEST(SignalPacker, NeverTouchesBytesOutsideThePayload) {
  // The payload is a 3-byte window of a larger buffer; signals reaching byte 3 are rejected.
  std::array<std::uint8_t, 8> buf{};
  buf.fill(0x5A);
  std::span<std::uint8_t> payload(buf.data(), 3);
  EXPECT_EQ(write_raw(payload, intel(20, 5, false), 31), DecodeStatus::kOutOfFrame);
  EXPECT_EQ(write_raw(payload, motorola(23, 9, false), 0), DecodeStatus::kOutOfFrame);  // LSB in byte 3
  EXPECT_EQ(write_raw(payload, intel(16, 8, false), 0), DecodeStatus::kOk);
  for (std::size_t i = 3; i < 8; ++i) EXPECT_EQ(buf[i], 0x5A);
  std::int64_t r = 0;
  EXPECT_EQ(read_raw(std::span<const std::uint8_t>(buf.data(), 0), intel(0, 1, false), r), DecodeStatus::kOutOfFrame);
  EXPECT_EQ(read_raw(payload, intel(0, 0, false), r), DecodeStatus::kOutOfFrame);   // length 0
  EXPECT_EQ(read_raw(payload, intel(0, 65, false), r), DecodeStatus::kOutOfFrame);  // length > 64
  EXPECT_EQ(read_raw(payload, intel(0xFFFF, 1, false), r), DecodeStatus::kOutOfFrame);
}

TEST(SignalScaling, RoundsToNearestHalfAwayFromZero) {
  const auto s = intel(0, 16, true, 0.01, 0.0, -327.68, 327.67);
  std::int64_t r = 0;
  EXPECT_EQ(physical_to_raw(s, 1.234, r), EncodeStatus::kOk);
  EXPECT_EQ(r, 123);
  EXPECT_EQ(physical_to_raw(s, 1.236, r), EncodeStatus::kOk);
  EXPECT_EQ(r, 124);
  EXPECT_EQ(physical_to_raw(s, -1.236, r), EncodeStatus::kOk);
  EXPECT_EQ(r, -124);
  const auto u = intel(0, 8, false, 1.0, 0.0, 0, 255);
  EXPECT_EQ(physical_to_raw(u, 2.5, r), EncodeStatus::kOk);
  EXPECT_EQ(r, 3);
}

TEST(SignalScaling, ClampsAtRangeEndsAndReportsIt) {
  const auto s = intel(0, 16, true, 0.001, 0.0, -32.768, 32.767);  // Amp_Uc
  std::int64_t r = 0;
  EXPECT_EQ(physical_to_raw(s, 32.767, r), EncodeStatus::kOk);
  EXPECT_EQ(r, 32767);
  EXPECT_EQ(physical_to_raw(s, -32.768, r), EncodeStatus::kOk);
  EXPECT_EQ(r, -32768);
  EXPECT_EQ(physical_to_raw(s, 32.7674, r), EncodeStatus::kOk);  // rounds onto the end
  EXPECT_EQ(r, 32767);
  EXPECT_EQ(physical_to_raw(s, 32.768, r), EncodeStatus::kClamped);
  EXPECT_EQ(r, 32767);
  EXPECT_EQ(physical_to_raw(s, 1e300, r), EncodeStatus::kClamped);
  EXPECT_EQ(r, 32767);
  EXPECT_EQ(physical_to_raw(s, -1e300, r), EncodeStatus::kClamped);
  EXPECT_EQ(r, -32768);
  // A DBC range narrower than the bits wins.
  const auto n = intel(0, 16, true, 0.1, 0.0, -10.0, 10.0);
  EXPECT_EQ(raw_min(n), -100);
  EXPECT_EQ(raw_max(n), 100);
  EXPECT_EQ(physical_to_raw(n, 12.0, r), EncodeStatus::kClamped);
  EXPECT_EQ(r, 100);
}

TEST(SignalScaling, NotFiniteEncodesTheValueClosestToZero) {
  const auto s = intel(0, 16, true, 0.001, 0.0, -32.768, 32.767);
  std::int64_t r = 77;
  EXPECT_EQ(physical_to_raw(s, std::numeric_limits<double>::quiet_NaN(), r), EncodeStatus::kNotFinite);
  EXPECT_EQ(r, 0);
  EXPECT_EQ(physical_to_raw(s, std::numeric_limits<double>::infinity(), r), EncodeStatus::kNotFinite);
  EXPECT_EQ(r, 0);
  // Offset signal whose range excludes 0: closest in-range raw.
  const auto o = intel(0, 8, false, 1.0, 10.0, 10.0, 265.0);
  EXPECT_EQ(physical_to_raw(o, std::numeric_limits<double>::quiet_NaN(), r), EncodeStatus::kNotFinite);
  EXPECT_EQ(r, 0);
}

TEST(SignalScaling, OffsetAndNegativeScale) {
  const auto o = intel(0, 8, false, 0.5, -20.0, -20.0, 107.5);
  std::int64_t r = 0;
  EXPECT_EQ(physical_to_raw(o, 0.0, r), EncodeStatus::kOk);
  EXPECT_EQ(r, 40);
  EXPECT_DOUBLE_EQ(raw_to_physical(o, 40), 0.0);
  const auto neg = intel(0, 8, true, -0.5, 0.0, -63.5, 64.0);
  EXPECT_EQ(raw_min(neg), -128);
  EXPECT_EQ(raw_max(neg), 127);
  EXPECT_EQ(physical_to_raw(neg, 10.0, r), EncodeStatus::kOk);
  EXPECT_EQ(r, -20);
}

TEST(SignalScaling, EncodeDecodeSignalInFrameRespectsDlc) {
  CanFrame f;
  f.dlc = 2;
  const auto s = intel(8, 16, false);
  EXPECT_EQ(encode_signal(f, s, 5.0), EncodeStatus::kInvalidField);  // does not fit 2 bytes
  EXPECT_EQ(f.data[2], 0);
  double v = 0;
  EXPECT_EQ(decode_signal(f, s, v), DecodeStatus::kOutOfFrame);
  f.dlc = 3;
  EXPECT_EQ(encode_signal(f, s, 513.0), EncodeStatus::kOk);
  EXPECT_EQ(decode_signal(f, s, v), DecodeStatus::kOk);
  EXPECT_EQ(v, 513.0);
}

TEST(ContractTables, EverySignalFitsItsMessageAndNoTwoSignalsOverlap) {
  for (const auto& m : kMessages) {
    std::array<int, 64> owner{};
    owner.fill(-1);
    for (std::size_t i = 0; i < m.signals.size(); ++i) {
      const auto& s = m.signals[i];
      ASSERT_TRUE(signal_fits(s, m.dlc)) << m.name << "." << s.name;
      for (std::uint32_t b = 0; b < s.length; ++b) {
        const std::uint32_t pos = s.start_bit + b;  // all contract signals are Intel
        ASSERT_EQ(s.order, ByteOrder::kLittleEndian);
        EXPECT_EQ(owner[pos], -1) << m.name << "." << s.name << " overlaps at bit " << pos;
        owner[pos] = static_cast<int>(i);
      }
    }
    if (m.e2e) {
      ASSERT_GE(m.signals.size(), 2U);
      EXPECT_EQ(m.signals[0].start_bit, 0);
      EXPECT_EQ(m.signals[0].length, 8);
      EXPECT_EQ(m.signals[1].start_bit, 8);
      EXPECT_EQ(m.signals[1].length, 4);
      EXPECT_EQ(m.data_id, 0xF000U | m.id);
    }
    EXPECT_EQ(find_message(m.id), &m);
    EXPECT_EQ(&message_spec(m.message), &m);
  }
  EXPECT_EQ(find_message(0x181, true), nullptr);
  EXPECT_EQ(find_message(0x7FF), nullptr);
}

TEST(ContractTables, AngleResolutionBetterThanOneHundredthDegreeOverTheFullFinRange) {
  const SignalSpec* a = find_signal(message_spec(MessageId::kPotentiometer), "Pot_Angle");
  ASSERT_NE(a, nullptr);
  EXPECT_LT(a->scale * 180.0 / M_PI, 0.01);
  EXPECT_GE(a->maximum, M_PI / 2.0);  // covers ±90° of fin
  EXPECT_LE(a->minimum, -M_PI / 2.0);
}

}  // namespace
}  // namespace finhil::hil_io
