// The bench's own state in an output directory: OUT's safety, the run-directory manifest, stale-run cleanup and
// the node registry (out_dir.hpp).
#include "finhil/bench/out_dir.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "finhil/reports/atomic_file.hpp"
#include "finhil/reports/records.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace finhil::bench {

namespace {

constexpr const char* kRunsFile = ".finhil-bench.runs";

// Temporary files of write_file_atomic (".NAME.tmp.RANDOM") and of the CAN recorder (".can.log.rec.*").
bool is_temp_name(const std::string& n) {
  return (n.size() > 1 && n[0] == '.' && n.find(".tmp.") != std::string::npos) || n.rfind(".can.log.rec.", 0) == 0;
}

// Regular (not a symlink) / directory (not a symlink), without following a symlink at `p`.
bool is_plain_file(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() == fs::file_type::regular;
}
bool is_plain_dir(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() == fs::file_type::directory;
}

std::string read_small(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

}  // namespace

std::string out_dir_problem(const fs::path& out) {
  std::error_code ec;
  fs::path p = fs::absolute(out, ec);
  if (ec) return "cannot resolve: " + ec.message();
  const bool exists = fs::exists(p, ec);
  while (!fs::exists(p, ec) && p.has_parent_path() && p != p.parent_path()) p = p.parent_path();
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return p.string() + ": " + std::strerror(errno);
  if (!S_ISDIR(st.st_mode)) return p.string() + " is not a directory";
  if ((st.st_mode & S_IWOTH) != 0 && (st.st_mode & S_ISVTX) == 0)
    return p.string() + " is world-writable without the sticky bit (anyone could replace the records); use a "
                        "private directory";
  if (exists && st.st_uid != ::geteuid())
    return p.string() + " is owned by another user (uid " + std::to_string(st.st_uid) + ")";
  return {};
}

void record_run_dir(const fs::path& out, const fs::path& run_dir) {
  const fs::path file = out / kRunsFile;
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(file.string() + ": cannot open: " + std::strerror(errno));
  const std::string line = run_dir.lexically_relative(out).string() + "\n";
  const ssize_t n = ::write(fd, line.data(), line.size());
  const int e = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(line.size())) throw std::runtime_error(file.string() + ": write: " + std::strerror(e));
}

std::vector<fs::path> clean_stale(const fs::path& out) {
  std::vector<fs::path> removed;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec)) {  // the reports' temporaries in OUT itself
    if (is_plain_file(e.path()) && is_temp_name(e.path().filename().string())) removed.push_back(e.path());
  }
  const fs::path manifest = out / kRunsFile;
  if (is_plain_file(manifest)) {
    std::istringstream lines(read_small(manifest));
    std::string line;
    while (std::getline(lines, line)) {
      // SUITE/SCENARIO/RUN_ID: three valid names, every level a real directory (no symlink, no '..')
      const fs::path rel(line);
      std::vector<std::string> parts(rel.begin(), rel.end());
      bool ok = parts.size() == 3;
      for (const auto& p : parts) ok = ok && name_problem(p).empty();
      if (!ok) continue;
      const fs::path run = out / parts[0] / parts[1] / parts[2];
      if (!is_plain_dir(out / parts[0]) || !is_plain_dir(out / parts[0] / parts[1]) || !is_plain_dir(run)) continue;
      if (!fs::exists(run / "run.json", ec)) {
        fs::remove_all(run, ec);
        removed.push_back(run);
        continue;
      }
      for (const auto& f : fs::recursive_directory_iterator(run, ec))
        if (is_plain_file(f.path()) && is_temp_name(f.path().filename().string())) removed.push_back(f.path());
    }
    fs::remove(manifest, ec);
  }
  for (const auto& p : removed) fs::remove(p, ec);
  return removed;
}

// ---------------------------------------------------------------- node registry
unsigned long long process_start_time(pid_t pid) {
  const std::string s = read_small("/proc/" + std::to_string(pid) + "/stat");
  const auto rp = s.rfind(')');
  if (rp == std::string::npos || rp + 2 > s.size()) return 0;
  std::istringstream rest(s.substr(rp + 2));
  std::string field;
  for (int i = 3; i <= 22 && rest >> field; ++i)
    if (i == 22) return std::strtoull(field.c_str(), nullptr, 10);
  return 0;
}

namespace {
// The process's environment holds NAME=VALUE (/proc/<pid>/environ, NUL-separated; readable for own processes).
bool environ_has(pid_t pid, const std::string& entry) {
  const std::string env = read_small("/proc/" + std::to_string(pid) + "/environ");
  std::size_t at = 0;
  while (at < env.size()) {
    const std::size_t end = env.find('\0', at);
    if (env.compare(at, (end == std::string::npos ? env.size() : end) - at, entry) == 0) return true;
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return false;
}
}  // namespace

std::string new_bench_token() {
  unsigned char rnd[16];
  if (::getrandom(rnd, sizeof rnd, 0) != static_cast<ssize_t>(sizeof rnd))
    throw std::runtime_error(std::string("getrandom: ") + std::strerror(errno));
  static constexpr char kHex[] = "0123456789abcdef";
  std::string t;
  for (unsigned char b : rnd) {
    t += kHex[b >> 4];
    t += kHex[b & 15];
  }
  return t;
}

// ---------------------------------------------------------------- Fast DDS shared memory
namespace {
bool is_dds_shm_lock(const std::string& n) {
  constexpr std::string_view kEl = "_el";
  const bool fast = n.rfind("fastrtps_", 0) == 0 || n.rfind("fast_datasharing_", 0) == 0;
  return fast && n.size() > kEl.size() && n.compare(n.size() - kEl.size(), kEl.size(), kEl) == 0;
}
}  // namespace

std::vector<std::string> owned_shm_locks(pid_t pid, const fs::path& shm_dir) {
  std::vector<std::string> locks;
  std::error_code ec;
  const fs::path fd_dir = "/proc/" + std::to_string(pid) + "/fd";
  for (const auto& e : fs::directory_iterator(fd_dir, ec)) {
    std::error_code lec;
    const fs::path target = fs::read_symlink(e.path(), lec);
    if (lec || target.parent_path() != shm_dir) continue;
    if (const std::string n = target.filename().string(); is_dds_shm_lock(n)) locks.push_back(n);
  }
  return locks;
}

std::vector<fs::path> remove_dead_shm(const std::vector<std::string>& locks, const fs::path& shm_dir) {
  std::vector<fs::path> removed;
  for (const auto& lock : locks) {
    if (!is_dds_shm_lock(lock) || lock.find('/') != std::string::npos) continue;
    const fs::path lock_path = shm_dir / lock;
    const int fd = ::open(lock_path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0) continue;  // gone already
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {  // a live process holds it
      ::close(fd);
      continue;
    }
    const std::string name = lock.substr(0, lock.size() - 3);
    std::vector<fs::path> files{shm_dir / name};
    if (name.rfind("fastrtps_port", 0) == 0) files.push_back(shm_dir / ("sem." + name + "_mutex"));
    files.push_back(lock_path);  // last, while we hold it: no one takes the name over in between
    for (const auto& f : files) {
      if (is_plain_file(f) && ::unlink(f.c_str()) == 0) removed.push_back(f);
    }
    ::close(fd);
  }
  return removed;
}

NodeRegistry::NodeRegistry(fs::path file, std::string token) : file_(std::move(file)), token_(std::move(token)) {}

void NodeRegistry::add(pid_t pid, const std::string& exe) {
  std::lock_guard<std::mutex> lk(mu_);
  std::error_code ec;
  const fs::path real = fs::canonical(exe, ec);
  nodes_[pid] = {ec ? exe : real.string(), process_start_time(pid)};
  save_locked();
}

void NodeRegistry::remove(pid_t pid) {
  std::lock_guard<std::mutex> lk(mu_);
  nodes_.erase(pid);
  save_locked();
}

void NodeRegistry::clear() {
  std::lock_guard<std::mutex> lk(mu_);
  nodes_.clear();
  std::error_code ec;
  fs::remove(file_, ec);
}

int NodeRegistry::kill_leftovers(const fs::path& file, std::ostream& err) {
  std::error_code ec;
  if (fs::symlink_status(file, ec).type() == fs::file_type::not_found) return -1;
  int killed = 0;
  try {
    if (!is_plain_file(file)) throw std::runtime_error("not a regular file");
    const json j = reports::read_json(file);
    const std::string token = j.at("token").get<std::string>();
    for (const auto& n : j.at("nodes")) {
      const auto pid = n.at("pid").get<pid_t>();
      const auto start = n.at("start").get<unsigned long long>();
      const std::string exe = n.at("exe").get<std::string>();
      if (pid <= 1 || pid == ::getpid() || start == 0 || process_start_time(pid) != start) continue;  // gone
      const fs::path real = fs::read_symlink("/proc/" + std::to_string(pid) + "/exe", ec);
      // Identity: the same process (start time), the same executable, started by that bench (its token).
      if (ec || real.string() != exe || token.size() != 32 || !environ_has(pid, std::string(kBenchTokenEnv) + "=" + token)) {
        err << "finhil bench: not stopping pid " << pid << " listed in " << file.string()
            << ": it is not a node that bench started (executable or token differ)\n";
        continue;
      }
      ::kill(pid, SIGKILL);
      ++killed;
      err << "finhil bench: stopped node pid " << pid << " (" << real.filename().string()
          << ") left by a previous bench\n";
    }
  } catch (const std::exception& e) {
    err << "finhil bench: ignoring unreadable " << file.string() << ": " << e.what() << "\n";
  }
  fs::remove(file, ec);
  return killed;
}

void NodeRegistry::save_locked() {
  json a = json::array();
  for (const auto& [pid, n] : nodes_) a.push_back(json{{"pid", pid}, {"exe", n.first}, {"start", n.second}});
  try {
    reports::write_file_atomic(file_, json{{"bench_pid", ::getpid()}, {"token", token_}, {"nodes", a}}.dump() + "\n");
  } catch (const std::exception&) {  // best effort: the registry only helps the next bench clean up
  }
}

}  // namespace finhil::bench
