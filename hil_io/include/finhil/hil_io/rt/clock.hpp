#pragma once
// finhil::hil_io::rt — clocks for the real-time runtime.
//
// All times are signed 64-bit nanoseconds. "Monotonic" is CLOCK_MONOTONIC (never steps, what the cycle timer
// uses); "realtime" is CLOCK_REALTIME (wall clock, what CAN frame timestamps and run-control start times use).
//
// `Clock` is the injectable time source of PeriodicLoop: MonotonicClock for production, ManualClock for
// deterministic tests (time only moves when the test or a sleep moves it).
#include <cstdint>
#include <ctime>

namespace finhil::hil_io::rt {

inline constexpr std::int64_t kNsPerUs = 1'000;
inline constexpr std::int64_t kNsPerMs = 1'000'000;
inline constexpr std::int64_t kNsPerS = 1'000'000'000;

/// CLOCK_MONOTONIC now [ns].                                                            // real-time
[[nodiscard]] std::int64_t monotonic_ns() noexcept;
/// Lockstep waits: how long a waiter polls without blocking (cooperatively, see spin_pause) after its last
/// frame before it sleeps in epoll. FINHIL_LOCKSTEP_SPIN_US, default 0 = always block: spinning gains ≈ 20 %
/// on an idle 2-core VM (docs/nodes.md "Performance") but starves the peer when the cores are shared with
/// other work (a parallel build: 2.7× instead of 11×), which is the normal state of a CI machine. Setup only.
[[nodiscard]] std::int64_t lockstep_spin_budget_ns() noexcept;
/// One turn of a cooperative spin: hands the CPU to a runnable thread on this core (sched_yield) and returns
/// at once when there is none, so two spinning waiters on one core still let the peer they wait for run.
void spin_pause() noexcept;                                                              // real-time
/// CLOCK_REALTIME now [ns since the Unix epoch].                                        // real-time
[[nodiscard]] std::int64_t realtime_ns() noexcept;
/// Convert a CLOCK_REALTIME instant (e.g. a run-control "start at") into CLOCK_MONOTONIC, using the current
/// offset between the two clocks (sampled now; accurate to a few hundred ns).            // real-time
[[nodiscard]] std::int64_t realtime_to_monotonic_ns(std::int64_t realtime_instant_ns) noexcept;
/// The inverse of realtime_to_monotonic_ns.                                             // real-time
[[nodiscard]] std::int64_t monotonic_to_realtime_ns(std::int64_t monotonic_instant_ns) noexcept;

[[nodiscard]] constexpr timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  if (ts.tv_nsec < 0) {  // floor division for negative instants
    ts.tv_nsec += kNsPerS;
    ts.tv_sec -= 1;
  }
  return ts;
}
[[nodiscard]] constexpr std::int64_t from_timespec(const timespec& ts) noexcept {
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
}

/// Sleep until the absolute CLOCK_MONOTONIC instant (clock_nanosleep TIMER_ABSTIME, restarted on EINTR).
/// Returns immediately when the instant is already past.                                // real-time
void sleep_until_monotonic_ns(std::int64_t deadline_ns) noexcept;

/// Time source of a PeriodicLoop.
class Clock {
 public:
  Clock() = default;
  Clock(const Clock&) = delete;
  Clock& operator=(const Clock&) = delete;
  virtual ~Clock() = default;
  /// Current time [ns] on this clock's time line.                                       // real-time
  [[nodiscard]] virtual std::int64_t now_ns() noexcept = 0;
  /// Block until now_ns() >= deadline_ns (absolute). Returns at once if already past.   // real-time
  virtual void sleep_until_ns(std::int64_t deadline_ns) noexcept = 0;
};

/// CLOCK_MONOTONIC + clock_nanosleep(TIMER_ABSTIME).
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() noexcept override { return monotonic_ns(); }
  void sleep_until_ns(std::int64_t deadline_ns) noexcept override { sleep_until_monotonic_ns(deadline_ns); }
};

/// Deterministic fake clock for tests and simulations. Single-threaded (not synchronised).
/// - now_ns() returns the stored time; advance_ns() moves it (e.g. a test body "spending" compute time).
/// - sleep_until_ns(d) sets time to max(now, d) + wake_delay_ns() when it had to wait (a scripted wake-up
///   latency, default 0), or leaves it unchanged when d is already past (no sleep, like clock_nanosleep).
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_ns = 0) noexcept : now_(start_ns) {}
  [[nodiscard]] std::int64_t now_ns() noexcept override { return now_; }
  void sleep_until_ns(std::int64_t deadline_ns) noexcept override {
    ++sleeps_;
    if (deadline_ns > now_) {
      now_ = deadline_ns + wake_delay_;
      ++waits_;
    }
  }
  void advance_ns(std::int64_t dt_ns) noexcept { now_ += dt_ns; }
  void set_ns(std::int64_t t_ns) noexcept { now_ = t_ns; }
  /// Lateness added to every sleep that actually waited (until changed).
  void set_wake_delay_ns(std::int64_t d) noexcept { wake_delay_ = d; }
  [[nodiscard]] std::int64_t wake_delay_ns() const noexcept { return wake_delay_; }
  [[nodiscard]] std::uint64_t sleep_calls() const noexcept { return sleeps_; }
  [[nodiscard]] std::uint64_t waits() const noexcept { return waits_; }

 private:
  std::int64_t now_ = 0;
  std::int64_t wake_delay_ = 0;
  std::uint64_t sleeps_ = 0;
  std::uint64_t waits_ = 0;
};

}  // namespace finhil::hil_io::rt
