// finhil::hil_io — python-can udp_multicast msgpack codec.
#include <gtest/gtest.h>

#include <array>
#include <random>
#include <vector>

#include "finhil/hil_io/msgpack_can.hpp"

using namespace finhil::hil_io;

namespace {
CanFrame sample(std::uint32_t id, std::uint8_t dlc, bool ext = false, bool fd = false) {
  CanFrame f;
  f.id = id;
  f.extended = ext;
  f.fd = fd;
  f.dlc = dlc;
  for (std::uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<std::uint8_t>(0x11 * i + 3);
  f.timestamp_ns = 1765600000123456000LL;
  return f;
}
}  // namespace

// Bytes of msgpack.packb(pack_message(can.Message(timestamp=1.5, arbitration_id=0x123, data=[0xDE, 0xAD])),
// use_bin_type=True) as python-can 4.1 produces them (channel None).
TEST(Msgpack, ExactBytesOfPythonCan) {
  CanFrame f;
  f.id = 0x123;
  f.dlc = 2;
  f.data[0] = 0xDE;
  f.data[1] = 0xAD;
  f.timestamp_ns = 1500000000;
  std::array<std::uint8_t, kMsgpackMaxFrameBytes> buf{};
  const std::size_t n = encode_msgpack_can(f, 0, buf);
  const std::vector<std::uint8_t> expected = {
      0x8b, 0xa9, 't', 'i', 'm', 'e', 's', 't', 'a', 'm', 'p', 0xcb, 0x3f, 0xf8, 0, 0, 0, 0, 0, 0,
      0xae, 'a', 'r', 'b', 'i', 't', 'r', 'a', 't', 'i', 'o', 'n', '_', 'i', 'd', 0xcd, 0x01, 0x23,
      0xae, 'i', 's', '_', 'e', 'x', 't', 'e', 'n', 'd', 'e', 'd', '_', 'i', 'd', 0xc2,
      0xaf, 'i', 's', '_', 'r', 'e', 'm', 'o', 't', 'e', '_', 'f', 'r', 'a', 'm', 'e', 0xc2,
      0xae, 'i', 's', '_', 'e', 'r', 'r', 'o', 'r', '_', 'f', 'r', 'a', 'm', 'e', 0xc2,
      0xa7, 'c', 'h', 'a', 'n', 'n', 'e', 'l', 0xc0,
      0xa3, 'd', 'l', 'c', 0x02,
      0xa4, 'd', 'a', 't', 'a', 0xc4, 0x02, 0xde, 0xad,
      0xa5, 'i', 's', '_', 'f', 'd', 0xc2,
      0xae, 'b', 'i', 't', 'r', 'a', 't', 'e', '_', 's', 'w', 'i', 't', 'c', 'h', 0xc2,
      0xb5, 'e', 'r', 'r', 'o', 'r', '_', 's', 't', 'a', 't', 'e', '_', 'i', 'n', 'd', 'i', 'c', 'a', 't', 'o', 'r', 0xc2};
  ASSERT_EQ(n, expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), buf.begin()));
}

TEST(Msgpack, RoundTrip) {
  for (const CanFrame& f : {sample(0x080, 0), sample(0x181, 8), sample(0x1ABCDEF0, 8, true), sample(0x7FF, 64, false, true),
                            sample(0x101, 5)}) {
    std::array<std::uint8_t, kMsgpackMaxFrameBytes> buf{};
    const std::size_t n = encode_msgpack_can(f, 7, buf);
    ASSERT_GT(n, 0U);
    CanFrame g;
    MsgpackCanExtra ex;
    ASSERT_EQ(decode_msgpack_can(std::span<const std::uint8_t>(buf.data(), n), g, &ex), MsgpackDecodeResult::kOk);
    EXPECT_EQ(g, f);
    EXPECT_EQ(g.channel, 7);
    EXPECT_TRUE(ex.has_channel_int);
    EXPECT_NEAR(static_cast<double>(g.timestamp_ns), static_cast<double>(f.timestamp_ns), 1e3);
  }
  CanFrame r;
  r.id = 0x700;
  r.remote = true;
  r.dlc = 1;
  std::array<std::uint8_t, kMsgpackMaxFrameBytes> buf{};
  const std::size_t n = encode_msgpack_can(r, 0, buf);
  CanFrame g;
  ASSERT_EQ(decode_msgpack_can(std::span<const std::uint8_t>(buf.data(), n), g), MsgpackDecodeResult::kOk);
  EXPECT_TRUE(g.remote);
  EXPECT_EQ(g.dlc, 1);
}

TEST(Msgpack, RejectsInconsistentFrames) {
  // hand-built maps: {"arbitration_id": 0x800, "data": b""} — an 11-bit id out of range
  const std::vector<std::uint8_t> big_id = {0x82, 0xae, 'a', 'r', 'b', 'i', 't', 'r', 'a', 't', 'i', 'o', 'n', '_', 'i',
                                            'd', 0xcd, 0x08, 0x00, 0xa4, 'd', 'a', 't', 'a', 0xc4, 0x00};
  CanFrame f;
  EXPECT_EQ(decode_msgpack_can(big_id, f), MsgpackDecodeResult::kBadValue);
  // dlc 3 but 2 data bytes (python-can's check=True rejects it too)
  const std::vector<std::uint8_t> bad_dlc = {0x83, 0xae, 'a', 'r', 'b', 'i', 't', 'r', 'a', 't', 'i', 'o', 'n', '_', 'i', 'd', 0x05,
                                             0xa3, 'd', 'l', 'c', 0x03, 0xa4, 'd', 'a', 't', 'a', 0xc4, 0x02, 1, 2};
  EXPECT_EQ(decode_msgpack_can(bad_dlc, f), MsgpackDecodeResult::kBadValue);
  // 9 bytes on a classic frame
  std::vector<std::uint8_t> nine = {0x82, 0xae, 'a', 'r', 'b', 'i', 't', 'r', 'a', 't', 'i', 'o', 'n', '_', 'i', 'd', 0x05,
                                    0xa4, 'd', 'a', 't', 'a', 0xc4, 0x09};
  nine.insert(nine.end(), 9, 0xAA);
  EXPECT_EQ(decode_msgpack_can(nine, f), MsgpackDecodeResult::kBadValue);
  const std::vector<std::uint8_t> array_top = {0x91, 0x01};
  EXPECT_EQ(decode_msgpack_can(array_top, f), MsgpackDecodeResult::kNotAMap);
  const std::vector<std::uint8_t> empty_map = {0x80};
  EXPECT_EQ(decode_msgpack_can(empty_map, f), MsgpackDecodeResult::kMissingField);
  // unknown keys with nested values are skipped; data as an array of ints is accepted
  const std::vector<std::uint8_t> extra = {0x83, 0xa1, 'x', 0x92, 0x81, 0x01, 0x02, 0x03, 0xae, 'a', 'r', 'b', 'i', 't', 'r', 'a',
                                           't', 'i', 'o', 'n', '_', 'i', 'd', 0x05, 0xa4, 'd', 'a', 't', 'a', 0x92, 0x07, 0xcc, 0xff};
  ASSERT_EQ(decode_msgpack_can(extra, f), MsgpackDecodeResult::kOk);
  EXPECT_EQ(f.id, 5U);
  EXPECT_EQ(f.dlc, 2);
  EXPECT_EQ(f.data[1], 0xFF);
}

TEST(Msgpack, EveryPrefixAndRandomMutationIsHandled) {
  std::mt19937 rng(1234);
  const CanFrame f = sample(0x181, 8);
  std::array<std::uint8_t, kMsgpackMaxFrameBytes> buf{};
  const std::size_t n = encode_msgpack_can(f, 2, buf);
  for (std::size_t k = 0; k < n; ++k) {
    CanFrame g;
    EXPECT_NE(decode_msgpack_can(std::span<const std::uint8_t>(buf.data(), k), g), MsgpackDecodeResult::kOk) << k;
  }
  std::size_t ok = 0;
  for (int it = 0; it < 20000; ++it) {
    std::vector<std::uint8_t> m(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int j = 0; j < flips; ++j) m[rng() % m.size()] = static_cast<std::uint8_t>(rng());
    CanFrame g;
    if (decode_msgpack_can(m, g) == MsgpackDecodeResult::kOk) {
      ++ok;
      EXPECT_LE(g.dlc, g.fd ? 64 : 8);
    }
  }
  EXPECT_LT(ok, 20000U);  // mutations are noticed (and nothing crashed — run under ASan in the fuzz test)
}
