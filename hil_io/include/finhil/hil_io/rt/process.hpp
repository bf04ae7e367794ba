#pragma once
// finhil::hil_io::rt — process-level helpers: memory use and stop signals.
#include <atomic>
#include <cstdint>

namespace finhil::hil_io::rt {

/// Resident set size of this process [bytes] from /proc/self/statm (field 2 × page size); -1 on error.
[[nodiscard]] std::int64_t rss_bytes() noexcept;
/// rss_bytes() in MiB (2^20 bytes); negative on error.
[[nodiscard]] double rss_mib() noexcept;
/// Peak resident set size [bytes] (VmHWM from /proc/self/status); -1 on error.
[[nodiscard]] std::int64_t peak_rss_bytes() noexcept;

/// Install SIGINT and SIGTERM handlers (sigaction, SA_RESTART off so blocking calls return EINTR) that set
/// the process-wide stop flag. A second signal while the flag is already set restores the default action
/// and re-raises, so a hung process still dies on the second Ctrl-C. Idempotent. Returns the flag: poll
/// it with stop_flag().load() (lock-free, async-signal-safe). Throws std::runtime_error if sigaction fails.
const std::atomic<bool>& install_stop_signal_handlers();
/// The process-wide stop flag (false until a signal arrives or request_stop() is called).
[[nodiscard]] const std::atomic<bool>& stop_flag() noexcept;
/// Set the flag from code (e.g. a run-control "abort") — same effect as a signal.
void request_stop() noexcept;
/// Clear the flag (tests; between runs).
void clear_stop() noexcept;
/// Number of the last signal that set the flag (0 = none / request_stop()).
[[nodiscard]] int last_stop_signal() noexcept;

}  // namespace finhil::hil_io::rt
