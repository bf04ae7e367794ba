#pragma once
// finhil::hil_io::rt — Publisher: the non-real-time side of the DDS hand-off.
//
// The real-time cycle pushes samples into SpscRing<T>s (wait-free, drops when full). A Publisher owns one
// worker thread that, every `period`, drains each registered ring in batches of at most `max_batch` and
// calls that channel's callback with a span of samples (the callback does the DDS write). Callbacks run on
// the worker thread only, one at a time, in registration order. Exceptions thrown by a callback are caught
// and counted (callback_errors) — the worker keeps running.
//
// Lifecycle: construct → add_channel() (any number, only before start()) → start() → … → stop(): wakes the
// worker at once, which drains every ring a final time (samples pushed before stop() was called are
// delivered), and joins. The destructor calls stop(). The producer must not push after stop() returns if
// it wants the samples delivered (they would simply stay in the ring).
//
// Nothing here is called from the real-time thread except through the ring itself.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "finhil/hil_io/rt/spsc_ring.hpp"

namespace finhil::hil_io::rt {

struct PublisherChannelStats {
  std::string name;
  std::uint64_t delivered = 0;        ///< samples handed to the callback
  std::uint64_t batches = 0;          ///< callback invocations
  std::uint64_t dropped = 0;          ///< samples the producer could not push (ring full)
  std::uint64_t callback_errors = 0;  ///< callback invocations that threw
  std::size_t max_backlog = 0;        ///< largest ring fill seen at the start of a drain
};

class Publisher {
 public:
  /// period: drain interval (> 0). Throws std::invalid_argument otherwise.
  explicit Publisher(std::chrono::nanoseconds period, std::string thread_name = "finhil-pub");
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// Register a ring and its batch callback. `ring` must outlive the Publisher. max_batch ≥ 1 (the batch
  /// buffer is allocated here). Only before start(); throws std::logic_error afterwards.
  template <class T>
  void add_channel(std::string name, SpscRing<T>& ring, std::function<void(std::span<const T>)> on_batch,
                   std::size_t max_batch = 256) {
    if (running_.load()) throw std::logic_error("rt::Publisher::add_channel: called after start()");
    if (max_batch == 0) throw std::invalid_argument("rt::Publisher::add_channel: max_batch must be >= 1");
    if (!on_batch) throw std::invalid_argument("rt::Publisher::add_channel: empty callback for " + name);
    channels_.push_back(
        std::make_unique<TypedChannel<T>>(std::move(name), ring, std::move(on_batch), max_batch));
  }

  void start();           ///< spawn the worker (once)
  void stop() noexcept;   ///< final drain + join; idempotent
  /// Drain every channel now on the calling thread (for use without start(), e.g. lockstep or tests).
  /// Must not be called while the worker runs. Returns the number of samples delivered.
  std::size_t drain_now();

  [[nodiscard]] bool running() const noexcept { return running_.load(); }
  [[nodiscard]] std::size_t channel_count() const noexcept { return channels_.size(); }
  [[nodiscard]] std::uint64_t wakeups() const noexcept { return wakeups_.load(std::memory_order_relaxed); }
  /// Sum of dropped samples over all channels (producer-side ring-full count).
  [[nodiscard]] std::uint64_t dropped() const noexcept;
  /// Snapshot of each channel's counters (thread-safe; counters are atomics).
  [[nodiscard]] std::vector<PublisherChannelStats> stats() const;

 private:
  struct Channel {
    explicit Channel(std::string n) : name(std::move(n)) {}
    virtual ~Channel() = default;
    virtual std::size_t drain() = 0;  // returns delivered samples
    [[nodiscard]] virtual std::uint64_t ring_dropped() const noexcept = 0;
    std::string name;
    std::atomic<std::uint64_t> delivered{0};
    std::atomic<std::uint64_t> batches{0};
    std::atomic<std::uint64_t> callback_errors{0};
    std::atomic<std::size_t> max_backlog{0};
  };

  template <class T>
  struct TypedChannel final : Channel {
    TypedChannel(std::string n, SpscRing<T>& r, std::function<void(std::span<const T>)> f, std::size_t mb)
        : Channel(std::move(n)), ring(r), fn(std::move(f)), buffer(mb) {}
    std::size_t drain() override {
      const std::size_t backlog = ring.size_approx();
      if (backlog > max_backlog.load(std::memory_order_relaxed))
        max_backlog.store(backlog, std::memory_order_relaxed);
      std::size_t total = 0;
      // Bounded: at most one ring's worth per wake-up so a fast producer cannot starve the other channels.
      while (total < ring.capacity()) {
        const std::size_t n = ring.pop_batch(buffer.data(), buffer.size());
        if (n == 0) break;
        total += n;
        batches.fetch_add(1, std::memory_order_relaxed);
        delivered.fetch_add(n, std::memory_order_relaxed);
        try {
          fn(std::span<const T>(buffer.data(), n));
        } catch (...) {
          callback_errors.fetch_add(1, std::memory_order_relaxed);
        }
      }
      return total;
    }
    [[nodiscard]] std::uint64_t ring_dropped() const noexcept override { return ring.dropped(); }
    SpscRing<T>& ring;
    std::function<void(std::span<const T>)> fn;
    std::vector<T> buffer;
  };

  void worker();
  std::size_t drain_all();

  std::chrono::nanoseconds period_;
  std::string thread_name_;
  std::vector<std::unique_ptr<Channel>> channels_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_requested_ = false;  // guarded by mutex_
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> wakeups_{0};
};

/// A ring big enough for a run of `ticks` rows with headroom: the next power of two ≥ ticks + 16, at least 1024,
/// at most 2^17 (the publisher drains it while the run goes on).
[[nodiscard]] inline std::size_t ring_capacity_for(std::size_t ticks) noexcept {
  std::size_t cap = 1024;
  while (cap < ticks + 16 && cap < (std::size_t{1} << 17)) cap <<= 1U;
  return cap;
}

/// The nodes' one way of publishing a series: every drained batch of rows becomes one `Batch` message (run_id,
/// a running batch_index, the rows converted by `to_sample`), handed to `write`. Batch is a DDS-generated type
/// (run_id(), batch_index(), samples()); nothing here depends on DDS. `run_id` and `batch_index` must outlive
/// the publisher. The callback runs on the publisher's thread (it allocates; the real-time side only pushes).
template <class Batch, class Row, class ToSample, class Write>
void add_batch_channel(Publisher& pub, std::string name, SpscRing<Row>& ring, std::size_t max_batch,
                       const std::string& run_id, std::uint32_t& batch_index, ToSample to_sample, Write write) {
  pub.add_channel<Row>(
      std::move(name), ring,
      [&run_id, &batch_index, to_sample, write](std::span<const Row> rows) {
        using Sample = std::decay_t<decltype(to_sample(rows.front()))>;
        std::vector<Sample> v;
        v.reserve(rows.size());
        for (const Row& w : rows) v.push_back(to_sample(w));
        Batch b;
        b.run_id(run_id);
        b.batch_index(batch_index++);
        b.samples(std::move(v));
        write(b);
      },
      max_batch);
}

}  // namespace finhil::hil_io::rt
