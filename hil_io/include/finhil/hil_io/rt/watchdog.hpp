#pragma once
// finhil::hil_io::rt — input watchdog and latency statistics. Pure: time is passed in (any time line, ns).
//
// Watchdog (the plant's amplifier-frame watchdog, default 20 ms):
//   kDisarmed --arm(t)--> kArmed --(update(t) with t − last_valid > timeout)--> kTripped
//   kTripped --feed(t)--> kArmed (only when latching == false; returns kRecovered)   --reset(t)--> kArmed
//   any --disarm()--> kDisarmed
// feed(t) marks a valid input at t. arm(t) starts the timer as if an input had arrived at t. Input exactly
// `timeout` after the previous one does not trip (strictly greater). Trips are reported once (kTripped event)
// so the caller can emit its fault frame once.
#include <array>
#include <cstdint>

#include "finhil/hil_io/rt/histogram.hpp"

namespace finhil::hil_io::rt {

enum class WatchdogState : std::uint8_t { kDisarmed, kArmed, kTripped };
enum class WatchdogEvent : std::uint8_t { kNone, kTripped, kRecovered };
[[nodiscard]] const char* to_string(WatchdogState s) noexcept;

struct WatchdogConfig {
  std::int64_t timeout_ns = 20'000'000;  ///< > 0
  bool latching = true;                  ///< a trip holds until reset() (true) or the next feed() (false)
  void validate() const;                 ///< throws std::invalid_argument naming the field
};

class Watchdog {
 public:
  explicit Watchdog(const WatchdogConfig& config = {});

  void arm(std::int64_t now_ns) noexcept;                       // real-time
  void disarm() noexcept;                                       // real-time
  /// A valid input arrived at now_ns.                                                      // real-time
  WatchdogEvent feed(std::int64_t now_ns) noexcept;
  /// Evaluate at now_ns (call every cycle).                                                // real-time
  WatchdogEvent update(std::int64_t now_ns) noexcept;
  /// Clear a (latched) trip: back to kArmed with the timer restarted at now_ns.            // real-time
  void reset(std::int64_t now_ns) noexcept;

  [[nodiscard]] WatchdogState state() const noexcept { return state_; }
  [[nodiscard]] bool tripped() const noexcept { return state_ == WatchdogState::kTripped; }
  /// Output enable for the guarded actuator: armed and not tripped.
  [[nodiscard]] bool ok() const noexcept { return state_ == WatchdogState::kArmed; }
  [[nodiscard]] std::int64_t last_valid_ns() const noexcept { return last_valid_; }
  [[nodiscard]] std::int64_t silence_ns(std::int64_t now_ns) const noexcept { return now_ns - last_valid_; }
  [[nodiscard]] std::uint64_t trip_count() const noexcept { return trips_; }
  [[nodiscard]] std::int64_t last_trip_ns() const noexcept { return last_trip_; }
  [[nodiscard]] const WatchdogConfig& config() const noexcept { return config_; }

 private:
  WatchdogConfig config_;
  WatchdogState state_ = WatchdogState::kDisarmed;
  std::int64_t last_valid_ = 0;
  std::int64_t last_trip_ = 0;
  std::uint64_t trips_ = 0;
};

/// Latency statistics from (start, end) timestamp pairs, e.g. sensor-frame → amplifier-frame CAN timestamps.
class LatencyStats {
 public:
  /// Record end − start [ns]; negative differences (clock skew, mis-pairing) go to negatives(). // real-time
  void record(std::int64_t start_ns, std::int64_t end_ns) noexcept { hist_.record(end_ns - start_ns); }
  void reset() noexcept { hist_.reset(); }
  [[nodiscard]] const LogLinearHistogram& histogram() const noexcept { return hist_; }
  [[nodiscard]] std::int64_t p50_ns() const noexcept { return hist_.percentile(0.50); }
  [[nodiscard]] std::int64_t p99_ns() const noexcept { return hist_.percentile(0.99); }
  [[nodiscard]] std::int64_t max_ns() const noexcept { return hist_.max(); }
  [[nodiscard]] std::uint64_t count() const noexcept { return hist_.count(); }
  [[nodiscard]] std::uint64_t negatives() const noexcept { return hist_.negatives(); }
  [[nodiscard]] HistogramSummary summary() const noexcept { return summarize(hist_); }

 private:
  LogLinearHistogram hist_;
};

/// Pairs stimuli with responses and records the latency between them.
///  - Sequenced: stimulus(seq, t) … response(seq, t'): records t' − t for the stimulus with the same
///    sequence number (mod kSlots; e.g. the 8-bit E2E counter the response echoes). Each stimulus is matched
///    at most once; a response with no pending stimulus counts as unmatched().
///  - Latest: stimulus(t) … response(t'): records t' − (latest stimulus not yet answered), i.e. "time from
///    the newest sensor frame to the next amplifier frame" — for protocols without an echoed counter.
class LatencyMatcher {
 public:
  static constexpr std::size_t kSlots = 256;

  void stimulus(std::uint32_t seq, std::int64_t t_ns) noexcept;          // real-time
  /// Returns true when matched (and recorded).                                             // real-time
  bool response(std::uint32_t seq, std::int64_t t_ns) noexcept;
  void stimulus(std::int64_t t_ns) noexcept;                              // real-time
  bool response(std::int64_t t_ns) noexcept;                              // real-time

  [[nodiscard]] const LatencyStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::uint64_t unmatched() const noexcept { return unmatched_; }
  /// Stimuli overwritten before a response came (sequenced: slot reused; latest: superseded).
  [[nodiscard]] std::uint64_t unanswered() const noexcept { return unanswered_; }
  void reset() noexcept;

 private:
  struct Slot {
    std::int64_t t_ns = 0;
    std::uint32_t seq = 0;
    bool pending = false;
  };
  std::array<Slot, kSlots> slots_{};
  Slot latest_{};
  LatencyStats stats_;
  std::uint64_t unmatched_ = 0;
  std::uint64_t unanswered_ = 0;
};

}  // namespace finhil::hil_io::rt
