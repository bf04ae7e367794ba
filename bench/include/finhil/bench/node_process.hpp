#pragma once
// finhil::bench — a node process the bench starts (posix_spawn) and supervises. Its stdout and stderr go
// into one pipe that a pump thread drains into a buffer; take_log() hands the text gathered so far to the
// run's logs/<node>.log (a long-lived node serves many runs: each run gets the lines of its own time).
#include <sys/types.h>

#include <chrono>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace finhil::bench {

struct SpawnSpec {
  std::string name;               ///< for messages and the log file name ("plant", "controller")
  std::string exe;                ///< path of the executable
  std::vector<std::string> args;  ///< argv[1..]
  std::vector<std::string> env;   ///< NAME=VALUE entries added to (replacing) the inherited environment
};

class NodeProcess {
 public:
  /// Starts the process. Throws std::runtime_error naming the executable when it is missing, not executable
  /// or cannot be spawned.
  explicit NodeProcess(SpawnSpec spec);
  /// Stops the process if it still runs (SIGTERM, then SIGKILL after 2 s) and reaps it.
  ~NodeProcess();
  NodeProcess(const NodeProcess&) = delete;
  NodeProcess& operator=(const NodeProcess&) = delete;

  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  [[nodiscard]] const SpawnSpec& spec() const noexcept { return spec_; }
  /// Non-blocking: false once the process has exited (reaped; exit_description() says how).
  bool running();
  /// "exited with code N" / "killed by signal N (SIGKILL)" / "running".
  [[nodiscard]] std::string exit_description() const;
  [[nodiscard]] std::optional<int> exit_code() const noexcept { return exit_code_; }
  /// SIGTERM, wait up to `grace`, then SIGKILL; reaps. Idempotent.
  void stop(std::chrono::milliseconds grace = std::chrono::milliseconds(2000));
  /// The output gathered since the last call (waits briefly for the pipe to drain when the process exited).
  std::string take_log();
  /// The command line, shell-quoted (for logs and reports).
  [[nodiscard]] std::string command_line() const;
  /// The Fast DDS /dev/shm files removed after the process ended (it was killed before Fast DDS could remove
  /// them: its segments and listening ports whose locks nobody holds any more; out_dir.hpp remove_dead_shm).
  [[nodiscard]] std::vector<std::string> shm_removed();

 private:
  void pump();
  void reap(int status);
  void note_shm_locks();
  SpawnSpec spec_;
  pid_t pid_ = -1;
  int out_fd_ = -1;
  bool reaped_ = false;
  std::optional<int> exit_code_;
  int signal_ = 0;
  std::mutex mu_;
  std::string buffer_;
  bool eof_ = false;
  std::vector<std::string> shm_locks_;    ///< every Fast DDS shm lock the process was seen to hold (union)
  std::vector<std::string> shm_removed_;  ///< what remove_dead_shm removed after it ended
  std::thread pump_thread_;
};

}  // namespace finhil::bench
