// finhil::hil_io — Bus base class, load meter, URI parsing, open_bus() factory.
#include "finhil/hil_io/bus.hpp"

#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <charconv>
#include <stdexcept>

#include <arpa/inet.h>

#include "finhil/hil_io/bus_emulation.hpp"
#include "finhil/hil_io/bus_uri.hpp"
#include "finhil/hil_io/inproc_bus.hpp"
#include "finhil/hil_io/socketcan_bus.hpp"
#include "finhil/hil_io/udp_bus.hpp"

namespace finhil::hil_io {

const char* to_string(SendResult r) noexcept {
  switch (r) {
    case SendResult::kOk: return "ok";
    case SendResult::kWouldBlock: return "would_block";
    case SendResult::kNotOpen: return "not_open";
    case SendResult::kInvalidFrame: return "invalid_frame";
    case SendResult::kBusOff: return "bus_off";
    case SendResult::kError: return "error";
  }
  return "?";
}

std::int64_t realtime_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
std::int64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::uint32_t flagged_id(const CanFrame& f) noexcept {
  std::uint32_t id = f.extended ? (f.id & 0x1FFFFFFFU) | CanFrame::kExtendedFlag : (f.id & 0x7FFU);
  if (f.remote) id |= CanFrame::kRtrFlag;
  if (f.error) id |= CanFrame::kErrorFlag;
  return id;
}

bool filters_accept(std::span<const IdFilter> filters, const CanFrame& f) noexcept {
  if (filters.empty()) return true;
  const std::uint32_t id = flagged_id(f);
  for (const auto& flt : filters) {
    const bool match = (id & flt.mask) == (flt.id & flt.mask);
    if (match != flt.invert) return true;
  }
  return false;
}

// ---------------- BusLoadMeter ----------------
BusLoadMeter::BusLoadMeter(double window_s, std::uint32_t bitrate)
    : bucket_ns_(std::max<std::int64_t>(1, static_cast<std::int64_t>(window_s * 1e9) /
                                               static_cast<std::int64_t>(kBuckets))),
      bitrate_(bitrate) {}

void BusLoadMeter::record(std::int64_t t_ns, std::uint32_t bits) noexcept {
  const std::int64_t e = t_ns / bucket_ns_;
  Bucket& b = buckets_[static_cast<std::size_t>(e % static_cast<std::int64_t>(kBuckets))];
  std::int64_t old = b.epoch.load(std::memory_order_acquire);
  if (old != e) {
    if (old > e) return;  // a sample older than the bucket's window: ignore
    if (b.epoch.compare_exchange_strong(old, e, std::memory_order_acq_rel)) {
      b.bits.store(0, std::memory_order_relaxed);
      b.frames.store(0, std::memory_order_relaxed);
    }
  }
  b.bits.fetch_add(bits, std::memory_order_relaxed);
  b.frames.fetch_add(1, std::memory_order_relaxed);
}

BusLoad BusLoadMeter::load(std::int64_t now_ns) const noexcept {
  // The window is the kBuckets-1 complete buckets before the current one (the current one is partial).
  const std::int64_t cur = now_ns / bucket_ns_;
  std::uint64_t bits = 0, frames = 0;
  for (std::int64_t e = cur - static_cast<std::int64_t>(kBuckets) + 1; e < cur; ++e) {
    if (e < 0) continue;
    const Bucket& b = buckets_[static_cast<std::size_t>(e % static_cast<std::int64_t>(kBuckets))];
    if (b.epoch.load(std::memory_order_acquire) != e) continue;
    bits += b.bits.load(std::memory_order_relaxed);
    frames += b.frames.load(std::memory_order_relaxed);
  }
  BusLoad l;
  l.window_s = static_cast<double>(bucket_ns_) * static_cast<double>(kBuckets - 1) * 1e-9;
  const double rate = bitrate_ > 0 ? static_cast<double>(bitrate_) : 1e6;
  l.percent = 100.0 * (static_cast<double>(bits) / rate) / l.window_s;
  l.frames_per_s = static_cast<double>(frames) / l.window_s;
  return l;
}

// ---------------- Bus ----------------
Bus::Bus(std::string uri, BusOptions options)
    : uri_(std::move(uri)), options_(options), rx_queue_(options.rx_queue_capacity) {
  if (options_.io != nullptr) {
    io_ = options_.io;
  } else {
    own_io_ = std::make_unique<boost::asio::io_context>(1);
    io_ = own_io_.get();
  }
}

Bus::~Bus() { stop_loop(); }

std::size_t Bus::poll(CanFrame* out, std::size_t max) noexcept {
  std::size_t n = 0;
  while (n < max && rx_queue_.try_pop(out[n])) ++n;
  return n;
}

void Bus::set_receive_callback(ReceiveCallback cb) {
  callback_ = std::move(cb);
  has_callback_.store(static_cast<bool>(callback_), std::memory_order_release);
}

void Bus::set_filters(std::vector<IdFilter> filters) { filters_ = std::move(filters); }

BusCounters Bus::counters() const noexcept {
  BusCounters c;
  c.tx = tx_.load(std::memory_order_relaxed);
  c.rx = rx_.load(std::memory_order_relaxed);
  c.dropped = dropped_.load(std::memory_order_relaxed);
  c.tx_dropped = tx_dropped_.load(std::memory_order_relaxed);
  c.errors = errors_.load(std::memory_order_relaxed);
  c.filtered = filtered_.load(std::memory_order_relaxed);
  c.own_ignored = own_ignored_.load(std::memory_order_relaxed);
  return c;
}

void Bus::reset_counters() noexcept {
  for (auto* a : {&tx_, &rx_, &dropped_, &tx_dropped_, &errors_, &filtered_, &own_ignored_}) a->store(0);
}

BusLoad Bus::load() const noexcept { return meter_.load(monotonic_now_ns()); }

void Bus::set_bitrate(std::uint32_t bitrate) noexcept {
  bitrate_ = bitrate;
  meter_.set_bitrate(bitrate);
}

void Bus::record_load(std::int64_t t_ns, const CanFrame& f) noexcept {
  meter_.record(t_ns, frame_bits_exact(f));
}

void Bus::deliver(const CanFrame& frame) noexcept {
  if (frame.error) count_error();
  if (!filters_accept(filters_, frame)) {
    filtered_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  rx_.fetch_add(1, std::memory_order_relaxed);
  record_load(monotonic_now_ns(), frame);
  const bool cb = has_callback();
  if (!cb || options_.queue_with_callback) {
    if (!rx_queue_.try_push(frame)) count_dropped();
  }
  if (cb) callback_(frame);
}

void Bus::start_loop() {
  if (!own_io_ || loop_thread_.joinable()) return;
  own_io_->restart();
  guard_ = std::make_unique<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>>(
      own_io_->get_executor());
  loop_thread_ = std::thread([this] {
    // 1 µs timer slack (default 50 µs): emulated frame times and fault delays fire on time
    ::prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);
    own_io_->run();
  });
}

void Bus::stop_loop() noexcept {
  if (!own_io_) return;
  guard_.reset();
  own_io_->stop();
  if (loop_thread_.joinable()) loop_thread_.join();
}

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
