// `finhil bench run`: suites → shards → slots → records → scores → reports (docs/bench.md).
#include "finhil/bench/orchestrator.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "finhil/bench/actuator_probe.hpp"    // issue 6
#include "finhil/bench/actuator_profile.hpp"  // issue 6
#include "finhil/bench/controller_profile.hpp"  // issue 15
#include "finhil/bench/run_slot.hpp"
#include "finhil/dds/participant.hpp"
#include "finhil/hil_io/rt/process.hpp"
#include "finhil/reports/atomic_file.hpp"
#include "finhil/reports/records.hpp"
#include "finhil/reports/report.hpp"
#include "finhil/reports/score.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace finhil::bench {

// ---------------------------------------------------------------- sharding
Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&](const std::string& why) {
    return std::invalid_argument("--shard '" + text + "': " + why + " (expected I/N with 1 <= I <= N, e.g. 2/4)");
  };
  if (slash == std::string::npos) throw bad("no '/'");
  std::size_t i = 0, n = 0;
  try {
    std::size_t p1 = 0, p2 = 0;
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    i = std::stoul(a, &p1);
    n = std::stoul(b, &p2);
    if (p1 != a.size() || p2 != b.size() || a.empty() || b.empty() || a[0] == '-' || b[0] == '-') throw bad("not integers");
  } catch (const std::invalid_argument&) {
    throw bad("not integers");
  } catch (const std::out_of_range&) {
    throw bad("out of range");
  }
  if (n < 1 || i < 1 || i > n) throw bad("index out of range");
  return Shard{i, n};
}

std::optional<Shard> shard_from_env(const std::function<const char*(const char*)>& getenv_fn) {
  auto get = [&](const char* name) -> std::optional<std::string> {
    const char* v = getenv_fn ? getenv_fn(name) : std::getenv(name);
    if (!v || !*v) return std::nullopt;
    return std::string(v);
  };
  auto num = [](const std::string& name, const std::string& v) -> long {
    std::size_t p = 0;
    long x = 0;
    try {
      x = std::stol(v, &p);
    } catch (const std::exception&) {
      p = 0;
    }
    if (p != v.size()) throw std::invalid_argument(name + "='" + v + "': not an integer");
    return x;
  };
  if (auto idx = get("CI_NODE_INDEX"), tot = get("CI_NODE_TOTAL"); idx && tot) {
    return parse_shard(std::to_string(num("CI_NODE_INDEX", *idx)) + "/" + std::to_string(num("CI_NODE_TOTAL", *tot)));
  }
  if (auto id = get("SLURM_ARRAY_TASK_ID"), cnt = get("SLURM_ARRAY_TASK_COUNT"); id && cnt) {
    const long mn = get("SLURM_ARRAY_TASK_MIN") ? num("SLURM_ARRAY_TASK_MIN", *get("SLURM_ARRAY_TASK_MIN")) : 0;
    const long i = num("SLURM_ARRAY_TASK_ID", *id) - mn + 1;
    const long n = num("SLURM_ARRAY_TASK_COUNT", *cnt);
    if (i < 1 || i > n)
      throw std::invalid_argument("SLURM_ARRAY_TASK_ID=" + *id + " (min " + std::to_string(mn) + ") outside 1.." +
                                  std::to_string(n) + " tasks (use a contiguous array, e.g. --array=0-" +
                                  std::to_string(n - 1) + ")");
    return Shard{static_cast<std::size_t>(i), static_cast<std::size_t>(n)};
  }
  return std::nullopt;
}

std::vector<RunRef> all_runs(const std::vector<Suite>& suites) {
  std::vector<RunRef> r;
  for (std::size_t s = 0; s < suites.size(); ++s)
    for (std::size_t i = 0; i < suites[s].runs.size(); ++i) r.push_back({s, i});
  return r;
}

std::vector<RunRef> select_shard(const std::vector<Suite>& suites, const std::vector<RunRef>& runs, Shard shard) {
  if (shard.count <= 1) return runs;
  constexpr double kPerRunCost = 0.5;  // [s] start-up and records per run, besides the simulated time
  std::vector<std::size_t> order(runs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto cost = [&](std::size_t i) {
    const auto& p = suites[runs[i].suite].runs[runs[i].run].plan;
    return p.duration_s + p.start_delay_s + kPerRunCost;
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost(a) > cost(b); });
  std::vector<double> load(shard.count, 0.0);
  std::vector<std::size_t> owner(runs.size(), 0);
  for (std::size_t i : order) {
    const auto best = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    owner[i] = best;
    load[best] += cost(i);
  }
  std::vector<RunRef> out;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (owner[i] == shard.index - 1) out.push_back(runs[i]);
  return out;
}

std::string executable_dir() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

// ---------------------------------------------------------------- output directory state
namespace {

bool is_temp_name(const std::string& n) {
  return (n.size() > 1 && n[0] == '.' && n.find(".tmp.") != std::string::npos) || n.rfind(".can.log.rec.", 0) == 0;
}

// /proc/<pid>/stat field 22 (start time in clock ticks since boot); 0 when the process does not exist.
unsigned long long process_start_time(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const auto rp = s.rfind(')');
  if (rp == std::string::npos) return 0;
  std::istringstream rest(s.substr(rp + 2));
  std::string field;
  for (int i = 3; i <= 22 && rest >> field; ++i)
    if (i == 22) return std::stoull(field);
  return 0;
}

// Node processes the bench started, in OUT/.finhil-bench.nodes, so that a bench killed with -9 leaves
// nothing behind for long: the next bench on the same OUT stops them.
class NodeRegistry {
 public:
  explicit NodeRegistry(fs::path file) : file_(std::move(file)) {}
  void add(pid_t pid, const std::string& exe) {
    std::lock_guard<std::mutex> lk(mu_);
    nodes_[pid] = {exe, process_start_time(pid)};
    save_locked();
  }
  void remove(pid_t pid) {
    std::lock_guard<std::mutex> lk(mu_);
    nodes_.erase(pid);
    save_locked();
  }
  void clear() {
    std::lock_guard<std::mutex> lk(mu_);
    nodes_.clear();
    std::error_code ec;
    fs::remove(file_, ec);
  }
  // Kills the processes a previous bench left (same executable, same start time). Returns how many.
  static int kill_leftovers(const fs::path& file, std::ostream& err) {
    std::error_code ec;
    if (!fs::exists(file, ec)) return -1;
    int killed = 0;
    try {
      const json j = reports::read_json(file);
      for (const auto& n : j.at("nodes")) {
        const auto pid = n.at("pid").get<pid_t>();
        const auto start = n.at("start").get<unsigned long long>();
        if (pid <= 1 || process_start_time(pid) != start || start == 0) continue;
        const fs::path exe = fs::read_symlink("/proc/" + std::to_string(pid) + "/exe", ec);
        if (ec || exe.filename() != fs::path(n.at("exe").get<std::string>()).filename()) continue;
        ::kill(pid, SIGKILL);
        ++killed;
        err << "finhil bench: stopped node pid " << pid << " (" << exe.filename().string()
            << ") left by a previous bench\n";
      }
    } catch (const std::exception& e) {
      err << "finhil bench: ignoring unreadable " << file.string() << ": " << e.what() << "\n";
    }
    fs::remove(file, ec);
    return killed;
  }

 private:
  void save_locked() {
    json a = json::array();
    for (const auto& [pid, n] : nodes_) a.push_back(json{{"pid", pid}, {"exe", n.first}, {"start", n.second}});
    try {
      reports::write_file_atomic(file_, json{{"bench_pid", ::getpid()}, {"nodes", a}}.dump() + "\n");
    } catch (const std::exception&) {
    }
  }
  fs::path file_;
  std::mutex mu_;
  std::map<pid_t, std::pair<std::string, unsigned long long>> nodes_;
};

}  // namespace

std::vector<fs::path> clean_stale(const fs::path& out, const std::vector<std::string>& suite_names) {
  std::vector<fs::path> removed;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec))
    if (e.is_regular_file(ec) && is_temp_name(e.path().filename().string())) {
      fs::remove(e.path(), ec);
      removed.push_back(e.path());
    }
  for (const auto& suite : std::set<std::string>(suite_names.begin(), suite_names.end())) {
    const fs::path sdir = out / suite;
    if (!fs::is_directory(sdir, ec)) continue;
    for (const auto& scen : fs::directory_iterator(sdir, ec)) {
      if (!scen.is_directory(ec)) continue;
      for (const auto& run : fs::directory_iterator(scen.path(), ec)) {
        if (!run.is_directory(ec)) continue;
        if (!fs::exists(run.path() / "run.json", ec)) {
          fs::remove_all(run.path(), ec);
          removed.push_back(run.path());
          continue;
        }
        for (const auto& f : fs::recursive_directory_iterator(run.path(), ec))
          if (f.is_regular_file(ec) && is_temp_name(f.path().filename().string())) removed.push_back(f.path());
      }
    }
  }
  for (const auto& p : removed) fs::remove(p, ec);
  return removed;
}

// ---------------------------------------------------------------- progress
namespace {

struct Counts {
  std::size_t done = 0, pass = 0, fail = 0, error = 0, outside = 0, met = 0, not_met = 0, skipped = 0;
};

class Progress {
 public:
  Progress(ProgressMode mode, std::size_t total, std::ostream& out, std::ostream& err)
      : mode_(mode), total_(total), out_(out), err_(err) {
    if (mode_ == ProgressMode::kAuto) mode_ = ::isatty(2) ? ProgressMode::kTty : ProgressMode::kPlain;
    t0_ = Clock::now();
  }
  ProgressMode mode() const { return mode_; }
  void event(const json& j) {
    if (mode_ != ProgressMode::kJsonLines) return;
    std::lock_guard<std::mutex> lk(mu_);
    out_ << j.dump() << "\n" << std::flush;
  }
  void message(const std::string& m) {
    std::lock_guard<std::mutex> lk(mu_);
    if (mode_ == ProgressMode::kJsonLines) {
      out_ << json{{"event", "message"}, {"text", m}}.dump() << "\n" << std::flush;
      return;
    }
    clear_line();
    err_ << m << "\n";
    redraw();
  }
  void started(const std::string& run_id, int slot) {
    event(json{{"event", "run_start"}, {"run_id", run_id}, {"slot", slot}});
    std::lock_guard<std::mutex> lk(mu_);
    running_[slot] = run_id;
    redraw();
  }
  void finished(int slot, const reports::ScoredRun& r, const SlotRunResult& s, bool resumed) {
    json j{{"event", "run_end"},
           {"run_id", r.run_id},
           {"suite", r.suite},
           {"scenario", r.scenario},
           {"controller", r.controller},
           {"outcome", r.outcome},
           {"verdict", reports::to_string(r.verdict)},
           {"expect", reports::to_string(r.expect)},
           {"met_expect", r.met_expect},
           {"margin", std::isfinite(r.stability.margin) ? json(r.stability.margin) : json(nullptr)},
           {"wall_s", s.wall_s},
           {"resumed", resumed},
           {"reason", r.reasons.empty() ? std::string() : r.reasons.front()}};
    event(j);
    std::lock_guard<std::mutex> lk(mu_);
    running_.erase(slot);
    ++c_.done;
    switch (r.verdict) {
      case reports::Verdict::pass: ++c_.pass; break;
      case reports::Verdict::fail: ++c_.fail; break;
      case reports::Verdict::error: ++c_.error; break;
      case reports::Verdict::outside_certificate: ++c_.outside; break;
    }
    (r.met_expect ? c_.met : c_.not_met)++;
    if (mode_ == ProgressMode::kTty || mode_ == ProgressMode::kPlain) {
      clear_line();
      std::ostringstream l;
      l << "[" << std::setw(3) << c_.done << "/" << total_ << "] " << (r.met_expect ? "ok  " : "NOT ") << std::left
        << std::setw(20) << reports::to_string(r.verdict) << std::setw(40) << (r.suite + "/" + r.run_id)
        << std::right << std::fixed << std::setprecision(2) << std::setw(6) << s.wall_s << " s";
      if (resumed) l << "  (kept)";
      if (!r.met_expect && !r.reasons.empty()) l << "  " << r.reasons.front();
      err_ << l.str() << "\n";
      redraw();
    }
  }
  void skipped(const std::string& run_id, const std::string& why) {
    event(json{{"event", "run_skipped"}, {"run_id", run_id}, {"reason", why}});
    std::lock_guard<std::mutex> lk(mu_);
    ++c_.skipped;
    if (mode_ == ProgressMode::kTty || mode_ == ProgressMode::kPlain) err_ << "skip " << run_id << ": " << why << "\n";
  }
  void done() {
    std::lock_guard<std::mutex> lk(mu_);
    clear_line();
  }
  Counts counts() {
    std::lock_guard<std::mutex> lk(mu_);
    return c_;
  }

 private:
  void clear_line() {
    if (mode_ == ProgressMode::kTty && drawn_) {
      err_ << "\r\033[K";
      drawn_ = false;
    }
  }
  void redraw() {
    if (mode_ != ProgressMode::kTty) return;
    constexpr int kWidth = 24;
    const int filled = total_ ? static_cast<int>(kWidth * c_.done / total_) : kWidth;
    std::ostringstream l;
    l << "\r\033[K[" << std::string(static_cast<std::size_t>(filled), '#')
      << std::string(static_cast<std::size_t>(kWidth - filled), '-') << "] " << c_.done << "/" << total_
      << "  pass " << c_.pass << "  fail " << c_.fail << "  error " << c_.error;
    if (c_.outside) l << "  outside " << c_.outside;
    if (c_.not_met) l << "  \033[1mnot as expected " << c_.not_met << "\033[0m";
    l << "  " << std::fixed << std::setprecision(1)
      << std::chrono::duration<double>(Clock::now() - t0_).count() << " s";
    for (const auto& [slot, id] : running_) l << "  [" << slot << "] " << id;
    std::string s = l.str();
    if (s.size() > 200) s.resize(200);
    err_ << s << std::flush;
    drawn_ = true;
  }
  ProgressMode mode_;
  std::size_t total_;
  std::ostream& out_;
  std::ostream& err_;
  std::mutex mu_;
  Counts c_;
  std::map<int, std::string> running_;
  bool drawn_ = false;
  Clock::time_point t0_;
};

// The existing records of `dir` are a complete run of exactly this plan (for --resume).
bool complete_and_same(const fs::path& dir, const RunSpec& spec) {
  try {
    const json run = reports::read_json(dir / "run.json");
    if (run.value("outcome", "") != "completed") return false;
    json have = reports::read_json(dir / "plan.json");
    json want = to_json(spec);
    have.erase("can_uri");
    want.erase("can_uri");
    return have == want;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

// ---------------------------------------------------------------- run_bench
int run_bench(const BenchOptions& o, std::ostream& out, std::ostream& err) {
  const auto t_start = Clock::now();
  // 1. suites: a bad suite runs nothing.
  std::vector<Suite> suites;
  try {
    suites = load_suites(o.suites);
  } catch (const ScenarioError& e) {
    for (const auto& d : e.diagnostics()) err << d.message() << "\n";
    err << "finhil bench: " << e.diagnostics().size() << " error(s) in the suites; nothing run\n";
    return 2;
  }
  // issue 15: a controller profile for every run (a contradiction, e.g. certificate criteria for an external
  // controller without a declared certificate, is bad input: nothing runs)
  if (!o.controller_profile.empty()) {
    ControllerProfile cp;
    try {
      cp = resolve_controller_profile(o.controller_profile);
    } catch (const std::exception& e) {
      err << "finhil bench: --controller-profile: " << e.what() << "\n";
      return 2;
    }
    std::string contradictions;
    for (auto& s : suites)
      for (auto& r : s.runs)
        if (const std::string why = apply_controller_profile(cp, r); !why.empty())
          contradictions += "\n  " + r.plan.run_id + ": " + why;
    if (!contradictions.empty()) {
      err << "finhil bench: controller profile '" << cp.name << "' contradicts the suite (nothing run):"
          << contradictions << "\n";
      return 2;
    }
  }
  reports::Formats formats;
  std::optional<Shard> shard = o.shard;
  try {
    formats = reports::Formats::parse(o.formats);
    if (!shard) shard = shard_from_env();
  } catch (const std::exception& e) {
    err << "finhil bench: " << e.what() << "\n";
    return 2;
  }
  if (o.jobs < 1) {
    err << "finhil bench: -j " << o.jobs << ": expected at least 1\n";
    return 2;
  }
  const bool attach = o.attach || o.external_actuator;
  int base_domain = 0;
  try {
    base_domain = dds::resolve_domain_id(o.domain);
  } catch (const std::exception& e) {
    err << "finhil bench: " << e.what() << "\n";
    return 2;
  }
  if (base_domain + o.jobs - 1 > 232) {
    err << "finhil bench: --domain " << base_domain << " with -j " << o.jobs << " needs domains up to "
        << base_domain + o.jobs - 1 << " (max 232)\n";
    return 2;
  }
  std::string base_partition = o.partition;
  if (base_partition.empty()) {
    const char* p = std::getenv("FINHIL_DDS_PARTITION");
    base_partition = p && *p ? p : "finhil";
  }
  const std::string bin_dir = o.bin_dir.empty() ? executable_dir() : o.bin_dir;
  const std::string plant_exe = !o.plant_exe.empty() ? o.plant_exe : (fs::path(bin_dir) / "finhil-plant").string();
  const std::string controller_exe =
      !o.controller_exe.empty() ? o.controller_exe : (fs::path(bin_dir) / "finhil-controller").string();

  // 2. which runs (shard, actuator capabilities)
  std::vector<RunRef> runs = all_runs(suites);
  const std::size_t n_all = runs.size();
  if (shard) runs = select_shard(suites, runs, *shard);

  // issue 6: the actuator profile and capability negotiation (run / skip with the reason / contradiction)
  std::optional<ActuatorProfile> profile;
  std::vector<RunRef> negotiated;
  std::vector<std::pair<std::string, std::string>> negotiated_skips;
  if (!o.actuator_profile.empty() || o.dry_run) {
    try {
      profile = resolve_actuator_profile(o.actuator_profile.empty() ? "emulator" : o.actuator_profile);
    } catch (const std::exception& e) {
      err << "finhil bench: --actuator: " << e.what() << "\n";
      return 2;
    }
    if (o.dry_run) {
      std::vector<const RunSpec*> specs;
      for (const auto& r : runs) specs.push_back(&suites[r.suite].runs[r.run]);
      return dry_run(*profile, specs, out, err);
    }
    std::string contradictions;
    for (const auto& r : runs) {
      const RunSpec& spec = suites[r.suite].runs[r.run];
      const Negotiation n = negotiate(*profile, spec);
      if (n.decision == Decision::kError) contradictions += "\n  " + spec.plan.run_id + ": " + n.reason;
      else if (n.decision == Decision::kSkip) negotiated_skips.emplace_back(spec.plan.run_id, n.reason);
      else negotiated.push_back(r);
    }
    if (!contradictions.empty()) {
      err << "finhil bench: actuator '" << profile->name << "' contradicts the suite (nothing run):" << contradictions
          << "\n";
      return 2;
    }
  }
  const bool issue6_external = profile && profile->kind == ActuatorKind::kExternal;
  std::vector<std::string> names;
  for (const auto& s : suites) names.push_back(s.name);

  // 3. output directory: lock, leftovers of a killed bench, stale files
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) {
    err << "finhil bench: cannot create " << o.out.string() << ": " << ec.message() << "\n";
    return 2;
  }
  const fs::path lock_path = o.out / ".finhil-bench.lock";
  const int lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd < 0 || ::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
    err << "finhil bench: " << o.out.string() << " is in use by another finhil bench (lock " << lock_path.string()
        << ")\n";
    if (lock_fd >= 0) ::close(lock_fd);
    return 2;
  }
  struct LockGuard {
    int fd;
    ~LockGuard() { ::close(fd); }
  } lock_guard{lock_fd};
  const fs::path nodes_file = o.out / ".finhil-bench.nodes";
  if (NodeRegistry::kill_leftovers(nodes_file, err) >= 0) {
    // The previous bench did not end cleanly: Fast DDS shared-memory segments of killed processes may be left.
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0)
      err << "finhil bench: note: 'fastdds shm clean' failed (fastdds-tools missing?)\n";
  }
  for (const auto& p : clean_stale(o.out, names)) err << "finhil bench: removed stale " << p.string() << "\n";
  NodeRegistry registry(nodes_file);

  Progress progress(o.progress, runs.size(), out, err);
  {
    json start{{"event", "start"}, {"runs", runs.size()}, {"runs_all_shards", n_all}, {"jobs", o.jobs},
               {"out", o.out.string()}, {"domain", base_domain}};
    if (shard) start["shard"] = std::to_string(shard->index) + "/" + std::to_string(shard->count);
    progress.event(start);
  }
  if (progress.mode() == ProgressMode::kTty || progress.mode() == ProgressMode::kPlain) {
    std::ostringstream m;
    m << "finhil bench: " << runs.size() << " run(s)";
    if (shard) m << " (shard " << shard->index << "/" << shard->count << " of " << n_all << ")";
    m << " from " << suites.size() << " suite(s), -j " << o.jobs << ", "
      << (attach ? "attached nodes" : "local nodes from " + bin_dir) << ", records in " << o.out.string();
    err << m.str() << "\n";
  }

  // Capabilities of the actuator: the emulator has all of them; an external actuator only a tachometer.
  std::set<std::string> caps;
  if (o.external_actuator) caps = {"tachometer"};
  else caps.insert(known_capabilities().begin(), known_capabilities().end());
  std::vector<RunRef> todo;
  if (profile) {  // issue 6: negotiated above
    for (const auto& [id, why] : negotiated_skips) progress.skipped(id, why);
    runs.clear();
    todo = negotiated;
  }
  for (const auto& r : runs) {
    const RunSpec& spec = suites[r.suite].runs[r.run];
    std::string missing;
    for (const auto& c : spec.requires_caps)
      if (!caps.count(c)) missing += (missing.empty() ? "" : ",") + c;
    if (!missing.empty()) progress.skipped(spec.plan.run_id, "the actuator lacks " + missing);
    else todo.push_back(r);
  }

  // 4. slots
  const std::atomic<bool>& stop = hil_io::rt::install_stop_signal_handlers();
  std::atomic<std::size_t> next{0};
  std::mutex results_mu;
  std::vector<reports::ScoredRun> scored(todo.size());
  std::vector<bool> have(todo.size(), false);
  std::atomic<bool> infra{false};
  bool any_external_controller = false;  // issue 15: one external controller on one bus: one slot
  for (const auto& r : todo)
    if (suites[r.suite].runs[r.run].controller_profile.kind == "external") any_external_controller = true;
  if (any_external_controller && (o.external_actuator || issue6_external)) {
    err << "finhil bench: an external controller needs the plant emulator (it is the time master and the actuator "
           "the bench starts); with an external actuator too there is nothing for the bench to run — nothing run\n";
    return 2;
  }
  const int issue6_jobs = issue6_external || any_external_controller ? 1 : o.jobs;  // issue 6: one actuator, one slot
  const int slots = std::max(1, std::min<int>(issue6_jobs, static_cast<int>(std::max<std::size_t>(todo.size(), 1))));
  auto slot_main = [&](int slot) {
    SlotConfig c;
    c.index = slot;
    c.domain_id = base_domain + slot;
    c.partition = attach ? base_partition : base_partition + "-" + std::to_string(::getpid());
    c.dds_profile = o.dds_profile;
    c.can_uri = "udp://239.74.163.2:" + std::to_string(o.can_port + slot) + "?iface=127.0.0.1";
    c.attach = attach;
    c.external_actuator = o.external_actuator;
    c.fresh_nodes = o.fresh_nodes;
    c.mcap = !o.no_mcap;
    c.plant_exe = plant_exe;
    c.controller_exe = controller_exe;
    c.plant_args = o.plant_args;
    c.controller_args = o.controller_args;
    if (profile) {  // issue 6: the profile's bus and safety limits
      c.external_actuator = c.external_actuator || issue6_external;
      if (issue6_external) c.can_uri = profile->bus;
      c.controller_args.insert(c.controller_args.end(),
                               {"--safety", hil_io::to_kv(profile->safety), "--safety-sensors",
                                profile->from_card ? "card" : "declared"});
    }
    c.run_timeout_s = o.timeout_s;
    c.startup_timeout_s = o.startup_timeout_s;
    c.on_spawn = [&](pid_t pid, const std::string& exe) { registry.add(pid, exe); };
    c.on_reap = [&](pid_t pid) { registry.remove(pid); };
    std::unique_ptr<RunSlot> rs;
    std::string slot_error;
    try {
      rs = std::make_unique<RunSlot>(c);
    } catch (const std::exception& e) {
      slot_error = std::string("DDS: ") + e.what();
      infra = true;
      progress.message("finhil bench: slot " + std::to_string(slot) + ": " + slot_error);
      return;
    }
    int runs_in_slot = 0;
    for (;;) {
      if (stop.load()) break;
      const std::size_t i = next.fetch_add(1);
      // --fresh-nodes: a new slot (participant, writers, nodes) per run, so that the --once nodes see
      // neither old plans nor old run control (transient-local) of the slot's earlier runs.
      if (i < todo.size() && runs_in_slot >= (o.fresh_nodes ? 1 : kRunsPerSlot)) {
        rs->shutdown();
        rs.reset();
        try {
          rs = std::make_unique<RunSlot>(c);
        } catch (const std::exception& e) {
          infra = true;
          progress.message("finhil bench: slot " + std::to_string(slot) + ": DDS: " + e.what());
          return;
        }
        runs_in_slot = 0;
      }
      if (i >= todo.size()) break;
      const RunSpec& spec = suites[todo[i].suite].runs[todo[i].run];
      const fs::path dir = o.out / spec.plan.suite / spec.plan.scenario / spec.plan.run_id;
      SlotRunResult sr;
      bool resumed = false;
      if (o.resume && complete_and_same(dir, spec)) {
        resumed = true;
        sr.outcome = "completed";
      } else {
        progress.started(spec.plan.run_id, slot);
        sr = rs->execute(spec, dir, stop);
        ++runs_in_slot;
        if (sr.infrastructure_error) infra = true;
      }
      reports::ScoredRun s = reports::score_run(dir);
      if (!resumed && s.wall_s == s.wall_s) sr.wall_s = s.wall_s;
      progress.finished(slot, s, sr, resumed);
      std::lock_guard<std::mutex> lk(results_mu);
      scored[i] = std::move(s);
      have[i] = true;
    }
    rs->shutdown();
  };
  std::vector<std::thread> threads;
  for (int s = 0; s < slots; ++s) threads.emplace_back(slot_main, s);
  for (auto& t : threads) t.join();
  registry.clear();
  progress.done();

  // 5. reports over the runs of this invocation
  std::vector<reports::ScoredRun> done;
  for (std::size_t i = 0; i < scored.size(); ++i)
    if (have[i]) done.push_back(std::move(scored[i]));
  const bool interrupted = stop.load();
  const std::size_t not_run = todo.size() - done.size();
  if (done.empty()) {
    err << "finhil bench: no run completed" << (interrupted ? " (interrupted)" : "") << "\n";
    return 2;
  }
  reports::SuiteReport report = reports::build_report(std::move(done));
  std::vector<fs::path> written;
  try {
    written = reports::write_reports(report, o.out, formats);
  } catch (const std::exception& e) {
    err << "finhil bench: cannot write reports: " << e.what() << "\n";
    return 2;
  }
  // 1: some run did not meet its expect (an ERROR run never does). 2: a record of a run that completed is
  // malformed (e.g. a criterion the reporter does not know: bad input), or the bench itself failed. A run
  // that did not complete lacks records by nature (no design.json after a rejection): that alone is 1.
  int rc = 0;
  for (const auto& r : report.runs) {
    if (!r.met_expect) rc = std::max(rc, 1);
    if (r.bad_records && r.outcome == "completed") rc = 2;
  }
  if (infra.load() || interrupted || not_run > 0) rc = 2;
  const double wall = std::chrono::duration<double>(Clock::now() - t_start).count();
  const auto& sm = report.summary;
  json summary{{"event", "summary"},      {"runs", sm.runs},       {"pass", sm.pass},
               {"fail", sm.fail},         {"error", sm.error},     {"outside_certificate", sm.outside_certificate},
               {"met_expect", sm.met_expect}, {"not_met_expect", sm.not_met_expect},
               {"skipped", progress.counts().skipped}, {"wall_s", wall}, {"exit_code", rc},
               {"interrupted", interrupted}, {"infrastructure_error", infra.load()}};
  json files = json::array();
  for (const auto& p : written) files.push_back(p.string());
  summary["reports"] = files;
  progress.event(summary);
  if (progress.mode() != ProgressMode::kJsonLines) {
    std::ostringstream m;
    m << "finhil bench: " << sm.runs << " runs: " << sm.pass << " pass, " << sm.fail << " fail, " << sm.error
      << " error, " << sm.outside_certificate << " outside certificate; " << sm.met_expect << " met expect, "
      << sm.not_met_expect << " did not";
    if (progress.counts().skipped) m << "; " << progress.counts().skipped << " skipped";
    m << "; " << std::fixed << std::setprecision(1) << wall << " s";
    if (interrupted) m << "; INTERRUPTED (" << not_run << " runs not run)";
    if (infra.load()) m << "; infrastructure error";
    err << m.str() << "\n";
    if (progress.mode() != ProgressMode::kQuiet)
      for (const auto& p : written) err << "  " << p.string() << "\n";
  }
  return rc;
}

}  // namespace finhil::bench
