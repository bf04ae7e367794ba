#include "finhil/dds/node_host.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace finhil::dds {

namespace {
void log_line(const NodeHostConfig& c, const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", c.node_name.c_str(), what.c_str());
  std::fflush(stderr);
}
}  // namespace

PlanBasics plan_basics(const msg::Plan& p, const std::string& can_override, int can_node_id) {
  const auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("plan." + field + ": " + why);
  };
  PlanBasics b;
  if (p.time_mode() != msg::TIME_LOCKSTEP && p.time_mode() != msg::TIME_REALTIME) bad("time_mode", "unknown value");
  b.lockstep = p.time_mode() == msg::TIME_LOCKSTEP;
  if (!(p.duration_s() > 0.0) || !std::isfinite(p.duration_s()) || p.duration_s() > 86400.0)
    bad("duration_s", "must be in (0, 86400] s, got " + std::to_string(p.duration_s()));
  if (!(p.control_period_s() > 0.0) || p.control_period_s() > 0.065535)
    bad("control_period_s", "must be in (0, 0.065535] s (SYNC carries it in µs), got " +
                                std::to_string(p.control_period_s()));
  b.T = p.control_period_s();
  b.N = static_cast<std::uint64_t>(std::llround(p.duration_s() / b.T));
  if (b.N == 0) bad("duration_s", "shorter than one control period");
  b.can_uri = !can_override.empty() ? can_override : p.can_uri();
  if (b.can_uri.empty()) bad("can_uri", "empty (and no --can override)");
  if ((b.can_uri.rfind("udp:", 0) == 0 || b.can_uri.rfind("inproc:", 0) == 0) &&
      b.can_uri.find("node=") == std::string::npos)
    b.can_uri += (b.can_uri.find('?') == std::string::npos ? "?" : "&") + std::string("node=") +
                 std::to_string(can_node_id);
  return b;
}

std::map<std::string, std::string> to_map(const std::vector<msg::KeyValue>& kv) {
  std::map<std::string, std::string> m;
  for (const auto& e : kv) m[e.key()] = e.value();
  return m;
}

namespace {
std::atomic<bool> g_parent_gone{false};
// PR_SET_PDEATHSIG fires once per exiting thread of the parent that the child was re-parented to (a killed
// multi-threaded bench sends several), and the stop handler takes a second SIGTERM as "die now": so the death
// signal is SIGHUP, turned into one SIGTERM — the stop handler's safe shutdown — exactly once.
extern "C" void finhil_on_parent_death(int) {
  if (!g_parent_gone.exchange(true)) (void)::kill(::getpid(), SIGTERM);
}
}  // namespace

std::string stop_reason(int stop) {
  switch (static_cast<StopRequest>(stop)) {
    case StopRequest::kNone: return {};
    case StopRequest::kStop: return "STOP received";
    case StopRequest::kAbort: return "ABORT received";
    case StopRequest::kShutdown:
      return g_parent_gone.load() ? "bench lost: the bench process died (parent-death signal; run incomplete)"
                                  : "node shutting down (signal)";
    case StopRequest::kBenchLost:
      return "bench lost: its RunControl writer lost its liveliness during the run (run incomplete)";
  }
  return "stop request " + std::to_string(stop);
}


std::string watch_parent_process() {
  (void)std::signal(SIGPIPE, SIG_IGN);
  const char* e = std::getenv("FINHIL_PARENT_PID");
  if (e == nullptr || *e == '\0') return {};
  char* end = nullptr;
  errno = 0;
  const long pid = std::strtol(e, &end, 10);
  if (errno != 0 || *end != '\0' || pid <= 1 || pid > INT_MAX)
    throw std::invalid_argument(std::string("environment FINHIL_PARENT_PID: '") + e + "': not a process id");
  struct sigaction sa {};
  sa.sa_handler = finhil_on_parent_death;
  sigemptyset(&sa.sa_mask);
  if (::sigaction(SIGHUP, &sa, nullptr) != 0 || ::prctl(PR_SET_PDEATHSIG, SIGHUP) != 0)
    throw std::runtime_error(std::string("parent watch (sigaction / prctl(PR_SET_PDEATHSIG)): ") + std::strerror(errno));
  // The bench may have died between spawning this process and the prctl: then this process was re-parented.
  if (::getppid() != static_cast<pid_t>(pid)) {
    finhil_on_parent_death(SIGHUP);
    return "bench (pid " + std::to_string(pid) + ") already gone: stopping";
  }
  return "safe stop (SIGTERM) when the bench (pid " + std::to_string(pid) + ") dies";
}

const char* to_string(msg::RunCommand c) noexcept {
  switch (c) {
    case msg::CMD_ARM: return "ARM";
    case msg::CMD_START: return "START";
    case msg::CMD_STOP: return "STOP";
    case msg::CMD_ABORT: return "ABORT";
    case msg::CMD_RELEASE: return "RELEASE";
  }
  return "?";
}
const char* to_string(msg::NodeState s) noexcept {
  switch (s) {
    case msg::NS_IDLE: return "IDLE";
    case msg::NS_ARMED: return "ARMED";
    case msg::NS_RUNNING: return "RUNNING";
    case msg::NS_DONE: return "DONE";
    case msg::NS_FAULT: return "FAULT";
    case msg::NS_REJECTED: return "REJECTED";
  }
  return "?";
}
const char* to_string(msg::RunOutcome o) noexcept {
  switch (o) {
    case msg::OUTCOME_COMPLETED: return "completed";
    case msg::OUTCOME_ABORTED: return "aborted";
    case msg::OUTCOME_ERROR: return "error";
    case msg::OUTCOME_REJECTED: return "rejected";
  }
  return "?";
}

NodeHost::NodeHost(NodeHostConfig config) : config_(std::move(config)) {
  // A node the bench spawned serves that bench from the start (environment FINHIL_BENCH_ID, its bench_id).
  if (const char* b = std::getenv("FINHIL_BENCH_ID"); b != nullptr && *b != '\0') {
    bench_ = std::string(b).substr(0, detail::kMaxBenchIdLength);
    bench_pinned_ = true;  // no lease: the node lives as long as that bench (it stops when the bench dies)
  }
  if (config_.node_name.empty()) throw std::invalid_argument("node_name: must not be empty");
  if (config_.node_name.size() > detail::kMaxNodeNameLength)
    throw std::invalid_argument("node_name: '" + config_.node_name + "' is longer than " +
                                std::to_string(detail::kMaxNodeNameLength) + " bytes (string<11> key in finhil.idl)");
  if (config_.dds.name.empty() || config_.dds.name == "finhil") config_.dds.name = config_.node_name;
  participant_ = std::make_unique<Participant>(config_.dds);
  WriterHooks sh;
  sh.on_offered_deadline_missed = [this](const DeadlineStatus&) { deadline_missed_.fetch_add(1); };
  status_writer_ = std::make_unique<StatusWriter>(*participant_, std::move(sh));
  result_writer_ = std::make_unique<ResultWriter>(*participant_);
  publish_status_now();
  status_thread_ = std::thread([this] { status_loop(); });
  ReaderHooks<msg::Plan> ph;
  ph.on_data = [this](const msg::Plan& p, const SampleMeta&) { on_plan(p); };
  plan_reader_ = std::make_unique<PlanReader>(*participant_, std::move(ph));
  ReaderHooks<msg::RunControl> ch;
  ch.on_data = [this](const msg::RunControl& rc, const SampleMeta&) { on_command(rc); };
  ch.on_liveliness_changed = [this](const LivelinessStatus& st) { on_control_liveliness(st); };
  ch.liveliness_lease_s = 0.5;  // = the RunControl writer's offered lease in every shipped profile (docs/dds-qos.md)
  control_reader_ = std::make_unique<RunControlReader>(*participant_, std::move(ch));
}

NodeHost::~NodeHost() {
  control_reader_.reset();
  plan_reader_.reset();
  status_stop_.store(true);
  if (status_thread_.joinable()) status_thread_.join();
  // Clean exit: the bench sees the instance go away instead of a lost lease.
  msg::NodeStatus s;
  s.node_name(config_.node_name);
  status_writer_->unregister(s);
}

bool NodeHost::own_bench_locked(const std::string& bench, std::uint64_t token, const char* what,
                                const std::string& run_id) {
  const auto now = std::chrono::steady_clock::now();
  const bool busy = state_ == msg::NS_ARMED || state_ == msg::NS_RUNNING;
  if (!bench.empty() && token != 0 &&
      (bench_.empty() || bench == bench_ || (!bench_pinned_ && !busy && now - bench_seen_ >= config_.bench_lease))) {
    if (bench != bench_) log_line(config_, "serving bench " + bench);
    bench_ = bench;
    bench_seen_ = now;
    return true;
  }
  ++foreign_plans_;
  foreign_bench_ = bench.empty() ? std::string("(no bench id)") : bench.substr(0, detail::kMaxBenchIdLength);
  foreign_token_ = token;
  char tok[24];
  std::snprintf(tok, sizeof tok, "%016llx", static_cast<unsigned long long>(token));
  log_line(config_, std::string("ignored ") + what + " run " + run_id + " of bench '" + foreign_bench_ + "' (token " +
                        tok + "): serving bench '" + bench_ + "' (" + std::to_string(foreign_plans_) + " so far)");
  return false;
}

std::uint64_t NodeHost::token_of_locked(const std::string& run_id) const {
  const auto it = plans_.find(run_id);
  return it == plans_.end() ? 0 : it->second.run_token();
}

void NodeHost::on_plan(const msg::Plan& p) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (p.run_id().empty()) return;
    if (!own_bench_locked(p.bench_id(), p.run_token(), "plan", p.run_id())) return;
    plans_[p.run_id()] = p;
    plans_to_validate_.push_back(p.run_id());
  }
  cv_.notify_all();
}

void NodeHost::on_command(const msg::RunControl& rc) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (rc.command() == msg::CMD_RELEASE) {
      if (!bench_.empty() && rc.bench_id() == bench_) {
        // The bench has its results, but this node may still be ending the run (results, acknowledgments):
        // a RELEASE dropped then would keep the node with that bench until its lease ran out, and the next
        // bench's plan would be ignored. Applied when the run ends.
        if (state_ == msg::NS_ARMED || state_ == msg::NS_RUNNING) {
          release_pending_ = true;
        } else {
          log_line(config_, "released by bench " + bench_);
          bench_.clear();
          bench_pinned_ = false;
        }
      }
      return;
    }
    // A command counts only from the bench this node serves (an ARM may arrive before its plan), with the
    // token of its run's plan (checked again at ARM when the plan came later).
    const std::uint64_t plan_token = token_of_locked(rc.run_id());
    if (!own_bench_locked(rc.bench_id(), rc.run_token(), to_string(rc.command()), rc.run_id())) return;
    if (plan_token != 0 && rc.run_token() != plan_token) {
      log_line(config_, std::string(to_string(rc.command())) + " run " + rc.run_id() +
                            " ignored: its token is not the plan's");
      return;
    }
    // STOP/ABORT of the run in progress: the serving thread is inside run(); tell it directly.
    if (!running_run_.empty() && rc.run_id() == running_run_ &&
        (rc.command() == msg::CMD_STOP || rc.command() == msg::CMD_ABORT)) {
      run_stop_.store(rc.command() == msg::CMD_STOP ? static_cast<int>(StopRequest::kStop)
                                                    : static_cast<int>(StopRequest::kAbort));
      return;
    }
    commands_.push_back(rc);
  }
  cv_.notify_all();
}

void NodeHost::on_control_liveliness(const LivelinessStatus& st) {
  // The bench's RunControl writer (AUTOMATIC liveliness, 500 ms lease: docs/dds-qos.md) is the run's
  // supervisor. None alive during a run: the bench died or hangs — end the run the safe way, as on ABORT.
  bool lost = false;
  {
    std::lock_guard<std::mutex> lk(mutex_);
    lost = st.alive_count == 0 && !running_run_.empty() && run_stop_.load() == 0;
    if (lost) run_stop_.store(static_cast<int>(StopRequest::kBenchLost));
  }
  if (lost)
    log_line(config_, "bench lost: RunControl writers alive 0 (" + std::to_string(st.not_alive_count) +
                          " not alive): ending the run");
}

void NodeHost::set_state(msg::NodeState s, const std::string& run_id, const std::string& detail) {
  {
    std::lock_guard<std::mutex> lk(mutex_);
    state_ = s;
    state_run_id_ = run_id;
    state_detail_ = detail;
    if (release_pending_ && s != msg::NS_ARMED && s != msg::NS_RUNNING) {
      release_pending_ = false;
      log_line(config_, "released by bench " + bench_ + " (at the end of its run)");
      bench_.clear();
      bench_pinned_ = false;
    }
  }
  log_line(config_, std::string("state ") + to_string(s) + (run_id.empty() ? "" : " run " + run_id) +
                        (detail.empty() ? "" : ": " + detail));
  publish_status_now();
}

void NodeHost::publish_status_now() {
  msg::NodeStatus s;
  s.node_name(config_.node_name);
  s.role(config_.role);
  s.version(config_.version);
  {
    std::lock_guard<std::mutex> lk(mutex_);
    s.state(state_);
    s.run_id(state_run_id_);
    s.detail(state_detail_);
    s.run_token(token_of_locked(state_run_id_));
    s.bench_id(bench_);
    s.foreign_plans(foreign_plans_);
    s.foreign_bench(foreign_bench_);
    s.foreign_run_token(foreign_token_);
  }
  std::lock_guard<std::mutex> lk(status_mutex_);
  if (behaviour_ != nullptr) behaviour_->fill_status(s);
  if (!status_writer_->write(s)) log_line(config_, "warning: NodeStatus write refused");
}

void NodeHost::status_loop() {
  auto next = std::chrono::steady_clock::now();
  while (!status_stop_.load()) {
    next += config_.status_period;
    std::this_thread::sleep_until(next);
    if (status_stop_.load()) break;
    publish_status_now();
  }
}

void NodeHost::publish_result(const std::string& run_id, msg::RunOutcome o, const std::string& reason,
                              double t_end) {
  msg::RunResult r;
  r.run_id(run_id);
  r.node_name(config_.node_name);
  {
    std::lock_guard<std::mutex> lk(mutex_);
    r.run_token(token_of_locked(run_id));
    bench_seen_ = std::chrono::steady_clock::now();  // the lease runs from the end of a run
  }
  r.outcome(o);
  r.reason(reason);
  r.t_end_s(t_end);
  if (!result_writer_->write(r)) log_line(config_, "warning: RunResult write refused (run_id too long?)");
  log_line(config_, "result run " + run_id + ": " + to_string(o) + (reason.empty() ? "" : " — " + reason));
}

void NodeHost::reject(const std::string& run_id, const std::string& reason) {
  publish_result(run_id, msg::OUTCOME_REJECTED, reason, 0.0);
  set_state(msg::NS_REJECTED, run_id, reason);
}

std::optional<msg::Plan> NodeHost::wait_plan(const std::string& run_id, const std::atomic<bool>& process_stop) {
  std::unique_lock<std::mutex> lk(mutex_);
  const auto deadline = std::chrono::steady_clock::now() + config_.plan_wait;
  while (plans_.find(run_id) == plans_.end()) {
    if (process_stop.load() || cv_.wait_until(lk, deadline) == std::cv_status::timeout) break;
  }
  const auto it = plans_.find(run_id);
  if (it == plans_.end()) return std::nullopt;
  return it->second;
}

int NodeHost::handle(const msg::RunControl& rc, const std::atomic<bool>& process_stop, bool& finished_once) {
  const std::string id = rc.run_id();
  {
    std::lock_guard<std::mutex> lk(mutex_);
    if (finished_runs_.count(id) != 0) return 0;  // history of a run this node already served
  }
  log_line(config_, std::string("command ") + to_string(rc.command()) + " run " + id);
  switch (rc.command()) {
    case msg::CMD_ARM: {
      if (!armed_run_.empty() && armed_run_ != id) {
        behaviour_->disarm();
        armed_run_.clear();
      }
      if (armed_run_ == id) return 0;  // duplicate ARM
      const auto plan = wait_plan(id, process_stop);
      if (plan && plan->run_token() != rc.run_token()) {
        log_line(config_, "ARM run " + id + " ignored: its token is not the plan's");
        return 0;
      }
      if (!plan) {
        reject(id, "no plan received for run_id '" + id + "' within " +
                       std::to_string(config_.plan_wait.count()) + " ms of ARM");
        finished_once = config_.once;
        return 2;
      }
      std::string verdict;
      {
        std::lock_guard<std::mutex> lk(mutex_);
        const auto v = verdicts_.find(id);
        if (v != verdicts_.end()) verdict = v->second;
      }
      if (verdict.empty()) verdict = behaviour_->validate(*plan);
      if (!verdict.empty()) {
        reject(id, verdict);
        std::lock_guard<std::mutex> lk(mutex_);
        finished_runs_.insert(id);
        finished_once = config_.once;
        return 2;
      }
      try {
        behaviour_->arm(*plan);
      } catch (const std::exception& e) {
        behaviour_->disarm();
        reject(id, e.what());
        std::lock_guard<std::mutex> lk(mutex_);
        finished_runs_.insert(id);
        finished_once = config_.once;
        return 2;
      }
      armed_run_ = id;
      set_state(msg::NS_ARMED, id, "");
      return 0;
    }
    case msg::CMD_START: {
      if (armed_run_ != id) {
        log_line(config_, "START for run " + id + " ignored: not armed for it");
        return 0;
      }
      const auto plan = wait_plan(id, process_stop);
      if (!plan) return 0;
      run_stop_.store(0);
      {
        std::lock_guard<std::mutex> lk(mutex_);
        running_run_ = id;
        // STOP/ABORT that queued behind this START apply to this run.
        for (const auto& c : commands_)
          if (c.run_id() == id && (c.command() == msg::CMD_STOP || c.command() == msg::CMD_ABORT))
            run_stop_.store(c.command() == msg::CMD_STOP ? 1 : 2);
      }
      set_state(msg::NS_RUNNING, id, "");
      // The process stop flag (SIGINT/SIGTERM) ends the run as an abort.
      std::atomic<bool> watcher_done{false};
      std::thread watcher([&] {
        while (!watcher_done.load()) {
          if (process_stop.load()) run_stop_.store(static_cast<int>(StopRequest::kShutdown));
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
      });
      RunReport rep;
      try {
        rep = behaviour_->run(RunContext{*plan, rc.start_time_ns(), run_stop_});
      } catch (const std::exception& e) {
        rep.outcome = msg::OUTCOME_ERROR;
        rep.reason = std::string("node error: ") + e.what();
      }
      watcher_done.store(true);
      watcher.join();
      behaviour_->disarm();
      {
        std::lock_guard<std::mutex> lk(mutex_);
        running_run_.clear();
        finished_runs_.insert(id);
      }
      armed_run_.clear();
      publish_result(id, rep.outcome, rep.reason, rep.t_end_s);
      set_state(rep.outcome == msg::OUTCOME_ERROR ? msg::NS_FAULT : msg::NS_DONE, id,
                rep.outcome == msg::OUTCOME_COMPLETED ? "" : rep.reason);
      finished_once = config_.once;
      return rep.outcome == msg::OUTCOME_COMPLETED ? 0 : 1;
    }
    case msg::CMD_STOP:
    case msg::CMD_ABORT: {
      if (armed_run_ != id) return 0;
      behaviour_->disarm();
      armed_run_.clear();
      {
        std::lock_guard<std::mutex> lk(mutex_);
        finished_runs_.insert(id);
      }
      const std::string why = std::string(to_string(rc.command())) + " before START" +
                              (rc.reason().empty() ? "" : ": " + rc.reason());
      publish_result(id, msg::OUTCOME_ABORTED, why, 0.0);
      set_state(msg::NS_DONE, id, why);
      finished_once = config_.once;
      return 1;
    }
    case msg::CMD_RELEASE: return 0;  // taken by on_command; never queued
  }
  return 0;
}

int NodeHost::serve(NodeBehaviour& behaviour, const std::atomic<bool>& process_stop) {
  {
    std::lock_guard<std::mutex> lk(status_mutex_);
    behaviour_ = &behaviour;
  }
  int code = 0;
  bool finished_once = false;
  while (!process_stop.load() && !finished_once) {
    std::unique_lock<std::mutex> lk(mutex_);
    cv_.wait_for(lk, std::chrono::milliseconds(50),
                 [&] { return !plans_to_validate_.empty() || !commands_.empty() || process_stop.load(); });
    // Validate every new plan once; reject the ones this node cannot execute right away.
    while (!plans_to_validate_.empty()) {
      const std::string id = plans_to_validate_.front();
      plans_to_validate_.pop_front();
      if (verdicts_.count(id) != 0 || finished_runs_.count(id) != 0) continue;
      const msg::Plan plan = plans_.at(id);
      lk.unlock();
      std::string verdict;
      try {
        verdict = behaviour_->validate(plan);
      } catch (const std::exception& e) {
        verdict = e.what();
      }
      if (!verdict.empty()) reject(id, verdict);
      lk.lock();
      verdicts_[id] = verdict;
      if (!verdict.empty()) {
        finished_runs_.insert(id);
        if (config_.once && armed_run_.empty()) {
          code = 2;
          finished_once = true;
        }
      }
    }
    if (finished_once) break;
    if (commands_.empty()) continue;
    const msg::RunControl rc = commands_.front();
    commands_.pop_front();
    lk.unlock();
    const int c = handle(rc, process_stop, finished_once);
    if (c != 0 || finished_once) code = c;
  }
  // Let the bench receive the result before the writers go away.
  result_writer_->wait_for_acknowledgments(config_.ack_wait);
  publish_status_now();
  status_writer_->wait_for_acknowledgments(config_.ack_wait);
  std::lock_guard<std::mutex> lk(status_mutex_);
  behaviour_ = nullptr;
  return code;
}

}  // namespace finhil::dds
