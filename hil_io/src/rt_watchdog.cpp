// finhil::hil_io::rt — watchdog and latency matching.
#include <stdexcept>
#include <string>

#include "finhil/hil_io/rt/watchdog.hpp"

namespace finhil::hil_io::rt {

const char* to_string(WatchdogState s) noexcept {
  switch (s) {
    case WatchdogState::kDisarmed: return "disarmed";
    case WatchdogState::kArmed: return "armed";
    case WatchdogState::kTripped: return "tripped";
  }
  return "?";
}

void WatchdogConfig::validate() const {
  if (timeout_ns <= 0)
    throw std::invalid_argument("rt::WatchdogConfig: timeout_ns must be > 0, got " + std::to_string(timeout_ns));
}

Watchdog::Watchdog(const WatchdogConfig& config) : config_(config) { config_.validate(); }

void Watchdog::arm(std::int64_t now_ns) noexcept {
  state_ = WatchdogState::kArmed;
  last_valid_ = now_ns;
}

void Watchdog::disarm() noexcept { state_ = WatchdogState::kDisarmed; }

WatchdogEvent Watchdog::feed(std::int64_t now_ns) noexcept {
  last_valid_ = now_ns;
  if (state_ == WatchdogState::kTripped && !config_.latching) {
    state_ = WatchdogState::kArmed;
    return WatchdogEvent::kRecovered;
  }
  return WatchdogEvent::kNone;
}

WatchdogEvent Watchdog::update(std::int64_t now_ns) noexcept {
  if (state_ == WatchdogState::kArmed && now_ns - last_valid_ > config_.timeout_ns) {
    state_ = WatchdogState::kTripped;
    last_trip_ = now_ns;
    ++trips_;
    return WatchdogEvent::kTripped;
  }
  return WatchdogEvent::kNone;
}

void Watchdog::reset(std::int64_t now_ns) noexcept {
  state_ = WatchdogState::kArmed;
  last_valid_ = now_ns;
}

void LatencyMatcher::stimulus(std::uint32_t seq, std::int64_t t_ns) noexcept {
  Slot& s = slots_[seq % kSlots];
  if (s.pending) ++unanswered_;
  s = Slot{t_ns, seq, true};
}

bool LatencyMatcher::response(std::uint32_t seq, std::int64_t t_ns) noexcept {
  Slot& s = slots_[seq % kSlots];
  if (!s.pending || s.seq != seq) {
    ++unmatched_;
    return false;
  }
  s.pending = false;
  stats_.record(s.t_ns, t_ns);
  return true;
}

void LatencyMatcher::stimulus(std::int64_t t_ns) noexcept {
  if (latest_.pending) ++unanswered_;
  latest_ = Slot{t_ns, 0, true};
}

bool LatencyMatcher::response(std::int64_t t_ns) noexcept {
  if (!latest_.pending) {
    ++unmatched_;
    return false;
  }
  latest_.pending = false;
  stats_.record(latest_.t_ns, t_ns);
  return true;
}

void LatencyMatcher::reset() noexcept { *this = LatencyMatcher{}; }

}  // namespace finhil::hil_io::rt
