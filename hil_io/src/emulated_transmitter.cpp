// finhil::hil_io (internal) — EmulatedTransmitter.
#include "emulated_transmitter.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <chrono>
#include <stdexcept>

#include <boost/asio/buffer.hpp>

namespace finhil::hil_io::detail {

EmulatedTransmitter::EmulatedTransmitter(boost::asio::io_context& io, BusTiming timing, Sink sink,
                                         std::size_t capacity)
    : io_(io), sched_(timing, capacity), timing_(timing), sink_(std::move(sink)), in_(capacity), efd_desc_(io), timer_(io) {}

EmulatedTransmitter::~EmulatedTransmitter() { stop(); }

void EmulatedTransmitter::start() {
  if (running_.load()) return;
  efd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (efd_ < 0) throw std::runtime_error("bus emulation: eventfd() failed");
  efd_desc_.assign(efd_);
  running_.store(true);
  arm_read();
}

void EmulatedTransmitter::stop() noexcept {
  if (!running_.exchange(false)) return;
  boost::system::error_code ec;
  timer_.cancel();
  efd_desc_.cancel(ec);
  efd_desc_.close(ec);  // closes efd_
  efd_ = -1;
  in_flight_.reset();
}

bool EmulatedTransmitter::submit(const CanFrame& f) noexcept {
  if (!running_.load(std::memory_order_acquire)) return false;
  if (!in_.try_push(Pending{f, monotonic_now_ns()})) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto w = ::write(efd_, &one, sizeof one);
  return true;
}

void EmulatedTransmitter::observe_foreign(const CanFrame& f, std::int64_t now_ns) {
  if (!running_.load()) return;
  const std::int64_t d = frame_time_ns(f, timing_);
  if (in_flight_ && in_flight_->start_ns < now_ns) {
    in_flight_->start_ns += d;
    in_flight_->end_ns += d;
    sched_.occupy_until(in_flight_->end_ns);
    arm_timer(in_flight_->end_ns);
  } else {
    sched_.occupy_until(now_ns);
  }
}

void EmulatedTransmitter::arm_read() {
  efd_desc_.async_wait(boost::asio::posix::stream_descriptor::wait_read, [this](const boost::system::error_code& ec) {
    if (ec || !running_.load()) return;
    [[maybe_unused]] const auto r = ::read(efd_, &efd_buf_, sizeof efd_buf_);
    service();
    arm_read();
  });
}

void EmulatedTransmitter::arm_timer(std::int64_t at_ns) {
  timer_.expires_at(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(at_ns)));
  timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || !running_.load()) return;
    service();
  });
}

void EmulatedTransmitter::service() {
  // move submitted frames into the scheduler while it has room; the rest stays in the lock-free queue, so a
  // full emulated bus pushes back on send() (kWouldBlock) instead of losing frames
  const auto drain = [this] {
    Pending p;
    while (sched_.pending() < sched_.capacity() && in_.try_pop(p)) {
      if (!sched_.submit(p.frame, p.ready_ns)) dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  };
  drain();
  for (;;) {
    const std::int64_t now = monotonic_now_ns();
    if (in_flight_) {
      if (in_flight_->end_ns <= now) {
        const ScheduledFrame done = *in_flight_;
        in_flight_.reset();
        sink_(done);
        drain();
        continue;
      }
      arm_timer(in_flight_->end_ns);
      return;
    }
    const auto start = sched_.next_start();
    if (!start) return;
    if (*start > now) {
      arm_timer(*start);
      return;
    }
    in_flight_ = sched_.commit(now);
  }
}

}  // namespace finhil::hil_io::detail
