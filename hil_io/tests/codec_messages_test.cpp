// Typed encode/decode of every message: round trips, range ends, clamping, malformed frames.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::hil_io {
namespace {

TEST(Messages, PotentiometerRoundTripAndKnownLayout) {
  PotentiometerFrame p;
  p.counter = 5;
  p.status = {false, true, false, true};
  p.tick = 0x1234;
  p.counts = 4095;
  p.angle_rad = 0.5;
  CanFrame f;
  ASSERT_EQ(encode(p, f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x181U);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[1], 0xA5);  // counter 5 | ClipLow (bit 13) | Emulated (bit 15)
  EXPECT_EQ(f.data[2], 0x34);
  EXPECT_EQ(f.data[3], 0x12);
  EXPECT_EQ(f.data[4], 0xFF);
  EXPECT_EQ(f.data[5], 0x0F);
  EXPECT_EQ(f.data[6] | (f.data[7] << 8), 10000);  // 0.5 rad / 5e-5
  EXPECT_EQ(f.data[0], e2e_p01_crc(data_id::kPotentiometer, {f.data.data(), 8}));
  PotentiometerFrame q;
  ASSERT_EQ(decode(f, q), DecodeStatus::kOk);
  EXPECT_EQ(q.counter, 5);
  EXPECT_EQ(q.status, p.status);
  EXPECT_EQ(q.tick, 0x1234);
  EXPECT_EQ(q.counts, 4095);
  EXPECT_DOUBLE_EQ(q.angle_rad, 0.5);
}

TEST(Messages, FinCmdRoundTripKnownLayoutAndReceiver) {
  FinCommandFrame c;
  c.counter = 7;
  c.rate_valid = true;
  c.tick = 0x1234;
  c.angle_rad = 0.0872665;   // 5 deg: 3490.66 steps of 2.5e-5 rad -> 3491
  c.rate_radps = -1.6449;    // -3289.8 steps of 5e-4 rad/s -> -3290
  CanFrame f;
  ASSERT_EQ(encode(c, f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x102U);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[1], 0x17);  // counter 7 | Fc_RateValid (bit 12)
  EXPECT_EQ(f.data[2], 0x34);
  EXPECT_EQ(f.data[3], 0x12);
  EXPECT_EQ(static_cast<std::int16_t>(f.data[4] | (f.data[5] << 8)), 3491);
  EXPECT_EQ(static_cast<std::int16_t>(f.data[6] | (f.data[7] << 8)), -3290);
  EXPECT_EQ(f.data[0], e2e_p01_crc(data_id::kFinCommand, {f.data.data(), 8}));
  FinCommandFrame d;
  ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
  EXPECT_EQ(d.counter, 7);
  EXPECT_TRUE(d.rate_valid);
  EXPECT_EQ(d.tick, 0x1234);
  EXPECT_DOUBLE_EQ(d.angle_rad, 3491 * 2.5e-5);
  EXPECT_DOUBLE_EQ(d.rate_radps, -3290 * 5e-4);
  // out of range clamps; a flipped bit is WRONG_CRC; the receiver stores only usable frames
  FinCommandFrame big{0, false, 0, 2.0, -100.0};
  CanFrame g;
  EXPECT_EQ(encode(big, g), EncodeStatus::kClamped);
  ASSERT_EQ(decode(g, d), DecodeStatus::kOk);
  EXPECT_DOUBLE_EQ(d.angle_rad, 32767 * 2.5e-5);
  EXPECT_DOUBLE_EQ(d.rate_radps, -16.384);
  CanFrame bad = f;
  bad.data[5] ^= 0x01;
  EXPECT_EQ(decode(bad, d), DecodeStatus::kWrongCrc);
  ContractReceiver rx(0);
  EXPECT_EQ(rx.on_frame(f, 0).status, E2eStatus::kInitial);
  EXPECT_EQ(rx.updates(MessageId::kFinCommand), 1U);
  EXPECT_EQ(rx.fin_command().tick, 0x1234);
  EXPECT_EQ(rx.on_frame(bad, 1).status, E2eStatus::kWrongCrc);
  EXPECT_EQ(rx.updates(MessageId::kFinCommand), 1U);
  EXPECT_EQ(find_message(0x102), &message_spec(MessageId::kFinCommand));
}

TEST(Messages, AllMessagesRandomRoundTrip) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 2000; ++n) {
    const auto ctr = static_cast<std::uint8_t>(rng() % 15);
    CanFrame f;
    {
      SyncFrame s{ctr, static_cast<std::uint32_t>(rng()), 1e-6 * static_cast<double>(rng() % 65536)};
      ASSERT_EQ(encode(s, f), EncodeStatus::kOk);
      SyncFrame d;
      ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
      EXPECT_EQ(d.tick, s.tick);
      EXPECT_EQ(d.counter, ctr);
      EXPECT_NEAR(d.period_s, s.period_s, 1e-12);
    }
    {
      AmplifierCommand a{ctr, (rng() & 1) != 0, (rng() & 2) != 0, static_cast<std::uint16_t>(rng()), 32.0 * u(rng)};
      ASSERT_EQ(encode(a, f), EncodeStatus::kOk);
      EXPECT_EQ(f.id, 0x101U);
      EXPECT_EQ(f.dlc, 6);
      AmplifierCommand d;
      ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
      EXPECT_EQ(d.enable, a.enable);
      EXPECT_EQ(d.fault_reset, a.fault_reset);
      EXPECT_EQ(d.tick, a.tick);
      EXPECT_NEAR(d.u_c_V, a.u_c_V, 0.0005 + 1e-12);
    }
    {
      TachometerFrame t{ctr, {(rng() & 1) != 0, (rng() & 2) != 0, (rng() & 4) != 0, (rng() & 8) != 0},
                        static_cast<std::uint16_t>(rng()), static_cast<std::int16_t>(rng()), 655.0 * u(rng)};
      ASSERT_EQ(encode(t, f), EncodeStatus::kOk);
      TachometerFrame d;
      ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
      EXPECT_EQ(d.status, t.status);
      EXPECT_EQ(d.counts, t.counts);
      EXPECT_NEAR(d.speed_radps, t.speed_radps, 0.01 + 1e-9);
    }
    {
      ActuatorStatusFrame s;
      s.counter = ctr;
      s.state = static_cast<ActuatorState>(rng() % 4);
      s.tick = static_cast<std::uint16_t>(rng());
      const auto bits = rng();
      s.faults = {(bits & 1) != 0,  (bits & 2) != 0,  (bits & 4) != 0,  (bits & 8) != 0,
                  (bits & 16) != 0, (bits & 32) != 0, (bits & 64) != 0, (bits & 128) != 0};
      s.e2e_error_count = static_cast<std::uint8_t>(rng());
      s.current_A = 300.0 * u(rng);
      ASSERT_EQ(encode(s, f), EncodeStatus::kOk);
      ActuatorStatusFrame d;
      ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
      EXPECT_EQ(d.state, s.state);
      EXPECT_EQ(d.faults, s.faults);
      EXPECT_EQ(d.e2e_error_count, s.e2e_error_count);
      EXPECT_NEAR(d.current_A, s.current_A, 0.005 + 1e-9);
    }
  }
}

TEST(Messages, HeartbeatIsCanopenCompatible) {
  CanFrame f;
  ASSERT_EQ(encode(HeartbeatFrame{NodeId::kController, NmtState::kOperational}, f), EncodeStatus::kOk);
  EXPECT_EQ(f.id, 0x702U);
  EXPECT_EQ(f.dlc, 1);
  EXPECT_EQ(f.data[0], 0x05);
  HeartbeatFrame h;
  ASSERT_EQ(decode(f, h), DecodeStatus::kOk);
  EXPECT_EQ(h.node, NodeId::kController);
  EXPECT_EQ(h.state, NmtState::kOperational);
  f.data[0] = 0x7F;
  ASSERT_EQ(decode(f, h), DecodeStatus::kOk);
  EXPECT_EQ(h.state, NmtState::kPreOperational);
  f.data[0] = 0x85;  // reserved bit 7 ignored
  ASSERT_EQ(decode(f, h), DecodeStatus::kOk);
  EXPECT_EQ(h.state, NmtState::kOperational);
  f.data[0] = 0x03;
  EXPECT_EQ(decode(f, h), DecodeStatus::kInvalidValue);
  f.id = 0x705;
  EXPECT_EQ(decode(f, h), DecodeStatus::kWrongId);
  EXPECT_EQ(encode(HeartbeatFrame{NodeId::kBench, static_cast<NmtState>(9)}, f), EncodeStatus::kInvalidField);
  EXPECT_EQ(f.data[0], 0x04);  // sent as Stopped
}

TEST(Messages, RangeEndsAndClamping) {
  CanFrame f;
  AmplifierCommand a;
  a.u_c_V = 32.767;
  EXPECT_EQ(encode(a, f), EncodeStatus::kOk);
  a.u_c_V = -32.768;
  EXPECT_EQ(encode(a, f), EncodeStatus::kOk);
  a.u_c_V = 40.0;
  EXPECT_EQ(encode(a, f), EncodeStatus::kClamped);
  AmplifierCommand d;
  ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
  EXPECT_DOUBLE_EQ(d.u_c_V, 32.767);
  a.u_c_V = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(encode(a, f), EncodeStatus::kNotFinite);
  ASSERT_EQ(decode(f, d), DecodeStatus::kOk);
  EXPECT_EQ(d.u_c_V, 0.0);

  PotentiometerFrame p;
  p.angle_rad = 1.63835;
  EXPECT_EQ(encode(p, f), EncodeStatus::kOk);
  p.angle_rad = -1.6384;
  EXPECT_EQ(encode(p, f), EncodeStatus::kOk);
  p.angle_rad = -2.0;
  EXPECT_EQ(encode(p, f), EncodeStatus::kClamped);
  PotentiometerFrame pd;
  ASSERT_EQ(decode(f, pd), DecodeStatus::kOk);
  EXPECT_DOUBLE_EQ(pd.angle_rad, -1.6384);

  SyncFrame s;
  s.period_s = 0.1;  // > 65.535 ms
  EXPECT_EQ(encode(s, f), EncodeStatus::kClamped);
  s.period_s = 0.001;
  s.counter = 15;
  EXPECT_EQ(encode(s, f), EncodeStatus::kInvalidField);
  SyncFrame sd;
  ASSERT_EQ(decode(f, sd), DecodeStatus::kOk);  // a valid frame was still sent
  EXPECT_EQ(sd.counter, 0);

  ActuatorStatusFrame st;
  st.state = static_cast<ActuatorState>(7);
  EXPECT_EQ(encode(st, f), EncodeStatus::kInvalidField);
  ActuatorStatusFrame sdd;
  ASSERT_EQ(decode(f, sdd), DecodeStatus::kOk);
  EXPECT_EQ(sdd.state, ActuatorState::kFault);
}

TEST(Messages, MalformedFramesAreRejectedWithTheirReason) {
  CanFrame good;
  ASSERT_EQ(encode(TachometerFrame{3, {}, 10, -100, 12.34}, good), EncodeStatus::kOk);
  TachometerFrame t;
  ASSERT_EQ(decode(good, t), DecodeStatus::kOk);

  CanFrame f = good;
  f.dlc = 7;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongDlc);
  f = good;
  f.dlc = 0;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongDlc);
  f = good;
  f.id = 0x181;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongId);
  f = good;
  f.extended = true;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongId);
  f = good;
  f.remote = true;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongFormat);
  f = good;
  f.fd = true;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongFormat);
  f = good;
  f.data[6] ^= 0x01;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongCrc);
  f = good;
  f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0xF0) | 0x0F);
  e2e_p01_protect(data_id::kTachometer, 0, {f.data.data(), 8});  // recompute CRC...
  f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0xF0) | 0x0F);  // ...then force counter 15 with a valid CRC
  f.data[0] = e2e_p01_crc(data_id::kTachometer, {f.data.data(), 8});
  EXPECT_EQ(decode(f, t), DecodeStatus::kInvalidCounter);

  CanFrame s;
  ASSERT_EQ(encode(ActuatorStatusFrame{}, s), EncodeStatus::kOk);
  s.data[1] = static_cast<std::uint8_t>((s.data[1] & 0x0F) | 0x90);  // St_State 9
  s.data[0] = e2e_p01_crc(data_id::kActuatorStatus, {s.data.data(), 8});
  ActuatorStatusFrame st;
  EXPECT_EQ(decode(s, st), DecodeStatus::kInvalidValue);
}

TEST(Messages, DecodeNeverDependsOnBytesBeyondTheDlc) {
  CanFrame f;
  ASSERT_EQ(encode(AmplifierCommand{1, true, false, 7, 3.3}, f), EncodeStatus::kOk);
  for (std::size_t i = f.dlc; i < f.data.size(); ++i) f.data[i] = 0xFF;
  AmplifierCommand a;
  ASSERT_EQ(decode(f, a), DecodeStatus::kOk);
  EXPECT_NEAR(a.u_c_V, 3.3, 1e-9);
  EXPECT_EQ(a.tick, 7);
}

TEST(Messages, CrcCoversTheMessageIdentity) {
  // The same payload under another contract id fails: data IDs differ per message.
  CanFrame f;
  ASSERT_EQ(encode(PotentiometerFrame{}, f), EncodeStatus::kOk);
  f.id = can_id::kTachometer;
  TachometerFrame t;
  EXPECT_EQ(decode(f, t), DecodeStatus::kWrongCrc);
}

}  // namespace
}  // namespace finhil::hil_io
