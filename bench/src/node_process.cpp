// Spawning and supervising a node process (posix_spawn, pipe → log buffer).
#include "finhil/bench/node_process.hpp"

#include "finhil/bench/out_dir.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace finhil::bench {

namespace {

// FD_CLOEXEC on every descriptor >= 3 of the bench (Fast DDS opens its sockets, pipes and /dev/shm locks without
// it and offers no option for it), so that no exec of this process (nodes, `fastdds shm clean`) inherits them.
void mark_descriptors_cloexec() noexcept {
  DIR* d = ::opendir("/proc/self/fd");
  if (d == nullptr) return;
  const int own = ::dirfd(d);
  while (const dirent* e = ::readdir(d)) {
    char* end = nullptr;
    const long fd = std::strtol(e->d_name, &end, 10);
    if (end == e->d_name || *end != '\0' || fd < 3 || fd == own) continue;
    const int flags = ::fcntl(static_cast<int>(fd), F_GETFD);
    if (flags >= 0 && (flags & FD_CLOEXEC) == 0) (void)::fcntl(static_cast<int>(fd), F_SETFD, flags | FD_CLOEXEC);
  }
  ::closedir(d);
}

}  // namespace

NodeProcess::NodeProcess(SpawnSpec spec) : spec_(std::move(spec)) {
  mark_descriptors_cloexec();
  if (::access(spec_.exe.c_str(), X_OK) != 0)
    throw std::runtime_error(spec_.name + " node: executable '" + spec_.exe + "' " +
                             (errno == ENOENT ? "not found" : std::string("not executable: ") + std::strerror(errno)));
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error(spec_.name + " node: pipe: " + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
  // Only 0, 1 and 2 reach the node: every other descriptor (the bench's DDS sockets and /dev/shm segments, which
  // Fast DDS opens without O_CLOEXEC, the CAN listener, records being written) is closed in the child before
  // exec (close_range(3, ~0U, 0) in glibc's posix_spawn; a fallback loop on kernels without it).
  if (const int e = posix_spawn_file_actions_addclosefrom_np(&fa, 3); e != 0) {
    posix_spawn_file_actions_destroy(&fa);
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(spec_.name + " node: posix_spawn closefrom: " + std::strerror(e));
  }
  std::vector<char*> argv;
  argv.push_back(spec_.exe.data());
  for (auto& a : spec_.args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  // Default signal dispositions and an empty mask in the child (the bench may block/handle signals).
  sigset_t all, none;
  sigfillset(&all);
  sigdelset(&all, SIGKILL);
  sigdelset(&all, SIGSTOP);
  sigemptyset(&none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
  // FINHIL_PARENT_PID: the node sets PR_SET_PDEATHSIG (SIGTERM) on itself, so that it stops its run the safe way
  // when this bench dies (docs/nodes.md "Losing the bench"); posix_spawn cannot set it in the child.
  std::vector<std::string> env_store{"FINHIL_PARENT_PID=" + std::to_string(::getpid())};
  env_store.insert(env_store.end(), spec_.env.begin(), spec_.env.end());
  const auto replaced = [&](const char* e) {
    for (const auto& s : env_store)
      if (const auto eq = s.find('='); eq != std::string::npos && std::strncmp(e, s.c_str(), eq + 1) == 0) return true;
    return false;
  };
  for (char** e = environ; e != nullptr && *e != nullptr; ++e)
    if (!replaced(*e)) env_store.emplace_back(*e);
  std::vector<char*> envp;
  for (auto& e : env_store) envp.push_back(e.data());
  envp.push_back(nullptr);
  const int rc = ::posix_spawn(&pid_, spec_.exe.c_str(), &fa, &attr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    pid_ = -1;
    throw std::runtime_error(spec_.name + " node: cannot spawn '" + spec_.exe + "': " + std::strerror(rc));
  }
  out_fd_ = fds[0];
  pump_thread_ = std::thread([this] { pump(); });
}

NodeProcess::~NodeProcess() {
  stop();
  if (pump_thread_.joinable()) pump_thread_.join();
  if (out_fd_ >= 0) ::close(out_fd_);
}

void NodeProcess::pump() {
  char buf[4096];
  constexpr auto kShmEvery = std::chrono::milliseconds(200);
  auto next_shm = std::chrono::steady_clock::now() + kShmEvery;
  for (;;) {
    // Every 200 ms the process's Fast DDS shm locks are noted: after a kill -9 they tell which /dev/shm files
    // were its own.
    if (std::chrono::steady_clock::now() >= next_shm) {
      note_shm_locks();
      next_shm = std::chrono::steady_clock::now() + kShmEvery;
    }
    pollfd p{out_fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(kShmEvery.count()));
    if (r == 0 || (r < 0 && errno == EINTR)) continue;
    const ssize_t n = ::read(out_fd_, buf, sizeof buf);
    if (n > 0) {
      std::lock_guard<std::mutex> lk(mu_);
      buffer_.append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    break;  // EOF (every writer closed: the process and its children exited) or error
  }
  std::lock_guard<std::mutex> lk(mu_);
  eof_ = true;
}

void NodeProcess::note_shm_locks() {
  std::vector<std::string> now = owned_shm_locks(pid_);
  std::lock_guard<std::mutex> lk(mu_);
  for (auto& l : now)
    if (std::find(shm_locks_.begin(), shm_locks_.end(), l) == shm_locks_.end()) shm_locks_.push_back(std::move(l));
}

std::vector<std::string> NodeProcess::shm_removed() {
  std::lock_guard<std::mutex> lk(mu_);
  return shm_removed_;
}

void NodeProcess::reap(int status) {
  reaped_ = true;
  if (WIFEXITED(status)) exit_code_ = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) signal_ = WTERMSIG(status);
  // A process that ended without closing its participant (kill -9, a crash) leaves its segments and ports;
  // only those whose lock nobody holds any more are removed (never a live process's).
  std::vector<std::string> locks;
  {
    std::lock_guard<std::mutex> lk(mu_);
    locks = shm_locks_;
  }
  std::vector<std::string> removed;
  for (const auto& p : remove_dead_shm(locks)) removed.push_back(p.filename().string());
  std::lock_guard<std::mutex> lk(mu_);
  if (!removed.empty()) {
    buffer_ += "# finhil bench: removed the " + std::to_string(removed.size()) + " /dev/shm file(s) the node left:";
    for (const auto& n : removed) buffer_ += " " + n;
    buffer_ += "\n";
  }
  shm_removed_.insert(shm_removed_.end(), removed.begin(), removed.end());
}

bool NodeProcess::running() {
  if (pid_ < 0 || reaped_) return false;
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    reap(status);
    return false;
  }
  return r == 0;
}

std::string NodeProcess::exit_description() const {
  if (!reaped_) return "running";
  if (exit_code_) return "exited with code " + std::to_string(*exit_code_);
  if (signal_) return "killed by signal " + std::to_string(signal_) + " (" + ::sigabbrev_np(signal_) + ")";
  return "ended";
}

void NodeProcess::stop(std::chrono::milliseconds grace) {
  // Signals go only to our own child, and only while it is not reaped: until waitpid() returns it, the pid
  // cannot be reused by another process, so the process signalled is the one this bench started.
  if (pid_ < 0 || !running()) return;
  ::kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!running()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid_, SIGKILL);
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  reap(status);
}

std::string NodeProcess::take_log() {
  if (reaped_) {  // let the pump drain what the process wrote before it died (bounded)
    for (int i = 0; i < 50; ++i) {
      {
        std::lock_guard<std::mutex> lk(mu_);
        if (eof_) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  std::lock_guard<std::mutex> lk(mu_);
  std::string out;
  out.swap(buffer_);
  return out;
}

std::string NodeProcess::command_line() const {
  auto quote = [](const std::string& s) {
    if (!s.empty() && s.find_first_of(" \t'\"\\$&;|<>*?()") == std::string::npos) return s;
    std::string q = "'";
    for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  std::string c = quote(spec_.exe);
  for (const auto& a : spec_.args) c += " " + quote(a);
  return c;
}

}  // namespace finhil::bench
