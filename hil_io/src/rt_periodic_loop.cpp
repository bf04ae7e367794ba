// finhil::hil_io::rt — PeriodicLoop (real-time and lockstep cycle runtime).
#include <stdexcept>
#include <string>

#include "finhil/hil_io/rt/periodic_loop.hpp"

namespace finhil::hil_io::rt {

const char* to_string(TimeMode m) noexcept {
  switch (m) {
    case TimeMode::kRealTime: return "realtime";
    case TimeMode::kLockstep: return "lockstep";
  }
  return "?";
}

const char* to_string(OverrunPolicy p) noexcept {
  switch (p) {
    case OverrunPolicy::kSkip: return "skip";
    case OverrunPolicy::kCatchUp: return "catch_up";
  }
  return "?";
}

const char* to_string(RunResult r) noexcept {
  switch (r) {
    case RunResult::kBodyStopped: return "body_stopped";
    case RunResult::kStopRequested: return "stop_requested";
    case RunResult::kMaxCycles: return "max_cycles";
    case RunResult::kTimeout: return "timeout";
    case RunResult::kSourceStopped: return "source_stopped";
  }
  return "?";
}

void LoopConfig::validate() const {
  if (period_ns <= 0)
    throw std::invalid_argument("rt::LoopConfig: period_ns must be > 0, got " + std::to_string(period_ns));
  if (start_ns < 0)
    throw std::invalid_argument("rt::LoopConfig: start_ns must be >= 0, got " + std::to_string(start_ns));
  if (lockstep_timeout_ns <= 0)
    throw std::invalid_argument("rt::LoopConfig: lockstep_timeout_ns must be > 0, got " +
                                std::to_string(lockstep_timeout_ns));
}

PeriodicLoop::PeriodicLoop(const LoopConfig& config, Clock& clock)
    : config_(config), mode_(TimeMode::kRealTime), clock_(&clock) {
  config_.validate();
  miss_threshold_ = config_.miss_threshold_ns < 0 ? config_.period_ns / 2 : config_.miss_threshold_ns;
}

PeriodicLoop::PeriodicLoop(const LoopConfig& config, Clock& clock, CycleTrigger& trigger)
    : PeriodicLoop(config, clock) {
  trigger_ = &trigger;
  trigger_timeout_ = config_.trigger_timeout_ns < 0 ? config_.period_ns / 2 : config_.trigger_timeout_ns;
}

PeriodicLoop::PeriodicLoop(const LoopConfig& config, TickSource& source, Clock* clock)
    : config_(config), mode_(TimeMode::kLockstep), clock_(clock), source_(&source) {
  config_.validate();
  if (clock_ == nullptr) clock_ = &own_clock_;
  miss_threshold_ = config_.miss_threshold_ns < 0 ? config_.period_ns / 2 : config_.miss_threshold_ns;
}

StepResult PeriodicLoop::begin_cycle(CycleInfo& info) noexcept {
  const std::int64_t period = config_.period_ns;
  info.period_ns = period;
  info.mode = mode_;
  info.cycle_count = stats_.cycles;

  if (mode_ == TimeMode::kRealTime) {
    if (!started_) {
      origin_ns_ = config_.start_ns != 0 ? config_.start_ns : clock_->now_ns() + period;
      next_tick_ = 0;
      started_ = true;
    }
    const std::int64_t deadline = origin_ns_ + static_cast<std::int64_t>(next_tick_) * period;
    if (trigger_ == nullptr) {
      clock_->sleep_until_ns(deadline);
    } else {
      const TriggerWait w = trigger_->wait_trigger(next_tick_, deadline + trigger_timeout_);
      if (w == TriggerWait::kStop) return StepResult::kStopped;
      if (w == TriggerWait::kTriggered) {
        ++stats_.triggered;
      } else {
        ++stats_.trigger_timeouts;
      }
    }
    const std::int64_t wake = clock_->now_ns();
    info.tick = next_tick_;
    info.t_ns = static_cast<std::int64_t>(next_tick_) * period;
    info.deadline_ns = deadline;
    info.wake_ns = wake;
    info.lateness_ns = wake - deadline;
    info.skipped_before = pending_skip_;
    pending_skip_ = 0;
    return StepResult::kRan;
  }

  // Lockstep: wait for the external event.
  for (;;) {
    const TickEvent ev = source_->wait_tick(config_.lockstep_timeout_ns);
    if (ev.status == TickEvent::Status::kStop) return StepResult::kStopped;
    if (ev.status == TickEvent::Status::kTimeout) {
      ++stats_.timeouts;
      return StepResult::kTimeout;
    }
    if (started_ && ev.tick < next_tick_) {
      ++stats_.stale_ticks;
      continue;
    }
    std::uint64_t skipped = 0;
    if (started_ && ev.tick > next_tick_) skipped = ev.tick - next_tick_;
    started_ = true;
    stats_.skipped_ticks += skipped;
    next_tick_ = ev.tick + 1;
    const std::int64_t wake = clock_->now_ns();
    info.tick = ev.tick;
    info.t_ns = static_cast<std::int64_t>(ev.tick) * period;
    info.deadline_ns = wake;
    info.wake_ns = wake;
    info.lateness_ns = 0;
    info.skipped_before = skipped;
    return StepResult::kRan;
  }
}

void PeriodicLoop::end_cycle(const CycleInfo& info) noexcept {
  const std::int64_t end = clock_->now_ns();
  stats_.compute.record(end - info.wake_ns);
  ++stats_.cycles;
  if (mode_ == TimeMode::kLockstep) return;

  const std::int64_t period = config_.period_ns;
  stats_.lateness.record(info.lateness_ns);
  const bool overrun = end > info.deadline_ns + period;
  const bool late = info.lateness_ns > miss_threshold_;
  if (overrun) ++stats_.overruns;
  if (late) ++stats_.late_wakeups;
  if (overrun || late) ++stats_.deadline_misses;

  std::uint64_t next = info.tick + 1;
  if (config_.overrun == OverrunPolicy::kSkip && end >= origin_ns_ + static_cast<std::int64_t>(next) * period) {
    // Most recent tick already due: j = floor((end − d_0) / period) ≥ next.
    const auto due = static_cast<std::uint64_t>((end - origin_ns_) / period);
    if (due > next) {
      pending_skip_ = due - next;
      stats_.skipped_ticks += pending_skip_;
      next = due;
    }
  }
  next_tick_ = next;
}

CycleStatsSummary PeriodicLoop::summary() const noexcept {
  CycleStatsSummary s;
  s.cycles = stats_.cycles;
  s.deadline_misses = stats_.deadline_misses;
  s.overruns = stats_.overruns;
  s.late_wakeups = stats_.late_wakeups;
  s.skipped_ticks = stats_.skipped_ticks;
  s.timeouts = stats_.timeouts;
  s.trigger_timeouts = stats_.trigger_timeouts;
  s.lateness = summarize(stats_.lateness);
  s.compute = summarize(stats_.compute);
  return s;
}

}  // namespace finhil::hil_io::rt
