#pragma once
// finhil::hil_io::rt — the cycle runtime of every node: one body, two time modes.
//
//   Real time  (TimeMode::kRealTime): ticks come from a Clock (MonotonicClock in production, ManualClock in
//              tests). Deadline of tick k: d_k = start_ns + k·period_ns, slept to with an absolute-deadline
//              sleep (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)).
//   Triggered  real time with a CycleTrigger: the cycle of tick k starts when tick k's trigger (its SYNC or
//              sensor frame) arrives, like a CANopen SYNC-driven drive; the Clock is the timeout: without a
//              trigger by d_k + trigger_timeout_ns the cycle runs on the clock (counted in trigger_timeouts).
//   Lockstep   (TimeMode::kLockstep): ticks come from a TickSource — an external event such as the arrival
//              of a SYNC(k) frame (controller), or "the previous cycle finished" (plant, the time master).
//              Virtual time of tick k is k·period_ns; nothing sleeps on the clock.
//
// The body is the same in both modes: `CycleAction body(const CycleInfo&)`; it reads the tick index and the
// scenario time `t_ns` from CycleInfo and never looks at a clock itself.
//
// Definitions (all per executed cycle k, real-time mode; W = wake time, E = time the body returned):
//   lateness      L_k = W_k − d_k  (≥ 0 with a real clock; recorded in stats().lateness).
//   compute time  C_k = E_k − W_k  (recorded in stats().compute, both modes).
//   overrun       E_k > d_k + period_ns — the body was still running when the next tick was due.
//   late wake-up  L_k > miss_threshold_ns (default period/2).
//   deadline miss a cycle that overran OR woke late (each cycle counted at most once).
//   skipped tick  a tick that was never executed (OverrunPolicy::kSkip, or a gap in lockstep tick numbers).
//
// Overrun policy (real time), applied when the next deadline d_{k+1} is already past on return of the body:
//   kSkip    (default) run the most recent due tick j = max{ j : d_j ≤ now } immediately and drop
//            k+1 … j−1 (counted in skipped_ticks). The schedule stays on the original grid, at most one late
//            cycle follows an overrun, and t_ns always matches the slot the cycle runs in.
//   kCatchUp run every tick k+1, k+2, … back to back without sleeping until the schedule is caught up;
//            no tick is lost but the following cycles run late (burst). Use only when every tick matters.
//
// Thread model: run()/step() from one thread (the real-time thread). stats() is owned by that thread; copy
// summary() out (e.g. through an SpscRing) for status messages.
#include <atomic>
#include <cstdint>

#include "finhil/hil_io/rt/clock.hpp"
#include "finhil/hil_io/rt/histogram.hpp"

namespace finhil::hil_io::rt {

enum class TimeMode : std::uint8_t { kRealTime, kLockstep };
enum class OverrunPolicy : std::uint8_t { kSkip, kCatchUp };

[[nodiscard]] const char* to_string(TimeMode m) noexcept;
[[nodiscard]] const char* to_string(OverrunPolicy p) noexcept;

struct LoopConfig {
  std::int64_t period_ns = kNsPerMs;        ///< > 0
  std::int64_t miss_threshold_ns = -1;      ///< lateness above which a cycle is a miss; < 0 → period_ns / 2
  OverrunPolicy overrun = OverrunPolicy::kSkip;
  /// Real time: absolute first deadline on the Clock's time line (e.g. realtime_to_monotonic_ns(start_at)).
  /// 0 → "now + period_ns" at the first step().
  std::int64_t start_ns = 0;
  std::uint64_t max_cycles = 0;             ///< stop run() after this many executed cycles; 0 = unlimited
  /// Lockstep: how long to wait for one tick event; on expiry the wait counts as a timeout.
  std::int64_t lockstep_timeout_ns = 100 * kNsPerMs;
  /// Triggered real time: the cycle of tick k runs on the clock when no trigger came by d_k + this; < 0 →
  /// period_ns / 2.
  std::int64_t trigger_timeout_ns = -1;
  /// Lockstep: end run() with RunResult::kTimeout on the first timeout (true) or keep waiting (false).
  bool stop_on_timeout = true;

  /// Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
};

/// What the body is told about the cycle it runs.
struct CycleInfo {
  std::uint64_t tick = 0;          ///< k (first tick 0); jumps over skipped ticks
  std::int64_t t_ns = 0;           ///< scenario time of the tick: k · period_ns
  std::int64_t period_ns = 0;
  std::int64_t deadline_ns = 0;    ///< real time: d_k on the Clock's line; lockstep: wake time
  std::int64_t wake_ns = 0;        ///< Clock (real time) / monotonic (lockstep) time the cycle started
  std::int64_t lateness_ns = 0;    ///< wake − deadline (0 in lockstep)
  std::uint64_t skipped_before = 0;  ///< ticks dropped right before this one
  std::uint64_t cycle_count = 0;   ///< cycles executed before this one
  TimeMode mode = TimeMode::kRealTime;
};

enum class CycleAction : std::uint8_t { kContinue, kStop };

/// Result of one lockstep wait.
struct TickEvent {
  enum class Status : std::uint8_t { kTick, kTimeout, kStop };
  Status status = Status::kTimeout;
  std::uint64_t tick = 0;          ///< tick index carried by the event (e.g. SYNC counter), for kTick
};

/// The external event that drives lockstep. Implementations block (e.g. poll() on a CAN socket for the SYNC
/// frame) for at most timeout_ns. Called from the cycle thread only.
class TickSource {
 public:
  TickSource() = default;
  TickSource(const TickSource&) = delete;
  TickSource& operator=(const TickSource&) = delete;
  virtual ~TickSource() = default;
  [[nodiscard]] virtual TickEvent wait_tick(std::int64_t timeout_ns) noexcept = 0;
};

/// The time master's tick source: every call immediately yields the next tick 0, 1, 2, … (the plant in
/// lockstep advances as soon as its previous cycle — which itself waited for the amplifier frame — is done).
class FreeRunningTickSource final : public TickSource {
 public:
  explicit FreeRunningTickSource(std::uint64_t first_tick = 0) noexcept : next_(first_tick) {}
  [[nodiscard]] TickEvent wait_tick(std::int64_t /*timeout_ns*/) noexcept override {
    return TickEvent{TickEvent::Status::kTick, next_++};
  }

 private:
  std::uint64_t next_;
};

/// Result of one wait for a cycle trigger.
enum class TriggerWait : std::uint8_t {
  kTriggered,  ///< the trigger of the awaited tick (or of a later one) has arrived
  kTimeout,    ///< no trigger: the clock reached the timeout, or the source knows it will not come (a later
               ///< tick's trigger arrived); the cycle runs now
  kStop,       ///< the trigger source ended (the run is over)
};

/// The event that starts a real-time cycle: e.g. the arrival of tick k's SYNC or sensor frame. Called from the
/// cycle thread only; implementations block (e.g. in epoll on the bus socket) no longer than until_ns.
class CycleTrigger {
 public:
  CycleTrigger() = default;
  CycleTrigger(const CycleTrigger&) = delete;
  CycleTrigger& operator=(const CycleTrigger&) = delete;
  virtual ~CycleTrigger() = default;
  /// Wait until the trigger of a tick ≥ `tick` has arrived (return at once if it already has) or the loop's
  /// Clock reaches `until_ns`.                                                               // real-time
  [[nodiscard]] virtual TriggerWait wait_trigger(std::uint64_t tick, std::int64_t until_ns) noexcept = 0;
};

/// The 64-bit tick nearest to `near` whose low 16 bits are `tick16` (frames carry 16-bit ticks).
[[nodiscard]] constexpr std::uint64_t unwrap_tick16(std::uint64_t near, std::uint16_t tick16) noexcept {
  const auto d = static_cast<std::int16_t>(static_cast<std::uint16_t>(tick16 - static_cast<std::uint16_t>(near)));
  const auto t = static_cast<std::int64_t>(near) + d;
  return t < 0 ? 0 : static_cast<std::uint64_t>(t);
}

struct CycleStats {
  LogLinearHistogram lateness;     ///< L_k [ns], real time only
  LogLinearHistogram compute;      ///< C_k [ns], both modes (monotonic clock in lockstep)
  std::uint64_t cycles = 0;        ///< executed cycles
  std::uint64_t deadline_misses = 0;
  std::uint64_t overruns = 0;
  std::uint64_t late_wakeups = 0;
  std::uint64_t skipped_ticks = 0;
  std::uint64_t timeouts = 0;      ///< lockstep waits that expired
  std::uint64_t stale_ticks = 0;   ///< lockstep events whose tick was not newer than the last one (ignored)
  std::uint64_t triggered = 0;       ///< triggered real time: cycles started by their trigger
  std::uint64_t trigger_timeouts = 0;  ///< triggered real time: cycles run on the clock (no trigger in time)
};

/// Trivially copyable digest for status/telemetry (push it through an SpscRing).
struct CycleStatsSummary {
  std::uint64_t cycles = 0;
  std::uint64_t deadline_misses = 0;
  std::uint64_t overruns = 0;
  std::uint64_t late_wakeups = 0;
  std::uint64_t skipped_ticks = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t trigger_timeouts = 0;
  HistogramSummary lateness;
  HistogramSummary compute;
};

enum class StepResult : std::uint8_t { kRan, kTimeout, kStopped };
enum class RunResult : std::uint8_t { kBodyStopped, kStopRequested, kMaxCycles, kTimeout, kSourceStopped };
[[nodiscard]] const char* to_string(RunResult r) noexcept;

class PeriodicLoop {
 public:
  /// Real-time mode on `clock` (which must outlive the loop). Throws std::invalid_argument on a bad config.
  PeriodicLoop(const LoopConfig& config, Clock& clock);
  /// Triggered real-time mode: tick k's cycle starts on `trigger`, at the latest at d_k + trigger_timeout_ns
  /// of `clock` (both must outlive the loop).
  PeriodicLoop(const LoopConfig& config, Clock& clock, CycleTrigger& trigger);
  /// Lockstep mode driven by `source` (must outlive the loop); `clock` only times the body (default:
  /// an internal MonotonicClock).
  PeriodicLoop(const LoopConfig& config, TickSource& source, Clock* clock = nullptr);

  PeriodicLoop(const PeriodicLoop&) = delete;
  PeriodicLoop& operator=(const PeriodicLoop&) = delete;

  /// Run cycles until the body returns kStop, *stop becomes true, max_cycles are done, or (lockstep) the
  /// source stops / times out (stop_on_timeout). `stop` is checked before every cycle.       // real-time
  template <class Body>
  RunResult run(Body&& body, const std::atomic<bool>* stop = nullptr) {
    for (;;) {
      if (stop != nullptr && stop->load(std::memory_order_relaxed)) return RunResult::kStopRequested;
      if (config_.max_cycles != 0 && stats_.cycles >= config_.max_cycles) return RunResult::kMaxCycles;
      CycleAction action = CycleAction::kContinue;
      const StepResult r = step([&](const CycleInfo& info) { action = body(info); });
      if (r == StepResult::kStopped) return RunResult::kSourceStopped;
      if (r == StepResult::kTimeout) {
        if (config_.stop_on_timeout) return RunResult::kTimeout;
        continue;
      }
      if (action == CycleAction::kStop) return RunResult::kBodyStopped;
    }
  }

  /// Wait for the next tick, run `body(const CycleInfo&)` once, record the statistics.     // real-time
  template <class Body>
  StepResult step(Body&& body) {
    CycleInfo info;
    const StepResult r = begin_cycle(info);
    if (r != StepResult::kRan) return r;
    body(static_cast<const CycleInfo&>(info));
    end_cycle(info);
    return StepResult::kRan;
  }

  /// The two halves of step() for callers that cannot pass a callable.                     // real-time
  StepResult begin_cycle(CycleInfo& info) noexcept;
  void end_cycle(const CycleInfo& info) noexcept;

  [[nodiscard]] TimeMode mode() const noexcept { return mode_; }
  [[nodiscard]] const LoopConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::int64_t miss_threshold_ns() const noexcept { return miss_threshold_; }
  [[nodiscard]] bool triggered() const noexcept { return trigger_ != nullptr; }
  [[nodiscard]] const CycleStats& stats() const noexcept { return stats_; }
  [[nodiscard]] CycleStatsSummary summary() const noexcept;                                 // real-time
  void reset_stats() noexcept { stats_ = CycleStats{}; }

 private:
  LoopConfig config_;
  TimeMode mode_;
  Clock* clock_;
  TickSource* source_ = nullptr;
  CycleTrigger* trigger_ = nullptr;
  MonotonicClock own_clock_;
  std::int64_t miss_threshold_ = 0;
  std::int64_t trigger_timeout_ = 0;
  CycleStats stats_;
  bool started_ = false;
  std::uint64_t next_tick_ = 0;     // real time: tick to run next; lockstep: lowest acceptable tick
  std::int64_t origin_ns_ = 0;      // real time: d_0
  std::uint64_t pending_skip_ = 0;
};

}  // namespace finhil::hil_io::rt
