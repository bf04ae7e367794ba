#pragma once
// finhil::hil_io::rt — lock-free single-producer / single-consumer ring (the real-time → DDS hand-off).
//
// - Fixed capacity, a power of two, chosen at construction (the only allocation; none afterwards).
// - T trivially copyable (samples are copied in and out by value).
// - push() and pop() are wait-free: a bounded number of instructions, no locks, no syscalls. The producer
//   owns `head_`, the consumer owns `tail_`; each publishes its index with a release store and reads the
//   other's with an acquire load, so the element write happens-before its read. Each side caches the
//   other's index to avoid touching the shared cache line on every call.
// - Exactly one producer thread and one consumer thread (they may be the same thread). Any thread may read
//   size_approx(), dropped(), pushed().
// - A failed push (ring full) drops the new sample and counts it in dropped(): the real-time side never
//   blocks or overwrites what the consumer may be reading.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace finhil::hil_io::rt {

inline constexpr std::size_t kCacheLine = 64;

template <class T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing<T>: T must be trivially copyable");
  static_assert(std::is_default_constructible_v<T>, "SpscRing<T>: T must be default constructible");

 public:
  using value_type = T;

  /// capacity: a power of two ≥ 2. Throws std::invalid_argument otherwise.
  explicit SpscRing(std::size_t capacity)
      : capacity_(check_capacity(capacity)), mask_(capacity - 1), slots_(new T[capacity]) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // ---- producer side ----
  /// Append a copy of v; false (and dropped() + 1) when full.                              // real-time
  bool push(const T& v) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= capacity_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= capacity_) {
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head & mask_] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // ---- consumer side ----
  /// Remove the oldest element into out; false when empty.                                 // real-time
  bool pop(T& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Remove up to max elements into out[0..n); returns n. One acquire and one release per batch. // real-time
  std::size_t pop_batch(T* out, std::size_t max) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    head_cache_ = head_.load(std::memory_order_acquire);
    const std::uint64_t avail = head_cache_ - tail;
    const std::size_t n = avail < max ? static_cast<std::size_t>(avail) : max;
    for (std::size_t i = 0; i < n; ++i) out[i] = slots_[(tail + i) & mask_];
    tail_.store(tail + n, std::memory_order_release);
    return n;
  }

  // ---- any thread ----
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// Elements in the ring at some instant during the call (exact when both sides are quiescent).
  [[nodiscard]] std::size_t size_approx() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    return head >= tail ? static_cast<std::size_t>(head - tail) : 0;
  }
  [[nodiscard]] bool empty_approx() const noexcept { return size_approx() == 0; }
  /// Samples successfully pushed / dropped because the ring was full, since construction.
  [[nodiscard]] std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  static std::size_t check_capacity(std::size_t c) {
    if (c < 2 || (c & (c - 1)) != 0)
      throw std::invalid_argument("rt::SpscRing: capacity must be a power of two >= 2, got " +
                                  std::to_string(c));
    return c;
  }

  const std::size_t capacity_;
  const std::uint64_t mask_;
  const std::unique_ptr<T[]> slots_;
  // Producer-owned line.
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;
  std::atomic<std::uint64_t> dropped_{0};
  // Consumer-owned line.
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;  // (the class is 64-byte aligned, so its size pads this line)
};

}  // namespace finhil::hil_io::rt
