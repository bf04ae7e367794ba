// finhil::hil_io — SocketCAN raw socket backend (after can-utils candump.c / cansend.c).
#include "finhil/hil_io/socketcan_bus.hpp"

#include <linux/can/error.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <boost/asio/posix/stream_descriptor.hpp>

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

namespace finhil::hil_io {

bool to_can_frame(const CanFrame& in, struct can_frame& out) noexcept {
  if (in.fd || in.dlc > CAN_MAX_DLEN) return false;
  std::memset(&out, 0, sizeof out);
  out.can_id = flagged_id(in);
  out.can_dlc = in.dlc;  // for remote frames: the requested length
  if (!in.remote) std::memcpy(out.data, in.data.data(), in.dlc);
  return true;
}

bool to_canfd_frame(const CanFrame& in, struct canfd_frame& out) noexcept {
  if (in.dlc > CANFD_MAX_DLEN || (!in.fd && in.dlc > CAN_MAX_DLEN) || (in.fd && in.remote)) return false;
  std::memset(&out, 0, sizeof out);
  out.can_id = flagged_id(in);
  out.len = in.dlc;
  if (in.fd && in.brs) out.flags |= CANFD_BRS;
  if (!in.remote) std::memcpy(out.data, in.data.data(), in.dlc);
  return true;
}

bool from_kernel_frame(const void* buf, std::size_t nbytes, CanFrame& out) noexcept {
  if (nbytes != CAN_MTU && nbytes != CANFD_MTU) return false;
  canfd_frame k{};
  std::memcpy(&k, buf, nbytes);
  CanFrame f{};
  f.fd = nbytes == CANFD_MTU;
  f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
  f.remote = (k.can_id & CAN_RTR_FLAG) != 0;
  f.error = (k.can_id & CAN_ERR_FLAG) != 0;
  f.id = f.extended ? (k.can_id & CAN_EFF_MASK) : f.error ? (k.can_id & CAN_ERR_MASK) : (k.can_id & CAN_SFF_MASK);
  const std::uint8_t len = k.len;  // same offset as can_frame::can_dlc
  if (len > (f.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN)) return false;
  f.dlc = len;
  f.brs = f.fd && (k.flags & CANFD_BRS) != 0;
  if (!f.remote) std::memcpy(f.data.data(), k.data, len);
  out = f;
  return true;
}

std::vector<struct can_filter> to_kernel_filters(std::span<const IdFilter> filters) {
  std::vector<struct can_filter> k;
  k.reserve(filters.size());
  for (const auto& f : filters) {
    can_filter c{};
    c.can_id = f.id;
    c.can_mask = f.mask;
    if (f.invert) c.can_id |= CAN_INV_FILTER;
    k.push_back(c);
  }
  return k;
}

RecvAncillary parse_ancillary(const void* control, std::size_t controllen) noexcept {
  RecvAncillary a;
  if (control == nullptr || controllen < sizeof(cmsghdr)) return a;
  msghdr msg{};
  msg.msg_control = const_cast<void*>(control);
  msg.msg_controllen = controllen;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_len < CMSG_LEN(0) || c->cmsg_len > controllen) break;
    const std::size_t payload = c->cmsg_len - CMSG_LEN(0);
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SO_TIMESTAMPNS && payload >= sizeof(timespec)) {
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      a.has_timestamp = true;
      a.timestamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
    } else if (c->cmsg_type == SO_TIMESTAMP && payload >= sizeof(timeval)) {
      timeval tv{};
      std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
      a.has_timestamp = true;
      a.timestamp_ns = static_cast<std::int64_t>(tv.tv_sec) * 1000000000LL + static_cast<std::int64_t>(tv.tv_usec) * 1000;
    } else if (c->cmsg_type == SO_RXQ_OVFL && payload >= sizeof(std::uint32_t)) {
      std::memcpy(&a.drop_count, CMSG_DATA(c), sizeof a.drop_count);
      a.has_drop_count = true;
    }
  }
  return a;
}

std::uint32_t drop_delta(std::uint32_t previous, std::uint32_t current) noexcept { return current - previous; }

struct SocketCanBus::Impl {
  explicit Impl(boost::asio::io_context& io) : desc(io) {}
  int fd = -1;
  boost::asio::posix::stream_descriptor desc;
  std::atomic<bool> open{false};
  bool fd_frames = false;
  DropCounter drops;
  alignas(canfd_frame) std::array<std::uint8_t, CANFD_MTU> buf{};
  alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 64> ctrl{};
};

SocketCanBus::SocketCanBus(const BusUri& uri, BusOptions options) : Bus(uri.text, options), cfg_(uri) {
  impl_ = std::make_unique<Impl>(io());
  set_bitrate(cfg_.bitrate);
}

SocketCanBus::~SocketCanBus() { close(); }

bool SocketCanBus::is_open() const noexcept { return impl_->open.load(); }

namespace {
[[noreturn]] void sc_fail(const BusUri& u, const std::string& what, int err) {
  throw std::runtime_error("socketcan bus '" + u.text + "': " + what + ": " + std::strerror(err));
}
}  // namespace

void SocketCanBus::open() {
  if (is_open()) return;
  auto& m = *impl_;
  const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s < 0) {
    const int e = errno;
    sc_fail(cfg_, e == EAFNOSUPPORT || e == EPROTONOSUPPORT ? "no PF_CAN/CAN_RAW in this kernel (modprobe can-raw)"
                                                            : "socket(PF_CAN, SOCK_RAW, CAN_RAW)", e);
  }
  try {
    const unsigned idx = if_nametoindex(cfg_.interface_name.c_str());
    if (idx == 0) sc_fail(cfg_, "no such CAN interface '" + cfg_.interface_name + "'", errno);
    const int one = 1;
    if (cfg_.fd) {
      if (::setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) != 0) sc_fail(cfg_, "CAN_RAW_FD_FRAMES", errno);
    }
    m.fd_frames = cfg_.fd;
    const can_err_mask_t err_mask = CAN_ERR_MASK;
    if (::setsockopt(s, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) != 0)
      sc_fail(cfg_, "CAN_RAW_ERR_FILTER", errno);
    if (::setsockopt(s, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) != 0) {
      if (::setsockopt(s, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one) != 0) sc_fail(cfg_, "SO_TIMESTAMP", errno);
    }
    if (::setsockopt(s, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) != 0) sc_fail(cfg_, "SO_RXQ_OVFL", errno);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(idx);
    if (::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) sc_fail(cfg_, "bind", errno);
  } catch (...) {
    ::close(s);
    throw;
  }
  m.fd = s;
  m.desc.assign(s);
  m.drops.reset();
  m.open.store(true);
  apply_kernel_filters();
  struct Reader {
    SocketCanBus* self;
    void operator()(const boost::system::error_code& ec) const {
      auto& im = *self->impl_;
      if (ec || !im.open.load()) return;
      for (;;) {
        iovec iov{im.buf.data(), im.buf.size()};
        msghdr msg{};
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = im.ctrl.data();
        msg.msg_controllen = im.ctrl.size();
        const ssize_t n = ::recvmsg(im.fd, &msg, MSG_DONTWAIT);
        if (n < 0) {
          if (errno == EINTR) continue;
          if (errno != EAGAIN && errno != EWOULDBLOCK) self->count_error();
          break;
        }
        const RecvAncillary anc = parse_ancillary(msg.msg_control, msg.msg_controllen);
        if (anc.has_drop_count) {
          if (const std::uint32_t d = im.drops.update(anc.drop_count); d != 0) self->count_dropped(d);
        }
        CanFrame f;
        if (!from_kernel_frame(im.buf.data(), static_cast<std::size_t>(n), f)) {
          self->count_error();
          continue;
        }
        f.timestamp_ns = anc.has_timestamp ? anc.timestamp_ns : realtime_now_ns();
        self->deliver(f);  // error frames are counted in errors by deliver()
      }
      im.desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, *this);
    }
  };
  m.desc.async_wait(boost::asio::posix::stream_descriptor::wait_read, Reader{this});
  start_loop();
}

void SocketCanBus::close() noexcept {
  auto& m = *impl_;
  if (!m.open.exchange(false)) return;
  stop_loop();
  boost::system::error_code ec;
  m.desc.cancel(ec);
  m.desc.close(ec);
  m.fd = -1;
}

void SocketCanBus::set_filters(std::vector<IdFilter> filters) {
  Bus::set_filters(std::move(filters));
  if (is_open()) apply_kernel_filters();
}

void SocketCanBus::apply_kernel_filters() {
  auto& m = *impl_;
  if (m.fd < 0) return;
  if (filters_.empty()) {
    const can_filter all{0, 0};  // default: receive everything
    ::setsockopt(m.fd, SOL_CAN_RAW, CAN_RAW_FILTER, &all, sizeof all);
    return;
  }
  const auto k = to_kernel_filters(filters_);
  if (::setsockopt(m.fd, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(), static_cast<socklen_t>(k.size() * sizeof(can_filter))) != 0)
    sc_fail(cfg_, "CAN_RAW_FILTER", errno);
}

SendResult SocketCanBus::send(const CanFrame& frame) noexcept {
  auto& m = *impl_;
  if (!is_open()) return SendResult::kNotOpen;
  ssize_t n = 0;
  if (frame.fd) {
    if (!m.fd_frames) return SendResult::kInvalidFrame;
    canfd_frame k{};
    if (!to_canfd_frame(frame, k)) return SendResult::kInvalidFrame;
    n = ::write(m.fd, &k, CANFD_MTU);
  } else {
    can_frame k{};
    if (!to_can_frame(frame, k)) return SendResult::kInvalidFrame;
    n = ::write(m.fd, &k, CAN_MTU);
  }
  return account_send(static_cast<long>(n), n < 0 ? errno : 0, frame);
}

}  // namespace finhil::hil_io
