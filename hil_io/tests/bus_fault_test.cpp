// finhil::hil_io — fault injection: every fault kind injected through a FaultInjector on an inproc bus and
// detected by the receiver's E2E checker (codec engineer's E2eChecker, AUTOSAR E2E profile 1 counters/CRC).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/fault_injection.hpp"

using namespace finhil::hil_io;
using namespace std::chrono_literals;

namespace {

struct StreamResult {
  E2eCounters e2e;
  FaultCounters faults;
  std::size_t pot_received = 0;
  std::size_t other_received = 0;
  std::size_t bus_off_results = 0;
};

struct Stream {
  std::string bus = "inproc://faults";
  std::vector<CanFault> faults;
  FaultPath path = FaultPath::kSend;
  int frames = 200;
  std::chrono::microseconds period = 1000us;
  std::int64_t timeout_ns = 1000000000;  // E2E STALE timeout of the receiver
  std::vector<CanFault> babbler;         // faults of a third node that only babbles
  std::uint64_t seed = 20261213;
};

// Sends `frames` potentiometer frames (E2E protected, counter 0..14) from node 1 to node 2 and classifies what
// node 2 receives with an E2eChecker (frame timestamps as its clock).
StreamResult run(const Stream& s) {
  BusOptions big;
  big.rx_queue_capacity = 1 << 15;
  std::unique_ptr<Bus> tx = make_bus(s.bus + (s.bus.find('?') == std::string::npos ? "?" : "&") + "node=1");
  std::unique_ptr<Bus> rx = make_bus(s.bus + (s.bus.find('?') == std::string::npos ? "?" : "&") + "node=2", big);
  FaultInjector* fi = nullptr;
  if (s.path == FaultPath::kSend) {
    auto f = std::make_unique<FaultInjector>(std::move(tx), FaultInjectorConfig{s.faults, s.seed, s.path, 1, 4096});
    fi = f.get();
    tx = std::move(f);
  } else {
    auto f = std::make_unique<FaultInjector>(std::move(rx), FaultInjectorConfig{s.faults, s.seed, s.path, 2, 4096}, big);
    fi = f.get();
    rx = std::move(f);
  }
  rx->open();
  tx->open();
  std::unique_ptr<Bus> babbler;
  if (!s.babbler.empty()) {
    auto inner = make_bus(s.bus + (s.bus.find('?') == std::string::npos ? "?" : "&") + "node=3");
    babbler = std::make_unique<FaultInjector>(std::move(inner), FaultInjectorConfig{s.babbler, s.seed, FaultPath::kSend, 3, 64});
    babbler->open();
    static_cast<FaultInjector*>(babbler.get())->set_time_origin_ns(monotonic_now_ns());
  }
  fi->set_time_origin_ns(monotonic_now_ns());
  StreamResult r;
  AliveCounter alive;
  for (int i = 0; i < s.frames; ++i) {
    PotentiometerFrame p;
    p.counter = alive.next();
    p.tick = static_cast<std::uint16_t>(i);
    p.counts = static_cast<std::uint16_t>(2048 + i);
    p.angle_rad = 1e-3 * i;
    CanFrame f;
    EXPECT_EQ(encode(p, f), EncodeStatus::kOk);
    if (tx->send(f) == SendResult::kBusOff) ++r.bus_off_results;
    std::this_thread::sleep_for(s.period);
  }
  if (babbler) babbler->close();
  // collect until the bus has been quiet for 200 ms (delayed frames, emulation backlog)
  std::vector<CanFrame> got;
  CanFrame buf[256];
  auto quiet_since = std::chrono::steady_clock::now();
  const auto hard_end = quiet_since + 10s;
  while (std::chrono::steady_clock::now() - quiet_since < 200ms && std::chrono::steady_clock::now() < hard_end) {
    const std::size_t k = rx->poll(buf, 256);
    if (k > 0) quiet_since = std::chrono::steady_clock::now();
    got.insert(got.end(), buf, buf + k);
    if (k == 0) std::this_thread::sleep_for(500us);
  }
  r.faults = fi->fault_counters();
  rx->close();
  tx->close();
  const MessageSpec& pot = message_spec(MessageId::kPotentiometer);
  std::int64_t t0 = got.empty() ? 0 : got.front().timestamp_ns;
  E2eChecker checker(pot, E2eCheckerConfig{3, s.timeout_ns}, t0);
  for (const auto& f : got) {
    if (f.id != pot.id) {
      ++r.other_received;
      continue;
    }
    ++r.pot_received;
    (void)checker.poll(f.timestamp_ns);
    (void)checker.check(f, f.timestamp_ns);
  }
  r.e2e = checker.counters();
  return r;
}

CanFault fault(CanFaultKind k, double p = 1.0) {
  CanFault f;
  f.kind = k;
  f.probability = p;
  f.can_id = can_id::kPotentiometer;
  return f;
}

}  // namespace

TEST(FaultInjection, NoFaultsNoDetections) {
  Stream s;
  s.bus = "inproc://f_none";
  const auto r = run(s);
  EXPECT_EQ(r.pot_received, 200U);
  EXPECT_EQ(r.e2e[E2eStatus::kOk], 199U);
  EXPECT_EQ(r.e2e.errors(), 0U);
}

TEST(FaultInjection, DropIsDetectedAsLostFrames) {
  Stream s;
  s.bus = "inproc://f_drop";
  s.faults = {fault(CanFaultKind::kDrop, 0.2)};
  const auto r = run(s);
  EXPECT_GT(r.faults.dropped, 10U);
  EXPECT_EQ(r.pot_received, 200U - r.faults.dropped);
  // every dropped frame shows up as a counter gap: lost within max_delta, or a wrong sequence beyond it
  EXPECT_GT(r.e2e[E2eStatus::kOkSomeLost] + r.e2e[E2eStatus::kWrongSequence], 0U);
  EXPECT_GE(r.e2e.lost_frames + 3 * r.e2e[E2eStatus::kWrongSequence], r.faults.dropped / 2);
  EXPECT_EQ(r.e2e[E2eStatus::kWrongCrc], 0U);
}

TEST(FaultInjection, CorruptionIsDetectedByTheCrc) {
  Stream s;
  s.bus = "inproc://f_corrupt";
  s.faults = {fault(CanFaultKind::kCorrupt, 0.25)};
  const auto r = run(s);
  EXPECT_GT(r.faults.corrupted, 20U);
  EXPECT_EQ(r.pot_received, 200U);
  EXPECT_EQ(r.e2e[E2eStatus::kWrongCrc], r.faults.corrupted);  // CRC-8 catches every single-bit flip
}

TEST(FaultInjection, RepeatIsDetectedAsRepeatedCounter) {
  Stream s;
  s.bus = "inproc://f_repeat";
  s.faults = {fault(CanFaultKind::kRepeat, 0.2)};
  const auto r = run(s);
  EXPECT_GT(r.faults.repeated, 10U);
  EXPECT_EQ(r.pot_received, 200U + r.faults.repeated);
  EXPECT_EQ(r.e2e[E2eStatus::kRepeated], r.faults.repeated);
}

TEST(FaultInjection, StuckSensorIsDetectedAsRepeatedAndStale) {
  Stream s;
  s.bus = "inproc://f_stuck";
  s.faults = {fault(CanFaultKind::kStuck)};
  s.timeout_ns = 20000000;  // 20 ms
  const auto r = run(s);
  EXPECT_EQ(r.faults.stuck, 199U);
  // frozen payload = frozen alive counter: never a fresh (kOk) frame; every frame is a repeat, or a
  // re-initialisation after a STALE episode (repeated frames do not refresh freshness)
  EXPECT_EQ(r.e2e[E2eStatus::kOk], 0U);
  EXPECT_EQ(r.e2e[E2eStatus::kRepeated] + r.e2e[E2eStatus::kInitial], 200U);
  EXPECT_GT(r.e2e[E2eStatus::kRepeated], 100U);
  EXPECT_GE(r.e2e[E2eStatus::kStale], 1U);
}

TEST(FaultInjection, DelayReordersAndIsDetected) {
  Stream s;
  s.bus = "inproc://f_delay";
  CanFault d = fault(CanFaultKind::kDelay, 0.1);
  d.delay_s = 0.005;
  d.jitter_s = 0.002;
  s.faults = {d};
  s.frames = 300;
  const auto r = run(s);
  EXPECT_GT(r.faults.delayed, 10U);
  EXPECT_EQ(r.pot_received, 300U);  // delayed, not lost
  EXPECT_GT(r.e2e[E2eStatus::kWrongSequence] + r.e2e[E2eStatus::kRepeated], 0U);  // late frame: counter went back
  EXPECT_GT(r.e2e[E2eStatus::kOkSomeLost], 0U);  // the gap it left
  EXPECT_EQ(r.e2e[E2eStatus::kWrongCrc], 0U);
}

TEST(FaultInjection, LongDelayIsDetectedAsStale) {
  Stream s;
  s.bus = "inproc://f_delay2";
  CanFault d = fault(CanFaultKind::kDelay, 1.0);
  d.delay_s = 0.05;
  d.t_start_s = 0.05;
  d.t_end_s = 0.12;  // every frame of this window held back 50 ms: the receiver sees a 50 ms gap
  s.faults = {d};
  s.timeout_ns = 20000000;
  const auto r = run(s);
  EXPECT_GT(r.faults.delayed, 0U);
  EXPECT_GE(r.e2e[E2eStatus::kStale] + r.e2e[E2eStatus::kWrongSequence], 1U);
}

TEST(FaultInjection, BusOffNodeIsDetectedAsStale) {
  Stream s;
  s.bus = "inproc://f_busoff";
  CanFault b;
  b.kind = CanFaultKind::kBusOff;
  b.node_id = 1;
  b.t_start_s = 0.05;
  b.t_end_s = 0.15;
  s.faults = {b};
  s.frames = 250;
  s.timeout_ns = 20000000;
  const auto r = run(s);
  EXPECT_GT(r.bus_off_results, 5U);  // ~100 at 1 ms per frame; fewer when the machine is loaded
  EXPECT_EQ(r.faults.bus_off, r.bus_off_results);
  EXPECT_EQ(r.pot_received, 250U - r.bus_off_results);
  EXPECT_GE(r.e2e[E2eStatus::kStale], 1U);
}

TEST(FaultInjection, BabblingNodeStarvesTheBusAndIsDetected) {
  Stream s;
  s.bus = "inproc://f_babble?bitrate=125000";
  s.frames = 150;
  s.period = 2000us;
  s.timeout_ns = 20000000;
  CanFault b;
  b.kind = CanFaultKind::kBabble;
  b.can_id = 0x000;
  b.babble_dlc = 0;
  b.delay_s = 300e-6;
  b.t_start_s = 0.05;
  b.t_end_s = 0.15;
  s.babbler = {b};
  const auto r = run(s);
  EXPECT_GT(r.other_received, 50U);               // the flood arrived (unknown id 0x000 for the contract)
  EXPECT_EQ(r.pot_received, 150U);                 // the potentiometer frames were starved, not lost …
  EXPECT_GE(r.e2e[E2eStatus::kStale], 1U);          // … so the receiver saw them go stale
}

TEST(FaultInjection, ReceivePathAndNodeMatching) {
  Stream s;
  s.bus = "inproc://f_rxpath";
  s.path = FaultPath::kReceive;
  CanFault d = fault(CanFaultKind::kDrop, 0.3);
  d.node_id = 1;  // frames from node 1 (the sender) — matches
  s.faults = {d};
  const auto r = run(s);
  EXPECT_GT(r.faults.dropped, 20U);
  EXPECT_EQ(r.pot_received, 200U - r.faults.dropped);
  Stream t = s;
  t.bus = "inproc://f_rxpath2";
  t.faults[0].node_id = 9;  // no such sender: nothing happens
  const auto q = run(t);
  EXPECT_EQ(q.faults.dropped, 0U);
  EXPECT_EQ(q.pot_received, 200U);
  EXPECT_EQ(q.e2e.errors(), 0U);
}

TEST(FaultEngine, DeterministicUnderASeed) {
  auto decide = [](std::uint64_t seed) {
    std::vector<CanFault> faults = {fault(CanFaultKind::kDrop, 0.3), fault(CanFaultKind::kCorrupt, 0.3),
                                    fault(CanFaultKind::kRepeat, 0.3)};
    CanFault d = fault(CanFaultKind::kDelay, 0.5);
    d.delay_s = 0.01;
    d.jitter_s = 0.005;
    faults.push_back(d);
    FaultEngine e(faults, seed, FaultPath::kSend, 1);
    std::vector<std::int64_t> trace;
    for (int i = 0; i < 500; ++i) {
      CanFrame f;
      f.id = can_id::kPotentiometer;
      f.dlc = 8;
      f.data[0] = static_cast<std::uint8_t>(i);
      FaultEngine::Decision dec;
      e.apply(f, 0.001 * i, dec);
      trace.push_back(static_cast<std::int64_t>(dec.count));
      for (std::size_t k = 0; k < dec.count; ++k) {
        trace.push_back(dec.out[k].delay_ns);
        EXPECT_GE(dec.out[k].delay_ns, 0);
        if (dec.out[k].delay_ns > 0) {
          EXPECT_GE(dec.out[k].delay_ns, 5000000);
          EXPECT_LE(dec.out[k].delay_ns, 15000000);
        }
        for (std::size_t b = 0; b < 8; ++b) trace.push_back(dec.out[k].frame.data[b]);
      }
    }
    return trace;
  };
  EXPECT_EQ(decide(1), decide(1));
  EXPECT_NE(decide(1), decide(2));
}

TEST(FaultEngine, WindowsIdsAndValidation) {
  CanFault d = fault(CanFaultKind::kDrop, 1.0);
  d.t_start_s = 1.0;
  d.t_end_s = 2.0;
  FaultEngine e({d}, 1, FaultPath::kSend, 1);
  CanFrame f;
  f.id = can_id::kPotentiometer;
  f.dlc = 8;
  FaultEngine::Decision dec;
  e.apply(f, 0.5, dec);
  EXPECT_EQ(dec.count, 1U);
  e.apply(f, 1.5, dec);
  EXPECT_EQ(dec.count, 0U);
  e.apply(f, 2.0, dec);
  EXPECT_EQ(dec.count, 1U);
  f.id = can_id::kTachometer;  // other id: untouched
  e.apply(f, 1.5, dec);
  EXPECT_EQ(dec.count, 1U);
  CanFault bad = fault(CanFaultKind::kDrop, 1.5);
  EXPECT_THROW(FaultEngine({bad}, 1, FaultPath::kSend, 1), std::invalid_argument);
  EXPECT_EQ(parse_can_fault_kind("CF_BUS_OFF"), CanFaultKind::kBusOff);
  EXPECT_EQ(parse_can_fault_kind("babble"), CanFaultKind::kBabble);
  EXPECT_THROW((void)parse_can_fault_kind("explode"), std::invalid_argument);
}
