// finhil::hil_io — bus URIs (socketcan:IFACE, udp://GROUP:PORT?iface=ADDR, inproc:NAME) and the backend factory: the one place that knows every backend.
#include <algorithm>
#include <charconv>
#include <stdexcept>

#include <arpa/inet.h>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_emulation.hpp"
#include "finhil/hil_io/bus_uri.hpp"
#include "finhil/hil_io/inproc_bus.hpp"
#include "finhil/hil_io/socketcan_bus.hpp"
#include "finhil/hil_io/udp_bus.hpp"

namespace finhil::hil_io {

// ---------------- URI ----------------
namespace {

[[noreturn]] void bad_uri(const std::string& uri, const std::string& what) {
  throw std::invalid_argument("bad bus URI '" + uri + "': " + what);
}

std::uint64_t parse_uint(const std::string& uri, const std::string& key, const std::string& v, std::uint64_t max) {
  std::uint64_t x = 0;
  const auto* b = v.data();
  const auto* e = v.data() + v.size();
  auto [p, ec] = std::from_chars(b, e, x);
  if (v.empty() || ec != std::errc() || p != e || x > max)
    bad_uri(uri, "parameter '" + key + "' has bad value '" + v + "' (expected an integer 0.." +
                     std::to_string(max) + ")");
  return x;
}

bool parse_bool(const std::string& uri, const std::string& key, const std::string& v) {
  if (v == "1" || v == "true" || v == "yes" || v == "on") return true;
  if (v == "0" || v == "false" || v == "no" || v == "off") return false;
  bad_uri(uri, "parameter '" + key + "' has bad value '" + v + "' (expected 0 or 1)");
}

}  // namespace

BusUri parse_bus_uri(const std::string& uri) {
  BusUri u;
  u.text = uri;
  std::string rest;
  if (uri.rfind("socketcan:", 0) == 0) {
    u.kind = BusKind::kSocketCan;
    rest = uri.substr(10);
    if (rest.rfind("//", 0) == 0) rest = rest.substr(2);
  } else if (uri.rfind("udp://", 0) == 0) {
    u.kind = BusKind::kUdp;
    rest = uri.substr(6);
  } else if (uri.rfind("inproc://", 0) == 0) {
    u.kind = BusKind::kInproc;
    rest = uri.substr(9);
  } else {
    const auto colon = uri.find(':');
    bad_uri(uri, "unknown scheme '" + (colon == std::string::npos ? uri : uri.substr(0, colon)) +
                     "' (expected socketcan:, udp:// or inproc://)");
  }
  std::string query;
  if (const auto q = rest.find('?'); q != std::string::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  // query parameters
  std::size_t pos = 0;
  while (pos < query.size()) {
    auto amp = query.find('&', pos);
    if (amp == std::string::npos) amp = query.size();
    const std::string kv = query.substr(pos, amp - pos);
    pos = amp + 1;
    if (kv.empty()) continue;
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) bad_uri(uri, "query part '" + kv + "' is not key=value");
    u.query[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  const auto allowed = [&](std::initializer_list<const char*> keys) {
    for (const auto& [k, v] : u.query) {
      if (std::none_of(keys.begin(), keys.end(), [&](const char* a) { return k == a; }))
        bad_uri(uri, "unknown parameter '" + k + "'");
    }
  };
  const auto get = [&](const char* k) -> const std::string* {
    auto it = u.query.find(k);
    return it == u.query.end() ? nullptr : &it->second;
  };
  if (const auto* v = get("bitrate")) {
    u.bitrate = static_cast<std::uint32_t>(parse_uint(uri, "bitrate", *v, 10000000));
    if (u.bitrate != 0 && u.bitrate < 10000) bad_uri(uri, "parameter 'bitrate' value '" + *v + "' below 10000 bit/s");
  }
  if (const auto* v = get("dbitrate")) u.data_bitrate = static_cast<std::uint32_t>(parse_uint(uri, "dbitrate", *v, 20000000));
  if (const auto* v = get("node")) u.node = static_cast<std::uint8_t>(parse_uint(uri, "node", *v, 127));
  if (const auto* v = get("fd")) u.fd = parse_bool(uri, "fd", *v);
  if (const auto* v = get("worst")) u.worst_case_stuffing = parse_bool(uri, "worst", *v);

  switch (u.kind) {
    case BusKind::kSocketCan: {
      allowed({"fd", "bitrate"});
      if (rest.empty() || rest.size() >= 16) bad_uri(uri, "interface name '" + rest + "' must be 1..15 characters");
      for (char c : rest) {
        if (c == '/' || c == ' ' || c == ':') bad_uri(uri, "interface name '" + rest + "' contains '" + std::string(1, c) + "'");
      }
      u.interface_name = rest;
      break;
    }
    case BusKind::kUdp: {
      allowed({"iface", "bitrate", "dbitrate", "node", "ttl", "own", "fd", "worst", "group", "port"});
      u.fd = true;  // python-can udp_multicast default fd=True
      if (const auto* v = get("fd")) u.fd = parse_bool(uri, "fd", *v);
      std::string host = rest, port;
      if (!host.empty() && host.back() == '/') host.pop_back();
      if (!host.empty() && host.front() == '[') {
        const auto close = host.find(']');
        if (close == std::string::npos) bad_uri(uri, "IPv6 group '" + host + "' lacks ']'");
        if (close + 1 < host.size()) {
          if (host[close + 1] != ':') bad_uri(uri, "garbage '" + host.substr(close + 1) + "' after IPv6 group");
          port = host.substr(close + 2);
        }
        host = host.substr(1, close - 1);
        u.ipv6 = true;
      } else if (const auto c = host.find(':'); c != std::string::npos) {
        port = host.substr(c + 1);
        host = host.substr(0, c);
      }
      if (const auto* v = get("group")) host = *v;
      if (const auto* v = get("port")) port = *v;
      if (host.empty() || host == "default") host = u.ipv6 ? kPythonCanGroupV6 : kPythonCanGroupV4;
      if (!port.empty()) u.port = static_cast<std::uint16_t>(parse_uint(uri, "port", port, 65535));
      if (u.port == 0) bad_uri(uri, "port 0 is not allowed");
      if (host.find(':') != std::string::npos) u.ipv6 = true;
      if (u.ipv6) {
        in6_addr a6{};
        if (inet_pton(AF_INET6, host.c_str(), &a6) != 1 || a6.s6_addr[0] != 0xFF)
          bad_uri(uri, "group '" + host + "' is not an IPv6 multicast address (ff00::/8)");
      } else {
        in_addr a{};
        if (inet_pton(AF_INET, host.c_str(), &a) != 1)
          bad_uri(uri, "group '" + host + "' is not an IPv4 address");
        const std::uint32_t h = ntohl(a.s_addr);
        if ((h >> 28) != 0xE) bad_uri(uri, "group '" + host + "' is not a multicast address (224.0.0.0/4)");
      }
      u.group = host;
      if (const auto* v = get("iface")) {
        in_addr a{};
        if (inet_pton(AF_INET, v->c_str(), &a) != 1)
          bad_uri(uri, "parameter 'iface' value '" + *v + "' is not an IPv4 interface address");
        u.iface = *v;
      }
      if (const auto* v = get("ttl")) u.ttl = static_cast<int>(parse_uint(uri, "ttl", *v, 255));
      if (const auto* v = get("own")) u.receive_own = parse_bool(uri, "own", *v);
      break;
    }
    case BusKind::kInproc: {
      allowed({"bitrate", "dbitrate", "node", "worst", "fd"});
      if (!rest.empty() && rest.back() == '/') rest.pop_back();
      if (rest.empty()) bad_uri(uri, "missing bus name after 'inproc://'");
      u.name = rest;
      u.fd = true;
      if (const auto* v = get("fd")) u.fd = parse_bool(uri, "fd", *v);
      break;
    }
  }
  return u;
}

std::unique_ptr<Bus> make_bus(const std::string& uri, BusOptions options) {
  const BusUri u = parse_bus_uri(uri);
  switch (u.kind) {
    case BusKind::kSocketCan: return std::make_unique<SocketCanBus>(u, options);
    case BusKind::kUdp: return std::make_unique<UdpBus>(u, options);
    case BusKind::kInproc: return std::make_unique<InprocBus>(u, options);
  }
  throw std::invalid_argument("bad bus URI '" + uri + "'");
}

std::unique_ptr<Bus> open_bus(const std::string& uri, BusOptions options) {
  auto bus = make_bus(uri, options);
  bus->open();
  return bus;
}

}  // namespace finhil::hil_io
