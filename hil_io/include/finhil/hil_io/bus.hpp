#pragma once
// finhil::hil_io — the one CAN bus interface every backend (socketcan, udp, inproc) and decorator
// (FaultInjector) implements, and the `open_bus(uri)` factory.
//
// Receive paths (both may be used at once):
//  * callback: `set_receive_callback(cb)`; cb runs on the bus's Boost.Asio event loop thread (the bus's own
//    thread, or the caller's io_context given in BusOptions::io).
//  * queue: `poll(out, max)` — non-blocking, lock-free, allocation-free; for a real-time cycle. Frames go to the
//    queue when no callback is set, or always when BusOptions::queue_with_callback is true.
// Transmit: `send(frame)` — non-blocking, allocation-free, lock-free (real-time safe), thread-safe.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/executor_work_guard.hpp>

#include "finhil/hil_io/can_frame.hpp"

namespace finhil::hil_io {

/// Result of a transmit request (real-time path: no exceptions).
enum class SendResult : std::uint8_t {
  kOk = 0,        ///< handed to the kernel / queued for emulated transmission / delivered (inproc)
  kWouldBlock,    ///< kernel buffer or emulation queue full; frame not sent (counted in tx_dropped)
  kNotOpen,       ///< bus closed
  kInvalidFrame,  ///< dlc out of range, FD frame on a classic bus, …
  kBusOff,        ///< this node is bus-off (fault injection) — frame discarded
  kError,         ///< other socket error (counted in errors)
};
[[nodiscard]] const char* to_string(SendResult r) noexcept;

/// Snapshot of the bus counters (monotonic since open()).
struct BusCounters {
  std::uint64_t tx = 0;            ///< frames transmitted (handed over successfully)
  std::uint64_t rx = 0;            ///< frames received and accepted by the filters
  std::uint64_t dropped = 0;       ///< frames lost: kernel overflow (SO_RXQ_OVFL), full receive queue
  std::uint64_t tx_dropped = 0;    ///< send() refused (kWouldBlock/kBusOff)
  std::uint64_t errors = 0;        ///< error frames, undecodable datagrams, socket errors
  std::uint64_t filtered = 0;      ///< frames rejected by the id filters (user-space part)
  std::uint64_t own_ignored = 0;   ///< own frames looped back by the transport and ignored
};

/// Acceptance filter, SocketCAN semantics: accept when (frame_id & mask) == (id & mask), where frame_id and id
/// carry the CanFrame::kExtendedFlag/kRtrFlag bits (mask may include them to distinguish 11/29-bit ids).
/// `invert` rejects matching frames instead (CAN_INV_FILTER).
struct IdFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool invert = false;
};
/// The frame's id with the flag bits (kExtendedFlag, kRtrFlag, kErrorFlag) as SocketCAN's can_id.
[[nodiscard]] std::uint32_t flagged_id(const CanFrame& f) noexcept;
/// True when the filter list accepts the frame (an empty list accepts everything; filters are OR-ed).
[[nodiscard]] bool filters_accept(std::span<const IdFilter> filters, const CanFrame& f) noexcept;

/// Bus load over a sliding window.
struct BusLoad {
  double percent = 0.0;          ///< busy time / window × 100 (frame bit times at the configured bit rate)
  double frames_per_s = 0.0;
  double window_s = 0.0;
};

/// Bounded multi-producer multi-consumer lock-free queue (D. Vyukov). No allocation after construction.
template <typename T>
class MpmcQueue {
 public:
  explicit MpmcQueue(std::size_t capacity_pow2);
  MpmcQueue(const MpmcQueue&) = delete;
  MpmcQueue& operator=(const MpmcQueue&) = delete;
  bool try_push(const T& v) noexcept;  // real-time
  bool try_pop(T& v) noexcept;         // real-time
  [[nodiscard]] std::size_t capacity() const noexcept { return mask_ + 1; }

 private:
  struct Cell {
    std::atomic<std::size_t> seq;
    T value;
  };
  std::unique_ptr<Cell[]> cells_;
  std::size_t mask_;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

/// Lock-free bus-load meter: time buckets of atomic counters (record from any thread, no allocation).
class BusLoadMeter {
 public:
  static constexpr std::size_t kBuckets = 20;
  explicit BusLoadMeter(double window_s = 1.0, std::uint32_t bitrate = 1000000);
  void set_bitrate(std::uint32_t bitrate) noexcept { bitrate_ = bitrate; }
  void record(std::int64_t t_ns, std::uint32_t bits) noexcept;  // real-time
  [[nodiscard]] BusLoad load(std::int64_t now_ns) const noexcept;

 private:
  struct Bucket {
    std::atomic<std::int64_t> epoch{-1};
    std::atomic<std::uint64_t> bits{0};
    std::atomic<std::uint64_t> frames{0};
  };
  std::int64_t bucket_ns_;
  std::uint32_t bitrate_;
  mutable std::array<Bucket, kBuckets> buckets_{};
};

struct BusOptions {
  /// Run the bus's asynchronous I/O on this io_context (the caller runs it). nullptr: the bus owns an
  /// io_context and a thread running it between open() and close().
  boost::asio::io_context* io = nullptr;
  std::size_t rx_queue_capacity = 4096;   ///< rounded up to a power of two
  bool queue_with_callback = false;       ///< also fill the poll() queue when a callback is set
};

using ReceiveCallback = std::function<void(const CanFrame&)>;

class Bus {
 public:
  explicit Bus(std::string uri, BusOptions options = {});
  virtual ~Bus();
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;

  /// Opens sockets / joins the bus and starts receiving. Throws std::runtime_error naming the URI on failure.
  virtual void open() = 0;
  /// Stops receiving, closes sockets. Idempotent, never throws.
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;

  /// Transmits one frame. real-time: non-blocking, no allocation, no lock; thread-safe.
  virtual SendResult send(const CanFrame& frame) noexcept = 0;

  /// Moves up to `max` received frames into `out`; returns the number moved. real-time: non-blocking, lock-free.
  virtual std::size_t poll(CanFrame* out, std::size_t max) noexcept;

  /// Callback invoked for every accepted frame on the event-loop thread. Set before open() or while the bus is
  /// open (not concurrently with delivery of the previous callback being replaced — set it once).
  void set_receive_callback(ReceiveCallback cb);
  /// Replaces the acceptance filters (setup path; backends with kernel filters also program the kernel).
  virtual void set_filters(std::vector<IdFilter> filters);
  [[nodiscard]] const std::vector<IdFilter>& filters() const noexcept { return filters_; }

  [[nodiscard]] BusCounters counters() const noexcept;
  /// Load seen by this node (own transmissions + received frames) over the meter's window.
  [[nodiscard]] BusLoad load() const noexcept;
  [[nodiscard]] const std::string& uri() const noexcept { return uri_; }
  /// Bit rate used for frame timing and the load meter (0: not emulated / unknown → 1 Mbit/s for the meter).
  [[nodiscard]] std::uint32_t bitrate() const noexcept { return bitrate_; }
  /// The event loop this bus runs on (own or external).
  boost::asio::io_context& io() noexcept { return *io_; }

 protected:
  /// Backends call this from their receive path for every frame (filters, counters, queue, callback).
  void deliver(const CanFrame& frame) noexcept;
  void count_tx() noexcept { tx_.fetch_add(1, std::memory_order_relaxed); }
  void count_tx_dropped() noexcept { tx_dropped_.fetch_add(1, std::memory_order_relaxed); }
  void count_dropped(std::uint64_t n = 1) noexcept { dropped_.fetch_add(n, std::memory_order_relaxed); }
  void count_error() noexcept { errors_.fetch_add(1, std::memory_order_relaxed); }
  void count_own_ignored() noexcept { own_ignored_.fetch_add(1, std::memory_order_relaxed); }
  void record_load(std::int64_t t_ns, const CanFrame& f) noexcept;
  /// A backend's send accounting: `written` is what write/sendto returned and `err` its errno. A full socket
  /// buffer (EAGAIN, EWOULDBLOCK, ENOBUFS) is a dropped frame (kWouldBlock), another failure an error, success
  /// counts the frame and its bus load. Real-time safe.
  SendResult account_send(long written, int err, const CanFrame& f) noexcept;
  void set_bitrate(std::uint32_t bitrate) noexcept;
  /// Starts the own event-loop thread (no-op with an external io_context).
  void start_loop();
  /// Stops and joins the own event-loop thread.
  void stop_loop() noexcept;
  void reset_counters() noexcept;
  [[nodiscard]] bool has_callback() const noexcept { return has_callback_.load(std::memory_order_acquire); }

  std::vector<IdFilter> filters_;

 private:
  std::string uri_;
  BusOptions options_;
  std::unique_ptr<boost::asio::io_context> own_io_;
  boost::asio::io_context* io_ = nullptr;
  std::unique_ptr<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> guard_;
  std::thread loop_thread_;
  MpmcQueue<CanFrame> rx_queue_;
  ReceiveCallback callback_;
  std::atomic<bool> has_callback_{false};
  std::uint32_t bitrate_ = 0;
  BusLoadMeter meter_;
  std::atomic<std::uint64_t> tx_{0}, rx_{0}, dropped_{0}, tx_dropped_{0}, errors_{0}, filtered_{0},
      own_ignored_{0};
};

/// Opens a bus from a URI (see bus_uri.hpp for the grammar):
///   socketcan:can0[?fd=1]      udp://239.74.163.2:43113?iface=127.0.0.1&bitrate=1000000&node=2
///   inproc://name[?bitrate=500000]
/// The returned bus is open. Throws std::invalid_argument naming the URI and the bad part on a bad URI,
/// std::runtime_error naming the URI when the backend cannot be opened.
[[nodiscard]] std::unique_ptr<Bus> open_bus(const std::string& uri, BusOptions options = {});
/// Same, but not yet opened (set callbacks/filters first, then call open()).
[[nodiscard]] std::unique_ptr<Bus> make_bus(const std::string& uri, BusOptions options = {});

/// CLOCK_REALTIME now in ns (the time base of CanFrame::timestamp_ns).
[[nodiscard]] std::int64_t realtime_now_ns() noexcept;
/// CLOCK_MONOTONIC now in ns (the time base of emulation schedules).
[[nodiscard]] std::int64_t monotonic_now_ns() noexcept;

// ---- template implementation ----
template <typename T>
MpmcQueue<T>::MpmcQueue(std::size_t capacity_pow2) {
  std::size_t cap = 2;
  while (cap < capacity_pow2) cap <<= 1U;
  cells_ = std::make_unique<Cell[]>(cap);
  for (std::size_t i = 0; i < cap; ++i) cells_[i].seq.store(i, std::memory_order_relaxed);
  mask_ = cap - 1;
}

template <typename T>
bool MpmcQueue<T>::try_push(const T& v) noexcept {
  std::size_t pos = tail_.load(std::memory_order_relaxed);
  for (;;) {
    Cell& c = cells_[pos & mask_];
    const std::size_t seq = c.seq.load(std::memory_order_acquire);
    const auto dif = static_cast<std::ptrdiff_t>(seq) - static_cast<std::ptrdiff_t>(pos);
    if (dif == 0) {
      if (tail_.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
        c.value = v;
        c.seq.store(pos + 1, std::memory_order_release);
        return true;
      }
    } else if (dif < 0) {
      return false;
    } else {
      pos = tail_.load(std::memory_order_relaxed);
    }
  }
}

template <typename T>
bool MpmcQueue<T>::try_pop(T& v) noexcept {
  std::size_t pos = head_.load(std::memory_order_relaxed);
  for (;;) {
    Cell& c = cells_[pos & mask_];
    const std::size_t seq = c.seq.load(std::memory_order_acquire);
    const auto dif = static_cast<std::ptrdiff_t>(seq) - static_cast<std::ptrdiff_t>(pos + 1);
    if (dif == 0) {
      if (head_.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
        v = c.value;
        c.seq.store(pos + mask_ + 1, std::memory_order_release);
        return true;
      }
    } else if (dif < 0) {
      return false;
    } else {
      pos = head_.load(std::memory_order_relaxed);
    }
  }
}

}  // namespace finhil::hil_io
