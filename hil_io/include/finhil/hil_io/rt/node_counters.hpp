#pragma once
// finhil::hil_io::rt — the status counters a node's cycle publishes to its status thread (both finhil nodes).
//
// The cycle stores the counters (relaxed atomics) and pushes cycle summaries (wait-free SPSC ring); the status
// thread calls read() and copies the values into its NodeStatus (dds::fill_counters). Nothing here allocates
// after construction, locks or blocks on the cycle side.
#include <atomic>
#include <cstdint>

#include "finhil/hil_io/rt/periodic_loop.hpp"
#include "finhil/hil_io/rt/process.hpp"
#include "finhil/hil_io/rt/spsc_ring.hpp"

namespace finhil::hil_io::rt {

/// One reading of NodeCounters (field names as in msg::NodeStatus).
struct NodeCounterValues {
  std::uint64_t cycles = 0, deadline_misses = 0, can_tx = 0, can_rx = 0, can_errors = 0, e2e_errors = 0,
                e2e_timeouts = 0, watchdog_trips = 0;
  double lateness_p50_us = 0.0, lateness_p99_us = 0.0, lateness_max_us = 0.0, rss_mib = 0.0;
};

class NodeCounters {
 public:
  std::atomic<std::uint64_t> cycles{0}, deadline_misses{0}, can_tx{0}, can_rx{0}, can_errors{0}, e2e_errors{0},
      e2e_timeouts{0}, watchdog_trips{0};

  /// Cycle side: the loop's latest lateness summary (dropped if the status thread is behind). // real-time
  void push_summary(const CycleStatsSummary& s) noexcept { (void)summaries_.push(s); }
  /// A new run is armed (no cycle running): every counter back to 0, so that NodeStatus in ARMED does not carry
  /// the previous run's figures. The status thread drops the previous run's lateness summary on its next read.
  void reset() noexcept {
    for (auto* c : {&cycles, &deadline_misses, &can_tx, &can_rx, &can_errors, &e2e_errors, &e2e_timeouts,
                    &watchdog_trips})
      c->store(0, std::memory_order_relaxed);
    reset_summary_.store(true, std::memory_order_release);
  }

  /// Status thread: the counters, the newest summary received so far, and the process RSS.
  [[nodiscard]] NodeCounterValues read() noexcept {
    CycleStatsSummary cs;
    if (reset_summary_.exchange(false, std::memory_order_acquire)) {
      while (summaries_.pop(cs)) {
      }
      last_ = CycleStatsSummary{};
    }
    while (summaries_.pop(cs)) last_ = cs;
    NodeCounterValues v;
    v.cycles = cycles.load(std::memory_order_relaxed);
    v.deadline_misses = deadline_misses.load(std::memory_order_relaxed);
    v.can_tx = can_tx.load(std::memory_order_relaxed);
    v.can_rx = can_rx.load(std::memory_order_relaxed);
    v.can_errors = can_errors.load(std::memory_order_relaxed);
    v.e2e_errors = e2e_errors.load(std::memory_order_relaxed);
    v.e2e_timeouts = e2e_timeouts.load(std::memory_order_relaxed);
    v.watchdog_trips = watchdog_trips.load(std::memory_order_relaxed);
    v.lateness_p50_us = static_cast<double>(last_.lateness.p50_ns) * 1e-3;
    v.lateness_p99_us = static_cast<double>(last_.lateness.p99_ns) * 1e-3;
    v.lateness_max_us = static_cast<double>(last_.lateness.max_ns) * 1e-3;
    v.rss_mib = rss_mib();
    return v;
  }

 private:
  SpscRing<CycleStatsSummary> summaries_{8};
  CycleStatsSummary last_{};
  std::atomic<bool> reset_summary_{false};
};

}  // namespace finhil::hil_io::rt
