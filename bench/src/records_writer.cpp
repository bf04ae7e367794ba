// One run's records (docs/records.md).
#include "finhil/bench/records_writer.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <cstdio>
#include <map>
#include <sstream>

#include "finhil/bench/run_mcap.hpp"
#include "finhil/dds/node_host.hpp"
#include "finhil/reports/atomic_file.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace finhil::bench {
namespace {

const msg::TruthSample* const kNoTruth = nullptr;

void put(std::string& out, double v) {
  if (std::isnan(v)) return;  // empty cell = not available
  char buf[40];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", v);
  out.append(buf, static_cast<std::size_t>(n));
}

std::int64_t tick_of(double t_s, double period_s) { return std::llround(t_s / period_s); }

json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

const std::vector<std::string>& timeseries_columns() {
  static const std::vector<std::string> c{
      "t_s", "theta_d_m_rad", "omega_d_m_radps", "alpha_d_m_radps2", "u_c_V", "y_theta_m_rad",
      "y_omega_m_radps", "xhat1_rad", "xhat2_radps", "mu_au", "p_V", "rho_V", "compute_ns", "flags",
      // ground truth
      "theta_m_rad", "omega_m_radps", "i_a_A", "theta_L_rad", "omega_L_radps", "T_L_Nm", "u_V",
      "u_c_applied_V", "U_mps", "e_true_V", "saturated", "at_end_stop", "safe_state"};
  return c;
}

std::string timeseries_csv(const std::vector<msg::TruthSample>& truth,
                           const std::vector<msg::TelemetrySample>& telemetry, double period_s) {
  struct Row {
    const msg::TruthSample* tr = kNoTruth;
    const msg::TelemetrySample* te = nullptr;
  };
  std::map<std::int64_t, Row> rows;
  for (const auto& s : truth) rows[tick_of(s.t_s(), period_s)].tr = &s;
  for (const auto& s : telemetry) rows[tick_of(s.t_s(), period_s)].te = &s;

  std::string out;
  out.reserve(rows.size() * 400 + 512);
  // No comment line: pandas.read_csv and numpy.genfromtxt(names=True) read the header at their defaults
  // (docs/records.md: one row per control tick, units in the column names, empty cell = not available).
  const auto& cols = timeseries_columns();
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (i) out += ',';
    out += cols[i];
  }
  out += '\n';
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& [k, r] : rows) {
    // The plant is the time master: its t_s when present, else the controller's.
    const double t = r.tr ? r.tr->t_s() : r.te->t_s();
    put(out, t);
    const msg::TelemetrySample* e = r.te;
    const double tel[] = {e ? e->xd1() : nan,   e ? e->xd2() : nan,   e ? e->xd2_dot() : nan,
                          e ? e->u_c() : nan,   e ? e->y_theta_m() : nan, e ? e->y_omega_m() : nan,
                          e ? e->xhat1() : nan, e ? e->xhat2() : nan, e ? e->mu() : nan,
                          e ? e->p() : nan,     e ? e->rho() : nan,
                          e ? static_cast<double>(e->compute_ns()) : nan, e ? static_cast<double>(e->flags()) : nan};
    for (double v : tel) {
      out += ',';
      put(out, v);
    }
    const msg::TruthSample* g = r.tr;
    const double tru[] = {g ? g->theta_m() : nan, g ? g->omega_m() : nan,  g ? g->i_a() : nan,
                          g ? g->theta_L() : nan, g ? g->omega_L() : nan,  g ? g->T_L() : nan,
                          g ? g->u_amp() : nan,   g ? g->u_c_applied() : nan, g ? g->U() : nan,
                          g ? g->e_bound() : nan, g ? (g->saturated() ? 1.0 : 0.0) : nan,
                          g ? (g->at_end_stop() ? 1.0 : 0.0) : nan, g ? (g->safe_state() ? 1.0 : 0.0) : nan};
    for (double v : tru) {
      out += ',';
      put(out, v);
    }
    out += '\n';
  }
  return out;
}

template <class S>
static std::size_t distinct(const std::vector<S>& s, double period_s, std::size_t n) {
  std::vector<bool> seen(n, false);
  std::size_t c = 0;
  for (const auto& x : s) {
    const std::int64_t k = tick_of(x.t_s(), period_s);
    if (k >= 0 && static_cast<std::size_t>(k) < n && !seen[static_cast<std::size_t>(k)]) {
      seen[static_cast<std::size_t>(k)] = true;
      ++c;
    }
  }
  return c;
}
std::size_t distinct_ticks(const std::vector<msg::TruthSample>& s, double period_s, std::size_t n) {
  return distinct(s, period_s, n);
}
std::size_t distinct_ticks(const std::vector<msg::TelemetrySample>& s, double period_s, std::size_t n) {
  return distinct(s, period_s, n);
}

const char* to_string(msg::NodeState s) noexcept {
  switch (s) {
    case msg::NS_IDLE: return "idle";
    case msg::NS_ARMED: return "armed";
    case msg::NS_RUNNING: return "running";
    case msg::NS_DONE: return "done";
    case msg::NS_FAULT: return "fault";
    case msg::NS_REJECTED: return "rejected";
  }
  return "unknown";
}
const char* to_string(msg::NodeRole r) noexcept {
  switch (r) {
    case msg::ROLE_BENCH: return "bench";
    case msg::ROLE_PLANT: return "plant";
    case msg::ROLE_CONTROLLER: return "controller";
    case msg::ROLE_LOAD_RIG: return "load_rig";
  }
  return "unknown";
}

json node_status_json(const msg::NodeStatus& s) {
  return json{{"node_name", s.node_name().to_string()},
              {"role", to_string(s.role())},
              {"state", to_string(s.state())},
              {"bench_id", s.bench_id()},
              {"run_token", s.run_token()},
              {"foreign_plans", s.foreign_plans()},
              {"foreign_bench", s.foreign_bench()},
              {"version", s.version()},
              {"run_id", s.run_id()},
              {"detail", s.detail()},
              {"cycles", s.cycles()},
              {"deadline_misses", s.deadline_misses()},
              {"lateness_p50_us", num(s.lateness_p50_us())},
              {"lateness_p99_us", num(s.lateness_p99_us())},
              {"lateness_max_us", num(s.lateness_max_us())},
              {"can_tx", s.can_tx()},
              {"can_rx", s.can_rx()},
              {"can_errors", s.can_errors()},
              {"e2e_errors", s.e2e_errors()},
              {"e2e_timeouts", s.e2e_timeouts()},
              {"realtime", s.realtime()},
              {"watchdog_trips", s.watchdog_trips()},
              {"rss_mib", num(s.rss_mib())}};
}

json status_json(const RunData& d) {
  json nodes = json::array();
  for (const auto& [name, s] : d.status) nodes.push_back(node_status_json(s));
  json j{{"nodes", nodes}};
  if (d.bus) {
    const BusStats& b = *d.bus;
    j["bus"] = json{{"load_percent", num(b.load_percent)},
                    {"load_percent_max", num(b.load_percent_max)},
                    {"frames_per_s", num(b.frames_per_s)},
                    {"frames", b.frames},
                    {"bits", b.bits},
                    {"sync_frames", b.sync_frames},
                    {"error_frames", b.error_frames},
                    {"listener_dropped", b.rx_dropped},
                    {"bitrate_bps", b.bitrate_bps}};
  }
  if (d.timing) {
    j["loop_latency"] = loop_latency_json(d.timing->latency);
    j["fault_resets"] = fault_resets_json(d.timing->fault_resets);
  }
  json results = json::array();
  for (const auto& r : d.results)
    results.push_back(json{{"node_name", r.node_name().to_string()},
                           {"outcome", dds::to_string(r.outcome())},
                           {"reason", r.reason()},
                           {"t_end_s", num(r.t_end_s())}});
  j["results"] = results;
  j["stop_reasons"] = d.stop_reasons;
  return j;
}

void reset_run_dir(const fs::path& dir) {
  std::error_code ec;
  fs::remove(dir / "run.json", ec);  // first: from here on the directory is incomplete
  if (fs::is_directory(dir, ec)) {
    for (const auto& e : fs::directory_iterator(dir, ec)) fs::remove_all(e.path(), ec);
  }
  fs::create_directories(dir);
}

namespace {

// The records written from memory (everything but run.json, run.mcap and can.log, which the CanRecorder put).
void write_data_records(const fs::path& dir, const RunSpec& spec, const RunData& d,
                        const std::map<std::string, std::string>& logs) {
  using reports::write_file_atomic;
  write_file_atomic(dir / "plan.json", to_json(spec).dump(2) + "\n");
  if (d.design_json) {
    std::string text = *d.design_json;
    if (text.empty() || text.back() != '\n') text += '\n';
    write_file_atomic(dir / "design.json", text);
  }
  write_file_atomic(dir / "timeseries.csv", [&](std::ostream& os) {
    os << timeseries_csv(d.truth, d.telemetry, spec.plan.control_period_s);
  });
  write_file_atomic(dir / "status.json", status_json(d).dump(2) + "\n");
  if (!logs.empty()) {
    fs::create_directories(dir / "logs");
    for (const auto& [node, text] : logs) write_file_atomic(dir / "logs" / (node + ".log"), text);
  }
}

// Marks the run's records incomplete and throws "records incomplete: ERROR". run.json says so (complete: false,
// outcome error, the error), written if at all possible: when the disk is full, the bulk records go first to
// make room (an incomplete run is not scored anyway). If even that fails there is no run.json, and its
// absence marks the run incomplete.
[[noreturn]] void mark_incomplete(const fs::path& dir, json run, std::string error) {
  run["complete"] = false;
  run["outcome"] = "error";
  run["reason"] = "records incomplete: " + error;
  run["error"] = error;
  run.erase("mcap");
  const std::string text = run.dump(2) + "\n";
  std::error_code ec;
  try {
    reports::write_file_atomic(dir / "run.json", text);
  } catch (const std::exception&) {
    for (const char* bulk : {"timeseries.csv", "run.mcap", "can.wall.log", "can.log"}) fs::remove(dir / bulk, ec);
    try {
      reports::write_file_atomic(dir / "run.json", text);
    } catch (const std::exception& e) {
      fs::remove(dir / "run.json", ec);
      error += std::string("; run.json (the incomplete-run marker) not written either: ") + e.what();
    }
  }
  throw std::runtime_error("records incomplete: " + error);
}

}  // namespace

void write_run_records(const fs::path& dir, const RunSpec& spec, const RunData& d, const RunOutcome& o,
                       const std::map<std::string, std::string>& logs, bool mcap) {
  // The first record that could not be written (can.log from the recorder, then ours): path, bytes, cause.
  std::string error = d.bus ? d.bus->record_error : std::string();
  if (error.empty()) {
    try {
      write_data_records(dir, spec, d, logs);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  json run{{"run_id", spec.plan.run_id},     {"suite", spec.plan.suite}, {"scenario", spec.plan.scenario},
           {"outcome", o.outcome},          {"reason", o.reason},       {"wall_s", o.wall_s},
           {"actuator", o.actuator},        {"truth", o.truth},         {"controller_kind", o.controller_kind},
           {"complete", error.empty()}};
  if (!o.controller_profile.empty()) run["controller_profile"] = o.controller_profile;
  if (!error.empty()) mark_incomplete(dir, run, error);
  if (mcap) {  // after the other records: it is made from them (timeseries.csv, can.log)
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    try {
      const McapSummary m = write_run_mcap(dir, spec, d);
      run["mcap"] = json{{"bytes", m.bytes}, {"messages", m.messages},
                         {"write_ms", std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count()},
                         {"cpu_ms", 1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC}};
    } catch (const std::exception& e) {  // a derived view: its failure is noted, the records stay complete
      run["mcap"] = json{{"error", e.what()}};
    }
  }
  try {
    reports::write_file_atomic(dir / "run.json", run.dump(2) + "\n");  // last: the run is complete
  } catch (const std::exception& e) {
    mark_incomplete(dir, run, e.what());
  }
}

}  // namespace finhil::bench
