// Real-time safety of the interlocks: no heap allocation in on_frame / poll / command / pre_run, including
// the trip and the ramp-down (this binary replaces the global operator new, see tests/support/alloc_guard.cpp).
#include <gtest/gtest.h>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/interlocks.hpp"
#include "finhil/test/alloc_guard.hpp"

namespace finhil::hil_io {
namespace {

TEST(SafetyRealTime, NoAllocationInTheCycle) {
  SafetyConfig cfg;
  ContractReceiver rx(0);
  SafetySupervisor sup(cfg, 0);
  AliveCounter pc, tc, sc;
  std::uint64_t enabled = 0, disabled_after_trip = 0;
  finhil::test::AllocGuard guard;
  for (std::int64_t k = 0; k < 3000; ++k) {
    const std::int64_t now = k * 1'000'000;
    CanFrame f;
    PotentiometerFrame p;
    p.counter = pc.next();
    p.tick = static_cast<std::uint16_t>(k);
    p.angle_rad = k < 2000 ? 0.0 : 0.6;  // out of the soft limit at 2 s
    (void)encode(p, f);
    if (k % 97 == 5) f.data[3] ^= 0x10U;  // a few CRC errors
    sup.on_frame(rx.on_frame(f, now), rx, now);
    TachometerFrame t;
    t.counter = tc.next();
    (void)encode(t, f);
    sup.on_frame(rx.on_frame(f, now), rx, now);
    if (k % 10 == 0) {
      ActuatorStatusFrame s;
      s.counter = sc.next();
      s.state = ActuatorState::kDisabled;
      (void)encode(s, f);
      sup.on_frame(rx.on_frame(f, now), rx, now);
    }
    if (k % 100 == 0) {
      (void)encode(HeartbeatFrame{NodeId::kActuator, NmtState::kOperational}, f);
      sup.on_frame(rx.on_frame(f, now), rx, now);
    }
    (void)sup.poll(now);
    if (k == 500) {
      const PreRunReport r = sup.pre_run(now);
      if (r.checks[0].passed) sup.arm(now);
    }
    const AmpOutput o = sup.command(now, 1.0);
    if (o.enable) ++enabled;
    if (sup.tripped() && !o.enable) ++disabled_after_trip;
  }
  EXPECT_EQ(guard.count(), 0U);
  EXPECT_TRUE(sup.tripped());
  EXPECT_GT(enabled, 1000U);
  EXPECT_GT(disabled_after_trip, 900U);
}

}  // namespace
}  // namespace finhil::hil_io
