// ACT_APPLIED (0x481), the applied-command echo: layout, round trip, saturation of the age, the counter echo's
// range and the receiver's stored value.
#include <gtest/gtest.h>

#include <array>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::hil_io {
namespace {

TEST(AppliedCommand, KnownLayoutAndRoundTrip) {
  AppliedCommandFrame a;
  a.counter = 3;
  a.valid = true;
  a.enable = true;
  a.tick = 0x1235;
  a.cmd_tick = 0x1234;
  a.cmd_counter = 9;
  a.age_s = 0.00043;  // 43 steps of 10 µs
  CanFrame f;
  ASSERT_EQ(encode(a, f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x481U);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[1], 0x33);  // counter 3 | Ap_Valid (bit 12) | Ap_Enable (bit 13)
  EXPECT_EQ(f.data[2] | (f.data[3] << 8), 0x1235);
  EXPECT_EQ(f.data[4] | (f.data[5] << 8), 0x1234);
  EXPECT_EQ(f.data[6] & 0x0F, 9);                           // Ap_CmdCounter, bits 48..51
  EXPECT_EQ((f.data[6] >> 4) | (f.data[7] << 4), 43);       // Ap_Age, bits 52..63
  EXPECT_EQ(f.data[0], e2e_p01_crc(data_id::kAppliedCommand, {f.data.data(), 8}));
  const std::array<std::uint8_t, 8> documented{0xCA, 0x33, 0x35, 0x12, 0x34, 0x12, 0xB9, 0x02};  // can-contract.md
  for (std::size_t i = 0; i < 8; ++i) EXPECT_EQ(f.data[i], documented[i]) << "byte " << i;
  AppliedCommandFrame b;
  ASSERT_EQ(decode(f, b), DecodeStatus::kOk);
  EXPECT_EQ(b.counter, 3);
  EXPECT_TRUE(b.valid);
  EXPECT_TRUE(b.enable);
  EXPECT_EQ(b.tick, 0x1235);
  EXPECT_EQ(b.cmd_tick, 0x1234);
  EXPECT_EQ(b.cmd_counter, 9);
  EXPECT_NEAR(b.age_s, 0.00043, 1e-12);
}

TEST(AppliedCommand, AgeSaturatesAndCounterIsChecked) {
  AppliedCommandFrame a;
  a.valid = true;
  a.age_s = 0.2;  // beyond 40.95 ms
  CanFrame f;
  EXPECT_EQ(encode(a, f), EncodeStatus::kClamped);
  AppliedCommandFrame b;
  ASSERT_EQ(decode(f, b), DecodeStatus::kOk);
  EXPECT_NEAR(b.age_s, 0.04095, 1e-12);
  a.age_s = 0.0;
  a.cmd_counter = 15;  // not an E2E counter value
  EXPECT_EQ(encode(a, f), EncodeStatus::kInvalidField);
  ASSERT_EQ(decode(f, b), DecodeStatus::kOk);
  EXPECT_EQ(b.cmd_counter, 0);  // sent modulo 15
  // A frame whose Ap_CmdCounter is 15 (with a valid CRC) is rejected.
  f.data[6] = static_cast<std::uint8_t>(f.data[6] | 0x0F);
  f.data[0] = e2e_p01_crc(data_id::kAppliedCommand, {f.data.data(), 8});
  EXPECT_EQ(decode(f, b), DecodeStatus::kInvalidValue);
}

TEST(AppliedCommand, ReceiverStoresOnlyUsableFrames) {
  ContractReceiver rx(0);
  AppliedCommandFrame a;
  a.valid = true;
  a.cmd_tick = 7;
  CanFrame f;
  ASSERT_EQ(encode(a, f), EncodeStatus::kOk);
  EXPECT_TRUE(is_usable(rx.on_frame(f, 1'000'000).status));
  EXPECT_EQ(rx.updates(MessageId::kAppliedCommand), 1U);
  EXPECT_EQ(rx.applied_command().cmd_tick, 7);
  a.counter = 1;
  a.cmd_tick = 8;
  ASSERT_EQ(encode(a, f), EncodeStatus::kOk);
  f.data[0] = static_cast<std::uint8_t>(f.data[0] ^ 0x01U);  // wrong CRC: counted, not stored
  EXPECT_EQ(rx.on_frame(f, 2'000'000).status, E2eStatus::kWrongCrc);
  EXPECT_EQ(rx.applied_command().cmd_tick, 7);
  EXPECT_EQ(find_message(0x481), &message_spec(MessageId::kAppliedCommand));
}

}  // namespace
}  // namespace finhil::hil_io
