// finhil::hil_io::rt — configure_realtime(): SCHED_FIFO, affinity, mlockall, stack prefault.
#include <alloca.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "finhil/hil_io/rt/realtime_setup.hpp"

namespace finhil::hil_io::rt {

namespace {

std::string errno_name(int e) {
  switch (e) {
    case EPERM: return "EPERM";
    case EINVAL: return "EINVAL";
    case ENOMEM: return "ENOMEM";
    case EAGAIN: return "EAGAIN";
    case ESRCH: return "ESRCH";
    case EFAULT: return "EFAULT";
    default: return "errno " + std::to_string(e);
  }
}

std::string rlimit_text(int resource, const char* unit) {
  rlimit rl{};
  if (::getrlimit(resource, &rl) != 0) return "unknown";
  auto fmt = [&](rlim_t v) { return v == RLIM_INFINITY ? std::string("unlimited") : std::to_string(v) + unit; };
  return "soft " + fmt(rl.rlim_cur) + ", hard " + fmt(rl.rlim_max);
}

std::string read_first_line(const char* path) {
  std::ifstream f(path);
  std::string line;
  if (f) std::getline(f, line);
  return line;
}

RealtimeStepReport applied(std::string name, std::string detail) {
  return RealtimeStepReport{std::move(name), StepStatus::kApplied, 0, std::move(detail)};
}
RealtimeStepReport skipped(std::string name) {
  return RealtimeStepReport{std::move(name), StepStatus::kSkipped, 0, "not requested"};
}
RealtimeStepReport failed(std::string name, int err, std::string detail) {
  return RealtimeStepReport{std::move(name), StepStatus::kFailed, err, errno_name(err) + ": " + detail};
}

// Touch `bytes` of stack below this frame so those pages are resident (and locked when mlockall is on).
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  auto* p = static_cast<volatile unsigned char*>(alloca(bytes));
  const auto page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  for (std::size_t i = 0; i < bytes; i += page) p[i] = 0;
  p[bytes - 1] = 0;
}

std::string cpu_list_text(const std::vector<int>& cpus) {
  std::string s;
  for (std::size_t i = 0; i < cpus.size(); ++i) s += (i ? "," : "") + std::to_string(cpus[i]);
  return s;
}

RealtimeReport configure_impl(const RealtimeOptions& o) {
  RealtimeReport rep;

  // 1. malloc tuning (only meaningful together with mlockall).
  if (o.lock_memory && o.tune_malloc) {
    const int a = ::mallopt(M_TRIM_THRESHOLD, -1);
    const int b = ::mallopt(M_MMAP_MAX, 0);
    if (a == 1 && b == 1)
      rep.steps.push_back(applied("malloc_tuning", "M_TRIM_THRESHOLD=-1, M_MMAP_MAX=0 (heap never returned)"));
    else
      rep.steps.push_back(failed("malloc_tuning", EINVAL, "mallopt refused"));
  } else {
    rep.steps.push_back(skipped("malloc_tuning"));
  }

  // 2. mlockall.
  if (o.lock_memory) {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      rep.steps.push_back(applied("mlockall", "MCL_CURRENT|MCL_FUTURE"));
    } else {
      const int e = errno;
      rep.steps.push_back(failed("mlockall", e,
                                 "memory not locked (page faults possible in the cycle); needs CAP_IPC_LOCK or "
                                 "RLIMIT_MEMLOCK large enough (ulimit -l; now " +
                                     rlimit_text(RLIMIT_MEMLOCK, " B") + ")"));
    }
  } else {
    rep.steps.push_back(skipped("mlockall"));
  }

  // 3. Stack prefault.
  if (o.prefault_stack_bytes > 0) {
    rlimit rl{};
    const bool have = ::getrlimit(RLIMIT_STACK, &rl) == 0;
    const std::size_t margin = 64 * 1024;
    if (have && rl.rlim_cur != RLIM_INFINITY && o.prefault_stack_bytes + margin > rl.rlim_cur) {
      rep.steps.push_back(failed("prefault_stack", EINVAL,
                                 std::to_string(o.prefault_stack_bytes) + " B requested exceeds RLIMIT_STACK (" +
                                     rlimit_text(RLIMIT_STACK, " B") + ") minus 64 KiB margin; not touched"));
    } else {
      prefault_stack(o.prefault_stack_bytes);
      rep.steps.push_back(applied("prefault_stack", std::to_string(o.prefault_stack_bytes) + " B touched"));
    }
  } else {
    rep.steps.push_back(skipped("prefault_stack"));
  }

  // 4. Timer slack of the calling thread.
  if (o.timer_slack_ns > 0) {
    if (::prctl(PR_SET_TIMERSLACK, o.timer_slack_ns, 0, 0, 0) == 0) {
      rep.steps.push_back(applied("timer_slack", std::to_string(o.timer_slack_ns) + " ns"));
    } else {
      const int e = errno;
      rep.steps.push_back(failed("timer_slack", e, "prctl(PR_SET_TIMERSLACK) refused; wake-ups may be deferred "
                                                   "by the default 50 µs slack"));
    }
  } else {
    rep.steps.push_back(skipped("timer_slack"));
  }

  // 5. CPU affinity of the calling thread.
  if (!o.cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    const long ncpu = ::sysconf(_SC_NPROCESSORS_CONF);
    bool bad = false;
    for (int c : o.cpus) {
      if (c < 0 || c >= CPU_SETSIZE || c >= ncpu) {
        bad = true;
        break;
      }
      CPU_SET(static_cast<std::size_t>(c), &set);
    }
    if (bad) {
      rep.steps.push_back(failed("affinity", EINVAL,
                                 "CPU list {" + cpu_list_text(o.cpus) + "} outside 0.." +
                                     std::to_string(ncpu - 1) + "; affinity unchanged"));
    } else if (const int e = ::pthread_setaffinity_np(::pthread_self(), sizeof(set), &set); e == 0) {
      rep.steps.push_back(applied("affinity", "calling thread pinned to CPUs {" + cpu_list_text(o.cpus) + "}"));
    } else {
      rep.steps.push_back(failed("affinity", e,
                                 "pthread_setaffinity_np refused CPUs {" + cpu_list_text(o.cpus) +
                                     "} (outside this cgroup/cpuset?); affinity unchanged"));
    }
  } else {
    rep.steps.push_back(skipped("affinity"));
  }

  // 6. SCHED_FIFO for the calling thread.
  if (o.fifo_priority != 0) {
    const int lo = ::sched_get_priority_min(SCHED_FIFO);
    const int hi = ::sched_get_priority_max(SCHED_FIFO);
    if (o.fifo_priority < lo || o.fifo_priority > hi) {
      rep.steps.push_back(failed("sched_fifo", EINVAL,
                                 "priority " + std::to_string(o.fifo_priority) + " outside " +
                                     std::to_string(lo) + ".." + std::to_string(hi) + "; still SCHED_OTHER"));
    } else {
      sched_param sp{};
      sp.sched_priority = o.fifo_priority;
      const int e = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &sp);
      const std::string throttle = read_first_line("/proc/sys/kernel/sched_rt_runtime_us");
      const std::string note = throttle.empty() || throttle == "-1"
                                   ? std::string()
                                   : " (RT throttling on: sched_rt_runtime_us=" + throttle + ")";
      if (e == 0) {
        rep.steps.push_back(applied("sched_fifo", "SCHED_FIFO priority " + std::to_string(o.fifo_priority) + note));
      } else {
        rep.steps.push_back(failed("sched_fifo", e,
                                   "SCHED_FIFO " + std::to_string(o.fifo_priority) +
                                       " refused; still SCHED_OTHER (jitter from other tasks). Needs "
                                       "CAP_SYS_NICE or RLIMIT_RTPRIO >= priority (ulimit -r; now " +
                                       rlimit_text(RLIMIT_RTPRIO, "") + ")" + note));
      }
    }
  } else {
    rep.steps.push_back(skipped("sched_fifo"));
  }

  if (o.warn_to_stderr) {
    for (const auto& s : rep.steps)
      if (s.status == StepStatus::kFailed)
        std::fprintf(stderr, "finhil rt: warning: %s: %s\n", s.name.c_str(), s.detail.c_str());
  }
  return rep;
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o;
}

}  // namespace

const char* to_string(StepStatus s) noexcept {
  switch (s) {
    case StepStatus::kApplied: return "applied";
    case StepStatus::kSkipped: return "skipped";
    case StepStatus::kFailed: return "failed";
  }
  return "?";
}

bool RealtimeReport::all_applied() const noexcept {
  for (const auto& s : steps)
    if (s.status == StepStatus::kFailed) return false;
  return true;
}

const RealtimeStepReport* RealtimeReport::find(const std::string& name) const noexcept {
  for (const auto& s : steps)
    if (s.name == name) return &s;
  return nullptr;
}

std::string RealtimeReport::to_string() const {
  std::ostringstream os;
  for (const auto& s : steps)
    os << s.name << ": " << (s.status == StepStatus::kFailed ? "FAILED" : rt::to_string(s.status)) << " — "
       << s.detail << "\n";
  return os.str();
}

std::string RealtimeReport::to_json() const {
  std::string o = "{";
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& s = steps[i];
    o += (i ? ", \"" : "\"") + json_escape(s.name) + "\": {\"status\": \"" + rt::to_string(s.status) +
         "\", \"errno\": " + std::to_string(s.error) + ", \"detail\": \"" + json_escape(s.detail) + "\"}";
  }
  return o + "}";
}

std::string RealtimeReport::refused() const {
  std::string o;
  for (const auto& s : steps)
    if (s.status == StepStatus::kFailed) o += (o.empty() ? "" : "; ") + s.name + ": " + s.detail;
  return o;
}

RealtimeOptions node_realtime_options(int fifo_priority, const std::vector<int>& cpus, bool lock_memory,
                                      bool defaults) {
  RealtimeOptions ro;
  ro.fifo_priority = fifo_priority > 0 ? fifo_priority : (defaults ? kDefaultNodeFifoPriority : 0);
  ro.cpus = cpus;
  ro.lock_memory = lock_memory || defaults;
  ro.prefault_stack_bytes = ro.lock_memory ? (256U << 10) : 0;
  ro.timer_slack_ns = 1;
  return ro;
}

RealtimeReport configure_realtime(const RealtimeOptions& options) noexcept {
  try {
    return configure_impl(options);
  } catch (...) {  // only std::bad_alloc can get here; report instead of terminating
    RealtimeReport r;
    try {
      r.steps.push_back(failed("configure_realtime", ENOMEM, "out of memory while configuring"));
    } catch (...) {
    }
    return r;
  }
}

ThreadSchedInfo current_thread_sched() {
  ThreadSchedInfo info;
  int policy = 0;
  sched_param sp{};
  if (::pthread_getschedparam(::pthread_self(), &policy, &sp) == 0) {
    info.priority = sp.sched_priority;
    switch (policy) {
      case SCHED_FIFO: info.policy = "SCHED_FIFO"; break;
      case SCHED_RR: info.policy = "SCHED_RR"; break;
      case SCHED_OTHER: info.policy = "SCHED_OTHER"; break;
      case SCHED_BATCH: info.policy = "SCHED_BATCH"; break;
      case SCHED_IDLE: info.policy = "SCHED_IDLE"; break;
      default: info.policy = "policy " + std::to_string(policy);
    }
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::pthread_getaffinity_np(::pthread_self(), sizeof(set), &set) == 0)
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(static_cast<std::size_t>(c), &set)) info.cpus.push_back(c);
  return info;
}

}  // namespace finhil::hil_io::rt
