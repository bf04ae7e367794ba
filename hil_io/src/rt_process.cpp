// finhil::hil_io::rt — RSS and stop-signal helpers.
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "finhil/hil_io/rt/process.hpp"

namespace finhil::hil_io::rt {

namespace {
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free, "stop flag must be lock-free (async-signal-safe)");
static_assert(std::atomic<int>::is_always_lock_free, "signal number must be lock-free");

extern "C" void finhil_rt_stop_handler(int sig) {
  if (g_stop.exchange(true)) {  // second signal: default action (terminate)
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_signal.store(sig);
}
}  // namespace

std::int64_t rss_bytes() noexcept {
  std::FILE* f = std::fopen("/proc/self/statm", "re");
  if (f == nullptr) return -1;
  long long size = 0;
  long long resident = 0;
  const int n = std::fscanf(f, "%lld %lld", &size, &resident);
  std::fclose(f);
  if (n != 2) return -1;
  return static_cast<std::int64_t>(resident) * static_cast<std::int64_t>(::sysconf(_SC_PAGESIZE));
}

double rss_mib() noexcept {
  const std::int64_t b = rss_bytes();
  return b < 0 ? -1.0 : static_cast<double>(b) / (1024.0 * 1024.0);
}

std::int64_t peak_rss_bytes() noexcept {
  std::FILE* f = std::fopen("/proc/self/status", "re");
  if (f == nullptr) return -1;
  char line[256];
  std::int64_t kib = -1;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    long long v = 0;
    if (std::sscanf(line, "VmHWM: %lld kB", &v) == 1) {
      kib = v;
      break;
    }
  }
  std::fclose(f);
  return kib < 0 ? -1 : kib * 1024;
}

const std::atomic<bool>& install_stop_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = finhil_rt_stop_handler;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking reads/polls return EINTR so loops see the flag promptly
  for (int sig : {SIGINT, SIGTERM}) {
    if (::sigaction(sig, &sa, nullptr) != 0)
      throw std::runtime_error(std::string("rt::install_stop_signal_handlers: sigaction(") + ::strsignal(sig) +
                               ") failed: " + std::strerror(errno));
  }
  return g_stop;
}

const std::atomic<bool>& stop_flag() noexcept { return g_stop; }
void request_stop() noexcept { g_stop.store(true); }
void clear_stop() noexcept {
  g_stop.store(false);
  g_signal.store(0);
}
int last_stop_signal() noexcept { return g_signal.load(); }

}  // namespace finhil::hil_io::rt
