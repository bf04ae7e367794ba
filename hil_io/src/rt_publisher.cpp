// finhil::hil_io::rt — Publisher worker thread.
#include <pthread.h>

#include "finhil/hil_io/rt/publisher.hpp"

namespace finhil::hil_io::rt {

Publisher::Publisher(std::chrono::nanoseconds period, std::string thread_name)
    : period_(period), thread_name_(std::move(thread_name)) {
  if (period_.count() <= 0)
    throw std::invalid_argument("rt::Publisher: period must be > 0 ns, got " + std::to_string(period_.count()));
}

Publisher::~Publisher() { stop(); }

void Publisher::start() {
  if (running_.load()) throw std::logic_error("rt::Publisher::start: already started");
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_requested_ = false;
  }
  running_.store(true);
  thread_ = std::thread([this] { worker(); });
  if (!thread_name_.empty()) {
    const std::string n = thread_name_.substr(0, 15);  // Linux limit: 16 bytes with the NUL
    ::pthread_setname_np(thread_.native_handle(), n.c_str());
  }
}

void Publisher::stop() noexcept {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_requested_ = true;
  }
  cv_.notify_all();
  thread_.join();
  running_.store(false);
}

std::size_t Publisher::drain_now() {
  if (running_.load()) throw std::logic_error("rt::Publisher::drain_now: the worker thread is running");
  return drain_all();
}

std::size_t Publisher::drain_all() {
  std::size_t n = 0;
  for (auto& c : channels_) n += c->drain();
  return n;
}

void Publisher::worker() {
  auto next = std::chrono::steady_clock::now() + period_;
  for (;;) {
    bool stopping = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      stopping = cv_.wait_until(lock, next, [this] { return stop_requested_; });
    }
    wakeups_.fetch_add(1, std::memory_order_relaxed);
    drain_all();  // on stop: the final drain (everything pushed before stop() is in the rings)
    if (stopping) return;
    next += period_;
    const auto now = std::chrono::steady_clock::now();
    if (next < now) next = now + period_;  // fell behind (slow callback): do not burst
  }
}

std::uint64_t Publisher::dropped() const noexcept {
  std::uint64_t n = 0;
  for (const auto& c : channels_) n += c->ring_dropped();
  return n;
}

std::vector<PublisherChannelStats> Publisher::stats() const {
  std::vector<PublisherChannelStats> out;
  out.reserve(channels_.size());
  for (const auto& c : channels_) {
    PublisherChannelStats s;
    s.name = c->name;
    s.delivered = c->delivered.load(std::memory_order_relaxed);
    s.batches = c->batches.load(std::memory_order_relaxed);
    s.dropped = c->ring_dropped();
    s.callback_errors = c->callback_errors.load(std::memory_order_relaxed);
    s.max_backlog = c->max_backlog.load(std::memory_order_relaxed);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace finhil::hil_io::rt
