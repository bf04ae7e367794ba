// `finhil bench run`: suites → shards → slots → records → scores → reports (docs/bench.md).
#include "finhil/bench/orchestrator.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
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

#include "finhil/bench/actuator_probe.hpp"
#include "finhil/bench/actuator_profile.hpp"
#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/out_dir.hpp"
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

std::string executable_dir() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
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
    sim_.erase(slot);
    first_.erase(slot);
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
    skipped_.emplace_back(run_id, why);
    if (mode_ == ProgressMode::kTty || mode_ == ProgressMode::kPlain) err_ << "skip " << run_id << ": " << why << "\n";
  }
  // Within a run: its simulated time and, from the rate so far, the ETA of the run (TTY line, JSON-lines event).
  void in_run(int slot, const std::string& run_id, double t_sim, double duration, double wall) {
    double eta = -1.0;  // from the rate since the first sample of the run (start-up excluded); -1: not known yet
    {
      std::lock_guard<std::mutex> lk(mu_);
      auto [it, fresh] = first_.try_emplace(slot, std::make_pair(wall, t_sim));
      if (!fresh && t_sim > it->second.second && wall > it->second.first)
        eta = (duration - t_sim) * (wall - it->second.first) / (t_sim - it->second.second);
    }
    event(json{{"event", "progress"}, {"run_id", run_id}, {"slot", slot}, {"t_sim_s", t_sim},
               {"duration_s", duration}, {"wall_s", wall}, {"eta_s", eta >= 0.0 ? json(eta) : json(nullptr)}});
    std::lock_guard<std::mutex> lk(mu_);
    std::ostringstream s;
    s << std::fixed << std::setprecision(1) << t_sim << "/" << duration << " s";
    if (eta >= 0.0) s << ", ETA " << eta << " s";
    sim_[slot] = s.str();
    redraw();
  }
  void done() {
    std::lock_guard<std::mutex> lk(mu_);
    clear_line();
  }
  Counts counts() {
    std::lock_guard<std::mutex> lk(mu_);
    return c_;
  }
  std::vector<std::pair<std::string, std::string>> skipped_runs() {
    std::lock_guard<std::mutex> lk(mu_);
    return skipped_;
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
    for (const auto& [slot, id] : running_) {
      l << "  [" << slot << "] " << id;
      if (auto it = sim_.find(slot); it != sim_.end()) l << " " << it->second;
    }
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
  std::vector<std::pair<std::string, std::string>> skipped_;  // run_id, why
  std::map<int, std::string> running_, sim_;  // per slot: the run, its simulated time / ETA
  std::map<int, std::pair<double, double>> first_;  // per slot: (wall, simulated time) of the run's first sample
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
// One invocation in named phases: prepare (suites, profiles, options) → select (shard, actuator negotiation,
// capabilities) → open the output directory → run the slots → finish (reports, exit code, summary). Each phase
// returns kContinue or the exit code (2: bad input / infrastructure, nothing or not everything run).
namespace {

constexpr int kContinue = -1;

class BenchInvocation {
 public:
  BenchInvocation(const BenchOptions& o, std::ostream& out, std::ostream& err) : o_(o), out_(out), err_(err) {}

  int run() {
    if (o_.private_records) ::umask(077);  // records 0700/0600: directories, files and the reports
    // The nodes this bench starts inherit the token: a later bench stops a listed pid only when it carries it.
    ::setenv(kBenchTokenEnv, token_.c_str(), 1);
    for (int (BenchInvocation::*phase)() : {&BenchInvocation::prepare, &BenchInvocation::select,
                                           &BenchInvocation::open_output, &BenchInvocation::run_slots}) {
      if (const int rc = (this->*phase)(); rc != kContinue) return rc;
    }
    return finish();
  }

 private:
  // 1. suites (a bad suite runs nothing), the controller profile for every run, options, node executables
  int prepare() {
    if (const std::string why = option_problem(); !why.empty()) {
      err_ << "finhil bench: " << why << "\n";
      return 2;
    }
    try {
      suites_ = load_suites(o_.suites, o_.load);
    } catch (const ScenarioError& e) {
      for (const auto& d : e.diagnostics()) err_ << d.message() << "\n";
      err_ << "finhil bench: " << e.diagnostics().size() << " error(s) in the suites; nothing run\n";
      return 2;
    }
    // a contradiction (e.g. certificate criteria for an external controller without a declared certificate) is
    // bad input: nothing runs
    if (!o_.controller_profile.empty()) {
      ControllerProfile cp;
      try {
        cp = resolve_controller_profile(o_.controller_profile);
      } catch (const std::exception& e) {
        err_ << "finhil bench: --controller-profile: " << e.what() << "\n";
        return 2;
      }
      std::string contradictions;
      for (auto& s : suites_)
        for (auto& r : s.runs)
          if (const std::string why = apply_controller_profile(cp, r); !why.empty())
            contradictions += "\n  " + r.plan.run_id + ": " + why;
      if (!contradictions.empty()) {
        err_ << "finhil bench: controller profile '" << cp.name << "' contradicts the suite (nothing run):"
             << contradictions << "\n";
        return 2;
      }
    }
    shard_ = o_.shard;
    try {
      formats_ = reports::Formats::parse(o_.formats);
      if (o_.shard_auto) {
        shard_ = shard_from_env(nullptr, ShardEnv::kAuto);
        if (!shard_)
          throw std::invalid_argument(
              "--shard auto: no scheduler variables set (CI_NODE_INDEX/CI_NODE_TOTAL, FINHIL_SHARD_INDEX/"
              "FINHIL_SHARD_TOTAL, JOB_COMPLETION_INDEX + FINHIL_SHARD_TOTAL, SLURM_ARRAY_TASK_ID, "
              "TEST_SHARD_INDEX/TEST_TOTAL_SHARDS; docs/scale-out.md)");
      } else if (!shard_) {
        shard_ = shard_from_env();
      }
      if (shard_) (void)acknowledge_shard(*shard_);
    } catch (const std::exception& e) {
      err_ << "finhil bench: " << e.what() << "\n";
      return 2;
    }
    if (o_.jobs < 1) {
      err_ << "finhil bench: -j " << o_.jobs << ": expected at least 1\n";
      return 2;
    }
    attach_ = o_.attach || o_.external_actuator;
    try {
      base_domain_ = dds::resolve_domain_id(o_.domain);
    } catch (const std::exception& e) {
      err_ << "finhil bench: " << e.what() << "\n";
      return 2;
    }
    if (base_domain_ + o_.jobs - 1 > 232) {
      err_ << "finhil bench: --domain " << base_domain_ << " with -j " << o_.jobs << " needs domains up to "
           << base_domain_ + o_.jobs - 1 << " (max 232)\n";
      return 2;
    }
    base_partition_ = o_.partition;
    if (base_partition_.empty()) {
      const char* p = std::getenv("FINHIL_DDS_PARTITION");
      base_partition_ = p && *p ? p : "finhil";
    }
    if (!o_.dry_run) {
      // The DDS profile is loaded (and refused) before OUT exists: a participant on the bench's first domain.
      try {
        // a regular file of at most 64 MiB (a FIFO or /dev/zero would block or never end)
        const std::string prof = o_.security_dir.empty() ? dds::resolve_profile_file(o_.dds_profile)
                                                         : dds::resolve_secure_profile_file(o_.dds_profile);
        std::error_code fe;
        if (!fs::is_regular_file(prof, fe) || fs::file_size(prof, fe) > kMaxInputFileBytes)
          throw std::runtime_error(prof + ": not a regular file of at most 64 MiB");
        dds::ParticipantOptions po;
        po.domain_id = base_domain_;
        po.profile_file = o_.dds_profile;
        po.security_dir = o_.security_dir;
        po.security_role = o_.security_role;
        po.name = "finhil-bench-probe";
        po.partition = base_partition_ + "-probe-" + std::to_string(::getpid());
        (void)dds::Participant(po);
      } catch (const std::exception& e) {
        err_ << "finhil bench: " << (o_.security_dir.empty() ? "--dds-profile" : "--security") << ": " << e.what()
             << " (nothing run)\n";
        return 2;
      }
    }
    bin_dir_ = o_.bin_dir.empty() ? executable_dir() : o_.bin_dir;
    plant_exe_ = !o_.plant_exe.empty() ? o_.plant_exe : (fs::path(bin_dir_) / "finhil-plant").string();
    controller_exe_ =
        !o_.controller_exe.empty() ? o_.controller_exe : (fs::path(bin_dir_) / "finhil-controller").string();
    return kContinue;
  }

  // 2. which runs: the shard, the actuator profile's negotiation (run / skip with the reason / contradiction;
  // --dry-run ends here)
  int select() {
    runs_ = all_runs(suites_);
    n_all_ = runs_.size();
    if (shard_) runs_ = select_shard(suites_, runs_, *shard_);
    // the build and the target the runs go to (the same plan on another actuator is another experiment); the plan
    // is the suites' before the actuator's negotiation, which each shard does for its own runs only
    build_ = build_id() + " actuator=" +
             (!o_.actuator_profile.empty() ? o_.actuator_profile : (o_.external_actuator ? "external" : "emulator"));
    plan_ = shard_plan(suites_, shard_ ? shard_->count : 1, build_);
    if (o_.external_actuator)  // the criteria the suite states for an external actuator (criteria_by_target)
      for (auto& s : suites_)
        for (auto& run : s.runs) apply_target_criteria(run, to_string(ActuatorKind::kExternal));
    if (o_.actuator_profile.empty() && !o_.dry_run) return kContinue;
    try {
      profile_ = resolve_actuator_profile(o_.actuator_profile.empty() ? "emulator" : o_.actuator_profile);
    } catch (const std::exception& e) {
      err_ << "finhil bench: --actuator: " << e.what() << "\n";
      return 2;
    }
    if (o_.dry_run) {
      std::vector<const RunSpec*> specs;
      for (const auto& r : runs_) specs.push_back(&spec_of(r));
      return dry_run(*profile_, specs, out_, err_);
    }
    std::string contradictions;
    for (const auto& r : runs_) {
      const RunSpec& spec = spec_of(r);
      const Negotiation n = negotiate(*profile_, spec);
      if (n.decision == Decision::kError) contradictions += "\n  " + spec.plan.run_id + ": " + n.reason;
      else if (n.decision == Decision::kSkip) negotiated_skips_.emplace_back(spec.plan.run_id, n.reason);
      else negotiated_.push_back(r);
      // an unpinned time mode follows the target (lockstep on the emulator, real time on an actuator), and so do
      // the criteria the suite states per target kind (criteria_by_target)
      if (n.decision == Decision::kRun) {
        RunSpec& run = suites_[r.suite].runs[r.run];
        run.plan.time_mode = n.time_mode;
        apply_target_criteria(run, to_string(profile_->kind));
      }
    }
    if (!contradictions.empty()) {
      err_ << "finhil bench: actuator '" << profile_->name << "' contradicts the suite (nothing run):"
           << contradictions << "\n";
      return 2;
    }
    profile_external_ = profile_->kind == ActuatorKind::kExternal;
    return kContinue;
  }

  // 3. the output directory: created, locked, leftovers of a killed bench killed, stale files removed; then the
  // progress reporter and the runs the actuator can do
  int open_output() {
    std::error_code ec;
    if (const std::string why = out_dir_problem(o_.out); !why.empty()) {
      err_ << "finhil bench: --out " << o_.out.string() << ": " << why << " (nothing run)\n";
      return 2;
    }
    fs::create_directories(o_.out, ec);
    if (ec) {
      err_ << "finhil bench: cannot create " << o_.out.string() << ": " << ec.message() << "\n";
      return 2;
    }
    const fs::path lock_path = o_.out / ".finhil-bench.lock";
    const int lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (lock_fd < 0 || ::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
      err_ << "finhil bench: " << o_.out.string() << " is in use by another finhil bench (lock "
           << lock_path.string() << ")\n";
      if (lock_fd >= 0) ::close(lock_fd);
      return 2;
    }
    lock_.fd = lock_fd;
    const fs::path nodes_file = o_.out / ".finhil-bench.nodes";
    if (NodeRegistry::kill_leftovers(nodes_file, err_) >= 0) {
      // The previous bench did not end cleanly: Fast DDS shared-memory segments of killed processes may be left.
      if (std::system("fastdds shm clean >/dev/null 2>&1") != 0)
        err_ << "finhil bench: note: 'fastdds shm clean' failed (fastdds-tools missing?)\n";
    }
    for (const auto& p : clean_stale(o_.out)) err_ << "finhil bench: removed stale " << p.string() << "\n";
    registry_ = std::make_unique<NodeRegistry>(nodes_file, token_);

    progress_ = std::make_unique<Progress>(o_.progress, runs_.size(), out_, err_);
    announce();
    // Capabilities of the actuator: the emulator has all of them; an external actuator only a tachometer.
    std::set<std::string> caps;
    if (o_.external_actuator) caps = {"tachometer"};
    else caps.insert(known_capabilities().begin(), known_capabilities().end());
    if (profile_) {  // negotiated in select()
      for (const auto& [id, why] : negotiated_skips_) progress_->skipped(id, why);
      runs_.clear();
      todo_ = negotiated_;
    }
    for (const auto& r : runs_) {
      const RunSpec& spec = spec_of(r);
      std::string missing;
      for (const auto& c : spec.requires_caps)
        if (!caps.count(c)) missing += (missing.empty() ? "" : ",") + c;
      if (!missing.empty()) progress_->skipped(spec.plan.run_id, "the actuator lacks " + missing);
      else todo_.push_back(r);
    }
    return kContinue;
  }

  void announce() {
    json start{{"event", "start"}, {"runs", runs_.size()}, {"runs_all_shards", n_all_}, {"jobs", o_.jobs},
               {"out", o_.out.string()}, {"domain", base_domain_}};
    if (shard_) {
      start["shard"] = std::to_string(shard_->index) + "/" + std::to_string(shard_->count);
      start["shard_source"] = shard_->source;
    }
    start["plan_id"] = plan_id(plan_, shard_ ? shard_->count : 1, build_);
    progress_->event(start);
    if (progress_->mode() == ProgressMode::kTty || progress_->mode() == ProgressMode::kPlain) {
      std::ostringstream m;
      m << "finhil bench: " << runs_.size() << " run(s)";
      if (shard_)
        m << " (shard " << shard_->index << "/" << shard_->count << " of " << n_all_
          << (shard_->variables.empty() ? std::string() : ", from " + shard_->variables) << ")";
      m << " from " << suites_.size() << " suite(s), -j " << o_.jobs << ", "
        << (attach_ ? "attached nodes" : "local nodes from " + bin_dir_) << ", records in " << o_.out.string();
      err_ << m.str() << "\n";
    }
  }

  // 4. the slots: one thread each, taking runs from a shared counter (-j; one slot when one actuator or one
  // external controller serves every run)
  int run_slots() {
    stop_ = &hil_io::rt::install_stop_signal_handlers();
    scored_.resize(todo_.size());
    have_.assign(todo_.size(), false);
    bool any_external_controller = false;  // one external controller on one bus: one slot
    for (const auto& r : todo_)
      if (spec_of(r).controller_profile.kind == "external") any_external_controller = true;
    if (any_external_controller && (o_.external_actuator || profile_external_)) {
      err_ << "finhil bench: an external controller needs the plant emulator (it is the time master and the "
              "actuator the bench starts); with an external actuator too there is nothing for the bench to run — "
              "nothing run\n";
      return 2;
    }
    const int jobs = profile_external_ || any_external_controller ? 1 : o_.jobs;
    slots_ = std::max(1, std::min<int>(jobs, static_cast<int>(std::max<std::size_t>(todo_.size(), 1))));
    // Live view: where each slot's traffic is, so that `finhil can dump URI` (or candump on a real bus) and a DDS
    // tool can watch the runs while they go.
    for (int s = 0; s < slots_; ++s) {
      const SlotConfig c = slot_config(s);
      progress_->event({{"event", "slot"}, {"slot", s}, {"can_uri", c.can_uri}, {"dds_domain", c.domain_id},
                        {"dds_partition", c.partition}});
      if (progress_->mode() == ProgressMode::kTty || progress_->mode() == ProgressMode::kPlain)
        err_ << "finhil bench: slot " << s << ": CAN " << c.can_uri << " (watch: finhil can dump '" << c.can_uri
             << "'), DDS domain " << c.domain_id << " partition '" << c.partition << "'"
             << (c.security_dir.empty() ? "" : ", DDS-Security " + c.security_dir + " as " + c.security_role) << "\n";
    }
    std::vector<std::thread> threads;
    for (int s = 0; s < slots_; ++s) threads.emplace_back([this, s] { slot_main(s); });
    for (auto& t : threads) t.join();
    registry_->clear();
    progress_->done();
    return kContinue;
  }

  SlotConfig slot_config(int slot) {
    SlotConfig c;
    c.index = slot;
    c.domain_id = base_domain_ + slot;
    c.partition = attach_ ? base_partition_ : base_partition_ + "-" + std::to_string(::getpid());
    c.dds_profile = o_.dds_profile;
    // absolute: the nodes resolve it, whatever their working directory
    c.security_dir = o_.security_dir.empty() ? std::string() : fs::absolute(o_.security_dir).string();
    c.security_role = o_.security_role;
    c.can_uri = "udp://239.74.163.2:" + std::to_string(o_.can_port + slot) + "?iface=127.0.0.1";
    c.attach = attach_;
    c.external_actuator = o_.external_actuator;
    c.fresh_nodes = o_.fresh_nodes;
    c.mcap = !o_.no_mcap;
    c.plant_exe = plant_exe_;
    c.controller_exe = controller_exe_;
    c.plant_args = o_.plant_args;
    c.controller_args = o_.controller_args;
    if (profile_) {  // the actuator profile's bus and safety limits
      c.external_actuator = c.external_actuator || profile_external_;
      if (profile_external_) c.can_uri = profile_->bus;
      c.controller_args.insert(c.controller_args.end(),
                               {"--safety", hil_io::to_kv(profile_->safety), "--safety-sensors",
                                profile_->from_card ? "card" : "declared"});
    }
    c.run_timeout_s = o_.timeout_s;
    c.startup_timeout_s = o_.startup_timeout_s;
    c.on_spawn = [this](pid_t pid, const std::string& exe) { registry_->add(pid, exe); };
    c.on_reap = [this](pid_t pid) { registry_->remove(pid); };
    return c;
  }

  void slot_main(int slot) {
    std::string current;  // the run in this slot, and when it started (for the in-run progress)
    Clock::time_point current_t0 = Clock::now();
    SlotConfig c = slot_config(slot);
    c.on_progress = [this, slot, &current, &current_t0](double t_sim, double duration) {
      progress_->in_run(slot, current, t_sim, duration,
                        std::chrono::duration<double>(Clock::now() - current_t0).count());
    };
    std::unique_ptr<RunSlot> rs;
    try {
      rs = std::make_unique<RunSlot>(c);
    } catch (const std::exception& e) {
      infra_ = true;
      progress_->message("finhil bench: slot " + std::to_string(slot) + ": DDS: " + e.what());
      return;
    }
    int runs_in_slot = 0;
    for (;;) {
      if (stop_->load()) break;
      const std::size_t i = next_.fetch_add(1);
      // --fresh-nodes: a new slot (participant, writers, nodes) per run, so that the --once nodes see
      // neither old plans nor old run control (transient-local) of the slot's earlier runs.
      if (i < todo_.size() && runs_in_slot >= (o_.fresh_nodes ? 1 : kRunsPerSlot)) {
        rs->shutdown();
        rs.reset();
        try {
          rs = std::make_unique<RunSlot>(c);
        } catch (const std::exception& e) {
          infra_ = true;
          progress_->message("finhil bench: slot " + std::to_string(slot) + ": DDS: " + e.what());
          return;
        }
        runs_in_slot = 0;
      }
      if (i >= todo_.size()) break;
      const RunSpec& spec = spec_of(todo_[i]);
      const fs::path dir = o_.out / spec.plan.suite / spec.plan.scenario / spec.plan.run_id;
      SlotRunResult sr;
      bool resumed = false;
      if (o_.resume && complete_and_same(dir, spec)) {
        resumed = true;
        sr.outcome = "completed";
      } else {
        try {  // listed before it exists: a later bench's cleanup removes only directories listed there
          record_run_dir(o_.out, dir);
        } catch (const std::exception& e) {
          infra_ = true;
          progress_->message(std::string("finhil bench: ") + e.what());
          break;
        }
        progress_->started(spec.plan.run_id, slot);
        current = spec.plan.run_id;
        current_t0 = Clock::now();
        sr = rs->execute(spec, dir, *stop_);
        ++runs_in_slot;
        if (sr.infrastructure_error) infra_ = true;
      }
      reports::ScoredRun s = reports::score_run(dir);
      if (!resumed && s.wall_s == s.wall_s) sr.wall_s = s.wall_s;
      progress_->finished(slot, s, sr, resumed);
      std::lock_guard<std::mutex> lk(results_mu_);
      scored_[i] = std::move(s);
      have_[i] = true;
    }
    rs->shutdown();
  }

  // 5. reports over the runs of this invocation, the exit code and the summary
  int finish() {
    std::vector<reports::ScoredRun> done;
    for (std::size_t i = 0; i < scored_.size(); ++i)
      if (have_[i]) done.push_back(std::move(scored_[i]));
    const bool interrupted = stop_->load();
    const std::size_t not_run = todo_.size() - done.size();
    if (done.empty()) {
      err_ << "finhil bench: no run completed" << (interrupted ? " (interrupted)" : "") << "\n";
      return 2;
    }
    const ShardOutcome outcome = shard_outcome();
    std::map<std::string, std::string> ids;  // suite/scenario/run_id → content ID
    for (const auto& p : plan_) ids[p.suite + "/" + p.scenario + "/" + p.run_id] = p.content_id;
    for (auto& r : done) r.content_id = ids[r.suite + "/" + r.scenario + "/" + r.run_id];
    reports::SuiteReport report = reports::build_report(std::move(done));
    report.meta.dds = {{"domains", json::array()}, {"partition", attach_ ? base_partition_ : base_partition_ + "-<pid>"},
                       {"profile", o_.dds_profile.empty() ? std::string("default (loopback)") : o_.dds_profile},
                       {"attached_nodes", attach_},
                       {"security", o_.security_dir.empty() ? json(false)
                                                            : json{{"dir", o_.security_dir}, {"role", o_.security_role}}}};
    for (int slot = 0; slot < slots_; ++slot) {
      const SlotConfig c = slot_config(slot);
      report.meta.dds["domains"].push_back(c.domain_id);
      report.meta.can.push_back(c.can_uri);
    }
    std::vector<fs::path> written;
    try {
      // shard.json: the plan (every run, its content ID and owner) for `finhil report merge`; a shard's JUnit
      // file has the shard in its name, so that collecting every shard's files into one place clashes nowhere.
      const Shard sh = shard_.value_or(Shard{1, 1, "none", ""});
      reports::write_file_atomic(o_.out / reports::kShardPlanFile, shard_json(plan_, sh, build_, outcome).dump(1) + "\n");
      written = reports::write_reports(report, o_.out, formats_, junit_name(sh));
      written.push_back(o_.out / reports::kShardPlanFile);
    } catch (const std::exception& e) {
      err_ << "finhil bench: cannot write reports: " << e.what() << "\n";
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
    if (infra_.load() || interrupted || not_run > 0) rc = 2;
    summarise(report, written, rc, interrupted, not_run);
    return rc;
  }

  void summarise(const reports::SuiteReport& report, const std::vector<fs::path>& written, int rc, bool interrupted,
                 std::size_t not_run) {
    const double wall = std::chrono::duration<double>(Clock::now() - t_start_).count();
    const auto& sm = report.summary;
    json summary{{"event", "summary"},      {"runs", sm.runs},       {"pass", sm.pass},
                 {"fail", sm.fail},         {"error", sm.error},     {"outside_certificate", sm.outside_certificate},
                 {"met_expect", sm.met_expect}, {"not_met_expect", sm.not_met_expect},
                 {"skipped", progress_->counts().skipped}, {"wall_s", wall}, {"exit_code", rc},
                 {"interrupted", interrupted}, {"infrastructure_error", infra_.load()}};
    json files = json::array();
    for (const auto& p : written) files.push_back(p.string());
    summary["reports"] = files;
    progress_->event(summary);
    if (progress_->mode() == ProgressMode::kJsonLines) return;
    std::ostringstream m;
    m << "finhil bench: " << sm.runs << " runs: " << sm.pass << " pass, " << sm.fail << " fail, " << sm.error
      << " error, " << sm.outside_certificate << " outside certificate; " << sm.met_expect << " met expect, "
      << sm.not_met_expect << " did not";
    if (progress_->counts().skipped) m << "; " << progress_->counts().skipped << " skipped";
    m << "; " << std::fixed << std::setprecision(1) << wall << " s";
    if (interrupted) m << "; INTERRUPTED (" << not_run << " runs not run)";
    if (infra_.load()) m << "; infrastructure error";
    err_ << m.str() << "\n";
    if (progress_->mode() != ProgressMode::kQuiet)
      for (const auto& p : written) err_ << "  " << p.string() << "\n";
  }

  const RunSpec& spec_of(const RunRef& r) const { return suites_[r.suite].runs[r.run]; }

  // The numeric options: finite and in range, each error naming its flag.
  std::string option_problem() const {
    auto fmt = [](double v) {
      std::ostringstream s;
      s << v;
      return s.str();
    };
    if (!std::isfinite(o_.timeout_s) || o_.timeout_s < 0.0 || o_.timeout_s > kMaxRunTimeout_s)
      return "--timeout " + fmt(o_.timeout_s) + ": expected seconds in [0, " + fmt(kMaxRunTimeout_s) + "] (0: automatic)";
    if (!std::isfinite(o_.startup_timeout_s) || !(o_.startup_timeout_s > 0.0) || o_.startup_timeout_s > kMaxStartupTimeout_s)
      return "--startup-timeout " + fmt(o_.startup_timeout_s) + ": expected seconds in (0, " + fmt(kMaxStartupTimeout_s) + "]";
    if (o_.can_port < 1 || o_.can_port > 65535 || o_.can_port + std::max(o_.jobs, 1) - 1 > 65535)
      return "--can-port " + std::to_string(o_.can_port) + ": expected a UDP port in [1, 65535] (slot i uses port + i, -j " +
             std::to_string(o_.jobs) + ")";
    return {};
  }

  // What this shard did with the runs it owns: ran (records scored), skipped (with the reason) or not run.
  ShardOutcome shard_outcome() const {
    ShardOutcome o;
    for (std::size_t i = 0; i < todo_.size(); ++i) {
      if (have_[i]) o.ran.push_back(spec_of(todo_[i]).plan.run_id);
      else o.not_run.push_back(spec_of(todo_[i]).plan.run_id);
    }
    o.skipped = progress_->skipped_runs();
    return o;
  }

  static std::string junit_name(const Shard& s) {
    if (s.count <= 1) return reports::kJunitFile;
    return "junit-shard-" + std::to_string(s.index) + "-of-" + std::to_string(s.count) + ".xml";
  }

  struct LockFd {
    int fd = -1;
    ~LockFd() {
      if (fd >= 0) ::close(fd);
    }
  };

  const BenchOptions& o_;
  std::ostream& out_;
  std::ostream& err_;
  const std::string token_ = new_bench_token();
  const Clock::time_point t_start_ = Clock::now();
  // prepare
  std::vector<Suite> suites_;
  reports::Formats formats_;
  std::optional<Shard> shard_;
  std::string build_;              // build_id(): part of every run's content ID
  std::vector<PlannedRun> plan_;   // every run of every suite with its content ID and owner (shard.json)
  bool attach_ = false;
  int base_domain_ = 0;
  std::string base_partition_, bin_dir_, plant_exe_, controller_exe_;
  // select
  std::vector<RunRef> runs_;
  std::size_t n_all_ = 0;
  std::optional<ActuatorProfile> profile_;
  bool profile_external_ = false;
  std::vector<RunRef> negotiated_;
  std::vector<std::pair<std::string, std::string>> negotiated_skips_;
  // open_output (the lock is released last: declared before what uses the directory)
  LockFd lock_;
  std::unique_ptr<NodeRegistry> registry_;
  std::unique_ptr<Progress> progress_;
  std::vector<RunRef> todo_;
  // run_slots
  const std::atomic<bool>* stop_ = nullptr;
  int slots_ = 0;
  std::atomic<std::size_t> next_{0};
  std::atomic<bool> infra_{false};
  std::mutex results_mu_;
  std::vector<reports::ScoredRun> scored_;
  std::vector<bool> have_;
};

}  // namespace

int run_bench(const BenchOptions& o, std::ostream& out, std::ostream& err) {
  return BenchInvocation(o, out, err).run();
}

}  // namespace finhil::bench
