// finhil::hil_io — bus URI parsing.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_uri.hpp"

using namespace finhil::hil_io;

namespace {
std::string error_of(const std::string& uri) {
  try {
    (void)parse_bus_uri(uri);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(BusUri, SocketCan) {
  auto u = parse_bus_uri("socketcan:can0");
  EXPECT_EQ(u.kind, BusKind::kSocketCan);
  EXPECT_EQ(u.interface_name, "can0");
  EXPECT_FALSE(u.fd);
  u = parse_bus_uri("socketcan:vcan3?fd=1");
  EXPECT_EQ(u.interface_name, "vcan3");
  EXPECT_TRUE(u.fd);
  EXPECT_EQ(parse_bus_uri("socketcan://can1").interface_name, "can1");
}

TEST(BusUri, UdpFull) {
  const auto u = parse_bus_uri("udp://239.74.163.2:43113?iface=127.0.0.1&bitrate=1000000&node=2");
  EXPECT_EQ(u.kind, BusKind::kUdp);
  EXPECT_EQ(u.group, "239.74.163.2");
  EXPECT_EQ(u.port, 43113);
  EXPECT_EQ(u.iface, "127.0.0.1");
  EXPECT_EQ(u.bitrate, 1000000U);
  EXPECT_EQ(u.node, 2);
  EXPECT_EQ(u.ttl, 1);
  EXPECT_FALSE(u.receive_own);
  EXPECT_FALSE(u.ipv6);
}

TEST(BusUri, UdpDefaultsArePythonCans) {
  for (const char* s : {"udp://", "udp://default", "udp://239.74.163.2"}) {
    const auto u = parse_bus_uri(s);
    EXPECT_EQ(u.group, kPythonCanGroupV4) << s;
    EXPECT_EQ(u.port, kPythonCanPort) << s;
    EXPECT_EQ(u.iface, "127.0.0.1") << s;  // loopback-confined by default
  }
  const auto g = parse_bus_uri("udp://?group=239.1.2.3&port=5000&own=1");
  EXPECT_EQ(g.group, "239.1.2.3");
  EXPECT_EQ(g.port, 5000);
  EXPECT_TRUE(g.receive_own);
  const auto v6 = parse_bus_uri("udp://[ff15::1]:4000");
  EXPECT_TRUE(v6.ipv6);
  EXPECT_EQ(v6.group, "ff15::1");
  EXPECT_EQ(v6.port, 4000);
}

TEST(BusUri, Inproc) {
  const auto u = parse_bus_uri("inproc://bench?bitrate=500000&node=3");
  EXPECT_EQ(u.kind, BusKind::kInproc);
  EXPECT_EQ(u.name, "bench");
  EXPECT_EQ(u.bitrate, 500000U);
  EXPECT_EQ(u.node, 3);
}

TEST(BusUri, BadUrisNameTheUriAndTheBadPart) {
  struct Case {
    const char* uri;
    const char* part;
  };
  for (const Case& c : {Case{"tcp://1.2.3.4", "'tcp'"}, Case{"udp://10.0.0.1:43113", "'10.0.0.1'"},
                        Case{"udp://239.1.1.1:99999", "'99999'"}, Case{"udp://239.1.1.1?iface=eth0", "'eth0'"},
                        Case{"udp://239.1.1.1?colour=red", "'colour'"}, Case{"udp://239.1.1.1?bitrate=fast", "'fast'"},
                        Case{"inproc://", "missing bus name"}, Case{"socketcan:", "interface name"},
                        Case{"socketcan:can0?fd=maybe", "'maybe'"}, Case{"udp://239.1.1.1?node=300", "'300'"},
                        Case{"udp://239.1.1.1?novalue", "'novalue'"}, Case{"udp://[ff15::1", "']'"}}) {
    const std::string e = error_of(c.uri);
    EXPECT_NE(e.find(std::string("'") + c.uri + "'"), std::string::npos) << c.uri << " → " << e;
    EXPECT_NE(e.find(c.part), std::string::npos) << c.uri << " → " << e;
  }
  EXPECT_THROW((void)open_bus("nope:x"), std::invalid_argument);
}

TEST(BusFilters, SocketCanSemantics) {
  CanFrame f;
  f.id = 0x181;
  EXPECT_TRUE(filters_accept({}, f));
  const std::vector<IdFilter> only_181{{0x181, 0x7FF, false}};
  EXPECT_TRUE(filters_accept(only_181, f));
  f.id = 0x182;
  EXPECT_FALSE(filters_accept(only_181, f));
  const std::vector<IdFilter> band{{0x180, 0x780, false}};  // 0x180..0x1FF
  EXPECT_TRUE(filters_accept(band, f));
  f.id = 0x281;
  EXPECT_FALSE(filters_accept(band, f));
  const std::vector<IdFilter> not_band{{0x180, 0x780, true}};
  EXPECT_TRUE(filters_accept(not_band, f));
  // the extended flag distinguishes 11-bit from 29-bit ids when in the mask
  CanFrame e;
  e.id = 0x181;
  e.extended = true;
  const std::vector<IdFilter> std_only{{0x181, 0x7FF | CanFrame::kExtendedFlag, false}};
  EXPECT_FALSE(filters_accept(std_only, e));
  EXPECT_EQ(flagged_id(e), 0x181U | CanFrame::kExtendedFlag);
}
