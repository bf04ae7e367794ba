// finhil::hil_io — SocketCAN backend: everything around the socket, plus a vcan test when the kernel has CAN.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <linux/can/error.h>

#include "finhil/hil_io/socketcan_bus.hpp"

using namespace finhil::hil_io;
using namespace std::chrono_literals;

TEST(SocketCanConvert, ClassicRoundTrip) {
  CanFrame f;
  f.id = 0x181;
  f.dlc = 8;
  for (std::size_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(i * 3);
  can_frame k{};
  ASSERT_TRUE(to_can_frame(f, k));
  EXPECT_EQ(k.can_id, 0x181U);
  EXPECT_EQ(k.can_dlc, 8);
  EXPECT_EQ(k.data[7], 21);
  CanFrame g;
  ASSERT_TRUE(from_kernel_frame(&k, CAN_MTU, g));
  EXPECT_EQ(g, f);
  f.extended = true;
  f.id = 0x1ABCDEF0 & 0x1FFFFFFF;
  ASSERT_TRUE(to_can_frame(f, k));
  EXPECT_EQ(k.can_id, (0x1ABCDEF0U & CAN_EFF_MASK) | CAN_EFF_FLAG);
  ASSERT_TRUE(from_kernel_frame(&k, CAN_MTU, g));
  EXPECT_TRUE(g.extended);
  EXPECT_EQ(g.id, 0x1ABCDEF0U & CAN_EFF_MASK);
  CanFrame r;
  r.id = 0x700;
  r.remote = true;
  r.dlc = 1;
  ASSERT_TRUE(to_can_frame(r, k));
  EXPECT_EQ(k.can_id, 0x700U | CAN_RTR_FLAG);
  ASSERT_TRUE(from_kernel_frame(&k, CAN_MTU, g));
  EXPECT_TRUE(g.remote);
  EXPECT_EQ(g.dlc, 1);
  CanFrame big;
  big.dlc = 9;
  EXPECT_FALSE(to_can_frame(big, k));
}

TEST(SocketCanConvert, FdAndErrorFrames) {
  CanFrame f;
  f.id = 0x123;
  f.fd = true;
  f.brs = true;
  f.dlc = 64;
  f.data[63] = 0xEE;
  canfd_frame k{};
  ASSERT_TRUE(to_canfd_frame(f, k));
  EXPECT_EQ(k.len, 64);
  EXPECT_TRUE(k.flags & CANFD_BRS);
  CanFrame g;
  ASSERT_TRUE(from_kernel_frame(&k, CANFD_MTU, g));
  EXPECT_TRUE(g.fd);
  EXPECT_TRUE(g.brs);
  EXPECT_EQ(g.data[63], 0xEE);
  can_frame c{};
  EXPECT_FALSE(to_can_frame(f, c));  // FD does not fit a classic frame
  EXPECT_FALSE(from_kernel_frame(&k, 10, g));  // bad size
  can_frame e{};
  e.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  e.can_dlc = CAN_ERR_DLC;
  ASSERT_TRUE(from_kernel_frame(&e, CAN_MTU, g));
  EXPECT_TRUE(g.error);
  EXPECT_EQ(g.id, static_cast<std::uint32_t>(CAN_ERR_BUSOFF));
  can_frame bad{};
  bad.can_dlc = 12;
  EXPECT_FALSE(from_kernel_frame(&bad, CAN_MTU, g));
}

TEST(SocketCanConvert, KernelFilters) {
  const std::vector<IdFilter> f = {{0x180, 0x780, false}, {0x700, 0x7F0, true}};
  const auto k = to_kernel_filters(f);
  ASSERT_EQ(k.size(), 2U);
  EXPECT_EQ(k[0].can_id, 0x180U);
  EXPECT_EQ(k[0].can_mask, 0x780U);
  EXPECT_EQ(k[1].can_id, 0x700U | CAN_INV_FILTER);
}

TEST(SocketCanAncillary, TimestampAndDropCounter) {
  alignas(cmsghdr) char buf[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))]{};
  msghdr msg{};
  msg.msg_control = buf;
  msg.msg_controllen = sizeof buf;
  cmsghdr* c = CMSG_FIRSTHDR(&msg);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SO_TIMESTAMPNS;
  c->cmsg_len = CMSG_LEN(sizeof(timespec));
  const timespec ts{1765600000, 123456789};
  std::memcpy(CMSG_DATA(c), &ts, sizeof ts);
  c = CMSG_NXTHDR(&msg, c);
  ASSERT_NE(c, nullptr);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SO_RXQ_OVFL;
  c->cmsg_len = CMSG_LEN(sizeof(std::uint32_t));
  const std::uint32_t drops = 17;
  std::memcpy(CMSG_DATA(c), &drops, sizeof drops);
  const auto a = parse_ancillary(buf, sizeof buf);
  EXPECT_TRUE(a.has_timestamp);
  EXPECT_EQ(a.timestamp_ns, 1765600000123456789LL);
  EXPECT_TRUE(a.has_drop_count);
  EXPECT_EQ(a.drop_count, 17U);
  EXPECT_EQ(drop_delta(0xFFFFFFF0U, 5U), 21U);  // wraps
  EXPECT_FALSE(parse_ancillary(nullptr, 0).has_timestamp);
  // a truncated control buffer is not read past
  EXPECT_FALSE(parse_ancillary(buf, 4).has_timestamp);
}

TEST(SocketCanBus, OpenFailsWithAClearMessageWithoutTheInterface) {
  auto bus = make_bus("socketcan:nosuchcan7");
  try {
    bus->open();
    FAIL() << "opened a non-existent interface";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("socketcan:nosuchcan7"), std::string::npos) << m;
  }
}

// End-to-end on a vcan interface. Needs root and a kernel with CAN (vcan, can-raw); skipped otherwise.
TEST(SocketCanBus, VcanRoundTripWithKernelFilter) {
  const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (probe < 0) GTEST_SKIP() << "kernel has no PF_CAN/CAN_RAW (no vcan possible): " << std::strerror(errno);
  ::close(probe);
  const std::string dev = "vcanfh" + std::to_string(::getpid() % 1000);
  if (std::system(("ip link add dev " + dev + " type vcan 2>/dev/null && ip link set up " + dev).c_str()) != 0)
    GTEST_SKIP() << "cannot create a vcan interface (no vcan module or not root)";
  struct Cleanup {
    std::string d;
    ~Cleanup() { [[maybe_unused]] int r = std::system(("ip link del " + d).c_str()); }
  } cleanup{dev};
  auto rx = make_bus("socketcan:" + dev);
  rx->set_filters({{0x181, 0x7FF, false}});
  rx->open();
  auto tx = open_bus("socketcan:" + dev);
  CanFrame a;
  a.id = 0x181;
  a.dlc = 1;
  CanFrame b = a;
  b.id = 0x281;
  ASSERT_EQ(tx->send(b), SendResult::kOk);
  ASSERT_EQ(tx->send(a), SendResult::kOk);
  CanFrame got[4];
  std::size_t n = 0;
  for (int i = 0; i < 1000 && n == 0; ++i) {
    n = rx->poll(got, 4);
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(n, 1U);
  EXPECT_EQ(got[0].id, 0x181U);
  EXPECT_GT(got[0].timestamp_ns, 0);
}

// The per-socket drop bookkeeping both receive paths use: the first reading counts in full, then differences,
// across the 32-bit wrap; reset() at (re)open starts over.
TEST(SocketCanAncillary, DropCounterCountsDifferencesAcrossTheWrap) {
  DropCounter d;
  EXPECT_EQ(d.update(3U), 3U);
  EXPECT_EQ(d.update(3U), 0U);
  EXPECT_EQ(d.update(10U), 7U);
  d.reset();
  EXPECT_EQ(d.update(0xFFFFFFFEU), 0xFFFFFFFEU);
  EXPECT_EQ(d.update(1U), 3U);  // 0xFFFFFFFE → 0xFFFFFFFF → 0 → 1
}
