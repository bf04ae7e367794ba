// finhil::hil_io — CAN over UDP multicast (python-can udp_multicast wire format).
#include "finhil/hil_io/udp_bus.hpp"

#include <arpa/inet.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <optional>
#include <stdexcept>

#include <boost/asio/posix/stream_descriptor.hpp>

#include "emulated_transmitter.hpp"
#include "finhil/hil_io/msgpack_can.hpp"
#include "finhil/hil_io/socketcan_bus.hpp"

namespace finhil::hil_io {

struct UdpBus::Impl {
  explicit Impl(boost::asio::io_context& io) : rx_desc(io) {}
  int rx_fd = -1;
  int tx_fd = -1;
  boost::asio::posix::stream_descriptor rx_desc;
  sockaddr_storage dest{};
  socklen_t dest_len = 0;
  sockaddr_storage tx_local{};
  socklen_t tx_local_len = 0;
  std::optional<detail::EmulatedTransmitter> emu;
  std::atomic<bool> open{false};
  DropCounter drops;
  // receive batch: one recvmmsg takes every datagram that is waiting (a syscall is the dominant cost of a
  // lockstep tick on a paravirtualised VM); a datagram longer than a slot is truncated (MSG_TRUNC) → error.
  static constexpr std::size_t kRxBatch = 16;
  static constexpr std::size_t kRxSlot = 1024;
  std::array<std::array<std::uint8_t, kRxSlot>, kRxBatch> rx_buf{};
  std::array<sockaddr_storage, kRxBatch> rx_src{};
  std::array<iovec, kRxBatch> rx_iov{};
  std::array<mmsghdr, kRxBatch> rx_msg{};
  struct alignas(cmsghdr) Ctrl {
    std::array<char, 256> b;
  };
  std::array<Ctrl, kRxBatch> rx_ctrl{};
  // cork()/flush() batch
  static constexpr std::size_t kBatch = 64;
  bool corked = false;
  std::size_t batched = 0;
  std::array<std::array<std::uint8_t, kMsgpackMaxFrameBytes>, kBatch> batch_buf{};
  std::array<CanFrame, kBatch> batch_frames{};
  std::array<iovec, kBatch> batch_iov{};
  std::array<mmsghdr, kBatch> batch_msg{};
};

namespace {
[[noreturn]] void fail(const BusUri& u, const std::string& what) {
  throw std::runtime_error("udp bus '" + u.text + "': " + what + (errno != 0 ? std::string(": ") + std::strerror(errno) : ""));
}
void setopt(const BusUri& u, int fd, int level, int name, const void* v, socklen_t len, const char* what) {
  if (::setsockopt(fd, level, name, v, len) != 0) fail(u, std::string("setsockopt ") + what);
}
bool same_addr(const sockaddr_storage& a, socklen_t alen, const sockaddr_storage& b, socklen_t blen) {
  (void)alen;
  (void)blen;
  if (a.ss_family != b.ss_family) return false;
  if (a.ss_family == AF_INET) {
    const auto& x = reinterpret_cast<const sockaddr_in&>(a);
    const auto& y = reinterpret_cast<const sockaddr_in&>(b);
    return x.sin_port == y.sin_port && x.sin_addr.s_addr == y.sin_addr.s_addr;
  }
  if (a.ss_family == AF_INET6) {
    const auto& x = reinterpret_cast<const sockaddr_in6&>(a);
    const auto& y = reinterpret_cast<const sockaddr_in6&>(b);
    return x.sin6_port == y.sin6_port && std::memcmp(&x.sin6_addr, &y.sin6_addr, sizeof x.sin6_addr) == 0;
  }
  return false;
}
}  // namespace

UdpBus::UdpBus(const BusUri& uri, BusOptions options) : Bus(uri.text, options), cfg_(uri) {
  impl_ = std::make_unique<Impl>(io());
  set_bitrate(cfg_.bitrate);
}

UdpBus::~UdpBus() { close(); }

bool UdpBus::is_open() const noexcept { return impl_->open.load(); }

void UdpBus::open() {
  if (is_open()) return;
  errno = 0;
  auto& m = *impl_;
  const int fam = cfg_.ipv6 ? AF_INET6 : AF_INET;
  const int one = 1;
  const int ttl = cfg_.ttl;
  const unsigned lo_index = if_nametoindex("lo");
  m.rx_fd = ::socket(fam, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  m.tx_fd = ::socket(fam, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (m.rx_fd < 0 || m.tx_fd < 0) fail(cfg_, "socket()");
  try {
    setopt(cfg_, m.rx_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one, "SO_REUSEADDR");
    setopt(cfg_, m.rx_fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one, "SO_TIMESTAMPNS");
    setopt(cfg_, m.rx_fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one, "SO_RXQ_OVFL");
    const int rcvbuf = 1 << 20;
    ::setsockopt(m.rx_fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);  // best effort
    if (!cfg_.ipv6) {
      in_addr group{}, iface{};
      inet_pton(AF_INET, cfg_.group.c_str(), &group);
      inet_pton(AF_INET, cfg_.iface.c_str(), &iface);
      sockaddr_in bind_addr{};
      bind_addr.sin_family = AF_INET;
      bind_addr.sin_port = htons(cfg_.port);
      bind_addr.sin_addr = group;  // only datagrams to this group (parallel runs on other groups stay apart)
      if (::bind(m.rx_fd, reinterpret_cast<sockaddr*>(&bind_addr), sizeof bind_addr) != 0) fail(cfg_, "bind group:port");
      ip_mreq mreq{};
      mreq.imr_multiaddr = group;
      mreq.imr_interface = iface;
      setopt(cfg_, m.rx_fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq, "IP_ADD_MEMBERSHIP");
      const unsigned char loop = 1;
      setopt(cfg_, m.tx_fd, IPPROTO_IP, IP_MULTICAST_IF, &iface, sizeof iface, "IP_MULTICAST_IF");
      setopt(cfg_, m.tx_fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl, "IP_MULTICAST_TTL");
      setopt(cfg_, m.tx_fd, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop, "IP_MULTICAST_LOOP");
      sockaddr_in local{};
      local.sin_family = AF_INET;
      local.sin_port = 0;
      local.sin_addr = iface;
      if (::bind(m.tx_fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) fail(cfg_, "bind tx socket to iface");
      auto& d = reinterpret_cast<sockaddr_in&>(m.dest);
      d.sin_family = AF_INET;
      d.sin_port = htons(cfg_.port);
      d.sin_addr = group;
      m.dest_len = sizeof(sockaddr_in);
    } else {
      in6_addr group{};
      inet_pton(AF_INET6, cfg_.group.c_str(), &group);
      sockaddr_in6 bind_addr{};
      bind_addr.sin6_family = AF_INET6;
      bind_addr.sin6_port = htons(cfg_.port);
      bind_addr.sin6_addr = in6addr_any;
      if (::bind(m.rx_fd, reinterpret_cast<sockaddr*>(&bind_addr), sizeof bind_addr) != 0) fail(cfg_, "bind [::]:port");
      ipv6_mreq mreq{};
      mreq.ipv6mr_multiaddr = group;
      mreq.ipv6mr_interface = lo_index;  // IPv6: loopback only
      setopt(cfg_, m.rx_fd, IPPROTO_IPV6, IPV6_JOIN_GROUP, &mreq, sizeof mreq, "IPV6_JOIN_GROUP");
      const unsigned loop = 1;
      setopt(cfg_, m.tx_fd, IPPROTO_IPV6, IPV6_MULTICAST_IF, &lo_index, sizeof lo_index, "IPV6_MULTICAST_IF");
      setopt(cfg_, m.tx_fd, IPPROTO_IPV6, IPV6_MULTICAST_HOPS, &ttl, sizeof ttl, "IPV6_MULTICAST_HOPS");
      setopt(cfg_, m.tx_fd, IPPROTO_IPV6, IPV6_MULTICAST_LOOP, &loop, sizeof loop, "IPV6_MULTICAST_LOOP");
      sockaddr_in6 local{};
      local.sin6_family = AF_INET6;
      local.sin6_addr = in6addr_loopback;
      if (::bind(m.tx_fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) fail(cfg_, "bind tx socket to ::1");
      auto& d = reinterpret_cast<sockaddr_in6&>(m.dest);
      d.sin6_family = AF_INET6;
      d.sin6_port = htons(cfg_.port);
      d.sin6_addr = group;
      d.sin6_scope_id = lo_index;
      m.dest_len = sizeof(sockaddr_in6);
    }
    m.tx_local_len = sizeof m.tx_local;
    if (::getsockname(m.tx_fd, reinterpret_cast<sockaddr*>(&m.tx_local), &m.tx_local_len) != 0) fail(cfg_, "getsockname");
  } catch (...) {
    ::close(m.rx_fd);
    ::close(m.tx_fd);
    m.rx_fd = m.tx_fd = -1;
    throw;
  }
  m.rx_desc.assign(m.rx_fd);
  m.drops.reset();
  if (cfg_.bitrate > 0) {
    BusTiming t{cfg_.bitrate, cfg_.data_bitrate, cfg_.worst_case_stuffing};
    m.emu.emplace(io(), t, [this](const ScheduledFrame& s) {
      CanFrame f = s.frame;
      if (transmit_now(f) != SendResult::kOk) count_tx_dropped();
    });
    m.emu->start();
  }
  m.open.store(true);
  // receive loop
  struct Reader {
    UdpBus* self;
    void operator()(const boost::system::error_code& ec) const {
      auto& im = *self->impl_;
      if (ec || !im.open.load()) return;
      for (;;) {  // until EAGAIN: Asio's reactor is edge-triggered
        for (std::size_t i = 0; i < Impl::kRxBatch; ++i) {
          im.rx_iov[i] = iovec{im.rx_buf[i].data(), im.rx_buf[i].size()};
          msghdr& h = im.rx_msg[i].msg_hdr;
          h = msghdr{};
          h.msg_name = &im.rx_src[i];
          h.msg_namelen = sizeof im.rx_src[i];
          h.msg_iov = &im.rx_iov[i];
          h.msg_iovlen = 1;
          h.msg_control = im.rx_ctrl[i].b.data();
          h.msg_controllen = im.rx_ctrl[i].b.size();
          im.rx_msg[i].msg_len = 0;
        }
        const int got = ::recvmmsg(im.rx_fd, im.rx_msg.data(), static_cast<unsigned>(Impl::kRxBatch), MSG_DONTWAIT,
                                   nullptr);
        if (got < 0) {
          if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) self->count_error();
          if (errno == EINTR) continue;
          break;
        }
        for (int i = 0; i < got; ++i) {
          const msghdr& msg = im.rx_msg[static_cast<std::size_t>(i)].msg_hdr;
          const std::size_t n = im.rx_msg[static_cast<std::size_t>(i)].msg_len;
          const RecvAncillary anc = parse_ancillary(msg.msg_control, msg.msg_controllen);
          if (anc.has_drop_count) {
            if (const std::uint32_t d = im.drops.update(anc.drop_count); d != 0) self->count_dropped(d);
          }
          const bool own = same_addr(im.rx_src[static_cast<std::size_t>(i)], msg.msg_namelen, im.tx_local,
                                     im.tx_local_len);
          if (own && !self->cfg_.receive_own) {
            self->count_own_ignored();
            continue;
          }
          CanFrame f;
          if ((msg.msg_flags & MSG_TRUNC) != 0 ||
              decode_msgpack_can(std::span<const std::uint8_t>(im.rx_buf[static_cast<std::size_t>(i)].data(), n), f) !=
                  MsgpackDecodeResult::kOk) {
            self->count_error();
            continue;
          }
          if (f.fd && !self->cfg_.fd) continue;  // like python-can with fd=False: FD frames ignored
          f.timestamp_ns = anc.has_timestamp ? anc.timestamp_ns : realtime_now_ns();
          if (im.emu && !own) im.emu->observe_foreign(f, monotonic_now_ns());  // the medium is shared with that node
          self->deliver(f);
        }
      }
      im.rx_desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, *this);
    }
  };
  m.rx_desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, Reader{this});
  start_loop();
}

void UdpBus::close() noexcept {
  auto& m = *impl_;
  if (!m.open.exchange(false)) return;
  stop_loop();
  if (m.emu) {
    m.emu->stop();
    m.emu.reset();
  }
  boost::system::error_code ec;
  m.rx_desc.cancel(ec);
  m.rx_desc.close(ec);
  m.rx_fd = -1;
  if (m.tx_fd >= 0) ::close(m.tx_fd);
  m.tx_fd = -1;
}

SendResult UdpBus::send(const CanFrame& frame) noexcept {
  if (!is_open()) return SendResult::kNotOpen;
  if ((frame.fd && !cfg_.fd) || frame.dlc > (frame.fd ? 64 : 8)) return SendResult::kInvalidFrame;
  if (impl_->corked && !impl_->emu) {
    auto& m = *impl_;
    if (m.batched == Impl::kBatch) {
      (void)flush();
      m.corked = true;
    }
    CanFrame f = frame;
    f.timestamp_ns = realtime_now_ns();
    const std::size_t n = encode_msgpack_can(f, cfg_.node, m.batch_buf[m.batched]);
    if (n == 0) return SendResult::kInvalidFrame;
    m.batch_iov[m.batched] = iovec{m.batch_buf[m.batched].data(), n};
    m.batch_frames[m.batched] = f;
    ++m.batched;
    return SendResult::kOk;
  }
  if (impl_->emu) {
    if (!impl_->emu->submit(frame)) {
      count_tx_dropped();
      return SendResult::kWouldBlock;
    }
    return SendResult::kOk;
  }
  return transmit_now(frame);
}

void UdpBus::cork() noexcept { impl_->corked = true; }

SendResult UdpBus::flush() noexcept {
  auto& m = *impl_;
  m.corked = false;
  SendResult res = SendResult::kOk;
  std::size_t done = 0;
  while (done < m.batched) {
    const std::size_t cnt = m.batched - done;
    for (std::size_t i = 0; i < cnt; ++i) {
      mmsghdr& h = m.batch_msg[i];
      h = mmsghdr{};
      h.msg_hdr.msg_name = &m.dest;
      h.msg_hdr.msg_namelen = m.dest_len;
      h.msg_hdr.msg_iov = &m.batch_iov[done + i];
      h.msg_hdr.msg_iovlen = 1;
    }
    const int s = ::sendmmsg(m.tx_fd, m.batch_msg.data(), static_cast<unsigned>(cnt), MSG_DONTWAIT);
    if (s <= 0) {
      if (s < 0 && errno == EINTR) continue;
      const bool wb = s < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS);
      for (std::size_t i = done; i < m.batched; ++i) wb ? count_tx_dropped() : count_error();
      res = wb ? SendResult::kWouldBlock : SendResult::kError;
      break;
    }
    const std::int64_t now = monotonic_now_ns();
    for (std::size_t i = 0; i < static_cast<std::size_t>(s); ++i) {
      count_tx();
      record_load(now, m.batch_frames[done + i]);
    }
    done += static_cast<std::size_t>(s);
  }
  m.batched = 0;
  return res;
}

SendResult UdpBus::transmit_now(const CanFrame& frame) noexcept {
  auto& m = *impl_;
  std::array<std::uint8_t, kMsgpackMaxFrameBytes> buf{};
  CanFrame f = frame;
  f.timestamp_ns = realtime_now_ns();
  const std::size_t n = encode_msgpack_can(f, cfg_.node, buf);
  if (n == 0) return SendResult::kInvalidFrame;
  const ssize_t s = ::sendto(m.tx_fd, buf.data(), n, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&m.dest), m.dest_len);
  return account_send(static_cast<long>(s), s < 0 ? errno : 0, f);
}

}  // namespace finhil::hil_io
