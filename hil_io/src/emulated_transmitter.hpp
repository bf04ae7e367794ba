#pragma once
// finhil::hil_io (internal) — real-time driver of a BusScheduler on a Boost.Asio event loop: frames submitted
// from any thread (lock-free queue + eventfd) are arbitrated and released to a sink at the end of their
// emulated transmission (CLOCK_MONOTONIC schedule, no drift: late timers deliver in a burst but never earlier
// or faster than the emulated bus).
#include <atomic>
#include <functional>
#include <optional>

#include <boost/asio/io_context.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_emulation.hpp"

namespace finhil::hil_io::detail {

class EmulatedTransmitter {
 public:
  using Sink = std::function<void(const ScheduledFrame&)>;
  EmulatedTransmitter(boost::asio::io_context& io, BusTiming timing, Sink sink, std::size_t capacity = 1024);
  ~EmulatedTransmitter();
  void start();
  void stop() noexcept;
  /// real-time: lock-free, no allocation. False when the submit queue is full.
  bool submit(const CanFrame& f) noexcept;
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(); }
  /// Another node's frame was seen on the shared medium (call on the event-loop thread): it occupied the bus
  /// for its frame time, so a frame of ours that was on the bus meanwhile is deferred by that time, and
  /// nothing of ours starts before now. Bounds the aggregate rate of several pacing nodes by the bus rate.
  void observe_foreign(const CanFrame& f, std::int64_t now_ns);

 private:
  struct Pending {
    CanFrame frame;
    std::int64_t ready_ns = 0;
  };
  void arm_read();
  void service();
  void arm_timer(std::int64_t at_ns);
  boost::asio::io_context& io_;
  BusScheduler sched_;
  BusTiming timing_;
  Sink sink_;
  MpmcQueue<Pending> in_;
  int efd_ = -1;
  boost::asio::posix::stream_descriptor efd_desc_;
  boost::asio::steady_timer timer_;
  std::optional<ScheduledFrame> in_flight_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> dropped_{0};
  std::uint64_t efd_buf_ = 0;
};

}  // namespace finhil::hil_io::detail
