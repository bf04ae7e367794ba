// finhil::hil_io::rt — clock helpers.
#include <sched.h>

#include <cerrno>
#include <cstdlib>
#include <ctime>

#include "finhil/hil_io/rt/clock.hpp"

namespace finhil::hil_io::rt {

namespace {
std::int64_t read_clock(clockid_t id) noexcept {
  timespec ts{};
  ::clock_gettime(id, &ts);
  return from_timespec(ts);
}
// Offset realtime − monotonic, sampled with the monotonic reading taken in the middle of two realtime ones.
std::int64_t realtime_minus_monotonic() noexcept {
  const std::int64_t m0 = read_clock(CLOCK_MONOTONIC);
  const std::int64_t r = read_clock(CLOCK_REALTIME);
  const std::int64_t m1 = read_clock(CLOCK_MONOTONIC);
  return r - (m0 + (m1 - m0) / 2);
}
}  // namespace

std::int64_t monotonic_ns() noexcept { return read_clock(CLOCK_MONOTONIC); }

std::int64_t lockstep_spin_budget_ns() noexcept {
  const char* e = std::getenv("FINHIL_LOCKSTEP_SPIN_US");
  if (e == nullptr || *e == '\0') return 0;
  const long long us = std::atoll(e);
  return us > 0 ? us * kNsPerUs : 0;
}
void spin_pause() noexcept { (void)::sched_yield(); }
std::int64_t realtime_ns() noexcept { return read_clock(CLOCK_REALTIME); }

std::int64_t realtime_to_monotonic_ns(std::int64_t realtime_instant_ns) noexcept {
  return realtime_instant_ns - realtime_minus_monotonic();
}
std::int64_t monotonic_to_realtime_ns(std::int64_t monotonic_instant_ns) noexcept {
  return monotonic_instant_ns + realtime_minus_monotonic();
}

void sleep_until_monotonic_ns(std::int64_t deadline_ns) noexcept {
  const timespec ts = to_timespec(deadline_ns);
  // clock_nanosleep returns the error number (not -1/errno); EINTR → sleep again to the same absolute time.
  while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace finhil::hil_io::rt
