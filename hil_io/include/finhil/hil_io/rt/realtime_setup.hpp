#pragma once
// finhil::hil_io::rt — process/thread real-time configuration with graceful fallback.
//
// configure_realtime() applies each requested measure to the CALLING thread (scheduling, affinity) or the
// process (memory locking), in this order: malloc tuning, mlockall, stack prefault, timer slack, affinity, SCHED_FIFO.
// It never throws for a refused measure and never aborts: each step is reported as applied / skipped (not
// requested) / failed with errno and a human-readable reason (e.g. "EPERM: needs CAP_SYS_NICE or RLIMIT_RTPRIO
// ≥ 80 (ulimit -r)"). With warn_to_stderr, every failure is printed as one "finhil rt: warning: …" line.
// Setup-time only (allocates strings); call it before the cycle starts, from the thread that will run it.
#include <cstddef>
#include <string>
#include <vector>

namespace finhil::hil_io::rt {

struct RealtimeOptions {
  int fifo_priority = 0;                 ///< 1..99 → SCHED_FIFO at that priority; 0 → leave the scheduler
  std::vector<int> cpus;                 ///< pin the calling thread to these CPUs; empty → leave affinity
  bool lock_memory = false;              ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t prefault_stack_bytes = 0;  ///< touch this much stack so the cycle never page-faults on it
  /// prctl(PR_SET_TIMERSLACK) for the calling thread [ns]; 0 → leave (Linux default 50 µs, which a
  /// SCHED_OTHER thread's clock_nanosleep wake-ups are deferred by). SCHED_FIFO threads have no slack.
  unsigned long timer_slack_ns = 0;
  /// With lock_memory: mallopt(M_TRIM_THRESHOLD=-1, M_MMAP_MAX=0) so freed heap is never returned and re-faulted.
  bool tune_malloc = true;
  bool warn_to_stderr = true;
};

enum class StepStatus : unsigned char { kApplied, kSkipped, kFailed };
[[nodiscard]] const char* to_string(StepStatus s) noexcept;

struct RealtimeStepReport {
  std::string name;    ///< "sched_fifo", "affinity", "mlockall", "prefault_stack", "malloc_tuning", "timer_slack"
  StepStatus status = StepStatus::kSkipped;
  int error = 0;       ///< errno of the failure, 0 otherwise
  std::string detail;  ///< what was done, or why it failed and how to permit it
};

struct RealtimeReport {
  std::vector<RealtimeStepReport> steps;
  /// True when nothing requested failed.
  [[nodiscard]] bool all_applied() const noexcept;
  [[nodiscard]] const RealtimeStepReport* find(const std::string& name) const noexcept;
  /// One line per step: "name: applied|skipped|FAILED — detail".
  [[nodiscard]] std::string to_string() const;
  /// JSON object {"name": {"status": "...", "errno": n, "detail": "..."}, ...}.
  [[nodiscard]] std::string to_json() const;
  /// The refused steps, "name: detail; name: detail" ("" when nothing requested failed): NodeStatus.realtime.
  [[nodiscard]] std::string refused() const;
};

[[nodiscard]] RealtimeReport configure_realtime(const RealtimeOptions& options) noexcept;

/// SCHED_FIFO priority a node requests for its real-time cycle by default.
inline constexpr int kDefaultNodeFifoPriority = 80;
/// What a node requests for a real-time run. With `defaults` (the nodes' default; `--no-realtime-defaults`
/// turns it off): SCHED_FIFO kDefaultNodeFifoPriority unless `fifo_priority` names one, and mlockall (with
/// malloc tuning and a 256 KiB stack prefault). Without: exactly `fifo_priority` / `lock_memory`. Timer slack
/// 1 ns and `cpus` in both cases.
[[nodiscard]] RealtimeOptions node_realtime_options(int fifo_priority, const std::vector<int>& cpus, bool lock_memory,
                                                    bool defaults);

/// Inspect the calling thread: scheduling policy name ("SCHED_FIFO", "SCHED_OTHER", …) and priority.
struct ThreadSchedInfo {
  std::string policy;
  int priority = 0;
  std::vector<int> cpus;  ///< current affinity
};
[[nodiscard]] ThreadSchedInfo current_thread_sched();

}  // namespace finhil::hil_io::rt
