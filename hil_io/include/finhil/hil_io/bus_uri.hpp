#pragma once
// finhil::hil_io — bus URI grammar.
//   socketcan:IFACE[?fd=0|1][&bitrate=N]                     e.g. socketcan:can0?fd=1
//   udp://GROUP[:PORT][?iface=ADDR][&bitrate=N][&node=N][&ttl=N][&own=0|1][&fd=0|1][&worst=0|1][&dbitrate=N]
//        GROUP is an IPv4 multicast address (224.0.0.0/4) or a bracketed IPv6 one ([ff15::1]); "udp://" alone
//        or "udp://default" means python-can's default IPv4 group 239.74.163.2, port 43113.
//   inproc://NAME[?bitrate=N][&node=N][&worst=0|1]
// bitrate > 0 turns the bus emulation on (frame times, arbitration by id); 0 (default) delivers immediately.
#include <cstdint>
#include <map>
#include <string>

namespace finhil::hil_io {

enum class BusKind : std::uint8_t { kSocketCan, kUdp, kInproc };

struct BusUri {
  BusKind kind = BusKind::kInproc;
  std::string text;            ///< the URI as given
  // socketcan
  std::string interface_name;  ///< can0, vcan0
  bool fd = false;             ///< CAN FD frames allowed (socketcan: CAN_RAW_FD_FRAMES; udp: accept/send FD)
  // udp
  std::string group = "239.74.163.2";
  std::uint16_t port = 43113;
  bool ipv6 = false;
  std::string iface = "127.0.0.1";  ///< IPv4 address of the interface for IP_MULTICAST_IF / membership
  int ttl = 1;
  bool receive_own = false;
  // inproc
  std::string name;
  // emulation and identity (udp, inproc)
  std::uint32_t bitrate = 0;         ///< nominal bit rate (classic CAN 125 k–1 M); 0 = no emulation
  std::uint32_t data_bitrate = 0;    ///< CAN FD data-phase bit rate (0 = same as bitrate)
  bool worst_case_stuffing = false;  ///< emulate every frame with worst-case stuffing instead of exact
  std::uint8_t node = 0;             ///< this node's id (0 = anonymous); sent as python-can's "channel"
  std::map<std::string, std::string> query;  ///< every query parameter as given
};

/// Parses a bus URI. Throws std::invalid_argument whose message names the URI and the bad part.
[[nodiscard]] BusUri parse_bus_uri(const std::string& uri);

/// python-can udp_multicast defaults.
inline constexpr const char* kPythonCanGroupV4 = "239.74.163.2";
inline constexpr const char* kPythonCanGroupV6 = "ff15:7079:7468:6f6e:6465:6d6f:6d63:6173";
inline constexpr std::uint16_t kPythonCanPort = 43113;

}  // namespace finhil::hil_io
