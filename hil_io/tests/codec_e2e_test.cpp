// The receiver-side E2E checker, the frame monitor and the contract receiver.
#include <gtest/gtest.h>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::hil_io {
namespace {

constexpr std::int64_t kMs = 1'000'000;

CanFrame pot(std::uint8_t counter, double angle = 0.1) {
  CanFrame f;
  PotentiometerFrame p;
  p.counter = counter;
  p.angle_rad = angle;
  p.counts = 2048;
  EXPECT_EQ(encode(p, f), EncodeStatus::kOk);
  return f;
}

class CheckerTest : public ::testing::Test {
 protected:
  E2eChecker c{message_spec(MessageId::kPotentiometer), E2eCheckerConfig{3, 10 * kMs}, 0};
};

TEST_F(CheckerTest, FirstFrameIsInitialThenConsecutiveIsOk) {
  EXPECT_EQ(c.check(pot(4), 1 * kMs), E2eStatus::kInitial);
  EXPECT_EQ(c.check(pot(5), 2 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.check(pot(6), 3 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.counters()[E2eStatus::kInitial], 1U);
  EXPECT_EQ(c.counters()[E2eStatus::kOk], 2U);
  EXPECT_EQ(c.counters().errors(), 0U);
}

TEST_F(CheckerTest, CounterWrapsFrom14To0) {
  EXPECT_EQ(c.check(pot(13), 1 * kMs), E2eStatus::kInitial);
  EXPECT_EQ(c.check(pot(14), 2 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.check(pot(0), 3 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.check(pot(2), 4 * kMs), E2eStatus::kOkSomeLost);  // 1 lost across the wrap
  EXPECT_EQ(c.counters().lost_frames, 1U);
}

TEST_F(CheckerTest, OkSomeLostUpToMaxDeltaThenWrongSequence) {
  EXPECT_EQ(c.check(pot(0), 1 * kMs), E2eStatus::kInitial);
  EXPECT_EQ(c.check(pot(3), 2 * kMs), E2eStatus::kOkSomeLost);  // delta 3 = max → 2 lost
  EXPECT_EQ(c.counters().lost_frames, 2U);
  EXPECT_EQ(c.check(pot(7), 3 * kMs), E2eStatus::kWrongSequence);  // delta 4 > 3
  // Re-anchored on 7: a replay of it is REPEATED, the continuation is OK.
  EXPECT_EQ(c.check(pot(7), 4 * kMs), E2eStatus::kRepeated);
  EXPECT_EQ(c.check(pot(8), 4 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.check(pot(9), 5 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.counters()[E2eStatus::kWrongSequence], 1U);
  EXPECT_EQ(c.counters()[E2eStatus::kOkSomeLost], 1U);
}

TEST_F(CheckerTest, RepeatedDoesNotRefreshFreshness) {
  EXPECT_EQ(c.check(pot(1), 1 * kMs), E2eStatus::kInitial);
  EXPECT_EQ(c.check(pot(1), 5 * kMs), E2eStatus::kRepeated);
  EXPECT_EQ(c.check(pot(1), 9 * kMs), E2eStatus::kRepeated);
  EXPECT_EQ(c.counters()[E2eStatus::kRepeated], 2U);
  EXPECT_EQ(c.poll(10 * kMs), E2eStatus::kOk);     // 9 ms since the last usable frame
  EXPECT_EQ(c.poll(11 * kMs + 1), E2eStatus::kStale);  // a stuck repeater goes stale
}

TEST_F(CheckerTest, WrongCrcIsCountedAndDoesNotAdvanceTheSequence) {
  EXPECT_EQ(c.check(pot(1), 1 * kMs), E2eStatus::kInitial);
  CanFrame bad = pot(2);
  bad.data[5] ^= 0x40;
  EXPECT_EQ(c.check(bad, 2 * kMs), E2eStatus::kWrongCrc);
  EXPECT_EQ(c.last_counter(), 1);
  EXPECT_EQ(c.check(pot(2), 3 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.counters()[E2eStatus::kWrongCrc], 1U);
}

TEST_F(CheckerTest, MalformedWrongDlcFormatAndCounter15) {
  CanFrame f = pot(1);
  f.dlc = 6;
  EXPECT_EQ(c.check(f, 1 * kMs), E2eStatus::kMalformed);
  f = pot(1);
  f.remote = true;
  EXPECT_EQ(c.check(f, 1 * kMs), E2eStatus::kMalformed);
  f = pot(1);
  f.data[1] = static_cast<std::uint8_t>(f.data[1] | 0x0F);
  f.data[0] = e2e_p01_crc(data_id::kPotentiometer, {f.data.data(), 8});
  EXPECT_EQ(c.check(f, 1 * kMs), E2eStatus::kMalformed);
  EXPECT_EQ(c.counters()[E2eStatus::kMalformed], 3U);
  EXPECT_FALSE(c.synchronised());
}

TEST_F(CheckerTest, StaleByPollOnceThenInitialOnRecovery) {
  CanFrame f_bad;
  EXPECT_EQ(c.poll(5 * kMs), E2eStatus::kOk);
  EXPECT_EQ(c.poll(11 * kMs), E2eStatus::kStale);  // never received anything
  EXPECT_EQ(c.poll(12 * kMs), E2eStatus::kStale);
  EXPECT_EQ(c.counters()[E2eStatus::kStale], 1U);  // one episode
  EXPECT_EQ(c.check(pot(3), 13 * kMs), E2eStatus::kInitial);
  EXPECT_FALSE(c.stale());
  EXPECT_EQ(c.check(pot(4), 14 * kMs), E2eStatus::kOk);
  // A gap detected at reception (nobody polled) is a stale episode too, and the sequence restarts.
  EXPECT_EQ(c.check(pot(5), 40 * kMs), E2eStatus::kInitial);
  EXPECT_EQ(c.counters()[E2eStatus::kStale], 2U);
  // Timeouts are counted apart from the E2E errors (CRC, counter, data ID).
  EXPECT_EQ(c.counters().timeouts(), 2U);
  EXPECT_EQ(c.counters().errors(), 0U);
  f_bad = pot(6);
  f_bad.data[0] = static_cast<std::uint8_t>(f_bad.data[0] ^ 0x5A);
  EXPECT_EQ(c.check(f_bad, 41 * kMs), E2eStatus::kWrongCrc);
  EXPECT_EQ(c.counters().errors(), 1U);
  EXPECT_EQ(c.counters().timeouts(), 2U);
}

TEST_F(CheckerTest, LivePlusReplayedStaleFramesNeverYieldUsableDataAndGoStale) {
  // A stale frame (counter 0) replayed between live frames 4..11. (A replay whose counter lies within
  // max_delta_counter of the live one is indistinguishable from frame loss — inherent to a 4-bit counter —
  // which is why the live counters here stay outside that window.)
  EXPECT_EQ(c.check(pot(3), 1 * kMs), E2eStatus::kInitial);
  int usable = 0;
  for (std::uint8_t live = 4; live <= 11; ++live) {
    usable += is_usable(c.check(pot(0, -1.0), live * kMs)) ? 1 : 0;
    usable += is_usable(c.check(pot(live, 0.1), live * kMs)) ? 1 : 0;
  }
  EXPECT_EQ(usable, 0);
  EXPECT_EQ(c.counters()[E2eStatus::kWrongSequence], 16U);
  EXPECT_EQ(c.poll(12 * kMs), E2eStatus::kStale);  // last usable frame at 1 ms
}

TEST_F(CheckerTest, ResetForgetsTheSequenceButKeepsCounters) {
  EXPECT_EQ(c.check(pot(1), 1 * kMs), E2eStatus::kInitial);
  c.reset(2 * kMs);
  EXPECT_EQ(c.check(pot(9), 3 * kMs), E2eStatus::kInitial);
  EXPECT_EQ(c.counters()[E2eStatus::kInitial], 2U);
}

TEST(E2eCheckerConfig, MaxDeltaOneMeansAnyLossIsWrongSequence) {
  E2eChecker c(message_spec(MessageId::kPotentiometer), E2eCheckerConfig{1, 0}, 0);
  EXPECT_EQ(c.timeout_ns(), message_spec(MessageId::kPotentiometer).default_timeout_ns);
  EXPECT_EQ(c.check(pot(0), 1), E2eStatus::kInitial);
  EXPECT_EQ(c.check(pot(2), 2), E2eStatus::kWrongSequence);
}

TEST(FrameMonitor, ClassifiesEveryKindAndCountsUnknownIds) {
  FrameMonitor m(0, E2eCheckerConfig{3, 10 * kMs});
  CanFrame unknown;
  unknown.id = 0x123;
  unknown.dlc = 8;
  EXPECT_EQ(m.check(unknown, 1).status, E2eStatus::kUnknownId);
  unknown.id = 0x181;
  unknown.extended = true;
  EXPECT_EQ(m.check(unknown, 1).status, E2eStatus::kUnknownId);
  EXPECT_EQ(m.unknown_id(), 2U);

  const FrameCheck r = m.check(pot(0), 1 * kMs);
  ASSERT_NE(r.message, nullptr);
  EXPECT_EQ(r.message->message, MessageId::kPotentiometer);
  EXPECT_EQ(r.status, E2eStatus::kInitial);

  CanFrame amp;
  ASSERT_EQ(encode(AmplifierCommand{0, true, false, 0, 1.0}, amp), EncodeStatus::kOk);
  EXPECT_EQ(m.check(amp, 1 * kMs).status, E2eStatus::kInitial);
  CanFrame hb;
  ASSERT_EQ(encode(HeartbeatFrame{NodeId::kController, NmtState::kOperational}, hb), EncodeStatus::kOk);
  EXPECT_EQ(m.check(hb, 1 * kMs).status, E2eStatus::kInitial);
  EXPECT_EQ(m.check(hb, 2 * kMs).status, E2eStatus::kOk);
  hb.data[0] = 0x22;
  EXPECT_EQ(m.check(hb, 3 * kMs).status, E2eStatus::kMalformed);

  // Only the pot keeps arriving; the amplifier command goes stale after its 10 ms timeout.
  for (std::uint8_t k = 1; k <= 12; ++k) EXPECT_EQ(m.check(pot(k), (1 + k) * kMs).status, E2eStatus::kOk);
  const std::uint32_t stale = m.poll(13 * kMs, FrameMonitor::bit(MessageId::kPotentiometer) |
                                                   FrameMonitor::bit(MessageId::kAmplifierCommand));
  EXPECT_EQ(stale, FrameMonitor::bit(MessageId::kAmplifierCommand));
  EXPECT_EQ(m.counters(MessageId::kAmplifierCommand)[E2eStatus::kStale], 1U);
  EXPECT_EQ(m.total_errors(), 2U /*unknown*/ + 1U /*malformed hb*/) << "a stale episode is a timeout, not an error";
  EXPECT_EQ(m.total_timeouts(), 1U /*stale amp*/);
}

TEST(ContractReceiver, BadFramesAreCountedAndNeverActedOn) {
  ContractReceiver rx(0, E2eCheckerConfig{3, 50 * kMs});
  EXPECT_EQ(rx.on_frame(pot(0, 0.25), 1 * kMs).status, E2eStatus::kInitial);
  EXPECT_DOUBLE_EQ(rx.potentiometer().angle_rad, 0.25);
  EXPECT_EQ(rx.updates(MessageId::kPotentiometer), 1U);

  CanFrame corrupt = pot(1, -0.5);
  corrupt.data[7] ^= 0x80;
  EXPECT_EQ(rx.on_frame(corrupt, 2 * kMs).status, E2eStatus::kWrongCrc);
  CanFrame shortf = pot(1, -0.5);
  shortf.dlc = 4;
  EXPECT_EQ(rx.on_frame(shortf, 2 * kMs).status, E2eStatus::kMalformed);
  EXPECT_EQ(rx.on_frame(pot(0, -0.5), 3 * kMs).status, E2eStatus::kRepeated);
  EXPECT_EQ(rx.on_frame(pot(9, -0.5), 4 * kMs).status, E2eStatus::kWrongSequence);
  // None of them changed the stored value.
  EXPECT_DOUBLE_EQ(rx.potentiometer().angle_rad, 0.25);
  EXPECT_EQ(rx.updates(MessageId::kPotentiometer), 1U);

  EXPECT_EQ(rx.on_frame(pot(9, -0.5), 4 * kMs).status, E2eStatus::kRepeated);  // replay of the rejected one
  EXPECT_DOUBLE_EQ(rx.potentiometer().angle_rad, 0.25);
  EXPECT_EQ(rx.on_frame(pot(10, -0.5), 5 * kMs).status, E2eStatus::kOk);
  EXPECT_DOUBLE_EQ(rx.potentiometer().angle_rad, -0.5);
  const E2eCounters& k = rx.monitor().counters(MessageId::kPotentiometer);
  EXPECT_EQ(k[E2eStatus::kWrongCrc], 1U);
  EXPECT_EQ(k[E2eStatus::kMalformed], 1U);
  EXPECT_EQ(k[E2eStatus::kRepeated], 2U);
  EXPECT_EQ(k[E2eStatus::kWrongSequence], 1U);
  EXPECT_EQ(k[E2eStatus::kInitial], 1U);
  EXPECT_EQ(k[E2eStatus::kOk], 1U);

  CanFrame st;
  ActuatorStatusFrame s;
  s.state = ActuatorState::kFault;
  s.faults.watchdog_tripped = true;
  s.faults.safe_state = true;
  ASSERT_EQ(encode(s, st), EncodeStatus::kOk);
  EXPECT_TRUE(is_usable(rx.on_frame(st, 6 * kMs).status));
  EXPECT_EQ(rx.actuator_status().state, ActuatorState::kFault);
  EXPECT_TRUE(rx.actuator_status().faults.watchdog_tripped);

  CanFrame hb;
  ASSERT_EQ(encode(HeartbeatFrame{NodeId::kLoadRig, NmtState::kPreOperational}, hb), EncodeStatus::kOk);
  EXPECT_TRUE(is_usable(rx.on_frame(hb, 7 * kMs).status));
  EXPECT_EQ(rx.heartbeat(NodeId::kLoadRig).state, NmtState::kPreOperational);
  EXPECT_EQ(rx.updates(MessageId::kHeartbeatLoadRig), 1U);
}

TEST(E2eStatusNames, AreDistinct) {
  for (std::size_t i = 0; i < kE2eStatusCount; ++i) {
    for (std::size_t j = i + 1; j < kE2eStatusCount; ++j) {
      EXPECT_STRNE(to_string(static_cast<E2eStatus>(i)), to_string(static_cast<E2eStatus>(j)));
    }
  }
}

TEST(AliveCounter, CountsZeroToFourteenAndWraps) {
  AliveCounter a;
  for (int i = 0; i < 45; ++i) EXPECT_EQ(a.next(), i % 15);
}

}  // namespace
}  // namespace finhil::hil_io
