// Scoring stage 1: the record files (docs/records.md) — run.json, plan.json, status.json and the time series,
// with the tracking error x~ reconstructed from the true state (emulator) or the measured one.
#include <algorithm>
#include <functional>
#include <sstream>
#include <system_error>

#include "score_internal.hpp"

namespace finhil::reports::detail {

namespace fs = std::filesystem;

void load_records(const fs::path& run_dir, ScoredRun& r, Scoring& s) {
  r.run_dir = run_dir;
  r.run_id = run_dir.filename().string();
  s.f_run = (run_dir / "run.json").string();
  s.f_plan = (run_dir / "plan.json").string();
  s.f_design = (run_dir / "design.json").string();
  s.f_status = (run_dir / "status.json").string();
  s.f_ts = (run_dir / "timeseries.csv").string();
  std::vector<std::string> file_errors;
  auto exists = [&](const char* name) {
    std::error_code ec;
    if (fs::exists(run_dir / name, ec)) return true;
    s.missing.push_back(std::string("missing record ") + name + " (run did not complete)");
    s.incomplete = true;
    return false;
  };
  auto load_json = [&](const char* name, json& dst, bool& ok) {
    if (!exists(name)) return;
    try {
      const fs::path f = run_dir / name;
      dst = read_json(f);
      if (!dst.is_object()) throw RecordError(f.string() + ":1:1: expected a JSON object");
      ok = true;
    } catch (const RecordError& e) {
      file_errors.emplace_back(e.what());
    }
  };
  load_json("run.json", s.run, s.has_run);
  load_json("plan.json", s.plan, s.has_plan);
  load_json("design.json", s.design, s.has_design);
  load_json("status.json", s.status, s.has_status);
  if (exists("timeseries.csv")) {
    try {
      s.ts = read_csv(run_dir / "timeseries.csv");
      s.has_ts = true;
    } catch (const RecordError& e) {
      file_errors.emplace_back(e.what());
    }
  }
  read_run_json(r, s);  // the run's own outcome and reason come first in the reasons
  for (const auto& m : s.missing) r.reasons.push_back(m);
  for (const auto& e : file_errors) s.bad(r, e);
  read_plan_json(r, s);
  read_status_json(r, s);
}

void read_run_json(ScoredRun& r, Scoring& s) {
  if (!s.has_run) return;
  const std::string& fr = s.f_run;
  try {
    if (auto v = get_str(s.run, "run_id", fr); !v.empty()) r.run_id = v;
    r.suite = get_str(s.run, "suite", fr);
    r.scenario = get_str(s.run, "scenario", fr);
    r.outcome = get_str(s.run, "outcome", fr);
    r.outcome_reason = get_str(s.run, "reason", fr);
    r.actuator = get_str(s.run, "actuator", fr);
    r.wall_s = get_num(s.run, "wall_s", fr);
    const auto truth = get_bool(s.run, "truth", fr);
    r.truth = truth ? *truth : r.actuator != "external";
    if (r.outcome.empty()) throw RecordError(fr + ": key 'outcome' missing");
    // The bench could not write every record (a full disk): the run is not scored, the error says why.
    if (const auto c = get_bool(s.run, "complete", fr); c && !*c) {
      const std::string why = get_str(s.run, "error", fr);
      r.reasons.push_back("records incomplete, not scored: " + (why.empty() ? std::string("run.json says complete: false") : why));
      s.incomplete = true;
      return;
    }
    if (r.outcome != "completed") {
      r.reasons.push_back("run " + r.outcome + (r.outcome_reason.empty() ? "" : ": " + r.outcome_reason));
      s.incomplete = true;
    }
  } catch (const RecordError& e) {
    s.bad(r, e.what());
  }
}

namespace {

std::map<std::string, std::string> read_overrides(const json& ov, const std::string& fp) {
  std::map<std::string, std::string> out;
  auto val = [&](const json& v) {
    if (v.is_string()) return v.get<std::string>();
    if (v.is_number()) return v.dump();
    throw RecordError(fp + ": key 'plant_overrides': expected string or number values, got " + v.dump());
  };
  if (ov.is_array()) {
    for (const auto& e : ov) {
      if (!e.is_object() || !e.contains("key") || !e.contains("value") || !e["key"].is_string())
        throw RecordError(fp + ": key 'plant_overrides': expected [{key, value}, ...], got " + e.dump());
      out[e["key"].get<std::string>()] = val(e["value"]);
    }
  } else if (ov.is_object()) {
    for (auto it = ov.begin(); it != ov.end(); ++it) out[it.key()] = val(it.value());
  } else {
    throw RecordError(fp + ": key 'plant_overrides': expected an array or object, got " + ov.dump());
  }
  return out;
}

Expect read_expect(const json& plan, const std::string& fp) {
  const std::string ex = get_str(plan, "expect", fp);
  if (ex.empty() || ex == "pass") return Expect::pass;
  if (ex == "fail") return Expect::fail;
  if (ex == "outside_certificate") return Expect::outside_certificate;
  if (ex == "error") return Expect::error;
  throw RecordError(fp + ": key 'expect': expected pass|fail|outside_certificate|error, got \"" + ex + "\"");
}

// The comparison key: the run's conditions without the controller and the seed.
void compare_key(ScoredRun& r, const json& plan, const std::string& fp) {
  if (auto g = get_str(plan, "compare_group", fp); !g.empty()) {
    r.compare_key = g;
    r.compare_title = g;
    return;
  }
  json cond = json::object();
  for (const char* k : {"reference", "load", "flow", "sensor_faults", "can_faults", "duration_s", "settle_time_s",
                        "plant_overrides", "plant_card_yaml", "time_mode"})
    if (plan.contains(k)) cond[k] = plan[k];
  cond["actuator"] = r.actuator;  // an emulator run and a real-actuator run are not the same conditions
  std::ostringstream h;
  h << std::hex << std::hash<std::string>{}(cond.dump());
  r.compare_key = h.str();
  r.compare_title = r.scenario;
}

}  // namespace

void read_plan_json(ScoredRun& r, Scoring& s) {
  if (s.has_plan) {
    const json& p = s.plan;
    const std::string& fp = s.f_plan;
    try {
      if (r.suite.empty()) r.suite = get_str(p, "suite", fp);
      if (r.scenario.empty()) r.scenario = get_str(p, "scenario", fp);
      r.settle_time_s = get_num(p, "settle_time_s", fp);
      r.duration_s = get_num(p, "duration_s", fp);
      s.control_period_s = get_num(p, "control_period_s", fp);
      s.u_c_max = get_num(p, "u_c_max_V", fp);
      s.card_yaml = get_str(p, "plant_card_yaml", fp);
      if (p.contains("plant_overrides") && !p["plant_overrides"].is_null()) s.overrides = read_overrides(p["plant_overrides"], fp);
      if (p.contains("controller") && p["controller"].is_object())
        r.controller = get_str(p["controller"], "name", fp, "controller.");
      else if (p.contains("controller") && p["controller"].is_string())
        r.controller = p["controller"].get<std::string>();
      r.expect = read_expect(p, fp);
      if (p.contains("criteria") && !p["criteria"].is_null()) {
        if (!p["criteria"].is_object()) throw RecordError(fp + ": key 'criteria': expected an object, got " + p["criteria"].dump());
        s.criteria = p["criteria"];
      }
      compare_key(r, p, fp);
    } catch (const RecordError& e) {
      s.bad(r, e.what());
    }
  }
  if (!finite(r.settle_time_s)) {
    if (s.has_plan) r.notes.push_back("plan.json has no settle_time_s: T_settle = 0");
    r.settle_time_s = 0.0;
  }
}

void read_status_json(ScoredRun& r, Scoring& s) {
  if (!s.has_status) return;
  const std::string& fs_ = s.f_status;
  try {
    Metrics& m = r.metrics;
    const json nodes = s.status.contains("nodes") ? s.status["nodes"] : json::array();
    std::vector<std::pair<std::string, json>> list;
    if (nodes.is_array()) {
      for (const auto& n : nodes) list.emplace_back(n.value("node_name", std::string()), n);
    } else if (nodes.is_object()) {
      for (auto it = nodes.begin(); it != nodes.end(); ++it) list.emplace_back(it.key(), it.value());
    } else {
      throw RecordError(fs_ + ": key 'nodes': expected an array or object");
    }
    auto sum = [&](const char* k, double& dst) {
      for (auto& [name, n] : list) {
        const double v = get_num(n, k, fs_, "nodes." + name + ".");
        if (finite(v)) dst = (finite(dst) ? dst : 0.0) + v;
      }
    };
    auto mx = [&](const char* k, double& dst) {
      for (auto& [name, n] : list) {
        const double v = get_num(n, k, fs_, "nodes." + name + ".");
        if (finite(v)) dst = finite(dst) ? std::max(dst, v) : v;
      }
    };
    sum("deadline_misses", m.deadline_misses);
    mx("lateness_p99_us", m.lateness_p99_us);
    mx("lateness_max_us", m.lateness_max_us);
    sum("can_errors", m.can_errors);
    sum("e2e_errors", m.e2e_errors);
    sum("e2e_timeouts", m.e2e_timeouts);
    sum("watchdog_trips", m.watchdog_trips);
    if (s.status.contains("bus") && s.status["bus"].is_object()) {
      m.bus_load_percent = get_num(s.status["bus"], "load_percent", fs_, "bus.");
      m.bus_load_percent_max = get_num(s.status["bus"], "load_percent_max", fs_, "bus.");
    }
    if (s.status.contains("stop_reasons")) r.stop_reasons = s.status["stop_reasons"];
    if (s.status.contains("loop_latency") && s.status["loop_latency"].is_object()) {
      m.loop_latency_p50_ms = get_num(s.status["loop_latency"], "p50_ms", fs_, "loop_latency.");
      m.loop_latency_p99_ms = get_num(s.status["loop_latency"], "p99_ms", fs_, "loop_latency.");
      m.loop_latency_max_ms = get_num(s.status["loop_latency"], "max_ms", fs_, "loop_latency.");
    }
    if (s.status.contains("fault_resets") && s.status["fault_resets"].is_array()) r.fault_resets = s.status["fault_resets"];
  } catch (const RecordError& e) {
    s.bad(r, e.what());
  }
}

namespace {

// Measured velocity: tachometer where present, else the central difference of the measured angle over ±h
// samples, h = max(1, round(half_window / median dt)), one-sided at the ends. Returns the velocity source text.
std::string measured_velocity(const Table& T, const std::vector<double>& t, double half_window, std::vector<double>& w_out) {
  const auto& y = *T.find("y_theta_m_rad");
  const auto tach = T.get_or_nan("y_omega_m_radps");
  std::vector<double> dts;
  for (std::size_t k = 1; k < T.rows; ++k) dts.push_back(t[k] - t[k - 1]);
  double dt_med = 0;
  if (!dts.empty()) {
    std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(dts.size() / 2), dts.end());
    dt_med = dts[dts.size() / 2];
  }
  const std::size_t h = dt_med > 0 ? std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(half_window / dt_med))) : 1;
  std::size_t n_tach = 0, n_deriv = 0;
  w_out.assign(T.rows, kNaN);
  for (std::size_t k = 0; k < T.rows; ++k) {
    double w = tach[k];
    if (finite(w)) {
      ++n_tach;
    } else if (T.rows >= 2) {
      const std::size_t lo = k >= h ? k - h : 0, hi = std::min(T.rows - 1, k + h);
      w = (y[hi] - y[lo]) / (t[hi] - t[lo]);
      if (finite(w)) ++n_deriv;
    }
    w_out[k] = w;
  }
  std::ostringstream vs;
  if (n_tach > 0) vs << "tachometer y_omega_m_radps (" << n_tach << " rows)";
  if (n_deriv > 0)
    vs << (n_tach > 0 ? ", " : "") << "central difference of y_theta_m_rad over ±" << h << " samples (" << n_deriv << " rows)";
  return vs.str();
}

void check_columns(const Table& T, const std::string& ft, std::vector<double>& t) {
  for (const char* req : {"t_s", "theta_d_m_rad", "omega_d_m_radps", "u_c_V", "y_theta_m_rad"})
    if (T.find(req) == nullptr) throw RecordError(ft + ":1:1: missing required column '" + req + "'");
  t = *T.find("t_s");
  for (std::size_t k = 0; k < T.rows; ++k) {
    if (!finite(t[k])) throw RecordError(ft + ":" + std::to_string(T.line_of_row[k]) + ":1: column 't_s': empty or non-finite time");
    if (k > 0 && !(t[k] > t[k - 1]))
      throw RecordError(ft + ":" + std::to_string(T.line_of_row[k]) + ":1: column 't_s': time not strictly increasing (" +
                        fmt(t[k - 1], 17) + " then " + fmt(t[k], 17) + ")");
  }
}

}  // namespace

void read_time_series(ScoredRun& r, Scoring& s, const ScoreOptions& opt) {
  if (!s.has_ts) return;
  // A run that did not complete (e.g. a design refused at configure time) leaves a partial or empty series:
  // what is wrong with it is a note, not a malformed record (the run is an ERROR anyway).
  const bool completed = r.outcome == "completed";
  if (!completed && s.ts.rows == 0) {
    r.notes.push_back("timeseries.csv has no samples (run " + (r.outcome.empty() ? std::string("incomplete") : r.outcome) + ")");
    return;
  }
  try {
    const Table& T = s.ts;
    check_columns(T, s.f_ts, s.t);
    r.rows = T.rows;
    const auto& th_d = *T.find("theta_d_m_rad");
    const auto& om_d = *T.find("omega_d_m_radps");
    const bool truth_cols = T.available("theta_m_rad") && T.available("omega_m_radps");
    if (r.truth && !truth_cols)
      throw RecordError(s.f_ts + ":1:1: run.json says truth=true but columns theta_m_rad/omega_m_radps hold no values");
    s.x1.assign(T.rows, kNaN);
    s.x2.assign(T.rows, kNaN);
    s.err_fin.assign(T.rows, kNaN);
    const double g = r.gear_ratio;
    if (r.truth) {
      r.state_source = StateSource::truth;
      r.state_note = "true state (emulator ground truth)";
      r.velocity_source = "omega_m_radps (ground truth)";
      const auto& th = *T.find("theta_m_rad");
      const auto& om = *T.find("omega_m_radps");
      const auto thL = T.get_or_nan("theta_L_rad");
      for (std::size_t k = 0; k < T.rows; ++k) {
        s.x1[k] = th[k] - th_d[k];
        s.x2[k] = om[k] - om_d[k];
        const double fin = finite(thL[k]) ? thL[k] : g * th[k];
        s.err_fin[k] = fin - g * th_d[k];
      }
    } else {
      r.state_source = StateSource::measured;
      r.state_note = "measured, not true state";
      const auto& y = *T.find("y_theta_m_rad");
      std::vector<double> w;
      r.velocity_source = measured_velocity(T, s.t, opt.derivative_half_window_s, w);
      for (std::size_t k = 0; k < T.rows; ++k) {
        s.x1[k] = y[k] - th_d[k];
        s.x2[k] = w[k] - om_d[k];
        s.err_fin[k] = g * s.x1[k];
      }
      r.notes.push_back("scored from measured sensor data: measured, not true state");
    }
    s.series_ok = true;
  } catch (const RecordError& e) {
    if (completed) s.bad(r, e.what());
    else r.notes.push_back(std::string("time series of an incomplete run not scored: ") + e.what());
  }
}

}  // namespace finhil::reports::detail
