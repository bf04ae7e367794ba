// finhil::hil_io — the real-time paths of every bus (send, poll, fault-injected send) allocate nothing.
// Uses the tests' allocation counter (tests/support: counts this thread's operator new calls).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/fault_injection.hpp"
#include "finhil/test/alloc_guard.hpp"

using namespace finhil::hil_io;
using finhil::test::AllocGuard;

namespace {
void exercise(Bus& tx, Bus& rx) {
  CanFrame f;
  f.id = 0x181;
  f.dlc = 8;
  CanFrame buf[64];
  std::size_t received = 0;
  {
    AllocGuard g;
    for (int i = 0; i < 500; ++i) {
      f.data[0] = static_cast<std::uint8_t>(i);
      const SendResult r = tx.send(f);
      EXPECT_TRUE(r == SendResult::kOk || r == SendResult::kWouldBlock) << to_string(r);
      received += rx.poll(buf, 64);
    }
    (void)tx.counters();
    EXPECT_EQ(g.count(), 0U);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (received < 100 && std::chrono::steady_clock::now() < deadline) {
    AllocGuard g;
    received += rx.poll(buf, 64);
    EXPECT_EQ(g.count(), 0U);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_GE(received, 100U);  // the frames did travel
}
std::string udp(const std::string& q) {
  const unsigned pid = static_cast<unsigned>(::getpid());
  return "udp://239.74.230." + std::to_string(1 + pid % 250) + ":" + std::to_string(48000 + pid % 1000) + q;
}
}  // namespace

TEST(BusNoAlloc, Inproc) {
  auto rx = open_bus("inproc://na1");
  auto tx = open_bus("inproc://na1");
  exercise(*tx, *rx);
}

TEST(BusNoAlloc, InprocEmulated) {
  auto rx = open_bus("inproc://na2?bitrate=1000000");
  auto tx = open_bus("inproc://na2?bitrate=1000000");
  exercise(*tx, *rx);
}

TEST(BusNoAlloc, Udp) {
  auto rx = open_bus(udp("?node=2"));
  auto tx = open_bus(udp("?node=1"));
  exercise(*tx, *rx);
}

TEST(BusNoAlloc, UdpEmulated) {
  auto rx = open_bus(udp("?node=2"));
  auto tx = open_bus(udp("?node=1&bitrate=1000000"));
  exercise(*tx, *rx);
}

TEST(BusNoAlloc, FaultInjectorSendPath) {
  std::vector<CanFault> faults(4);
  faults[0].kind = CanFaultKind::kDrop;
  faults[0].probability = 0.1;
  faults[1].kind = CanFaultKind::kCorrupt;
  faults[1].probability = 0.1;
  faults[2].kind = CanFaultKind::kRepeat;
  faults[2].probability = 0.1;
  faults[3].kind = CanFaultKind::kDelay;
  faults[3].probability = 0.1;
  faults[3].delay_s = 0.001;
  auto rx = open_bus("inproc://na3");
  FaultInjector tx(make_bus("inproc://na3"), FaultInjectorConfig{faults, 5, FaultPath::kSend, 1, 4096});
  tx.open();
  exercise(tx, *rx);
}
