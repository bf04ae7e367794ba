// finhil::hil_io — inproc and udp backends (loopback multicast, per-test group/port).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_emulation.hpp"
#include "finhil/hil_io/inproc_bus.hpp"
#include "finhil/hil_io/msgpack_can.hpp"
#include "finhil/hil_io/udp_bus.hpp"

using namespace finhil::hil_io;
using namespace std::chrono_literals;

namespace {
CanFrame frame(std::uint32_t id, std::uint8_t b0) {
  CanFrame f;
  f.id = id;
  f.dlc = 2;
  f.data[0] = b0;
  f.data[1] = 0x5A;
  return f;
}

// Polls until `n` frames arrived or 2 s passed (the wait is a bound, not an assertion on timing).
std::vector<CanFrame> collect(Bus& b, std::size_t n) {
  std::vector<CanFrame> out;
  const auto deadline = std::chrono::steady_clock::now() + 2s;
  CanFrame buf[64];
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    const std::size_t k = b.poll(buf, 64);
    out.insert(out.end(), buf, buf + k);
    if (k == 0) std::this_thread::sleep_for(200us);
  }
  return out;
}

// A group/port unique to this test process so parallel ctest runs never meet.
std::string udp_uri(const std::string& extra = "") {
  const unsigned pid = static_cast<unsigned>(::getpid());
  const std::string group = "239.74.200." + std::to_string(1 + pid % 250);
  return "udp://" + group + ":" + std::to_string(44000 + pid % 2000) + (extra.empty() ? "" : "?" + extra);
}
// How many frames of a back-to-back burst (started at or after `t0`) can have won the bus before a frame submitted
// at `t_submit`: the one on the wire when the burst began plus one per frame time since. A test thread that is
// preempted between the burst and the high-priority send lets more of the burst start; the arbitration property
// is that the late frame overtakes every frame that had not started, which this bound checks without timing luck.
std::size_t started_before(std::chrono::steady_clock::time_point t0, std::chrono::steady_clock::time_point t_submit,
                           const CanFrame& burst_frame, std::uint32_t bitrate) {
  const auto waited = std::chrono::duration_cast<std::chrono::nanoseconds>(t_submit - t0).count();
  const std::int64_t ft = frame_time_ns(burst_frame, BusTiming{bitrate, 0, false});
  return 2U + static_cast<std::size_t>(waited / ft);
}
}  // namespace

TEST(InprocBus, EveryMemberButTheSenderSeesEveryFrame) {
  auto a = open_bus("inproc://t1?node=1");
  auto b = open_bus("inproc://t1?node=2");
  auto c = open_bus("inproc://t1?node=3");
  EXPECT_EQ(inproc_member_count("t1"), 3U);
  for (int i = 0; i < 10; ++i) ASSERT_EQ(a->send(frame(0x181, static_cast<std::uint8_t>(i))), SendResult::kOk);
  ASSERT_EQ(b->send(frame(0x101, 99)), SendResult::kOk);
  const auto rb = collect(*b, 10);
  const auto rc = collect(*c, 11);
  ASSERT_EQ(rb.size(), 10U);
  ASSERT_EQ(rc.size(), 11U);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(rb[static_cast<std::size_t>(i)].data[0], i);
    EXPECT_EQ(rb[static_cast<std::size_t>(i)].channel, 1);  // sender node
  }
  const auto ra = collect(*a, 1);
  ASSERT_EQ(ra.size(), 1U);
  EXPECT_EQ(ra[0].id, 0x101U);
  EXPECT_EQ(a->counters().tx, 10U);
  EXPECT_EQ(c->counters().rx, 11U);
  c.reset();
  EXPECT_EQ(inproc_member_count("t1"), 2U);
  CanFrame buf[4];
  EXPECT_EQ(a->poll(buf, 4), 0U);
}

TEST(InprocBus, CallbackFiltersAndQueueOverflow) {
  BusOptions small;
  small.rx_queue_capacity = 8;
  auto rx = make_bus("inproc://t2", small);
  rx->set_filters({{0x180, 0x780, false}});
  rx->open();
  auto cb_bus = make_bus("inproc://t2");
  std::mutex mu;
  std::vector<CanFrame> got;
  cb_bus->set_receive_callback([&](const CanFrame& f) {
    std::lock_guard<std::mutex> lk(mu);
    got.push_back(f);
  });
  cb_bus->open();
  auto tx = open_bus("inproc://t2");
  for (int i = 0; i < 20; ++i) {
    (void)tx->send(frame(0x181, static_cast<std::uint8_t>(i)));
    (void)tx->send(frame(0x281, static_cast<std::uint8_t>(i)));
  }
  const auto deadline = std::chrono::steady_clock::now() + 2s;
  while (std::chrono::steady_clock::now() < deadline) {
    std::lock_guard<std::mutex> lk(mu);
    if (got.size() >= 40) break;
  }
  {
    std::lock_guard<std::mutex> lk(mu);
    EXPECT_EQ(got.size(), 40U);
  }
  const auto c = rx->counters();
  EXPECT_EQ(c.filtered, 20U);   // 0x281 rejected
  EXPECT_EQ(c.rx, 20U);         // 0x181 accepted …
  EXPECT_EQ(c.dropped, 12U);    // … but the queue holds 8
  EXPECT_EQ(collect(*rx, 8).size(), 8U);
}

TEST(InprocBus, EmulatedBusArbitratesAcrossMembersAndPacesFrames) {
  auto a = open_bus("inproc://t3?bitrate=125000&node=1");
  auto b = open_bus("inproc://t3?bitrate=125000&node=2");
  auto rx = open_bus("inproc://t3?bitrate=125000&node=3");
  EXPECT_THROW((void)open_bus("inproc://t3?bitrate=500000"), std::runtime_error);
  const auto t0 = std::chrono::steady_clock::now();
  // a burst of low-priority frames from a, then one high-priority frame from b: b's frame overtakes all of a's
  // frames that had not started yet
  for (int i = 0; i < 20; ++i) ASSERT_EQ(a->send(frame(0x700, static_cast<std::uint8_t>(i))), SendResult::kOk);
  const auto t_submit = std::chrono::steady_clock::now();
  ASSERT_EQ(b->send(frame(0x080, 0xFF)), SendResult::kOk);
  const std::size_t may_have_started = started_before(t0, t_submit, frame(0x700, 0), 125000);
  const auto got = collect(*rx, 21);
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  ASSERT_EQ(got.size(), 21U);
  std::size_t pos = 0;
  for (; pos < got.size(); ++pos) {
    if (got[pos].id == 0x080U) break;
  }
  EXPECT_LE(pos, may_have_started);  // at most the frame(s) already on the bus before it
  // 21 frames of ≥ 63 bits at 125 kbit/s take ≥ 10.6 ms: the emulated bus is no faster than a real one
  EXPECT_GE(std::chrono::duration_cast<std::chrono::microseconds>(elapsed).count(), 21 * 63 * 8);
  for (std::size_t i = 1; i < got.size(); ++i) EXPECT_GE(got[i].timestamp_ns, got[i - 1].timestamp_ns);
}

TEST(UdpBus, TwoNodesOnLoopbackMulticast) {
  const std::string uri = udp_uri();
  auto a = open_bus(uri + "?node=1");
  auto b = open_bus(uri + "?node=2");
  for (int i = 0; i < 50; ++i) ASSERT_EQ(a->send(frame(0x181, static_cast<std::uint8_t>(i))), SendResult::kOk);
  const auto got = collect(*b, 50);
  ASSERT_EQ(got.size(), 50U);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(got[static_cast<std::size_t>(i)].data[0], i);
    EXPECT_EQ(got[static_cast<std::size_t>(i)].channel, 1);
    EXPECT_GT(got[static_cast<std::size_t>(i)].timestamp_ns, 1600000000000000000LL);  // kernel CLOCK_REALTIME
  }
  // the sender ignores its own looped-back datagrams (python-can: receive_own_messages unsupported/False)
  std::this_thread::sleep_for(50ms);
  CanFrame buf[8];
  EXPECT_EQ(a->poll(buf, 8), 0U);
  EXPECT_EQ(a->counters().own_ignored, 50U);
  EXPECT_EQ(a->counters().tx, 50U);
  EXPECT_EQ(b->counters().rx, 50U);
}

TEST(UdpBus, ReceiveOwnOptionAndGarbageDatagramsAreCounted) {
  const std::string uri = udp_uri("own=1");
  auto a = open_bus(uri);
  ASSERT_EQ(a->send(frame(0x123, 1)), SendResult::kOk);
  EXPECT_EQ(collect(*a, 1).size(), 1U);
  // a non-msgpack datagram to the group → errors, nothing delivered
  const auto u = parse_bus_uri(uri);
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  in_addr ifa{};
  inet_pton(AF_INET, "127.0.0.1", &ifa);
  ::setsockopt(s, IPPROTO_IP, IP_MULTICAST_IF, &ifa, sizeof ifa);
  sockaddr_in d{};
  d.sin_family = AF_INET;
  d.sin_port = htons(u.port);
  inet_pton(AF_INET, u.group.c_str(), &d.sin_addr);
  const char junk[] = "\x91\x01not a frame";
  ASSERT_GT(::sendto(s, junk, sizeof junk, 0, reinterpret_cast<sockaddr*>(&d), sizeof d), 0);
  // an oversized datagram (a valid frame followed by 3 kB): longer than a receive slot → truncated → an error,
  // never a frame decoded from its first bytes
  std::vector<std::uint8_t> big(4000, 0xC0);
  ASSERT_GT(encode_msgpack_can(frame(0x124, 2), 9, std::span<std::uint8_t>(big.data(), big.size())), 0U);
  ASSERT_GT(::sendto(s, big.data(), big.size(), 0, reinterpret_cast<sockaddr*>(&d), sizeof d), 0);
  ::close(s);
  const auto deadline = std::chrono::steady_clock::now() + 2s;
  while (a->counters().errors < 2 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(1ms);
  EXPECT_EQ(a->counters().errors, 2U);
  EXPECT_EQ(a->counters().rx, 1U);
}

TEST(UdpBus, OtherGroupOrPortIsIsolated) {
  auto a = open_bus("udp://239.74.201.1:45001");
  auto b = open_bus("udp://239.74.201.2:45001");  // same port, other group
  auto c = open_bus("udp://239.74.201.1:45002");  // same group, other port
  ASSERT_EQ(a->send(frame(0x123, 1)), SendResult::kOk);
  std::this_thread::sleep_for(100ms);
  CanFrame buf[4];
  EXPECT_EQ(b->poll(buf, 4), 0U);
  EXPECT_EQ(c->poll(buf, 4), 0U);
}

TEST(UdpBus, EmulatedSenderArbitratesItsQueue) {
  const std::string uri = udp_uri("bitrate=125000");
  auto a = open_bus(uri + "&node=1");
  auto rx = open_bus(uri + "&node=3");
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 10; ++i) ASSERT_EQ(a->send(frame(0x700, static_cast<std::uint8_t>(i))), SendResult::kOk);
  const auto t_submit = std::chrono::steady_clock::now();
  ASSERT_EQ(a->send(frame(0x080, 0xFF)), SendResult::kOk);
  const std::size_t may_have_started = started_before(t0, t_submit, frame(0x700, 0), 125000);
  const auto got = collect(*rx, 11);
  ASSERT_EQ(got.size(), 11U);
  std::size_t pos = 0;
  while (pos < got.size() && got[pos].id != 0x080U) ++pos;
  EXPECT_LE(pos, may_have_started);
  EXPECT_EQ(a->send(CanFrame{.id = 1, .fd = true, .dlc = 12}), SendResult::kOk);  // FD allowed by default
  CanFrame bad;
  bad.dlc = 9;
  EXPECT_EQ(a->send(bad), SendResult::kInvalidFrame);
}

// Two pacing nodes share one emulated medium: each defers by the other's frame times, so together they are no
// faster than the bus (without it each would run at the full bus rate: the pair twice as fast).
TEST(UdpBus, EmulatedNodesShareTheBusRate) {
  const std::string uri = udp_uri("bitrate=125000");
  auto a = open_bus(uri + "&node=1");
  auto b = open_bus(uri + "&node=2");
  auto rx = open_bus(udp_uri() + "?node=3");
  constexpr int kEach = 40;
  for (int i = 0; i < kEach; ++i) {
    CanFrame f;
    f.id = 0x181;
    f.dlc = 8;
    f.data[0] = static_cast<std::uint8_t>(i);
    ASSERT_EQ(a->send(f), SendResult::kOk);
    f.id = 0x281;
    ASSERT_EQ(b->send(f), SendResult::kOk);
  }
  const auto got = collect(*rx, 2 * kEach);
  ASSERT_EQ(got.size(), 2U * kEach);
  const double span_s = static_cast<double>(got.back().timestamp_ns - got.front().timestamp_ns) * 1e-9;
  const double min_frame_s = 111.0 / 125000.0;
  EXPECT_GE(span_s, 0.8 * (2 * kEach - 1) * min_frame_s) << "span " << span_s << " s";
}

TEST(Bus, SendOnClosedBus) {
  auto a = make_bus("inproc://t5");
  EXPECT_EQ(a->send(frame(1, 1)), SendResult::kNotOpen);
  auto u = make_bus(udp_uri());
  EXPECT_EQ(u->send(frame(1, 1)), SendResult::kNotOpen);
  u->open();
  u->close();
  EXPECT_EQ(u->send(frame(1, 1)), SendResult::kNotOpen);
}
