#pragma once
// finhil::bench — the bench's own state in an output directory (docs/bench.md "The output directory"):
//  - whether OUT may be used at all (not world-writable without the sticky bit, not another user's);
//  - OUT/.finhil-bench.runs, the run directories this bench created (so that a later bench's stale-run
//    cleanup removes only those, never a directory it did not create);
//  - OUT/.finhil-bench.nodes, the node processes this bench started with their identity (pid, start time,
//    executable, the bench's token in their environment), so that a later bench stops only those.
#include <sys/types.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace finhil::bench {

/// "" or why OUT must not be used: OUT (or, before it exists, the nearest existing ancestor it would be
/// created in) is world-writable without the sticky bit, or OUT is owned by another user.
[[nodiscard]] std::string out_dir_problem(const std::filesystem::path& out);

/// Appends `run_dir` (a directory under OUT) to OUT/.finhil-bench.runs before the bench creates it. Throws
/// std::runtime_error naming the file.
void record_run_dir(const std::filesystem::path& out, const std::filesystem::path& run_dir);

/// Stale-state cleanup of OUT: of the run directories listed in OUT/.finhil-bench.runs, removes those without
/// run.json (a killed bench's) and the temporary files of atomic writes inside the rest; removes the temporary
/// files of the reports in OUT itself. Follows no symlink and touches nothing that is not listed. Returns the
/// paths removed.
std::vector<std::filesystem::path> clean_stale(const std::filesystem::path& out);

/// The environment variable that carries the bench's token to the nodes it starts.
inline constexpr const char* kBenchTokenEnv = "FINHIL_BENCH_TOKEN";

/// /proc/<pid>/stat field 22 (start time in clock ticks since boot); 0 when the process does not exist.
[[nodiscard]] unsigned long long process_start_time(pid_t pid);

/// The node processes this bench started, in OUT/.finhil-bench.nodes, so that a bench killed with -9 leaves
/// nothing behind for long: the next bench on the same OUT stops them.
class NodeRegistry {
 public:
  /// `token`: this bench's random token, also in the environment of every node it starts (kBenchTokenEnv).
  NodeRegistry(std::filesystem::path file, std::string token);
  void add(pid_t pid, const std::string& exe);
  void remove(pid_t pid);
  void clear();
  /// SIGKILLs the processes a previous bench listed in `file` — only those whose start time, executable and
  /// environment token all match the file (a forged entry naming another process is refused and reported).
  /// Returns how many were stopped, -1 when there is no file.
  static int kill_leftovers(const std::filesystem::path& file, std::ostream& err);

 private:
  void save_locked();
  std::filesystem::path file_;
  std::string token_;
  std::mutex mu_;
  std::map<pid_t, std::pair<std::string, unsigned long long>> nodes_;
};

/// Fast DDS's shared-memory files a live process owns: every file in `shm_dir` whose robust lock `NAME_el`
/// (Fast DDS: an flock'ed empty file next to each segment `fastrtps_<id>` and each port `fastrtps_port<N>`;
/// data-sharing pools `fast_datasharing_*` likewise) the process holds open (/proc/<pid>/fd). The lock files'
/// names are returned. A process only holds the locks of its own segments and listening ports; the segments of
/// other participants it merely maps.
[[nodiscard]] std::vector<std::string> owned_shm_locks(pid_t pid, const std::filesystem::path& shm_dir = "/dev/shm");
/// Removes the shared-memory files of a dead owner: for each lock `NAME_el` in `locks` that nobody holds any more
/// (flock LOCK_EX|LOCK_NB succeeds: no live process, Fast DDS's own zombie test), NAME, NAME_el and, for a
/// port, its semaphore `sem.NAME_mutex`. A lock some live process holds again (a new participant on the same
/// port) is left alone. Returns the paths removed.
std::vector<std::filesystem::path> remove_dead_shm(const std::vector<std::string>& locks,
                                                   const std::filesystem::path& shm_dir = "/dev/shm");

/// A fresh random token (32 hex digits) for a bench invocation.
[[nodiscard]] std::string new_bench_token();

}  // namespace finhil::bench
