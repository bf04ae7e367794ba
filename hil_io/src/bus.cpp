// finhil::hil_io — the Bus base class (receive loop, filters, counters) and its load meter. The URI parser and
// the backend factory are in bus_factory.cpp.
#include "finhil/hil_io/bus.hpp"

#include "finhil/hil_io/bus_emulation.hpp"  // frame_bits_exact (the load meter)

#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <stdexcept>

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

SendResult Bus::account_send(long written, int err, const CanFrame& f) noexcept {
  if (written < 0) {
    if (err == EAGAIN || err == EWOULDBLOCK || err == ENOBUFS) {
      count_tx_dropped();
      return SendResult::kWouldBlock;
    }
    count_error();
    return SendResult::kError;
  }
  count_tx();
  record_load(monotonic_now_ns(), f);
  return SendResult::kOk;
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

}  // namespace finhil::hil_io
