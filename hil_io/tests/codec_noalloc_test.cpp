// Real-time safety of the codec and the receiver: no heap allocation in encode/decode/check/poll.
// finhil::test_alloc replaces the global operator new/delete of this binary (allocations counted per AllocGuard).
#include <gtest/gtest.h>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/test/alloc_guard.hpp"

namespace finhil::hil_io {
namespace {

TEST(CodecRealTime, NoAllocationInEncodeDecodeCheckPoll) {
  ContractReceiver rx(0);
  AliveCounter pot_ctr, amp_ctr, tach_ctr, st_ctr, sync_ctr;
  std::uint64_t usable = 0;
  finhil::test::AllocGuard guard;
  for (std::uint32_t k = 0; k < 2000; ++k) {
    const std::int64_t now = static_cast<std::int64_t>(k) * 1'000'000;
    CanFrame f;
    (void)encode(SyncFrame{sync_ctr.next(), k, 0.001}, f);
    usable += is_usable(rx.on_frame(f, now).status) ? 1U : 0U;
    (void)encode(PotentiometerFrame{pot_ctr.next(), {}, static_cast<std::uint16_t>(k), 2048, 0.01 * k}, f);
    if (k % 7 == 3) f.data[4] ^= 0x10;  // corrupt some
    usable += is_usable(rx.on_frame(f, now).status) ? 1U : 0U;
    (void)encode(TachometerFrame{tach_ctr.next(), {}, static_cast<std::uint16_t>(k), -5, 1.0}, f);
    if (k % 11 == 5) f.dlc = 5;  // malformed some
    usable += is_usable(rx.on_frame(f, now).status) ? 1U : 0U;
    (void)encode(AmplifierCommand{amp_ctr.next(), true, false, static_cast<std::uint16_t>(k), 1.5}, f);
    usable += is_usable(rx.on_frame(f, now).status) ? 1U : 0U;
    if (k % 10 == 0) {
      (void)encode(ActuatorStatusFrame{st_ctr.next(), ActuatorState::kEnabled, static_cast<std::uint16_t>(k), {}, 0,
                                       0.5},
                   f);
      usable += is_usable(rx.on_frame(f, now).status) ? 1U : 0U;
      (void)encode(HeartbeatFrame{NodeId::kActuator, NmtState::kOperational}, f);
      usable += is_usable(rx.on_frame(f, now).status) ? 1U : 0U;
    }
    CanFrame unknown;
    unknown.id = 0x555;
    (void)rx.on_frame(unknown, now);
    (void)rx.monitor().poll(now);
    double v = 0;
    (void)decode_signal_by_name(f, message_spec(MessageId::kAmplifierCommand), "Amp_Uc", v);
  }
  const std::uint64_t allocations = guard.count();  // read before the checks (they may allocate)
  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(usable, 7000U);  // the loop really exercised the usable path
  EXPECT_GT(rx.monitor().counters(MessageId::kPotentiometer)[E2eStatus::kWrongCrc], 200U);
  EXPECT_GT(rx.monitor().counters(MessageId::kTachometer)[E2eStatus::kMalformed], 150U);
  EXPECT_EQ(rx.monitor().unknown_id(), 2000U);
}

TEST(CodecRealTime, TheCounterDetectsAllocations) {
  // The instrument itself works (so the test above can fail).
  finhil::test::AllocGuard guard;
  void* p = ::operator new(16);  // a direct call cannot be elided like a new-expression
  const std::uint64_t n = guard.count();
  ::operator delete(p);
  EXPECT_EQ(n, 1U);
}

}  // namespace
}  // namespace finhil::hil_io
