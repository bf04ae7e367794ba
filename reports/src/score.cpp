#include "finhil/reports/score.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <map>
#include <memory>
#include <numbers>
#include <set>
#include <sstream>
#include <system_error>

#include "finhil/controller/bounding.hpp"
#include "finhil/plant/plant_card.hpp"
#include "finhil/reports/records.hpp"

namespace finhil::reports {

namespace fs = std::filesystem;
using nlohmann::json;

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::pass: return "PASS";
    case Verdict::fail: return "FAIL";
    case Verdict::error: return "ERROR";
    case Verdict::outside_certificate: return "OUTSIDE_CERTIFICATE";
  }
  return "ERROR";
}
const char* to_string(Expect e) {
  switch (e) {
    case Expect::pass: return "pass";
    case Expect::fail: return "fail";
    case Expect::outside_certificate: return "outside_certificate";
  }
  return "pass";
}
const char* to_string(CertificateKind k) {
  switch (k) {
    case CertificateKind::lyapunov_ball: return "lyapunov_ball";
    case CertificateKind::output_ball: return "output_ball";
    case CertificateKind::none: return "none";
  }
  return "none";
}
const char* to_string(StateSource s) { return s == StateSource::truth ? "truth" : "measured"; }
const char* to_string(AssumptionStatus s) {
  switch (s) {
    case AssumptionStatus::held: return "held";
    case AssumptionStatus::violated: return "violated";
    case AssumptionStatus::unavailable: return "unavailable";
    case AssumptionStatus::not_applicable: return "not_applicable";
  }
  return "unavailable";
}

namespace {

constexpr double kRad2Deg = 180.0 / std::numbers::pi;

bool finite(double v) { return std::isfinite(v); }

// ---- JSON field access with errors naming file and key ----
double get_num(const json& j, const char* key, const std::string& file, const std::string& path = "") {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return kNaN;
  const json& v = j.at(key);
  if (v.is_number()) return v.get<double>();
  throw RecordError(file + ": key '" + path + key + "': expected a number, got " + v.dump());
}
std::string get_str(const json& j, const char* key, const std::string& file, const std::string& path = "") {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return {};
  const json& v = j.at(key);
  if (v.is_string()) return v.get<std::string>();
  throw RecordError(file + ": key '" + path + key + "': expected a string, got " + v.dump());
}

// 2x2 matrix as [[a,b],[c,d]] or [a,b,c,d]; false when absent.
bool get_mat2(const json& j, const char* key, const std::string& file, double out[2][2]) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return false;
  const json& m = j.at(key);
  auto bad = [&] { return RecordError(file + ": key '" + key + "': expected a 2x2 matrix, got " + m.dump()); };
  if (!m.is_array()) throw bad();
  if (m.size() == 4) {
    for (std::size_t i = 0; i < 4; ++i) {
      if (!m[i].is_number()) throw bad();
      out[i / 2][i % 2] = m[i].get<double>();
    }
    return true;
  }
  if (m.size() != 2) throw bad();
  for (std::size_t r = 0; r < 2; ++r) {
    if (!m[r].is_array() || m[r].size() != 2) throw bad();
    for (std::size_t c = 0; c < 2; ++c) {
      if (!m[r][c].is_number()) throw bad();
      out[r][c] = m[r][c].get<double>();
    }
  }
  return true;
}

std::string fmt(double v, int prec = 4) {
  if (!finite(v)) return std::isnan(v) ? "n/a" : (v > 0 ? "inf" : "-inf");
  std::ostringstream o;
  o << std::setprecision(prec) << v;
  return o.str();
}

struct CriterionDef {
  const char* name;
  const char* metric;
  const char* unit;
  bool is_min;
  std::function<double(const ScoredRun&)> value;
};

const std::vector<CriterionDef>& criterion_defs() {
  static const std::vector<CriterionDef> defs = {
      {"margin_min", "margin", "1", true, [](const ScoredRun& r) { return r.stability.margin; }},
      {"entry_time_s_max", "entry_time_s", "s", false, [](const ScoredRun& r) { return r.stability.entry_time_s; }},
      // bool: true ⇒ the error enters the certified region and stays for every t ≥ T_settle; false ⇒ it must not.
      {"entered_certificate", "entered_certificate", "bool", false, [](const ScoredRun& r) {
         return r.stability.applicable && r.stability.samples_after_settle > 0 ? (r.stability.stays_after_settle ? 1.0 : 0.0) : kNaN;
       }},
      {"rms_fin_error_deg_max", "rms_fin_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.rms_fin_error_deg; }},
      {"peak_fin_error_deg_max", "peak_fin_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.peak_fin_error_deg; }},
      {"rms_motor_error_deg_max", "rms_motor_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.rms_motor_error_deg; }},
      {"peak_motor_error_deg_max", "peak_motor_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.peak_motor_error_deg; }},
      {"u_rms_V_max", "u_rms_V", "V", false, [](const ScoredRun& r) { return r.metrics.u_rms_V; }},
      {"u_peak_V_max", "u_peak_V", "V", false, [](const ScoredRun& r) { return r.metrics.u_peak_V; }},
      {"saturation_fraction_max", "saturation_fraction", "1", false, [](const ScoredRun& r) { return r.metrics.saturation_fraction; }},
      {"deadline_misses_max", "deadline_misses", "count", false, [](const ScoredRun& r) { return r.metrics.deadline_misses; }},
      {"lateness_p99_us_max", "lateness_p99_us", "us", false, [](const ScoredRun& r) { return r.metrics.lateness_p99_us; }},
      {"lateness_max_us_max", "lateness_max_us", "us", false, [](const ScoredRun& r) { return r.metrics.lateness_max_us; }},
      {"can_errors_max", "can_errors", "count", false, [](const ScoredRun& r) { return r.metrics.can_errors; }},
      {"e2e_errors_max", "e2e_errors", "count", false, [](const ScoredRun& r) { return r.metrics.e2e_errors; }},
      {"watchdog_trips_max", "watchdog_trips", "count", false, [](const ScoredRun& r) { return r.metrics.watchdog_trips; }},
      {"bus_load_percent_max", "bus_load_percent", "%", false, [](const ScoredRun& r) { return r.metrics.bus_load_percent; }},
      {"observer_rms_error_deg_max", "observer_rms_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.observer_rms_error_deg; }},
      {"observer_peak_error_deg_max", "observer_peak_error_deg", "deg", false, [](const ScoredRun& r) { return r.metrics.observer_peak_error_deg; }},
  };
  return defs;
}

// Index-based min/max bucket decimation over several signals (peaks survive).
std::vector<std::size_t> decimate(std::size_t n, std::size_t buckets, const std::vector<const std::vector<double>*>& sig) {
  std::vector<std::size_t> idx;
  if (n <= 2 * buckets || buckets == 0) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t lo = b * n / buckets, hi = (b + 1) * n / buckets;
    std::set<std::size_t> pick{lo, hi - 1};
    for (const auto* s : sig) {
      std::size_t imin = lo, imax = lo;
      bool any = false;
      for (std::size_t i = lo; i < hi; ++i) {
        const double v = (*s)[i];
        if (!finite(v)) {
          pick.insert(i);  // keep gaps visible
          continue;
        }
        if (!any || v < (*s)[imin]) imin = i;
        if (!any || v > (*s)[imax]) imax = i;
        any = true;
      }
      if (any) {
        pick.insert(imin);
        pick.insert(imax);
      }
    }
    idx.insert(idx.end(), pick.begin(), pick.end());
  }
  return idx;
}

double lambda_max_sym2(const double P[2][2]) {
  const double a = P[0][0], d = P[1][1], b = 0.5 * (P[0][1] + P[1][0]);
  const double m = 0.5 * (a + d), q = std::sqrt(0.25 * (a - d) * (a - d) + b * b);
  return m + q;
}

struct Loaded {
  json run, plan, design, status;
  Table ts;
  bool has_run = false, has_plan = false, has_design = false, has_status = false, has_ts = false;
};

}  // namespace

const std::vector<std::string>& supported_criteria() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& d : criterion_defs()) v.emplace_back(d.name);
    return v;
  }();
  return names;
}

ScoredRun score_run(const fs::path& run_dir, const ScoreOptions& opt) {
  ScoredRun r;
  r.run_dir = run_dir;
  r.run_id = run_dir.filename().string();
  Loaded L;
  bool incomplete = false;

  auto load_json = [&](const char* name, json& dst, bool& ok) {
    const fs::path f = run_dir / name;
    std::error_code ec;
    if (!fs::exists(f, ec)) {
      r.reasons.push_back(std::string("missing record ") + name + " (run did not complete)");
      incomplete = true;
      return;
    }
    try {
      dst = read_json(f);
      if (!dst.is_object()) throw RecordError(f.string() + ":1:1: expected a JSON object");
      ok = true;
    } catch (const RecordError& e) {
      r.reasons.emplace_back(e.what());
      r.bad_records = true;
    }
  };
  load_json("run.json", L.run, L.has_run);
  load_json("plan.json", L.plan, L.has_plan);
  load_json("design.json", L.design, L.has_design);
  load_json("status.json", L.status, L.has_status);
  {
    const fs::path f = run_dir / "timeseries.csv";
    std::error_code ec;
    if (!fs::exists(f, ec)) {
      r.reasons.push_back("missing record timeseries.csv (run did not complete)");
      incomplete = true;
    } else {
      try {
        L.ts = read_csv(f);
        L.has_ts = true;
      } catch (const RecordError& e) {
        r.reasons.emplace_back(e.what());
        r.bad_records = true;
      }
    }
  }

  const std::string fr = (run_dir / "run.json").string(), fp = (run_dir / "plan.json").string(),
                    fd = (run_dir / "design.json").string(), fs_ = (run_dir / "status.json").string(),
                    ft = (run_dir / "timeseries.csv").string();
  auto bad = [&](const std::string& msg) {
    r.reasons.push_back(msg);
    r.bad_records = true;
  };

  // ---- run.json ----
  if (L.has_run) {
    try {
      if (auto s = get_str(L.run, "run_id", fr); !s.empty()) r.run_id = s;
      r.suite = get_str(L.run, "suite", fr);
      r.scenario = get_str(L.run, "scenario", fr);
      r.outcome = get_str(L.run, "outcome", fr);
      r.outcome_reason = get_str(L.run, "reason", fr);
      r.actuator = get_str(L.run, "actuator", fr);
      r.wall_s = get_num(L.run, "wall_s", fr);
      if (L.run.contains("truth") && !L.run["truth"].is_null()) {
        if (!L.run["truth"].is_boolean()) throw RecordError(fr + ": key 'truth': expected true|false, got " + L.run["truth"].dump());
        r.truth = L.run["truth"].get<bool>();
      } else {
        r.truth = r.actuator != "external";
      }
      if (r.outcome.empty()) throw RecordError(fr + ": key 'outcome' missing");
      if (r.outcome != "completed") {
        r.reasons.push_back("run " + r.outcome + (r.outcome_reason.empty() ? "" : ": " + r.outcome_reason));
        incomplete = true;
      }
    } catch (const RecordError& e) {
      bad(e.what());
    }
  }

  // ---- plan.json ----
  json criteria_obj = json::object();
  double u_c_max = kNaN;
  std::string card_yaml;                          // plan.json plant_card_yaml (the true plant's card)
  std::map<std::string, std::string> overrides;   // plan.json plant_overrides
  bool have_card = false;
  if (L.has_plan) {
    try {
      if (r.suite.empty()) r.suite = get_str(L.plan, "suite", fp);
      if (r.scenario.empty()) r.scenario = get_str(L.plan, "scenario", fp);
      r.settle_time_s = get_num(L.plan, "settle_time_s", fp);
      r.duration_s = get_num(L.plan, "duration_s", fp);
      u_c_max = get_num(L.plan, "u_c_max_V", fp);
      card_yaml = get_str(L.plan, "plant_card_yaml", fp);
      have_card = !card_yaml.empty();
      if (L.plan.contains("plant_overrides") && !L.plan["plant_overrides"].is_null()) {
        const json& ov = L.plan["plant_overrides"];
        auto val = [&](const json& v) {
          if (v.is_string()) return v.get<std::string>();
          if (v.is_number()) return v.dump();
          throw RecordError(fp + ": key 'plant_overrides': expected string or number values, got " + v.dump());
        };
        if (ov.is_array()) {
          for (const auto& e : ov) {
            if (!e.is_object() || !e.contains("key") || !e.contains("value") || !e["key"].is_string())
              throw RecordError(fp + ": key 'plant_overrides': expected [{key, value}, ...], got " + e.dump());
            overrides[e["key"].get<std::string>()] = val(e["value"]);
          }
        } else if (ov.is_object()) {
          for (auto it = ov.begin(); it != ov.end(); ++it) overrides[it.key()] = val(it.value());
        } else {
          throw RecordError(fp + ": key 'plant_overrides': expected an array or object, got " + ov.dump());
        }
      }
      if (L.plan.contains("controller") && L.plan["controller"].is_object())
        r.controller = get_str(L.plan["controller"], "name", fp, "controller.");
      else if (L.plan.contains("controller") && L.plan["controller"].is_string())
        r.controller = L.plan["controller"].get<std::string>();
      const std::string ex = get_str(L.plan, "expect", fp);
      if (ex.empty() || ex == "pass") r.expect = Expect::pass;
      else if (ex == "fail") r.expect = Expect::fail;
      else if (ex == "outside_certificate") r.expect = Expect::outside_certificate;
      else throw RecordError(fp + ": key 'expect': expected pass|fail|outside_certificate, got \"" + ex + "\"");
      if (L.plan.contains("criteria") && !L.plan["criteria"].is_null()) {
        if (!L.plan["criteria"].is_object())
          throw RecordError(fp + ": key 'criteria': expected an object, got " + L.plan["criteria"].dump());
        criteria_obj = L.plan["criteria"];
      }
      // The comparison key: the run's conditions without the controller and the seed.
      if (auto g = get_str(L.plan, "compare_group", fp); !g.empty()) {
        r.compare_key = g;
        r.compare_title = g;
      } else {
        json cond = json::object();
        for (const char* k : {"reference", "load", "flow", "sensor_faults", "can_faults", "duration_s", "settle_time_s",
                              "plant_overrides", "plant_card_yaml", "time_mode"})
          if (L.plan.contains(k)) cond[k] = L.plan[k];
        cond["actuator"] = r.actuator;  // an emulator run and a real-actuator run are not the same conditions
        std::ostringstream h;
        h << std::hex << std::hash<std::string>{}(cond.dump());
        r.compare_key = h.str();
        r.compare_title = r.scenario;
      }
    } catch (const RecordError& e) {
      bad(e.what());
    }
  }
  if (!finite(r.settle_time_s)) {
    if (L.has_plan) r.notes.push_back("plan.json has no settle_time_s: T_settle = 0");
    r.settle_time_s = 0.0;
  }

  // ---- design.json ----
  Certificate& cert = r.certificate;
  bool have_P = false;
  std::string rho_lumping;  // design.json rho.lumping ("" when absent)
  double rho_margin = kNaN, rho_extra = kNaN;
  if (L.has_design) {
    try {
      if (r.controller.empty()) r.controller = get_str(L.design, "controller", fd);
      const json plant = L.design.value("plant", json::object());
      double g = get_num(plant, "gear_ratio", fd, "plant.");
      if (!finite(g)) g = get_num(plant, "gear", fd, "plant.");  // `finhil design --json` spelling
      if (!finite(g)) {
        const double k1 = get_num(plant, "K1", fd, "plant."), k2 = get_num(plant, "K2", fd, "plant.");
        if (finite(k1) && finite(k2)) g = k1 * k2;
      }
      if (!finite(g)) {
        const double c1 = get_num(plant, "c1", fd, "plant."), ieq = get_num(plant, "I_eq", fd, "plant.");
        if (finite(c1) && finite(ieq)) g = -c1 * ieq;  // c1 = −K1 K2 / I_eq, eq. (17)
      }
      if (!finite(u_c_max)) u_c_max = get_num(plant, "u_c_max_V", fd, "plant.");
      if (!finite(u_c_max)) u_c_max = get_num(plant, "u_c_max", fd, "plant.");
      if (L.design.contains("rho") && L.design["rho"].is_object()) {
        const json& rj = L.design["rho"];
        rho_lumping = get_str(rj, "lumping", fd, "rho.");
        rho_margin = get_num(rj, "margin", fd, "rho.");
        rho_extra = get_num(rj, "extra", fd, "rho.");
        if (!rho_lumping.empty() && rho_lumping != "paper" && rho_lumping != "feedforward")
          throw RecordError(fd + ": key 'rho.lumping': expected paper|feedforward, got \"" + rho_lumping + "\"");
      }
      const json c = L.design.value("certificate", json::object());
      const std::string kind = get_str(c, "kind", fd, "certificate.");
      if (kind.empty() || kind == "none") cert.kind = CertificateKind::none;
      else if (kind == "lyapunov_ball") cert.kind = CertificateKind::lyapunov_ball;
      else if (kind == "output_ball") cert.kind = CertificateKind::output_ball;
      else throw RecordError(fd + ": key 'certificate.kind': expected lyapunov_ball|output_ball|none, got \"" + kind + "\"");
      // P: required (and positive definite) with a certificate; without one (PID) it is only used for the
      // V(t) plot when it is a usable matrix.
      if (cert.kind != CertificateKind::none) {
        have_P = get_mat2(L.design, "P", fd, cert.P);
      } else {
        try {
          have_P = get_mat2(L.design, "P", fd, cert.P);
          const double det = cert.P[0][0] * cert.P[1][1] - cert.P[0][1] * cert.P[1][0];
          if (!(cert.P[0][0] > 0 && det > 0 && finite(det))) have_P = false;
        } catch (const RecordError&) {
          have_P = false;
        }
        if (!have_P)
          for (auto& row : cert.P)
            for (double& v : row) v = kNaN;
      }
      cert.R = get_num(c, "R", fd, "certificate.");
      if (cert.kind != CertificateKind::output_ball) cert.R = kNaN;
      const double vb = get_num(c, "V_bound", fd, "certificate.");
      double tm_deg = get_num(c, "theta_m_bound_deg", fd, "certificate.");
      if (!finite(tm_deg)) tm_deg = get_num(c, "theta_m_bound_rad", fd, "certificate.") * kRad2Deg;
      const double tl_deg = get_num(c, "theta_L_bound_deg", fd, "certificate.");
      if (!finite(g) && finite(tm_deg) && finite(tl_deg) && tm_deg > 0) g = tl_deg / tm_deg;
      r.gear_ratio = g;
      if (cert.kind != CertificateKind::none && !have_P)
        throw RecordError(fd + ": key 'P': missing, but certificate.kind is " + kind);
      if (have_P) {
        const double det = cert.P[0][0] * cert.P[1][1] - cert.P[0][1] * cert.P[1][0];
        if (!(cert.P[0][0] > 0 && det > 0 && finite(det)))
          throw RecordError(fd + ": key 'P': not positive definite (P11 = " + fmt(cert.P[0][0]) + ", det = " + fmt(det) + ")");
      }
      if (cert.kind == CertificateKind::lyapunov_ball) {
        if (!(finite(vb) && vb > 0))
          throw RecordError(fd + ": key 'certificate.V_bound': expected a positive number for lyapunov_ball, got " + fmt(vb));
        cert.V_bound = vb;
        cert.V_bound_source = "certificate.V_bound";
      } else if (cert.kind == CertificateKind::output_ball) {
        if (!(finite(cert.R) && cert.R > 0))
          throw RecordError(fd + ": key 'certificate.R': expected a positive number for output_ball, got " + fmt(cert.R));
        if (finite(vb) && vb > 0) {
          cert.V_bound = vb;
          cert.V_bound_source = "certificate.V_bound";
        } else {
          cert.V_bound = lambda_max_sym2(cert.P) * cert.R * cert.R;
          cert.V_bound_source = "lambda_max(P)*R^2";
        }
      }
      if (cert.kind != CertificateKind::none) {
        if (finite(tm_deg)) {
          cert.theta_m_bound_deg = tm_deg;
          cert.theta_bound_source = "design.json";
        } else {
          const double det = cert.P[0][0] * cert.P[1][1] - cert.P[0][1] * cert.P[1][0];
          cert.theta_m_bound_deg = std::sqrt(cert.V_bound * cert.P[1][1] / det) * kRad2Deg;
          cert.theta_bound_source = "computed sqrt(V_bound (P^-1)_11)";
        }
        cert.theta_L_bound_deg = finite(tl_deg) ? tl_deg : cert.theta_m_bound_deg * g;
      }
    } catch (const RecordError& e) {
      bad(e.what());
    }
  }
  if (!finite(r.gear_ratio) && L.has_design)
    r.notes.push_back("design.json gives no gear ratio (plant.gear_ratio, K1·K2 or c1·I_eq): fin-angle metrics unavailable");

  // ---- status.json ----
  if (L.has_status) {
    try {
      Metrics& m = r.metrics;
      json nodes = L.status.contains("nodes") ? L.status["nodes"] : json::array();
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
      sum("watchdog_trips", m.watchdog_trips);
      if (L.status.contains("bus") && L.status["bus"].is_object()) {
        m.bus_load_percent = get_num(L.status["bus"], "load_percent", fs_, "bus.");
        m.bus_load_percent_max = get_num(L.status["bus"], "load_percent_max", fs_, "bus.");
      }
      if (L.status.contains("stop_reasons")) r.stop_reasons = L.status["stop_reasons"];
    } catch (const RecordError& e) {
      bad(e.what());
    }
  }

  // ---- time series ----
  std::vector<double> x1, x2, err_fin, Vs;
  std::vector<double> t;
  bool series_ok = false;
  if (L.has_ts) {
    try {
      const Table& T = L.ts;
      for (const char* req : {"t_s", "theta_d_m_rad", "omega_d_m_radps", "u_c_V", "y_theta_m_rad"})
        if (T.find(req) == nullptr) throw RecordError(ft + ":1:1: missing required column '" + req + "'");
      t = *T.find("t_s");
      for (std::size_t k = 0; k < T.rows; ++k) {
        if (!finite(t[k])) throw RecordError(ft + ":" + std::to_string(T.line_of_row[k]) + ":1: column 't_s': empty or non-finite time");
        if (k > 0 && !(t[k] > t[k - 1]))
          throw RecordError(ft + ":" + std::to_string(T.line_of_row[k]) + ":1: column 't_s': time not strictly increasing (" +
                            fmt(t[k - 1], 17) + " then " + fmt(t[k], 17) + ")");
      }
      r.rows = T.rows;
      const auto& th_d = *T.find("theta_d_m_rad");
      const auto& om_d = *T.find("omega_d_m_radps");
      const bool truth_cols = T.available("theta_m_rad") && T.available("omega_m_radps");
      if (r.truth && !truth_cols)
        throw RecordError(ft + ":1:1: run.json says truth=true but columns theta_m_rad/omega_m_radps hold no values");
      x1.assign(T.rows, kNaN);
      x2.assign(T.rows, kNaN);
      err_fin.assign(T.rows, kNaN);
      const double g = r.gear_ratio;
      if (r.truth) {
        r.state_source = StateSource::truth;
        r.state_note = "true state (emulator ground truth)";
        r.velocity_source = "omega_m_radps (ground truth)";
        const auto& th = *T.find("theta_m_rad");
        const auto& om = *T.find("omega_m_radps");
        const auto thL = T.get_or_nan("theta_L_rad");
        for (std::size_t k = 0; k < T.rows; ++k) {
          x1[k] = th[k] - th_d[k];
          x2[k] = om[k] - om_d[k];
          const double fin = finite(thL[k]) ? thL[k] : g * th[k];
          err_fin[k] = fin - g * th_d[k];
        }
      } else {
        r.state_source = StateSource::measured;
        r.state_note = "measured, not true state";
        const auto& y = *T.find("y_theta_m_rad");
        const auto tach = T.get_or_nan("y_omega_m_radps");
        // Measured velocity: tachometer where present, else central difference of the measured angle over
        // ±h samples, h = max(1, round(derivative_half_window_s / median dt)), one-sided at the ends.
        std::vector<double> dts;
        for (std::size_t k = 1; k < T.rows; ++k) dts.push_back(t[k] - t[k - 1]);
        double dt_med = 0;
        if (!dts.empty()) {
          std::nth_element(dts.begin(), dts.begin() + static_cast<std::ptrdiff_t>(dts.size() / 2), dts.end());
          dt_med = dts[dts.size() / 2];
        }
        const std::size_t h = dt_med > 0 ? std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(opt.derivative_half_window_s / dt_med))) : 1;
        std::size_t n_tach = 0, n_deriv = 0;
        for (std::size_t k = 0; k < T.rows; ++k) {
          x1[k] = y[k] - th_d[k];
          double w = tach[k];
          if (finite(w)) {
            ++n_tach;
          } else if (T.rows >= 2) {
            const std::size_t lo = k >= h ? k - h : 0, hi = std::min(T.rows - 1, k + h);
            w = (y[hi] - y[lo]) / (t[hi] - t[lo]);
            if (finite(w)) ++n_deriv;
          }
          x2[k] = w - om_d[k];
          err_fin[k] = g * x1[k];
        }
        std::ostringstream vs;
        if (n_tach > 0) vs << "tachometer y_omega_m_radps (" << n_tach << " rows)";
        if (n_deriv > 0)
          vs << (n_tach > 0 ? ", " : "") << "central difference of y_theta_m_rad over ±" << h << " samples (" << n_deriv
             << " rows)";
        r.velocity_source = vs.str();
        r.notes.push_back("scored from measured sensor data: measured, not true state");
      }
      series_ok = true;
    } catch (const RecordError& e) {
      bad(e.what());
    }
  }

  const double Ts = r.settle_time_s;
  if (series_ok) {
    const Table& T = L.ts;
    Metrics& m = r.metrics;
    // V(t)
    Vs.assign(T.rows, kNaN);
    if (have_P) {
      const double p11 = cert.P[0][0], p22 = cert.P[1][1], p12 = 0.5 * (cert.P[0][1] + cert.P[1][0]);
      for (std::size_t k = 0; k < T.rows; ++k)
        Vs[k] = p11 * x1[k] * x1[k] + 2.0 * p12 * x1[k] * x2[k] + p22 * x2[k] * x2[k];
    }
    // Stability against the certificate.
    Stability& s = r.stability;
    if (cert.kind != CertificateKind::none && finite(cert.V_bound)) {
      s.applicable = true;
      const double vb = cert.V_bound;
      std::ptrdiff_t last_out = -1, first_in = -1, first_scored = -1, last_scored = -1;
      double sup = -1.0, Vmax = -1.0, ball = -1.0;
      std::vector<std::size_t> scored;
      for (std::size_t k = 0; k < T.rows; ++k) {
        if (!finite(Vs[k])) continue;
        ++s.samples;
        const auto kk = static_cast<std::ptrdiff_t>(k);
        if (first_scored < 0) first_scored = kk;
        last_scored = kk;
        const bool inside = Vs[k] <= vb;
        if (inside && first_in < 0) first_in = kk;
        if (!inside) last_out = kk;
        scored.push_back(k);
        if (t[k] >= Ts) {
          ++s.samples_after_settle;
          sup = std::max(sup, std::sqrt(std::max(0.0, Vs[k]) / vb));
          Vmax = std::max(Vmax, Vs[k]);
          if (cert.kind == CertificateKind::output_ball)
            ball = std::max(ball, std::sqrt(x1[k] * x1[k] + x2[k] * x2[k]) / cert.R);
        }
      }
      if (first_in >= 0) s.first_entry_time_s = t[static_cast<std::size_t>(first_in)];
      if (first_scored >= 0) {
        if (last_out < 0) s.entry_time_s = t[static_cast<std::size_t>(first_scored)];
        else if (last_out < last_scored) {
          const auto it = std::upper_bound(scored.begin(), scored.end(), static_cast<std::size_t>(last_out));
          s.entry_time_s = t[*it];
        }
      }
      if (s.samples_after_settle > 0) {
        s.sup_ratio = sup;
        s.margin = 1.0 - sup;
        s.V_max_after_settle = Vmax;
        s.stays_after_settle = sup <= 1.0;
        if (ball >= 0) s.ball_ratio_max = ball;
      } else {
        r.notes.push_back("no sample with available x~ after the settle time: margin unavailable");
      }
    }
    // Assumption 2: ρ(x,t) ≥ |e(x,σ)| at the TRUE state (docs/reports.md §Assumption 2).
    Assumption& a = r.assumption;
    const bool has_e = T.available("e_true"), has_rho_tel = T.available("rho"), has_TL = T.available("T_L_Nm");
    // Statistic only: |e_true| against the controller's telemetry rho (evaluated at the controller's state).
    if (r.truth && has_e && has_rho_tel) {
      const auto& e = *T.find("e_true");
      const auto& rho = *T.find("rho");
      double mr = 0.0;
      for (std::size_t k = 0; k < T.rows; ++k) {
        if (!finite(e[k]) || !finite(rho[k])) continue;
        ++a.telemetry_samples;
        const double ae = std::fabs(e[k]);
        mr = std::max(mr, rho[k] > 0 ? ae / rho[k] : (ae > 0 ? INFINITY : 0.0));
        if (ae > rho[k] * (1.0 + 1e-9) + 1e-12) ++a.telemetry_exceed;
      }
      if (a.telemetry_samples > 0) a.telemetry_max_ratio = mr;
    }
    // The verdict: |e| against ρ_true, sample by sample.
    auto judge = [&](const std::vector<double>& e_abs, const std::vector<double>& rho, const std::string& what) {
      std::size_t viol = 0;
      double mr = 0.0;
      for (std::size_t k = 0; k < T.rows; ++k) {
        if (!finite(e_abs[k]) || !finite(rho[k])) continue;
        ++a.samples;
        const double ae = e_abs[k];
        mr = std::max(mr, rho[k] > 0 ? ae / rho[k] : (ae > 0 ? INFINITY : 0.0));
        if (ae > rho[k] * (1.0 + 1e-9) + 1e-12) {
          if (viol == 0) a.first_violation_t_s = t[k];
          ++viol;
        }
      }
      if (a.samples == 0) {
        a.status = AssumptionStatus::unavailable;
        a.detail = "assumption check unavailable: no row with both " + what;
        return;
      }
      a.max_ratio = mr;
      a.violation_fraction = static_cast<double>(viol) / static_cast<double>(a.samples);
      a.status = viol > 0 ? AssumptionStatus::violated : AssumptionStatus::held;
      std::ostringstream o;
      if (viol > 0)
        o << what << ": |e| exceeded rho in " << viol << " of " << a.samples << " samples (first at t = "
          << fmt(a.first_violation_t_s) << " s, max |e|/rho = " << fmt(mr) << ")";
      else
        o << what << ": |e| <= rho in all " << a.samples << " samples (max |e|/rho = " << fmt(mr) << ")";
      a.detail = o.str();
    };
    const bool have_bf = have_card && !rho_lumping.empty() && finite(rho_margin) && finite(rho_extra);
    if (!r.truth) {
      a.status = AssumptionStatus::unavailable;
      a.detail = "assumption check unavailable: no ground truth (measured, not true state)";
    } else if (cert.kind == CertificateKind::none && (!has_rho_tel || have_bf)) {
      a.status = AssumptionStatus::not_applicable;
      a.detail = "controller has no bounding function rho (no certificate)";
    } else if (have_bf && (has_TL || has_e)) {
      try {
        plant::PlantParams pp = plant::parse_plant_card(card_yaml, fp + ": key 'plant_card_yaml'");
        plant::apply_overrides(pp, overrides, fp + ": key 'plant_overrides'");
        const auto lump = rho_lumping == "paper" ? controller::Lumping::kPaper : controller::Lumping::kFeedforward;
        const controller::BoundingFunction bf(pp, lump, rho_margin, rho_extra);
        const auto& th = *T.find("theta_m_rad");
        const auto& om = *T.find("omega_m_radps");
        const auto& th_d = *T.find("theta_d_m_rad");
        const auto& om_d = *T.find("omega_d_m_radps");
        const auto al_d = T.get_or_nan("alpha_d_m_radps2");
        const double b1 = pp.b1(), c1 = pp.c1(), gr = pp.gear();
        std::vector<double> e_abs(T.rows, kNaN), rho_t(T.rows, kNaN);
        std::size_t no_alpha = 0;
        for (std::size_t k = 0; k < T.rows; ++k) {
          controller::RefSample ref{th_d[k], om_d[k], finite(al_d[k]) ? al_d[k] : 0.0};
          if (!finite(al_d[k]) && lump == controller::Lumping::kPaper) ++no_alpha;
          if (has_TL) {
            // Full e of the design's lumping from the true load torque: (k + c1 T_L)/b1.
            const double TL = (*T.find("T_L_Nm"))[k];
            e_abs[k] = std::fabs((bf.known_term(ref) + c1 * TL) / b1);
            rho_t[k] = bf(th[k], om[k], ref);
          } else if (lump == controller::Lumping::kFeedforward) {
            e_abs[k] = std::fabs((*T.find("e_true"))[k]);  // = |c1 T_L / b1| = |e| for this lumping
            rho_t[k] = bf(th[k], om[k], ref);
          } else {
            // Paper lumping without T_L_Nm: e_true is the load part |c1 T_L / b1| only; compare it with the
            // load part of the bound, margin · max_box |c1 T_L| / b1 + extra.
            e_abs[k] = std::fabs((*T.find("e_true"))[k]);
            const controller::Interval TLr = bf.load_torque_range(gr * th[k], gr * om[k]);
            rho_t[k] = rho_margin * std::max(std::fabs(c1 * TLr.lo), std::fabs(c1 * TLr.hi)) / b1 + rho_extra;
          }
        }
        if (no_alpha > 0)
          r.notes.push_back("assumption check: alpha_d_m_radps2 missing in " + std::to_string(no_alpha) +
                            " rows, taken as 0 in the paper lumping's known term");
        a.method = std::string("bounding function at the true state (") + rho_lumping + " lumping, " +
                   (has_TL ? "e from T_L_Nm" : (lump == controller::Lumping::kFeedforward ? "e = e_true" : "load part: e_true vs margin*max_box|c1 T_L|/b1 + extra")) + ")";
        judge(e_abs, rho_t, "rho(true state) vs true e");
      } catch (const std::exception& ex) {  // the bench accepted this card: a failure here is a malformed record
        a.status = AssumptionStatus::unavailable;
        a.detail = std::string("assumption check: cannot rebuild the plant from plan.json: ") + ex.what();
        bad(fp + ": " + a.detail);
      }
    } else if (!has_rho_tel) {
      a.status = AssumptionStatus::unavailable;
      a.detail = "assumption check unavailable: no bounding function (plan.json plant_card_yaml / design.json rho) and column rho not recorded";
    } else if (!has_e) {
      a.status = AssumptionStatus::unavailable;
      a.detail = "assumption check unavailable: column e_true not recorded";
    } else {
      // Old records without the plant card or design rho: fall back to the telemetry column.
      a.method = "telemetry rho (records give no plant card / design rho: controller-state rho, approximate)";
      const auto& e = *T.find("e_true");
      std::vector<double> e_abs(T.rows);
      for (std::size_t k = 0; k < T.rows; ++k) e_abs[k] = std::fabs(e[k]);
      judge(e_abs, *T.find("rho"), "telemetry rho vs e_true");
    }
    if (a.telemetry_samples > 0 && a.method.rfind("telemetry", 0) != 0)
      a.detail += "; statistic (not a verdict): |e_true| > telemetry rho (controller's state) in " +
                  std::to_string(a.telemetry_exceed) + " of " + std::to_string(a.telemetry_samples) +
                  " samples, max ratio " + fmt(a.telemetry_max_ratio);
    // Tracking error after settle.
    double sf = 0, pf = 0, sm = 0, pm = 0;
    std::size_t nf = 0, nm = 0;
    for (std::size_t k = 0; k < T.rows; ++k) {
      if (t[k] < Ts) continue;
      if (finite(err_fin[k])) {
        const double d = err_fin[k] * kRad2Deg;
        sf += d * d;
        pf = std::max(pf, std::fabs(d));
        ++nf;
      }
      if (finite(x1[k])) {
        const double d = x1[k] * kRad2Deg;
        sm += d * d;
        pm = std::max(pm, std::fabs(d));
        ++nm;
      }
    }
    if (nf > 0) {
      m.rms_fin_error_deg = std::sqrt(sf / static_cast<double>(nf));
      m.peak_fin_error_deg = pf;
    }
    if (nm > 0) {
      m.rms_motor_error_deg = std::sqrt(sm / static_cast<double>(nm));
      m.peak_motor_error_deg = pm;
    }
    // Control effort and saturation (whole run).
    const auto& u = *T.find("u_c_V");
    double su = 0, pu = 0;
    std::size_t nu = 0;
    for (double v : u)
      if (finite(v)) {
        su += v * v;
        pu = std::max(pu, std::fabs(v));
        ++nu;
      }
    if (nu > 0) {
      m.u_rms_V = std::sqrt(su / static_cast<double>(nu));
      m.u_peak_V = pu;
    }
    if (r.truth && T.available("saturated")) {
      const auto& sat = *T.find("saturated");
      std::size_t n = 0, ns = 0;
      for (double v : sat)
        if (finite(v)) {
          ++n;
          if (v != 0.0) ++ns;
        }
      m.saturation_fraction = static_cast<double>(ns) / static_cast<double>(n);
      m.saturation_source = "saturated column (ground truth)";
    } else if (finite(u_c_max) && nu > 0) {
      std::size_t ns = 0;
      for (double v : u)
        if (finite(v) && std::fabs(v) >= u_c_max * (1.0 - 1e-9)) ++ns;
      m.saturation_fraction = static_cast<double>(ns) / static_cast<double>(nu);
      m.saturation_source = "|u_c_V| >= u_c_max_V = " + fmt(u_c_max);
    }
    // Observer estimation error (truth only).
    if (r.truth && T.available("xhat1_rad")) {
      const auto& xh1 = *T.find("xhat1_rad");
      const auto xh2 = T.get_or_nan("xhat2_radps");
      const auto& th = *T.find("theta_m_rad");
      const auto& om = *T.find("omega_m_radps");
      double s1 = 0, p1 = 0, s2 = 0;
      std::size_t n1 = 0, n2 = 0;
      for (std::size_t k = 0; k < T.rows; ++k) {
        if (t[k] < Ts) continue;
        const double e1 = (xh1[k] - th[k]) * kRad2Deg;
        if (finite(e1)) {
          s1 += e1 * e1;
          p1 = std::max(p1, std::fabs(e1));
          ++n1;
        }
        const double e2 = xh2[k] - om[k];
        if (finite(e2)) {
          s2 += e2 * e2;
          ++n2;
        }
      }
      if (n1 > 0) {
        m.observer_rms_error_deg = std::sqrt(s1 / static_cast<double>(n1));
        m.observer_peak_error_deg = p1;
      }
      if (n2 > 0) m.observer_rms_speed_error_radps = std::sqrt(s2 / static_cast<double>(n2));
    }
    if (const auto* c = T.find("compute_ns")) {
      for (double v : *c)
        if (finite(v)) m.compute_ns_max = finite(m.compute_ns_max) ? std::max(m.compute_ns_max, v) : v;
    }
    // Plot data.
    const double g = finite(r.gear_ratio) ? r.gear_ratio : 1.0;
    std::vector<double> ref(T.rows), act(T.rows), errd(T.rows);
    const auto& th_d = *T.find("theta_d_m_rad");
    for (std::size_t k = 0; k < T.rows; ++k) {
      ref[k] = g * th_d[k] * kRad2Deg;
      errd[k] = (finite(r.gear_ratio) ? err_fin[k] : x1[k]) * kRad2Deg;
      act[k] = ref[k] + errd[k];
    }
    const auto idx = decimate(T.rows, opt.plot_buckets, {&act, &errd, &u, &Vs});
    for (std::size_t k : idx) {
      r.plot.t_s.push_back(t[k]);
      r.plot.ref_fin_deg.push_back(ref[k]);
      r.plot.fin_deg.push_back(act[k]);
      r.plot.err_fin_deg.push_back(errd[k]);
      r.plot.u_c_V.push_back(u[k]);
      r.plot.V.push_back(Vs[k]);
    }
    if (!finite(r.gear_ratio)) r.notes.push_back("plots show motor angles (no gear ratio)");
  }

  // ---- criteria ----
  if (series_ok && L.has_plan) {
    try {
      const auto& defs = criterion_defs();
      for (auto it = criteria_obj.begin(); it != criteria_obj.end(); ++it) {
        const bool known = std::any_of(defs.begin(), defs.end(), [&](const CriterionDef& d) { return it.key() == d.name; });
        if (!known) {
          std::string list;
          for (const auto& d : defs) list += (list.empty() ? "" : ", ") + std::string(d.name);
          throw RecordError(fp + ": key 'criteria." + it.key() + "': unknown criterion (supported: " + list + ")");
        }
        if (it.key() == "entered_certificate") {
          if (!it.value().is_null() && !it.value().is_boolean())
            throw RecordError(fp + ": key 'criteria.entered_certificate': expected true|false or null, got " + it.value().dump());
        } else if (!it.value().is_null() && !it.value().is_number())
          throw RecordError(fp + ": key 'criteria." + it.key() + "': expected a number or null, got " + it.value().dump());
      }
      for (const auto& d : defs) {
        const bool given = criteria_obj.contains(d.name);
        const bool implicit = !given && std::string(d.name) == "margin_min" && r.stability.applicable;
        if (!given && !implicit) continue;
        if (given && criteria_obj[d.name].is_null()) continue;  // explicitly disabled
        CriterionResult c;
        c.name = d.name;
        c.metric = d.metric;
        c.unit = d.unit;
        c.is_min = d.is_min;
        c.implicit = implicit;
        const bool is_bool = c.name == "entered_certificate";
        c.limit = implicit ? 0.0 : (is_bool ? (criteria_obj[d.name].get<bool>() ? 1.0 : 0.0) : criteria_obj[d.name].get<double>());
        c.value = d.value(r);
        if (is_bool) {
          const bool want = c.limit != 0.0;
          if (!r.stability.applicable) {
            c.applicable = false;
            c.passed = true;
            c.detail = "not applicable: the controller has no certificate";
          } else if (!finite(c.value)) {
            c.passed = false;
            c.detail = "no sample with available x~ after the settle time: never counted as passed";
          } else {
            const bool got = c.value != 0.0;
            c.passed = got == want;
            // Distance in the margin's sense: > 0 when the criterion holds.
            c.margin = want ? r.stability.margin : -r.stability.margin;
            c.margin_normalized = c.margin;
            c.detail = std::string(got ? "entered the certified region (entry t = " + fmt(r.stability.entry_time_s) +
                                             " s) and stayed for t >= T_settle"
                                       : "not inside the certified region for all t >= T_settle (sup sqrt(V/V_bound) = " +
                                             fmt(r.stability.sup_ratio) + ")") +
                       (want ? ", required: entered and stays" : ", required: must NOT stay") + (c.passed ? ": holds" : ": violated");
          }
        } else if (c.name == "margin_min" && !r.stability.applicable) {
          c.applicable = false;
          c.passed = true;
          c.detail = "not applicable: the controller has no certificate (scored by the other criteria only)";
        } else if (c.name == "entry_time_s_max" && !r.stability.applicable) {
          c.applicable = false;
          c.passed = true;
          c.detail = "not applicable: the controller has no certificate";
        } else if (!finite(c.value)) {
          c.passed = false;
          c.detail = c.name == "entry_time_s_max" && r.stability.applicable
                         ? "the error never entered the certified region for good"
                         : "metric " + c.metric + " unavailable for this run: never counted as passed";
        } else {
          c.margin = c.is_min ? c.value - c.limit : c.limit - c.value;
          c.margin_normalized = c.limit != 0.0 ? c.margin / std::fabs(c.limit) : c.margin;
          c.passed = c.name == "margin_min" ? c.value > c.limit : (c.is_min ? c.value >= c.limit : c.value <= c.limit);
          c.detail = c.metric + " = " + fmt(c.value) + " " + c.unit + (c.is_min ? (c.name == "margin_min" ? " > " : " >= ") : " <= ") +
                     fmt(c.limit) + (c.passed ? " holds" : " violated");
        }
        r.criteria.push_back(std::move(c));
      }
    } catch (const RecordError& e) {
      bad(e.what());
    }
  }

  // ---- verdict ----
  r.criteria_passed = std::all_of(r.criteria.begin(), r.criteria.end(), [](const CriterionResult& c) { return c.passed; });
  if (incomplete || r.bad_records || !series_ok) {
    r.verdict = Verdict::error;
    r.criteria_passed = false;
  } else {
    std::vector<std::string> why;
    for (const auto& c : r.criteria)
      if (!c.passed) why.push_back(c.name + ": " + c.detail);
    if (r.assumption.status == AssumptionStatus::violated) {
      r.verdict = Verdict::outside_certificate;
      r.reasons.push_back("outside certificate (Assumption 2 violated, not a controller failure): " + r.assumption.detail);
      for (auto& w : why) r.reasons.push_back("criteria (" + w + ")");
    } else if (!why.empty()) {
      r.verdict = Verdict::fail;
      for (auto& w : why) r.reasons.push_back(w);
    } else {
      r.verdict = Verdict::pass;
    }
  }
  switch (r.expect) {
    case Expect::pass: r.met_expect = r.verdict == Verdict::pass; break;
    case Expect::fail:
      r.met_expect = r.verdict == Verdict::fail || (r.verdict == Verdict::outside_certificate && !r.criteria_passed);
      break;
    case Expect::outside_certificate: r.met_expect = r.verdict == Verdict::outside_certificate; break;
  }
  return r;
}

// ---------------------------------------------------------------- JSON round trip
namespace {

json num(double v) { return finite(v) ? json(v) : json(nullptr); }
double rd(const json& j, const char* k) {
  if (!j.contains(k) || j.at(k).is_null()) return kNaN;
  if (!j.at(k).is_number()) throw RecordError(std::string("report.json: key '") + k + "': expected a number");
  return j.at(k).get<double>();
}
json vec(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(num(x));
  return a;
}
std::vector<double> rdvec(const json& j, const char* k) {
  std::vector<double> v;
  if (!j.contains(k)) return v;
  for (const auto& x : j.at(k)) v.push_back(x.is_null() ? kNaN : x.get<double>());
  return v;
}
template <class E>
E enum_from(const std::string& s, std::initializer_list<E> all, const char* what) {
  for (E e : all)
    if (s == to_string(e)) return e;
  throw RecordError(std::string("report.json: unknown ") + what + " '" + s + "'");
}

}  // namespace

json to_json(const ScoredRun& r) {
  json j;
  j["run_id"] = r.run_id;
  j["suite"] = r.suite;
  j["scenario"] = r.scenario;
  j["controller"] = r.controller;
  j["run_dir"] = r.run_dir.string();
  j["outcome"] = r.outcome;
  j["outcome_reason"] = r.outcome_reason;
  j["actuator"] = r.actuator;
  j["truth"] = r.truth;
  j["state_source"] = to_string(r.state_source);
  j["state_note"] = r.state_note;
  j["velocity_source"] = r.velocity_source;
  j["settle_time_s"] = num(r.settle_time_s);
  j["duration_s"] = num(r.duration_s);
  j["wall_s"] = num(r.wall_s);
  j["gear_ratio"] = num(r.gear_ratio);
  j["rows"] = r.rows;
  j["expect"] = to_string(r.expect);
  j["verdict"] = to_string(r.verdict);
  j["criteria_passed"] = r.criteria_passed;
  j["met_expect"] = r.met_expect;
  j["bad_records"] = r.bad_records;
  j["reasons"] = r.reasons;
  j["notes"] = r.notes;
  const Certificate& c = r.certificate;
  j["certificate"] = {{"kind", to_string(c.kind)},
                      {"V_bound", num(c.V_bound)},
                      {"R", num(c.R)},
                      {"V_bound_source", c.V_bound_source},
                      {"P", {{num(c.P[0][0]), num(c.P[0][1])}, {num(c.P[1][0]), num(c.P[1][1])}}},
                      {"theta_m_bound_deg", num(c.theta_m_bound_deg)},
                      {"theta_L_bound_deg", num(c.theta_L_bound_deg)},
                      {"theta_bound_source", c.theta_bound_source}};
  const Stability& s = r.stability;
  j["stability"] = {{"applicable", s.applicable},
                    {"margin", num(s.margin)},
                    {"sup_ratio", num(s.sup_ratio)},
                    {"entry_time_s", num(s.entry_time_s)},
                    {"first_entry_time_s", num(s.first_entry_time_s)},
                    {"stays_after_settle", s.stays_after_settle},
                    {"ball_ratio_max", num(s.ball_ratio_max)},
                    {"V_max_after_settle", num(s.V_max_after_settle)},
                    {"samples", s.samples},
                    {"samples_after_settle", s.samples_after_settle}};
  const Assumption& a = r.assumption;
  j["assumption"] = {{"status", to_string(a.status)},
                     {"max_ratio", num(a.max_ratio)},
                     {"violation_fraction", num(a.violation_fraction)},
                     {"first_violation_t_s", num(a.first_violation_t_s)},
                     {"samples", a.samples},
                     {"method", a.method},
                     {"detail", a.detail},
                     {"telemetry_rho", {{"max_ratio", num(a.telemetry_max_ratio)},
                                        {"exceed", a.telemetry_exceed},
                                        {"samples", a.telemetry_samples}}}};
  const Metrics& m = r.metrics;
  j["metrics"] = {{"rms_fin_error_deg", num(m.rms_fin_error_deg)},
                  {"peak_fin_error_deg", num(m.peak_fin_error_deg)},
                  {"rms_motor_error_deg", num(m.rms_motor_error_deg)},
                  {"peak_motor_error_deg", num(m.peak_motor_error_deg)},
                  {"u_rms_V", num(m.u_rms_V)},
                  {"u_peak_V", num(m.u_peak_V)},
                  {"saturation_fraction", num(m.saturation_fraction)},
                  {"saturation_source", m.saturation_source},
                  {"deadline_misses", num(m.deadline_misses)},
                  {"lateness_p99_us", num(m.lateness_p99_us)},
                  {"lateness_max_us", num(m.lateness_max_us)},
                  {"can_errors", num(m.can_errors)},
                  {"e2e_errors", num(m.e2e_errors)},
                  {"watchdog_trips", num(m.watchdog_trips)},
                  {"bus_load_percent", num(m.bus_load_percent)},
                  {"bus_load_percent_max", num(m.bus_load_percent_max)},
                  {"observer_rms_error_deg", num(m.observer_rms_error_deg)},
                  {"observer_peak_error_deg", num(m.observer_peak_error_deg)},
                  {"observer_rms_speed_error_radps", num(m.observer_rms_speed_error_radps)},
                  {"compute_ns_max", num(m.compute_ns_max)}};
  json cr = json::array();
  for (const auto& c2 : r.criteria)
    cr.push_back({{"name", c2.name}, {"metric", c2.metric}, {"unit", c2.unit}, {"is_min", c2.is_min},
                  {"limit", num(c2.limit)}, {"value", num(c2.value)}, {"applicable", c2.applicable},
                  {"implicit", c2.implicit}, {"passed", c2.passed}, {"margin", num(c2.margin)},
                  {"margin_normalized", num(c2.margin_normalized)}, {"detail", c2.detail}});
  j["criteria"] = cr;
  j["compare_key"] = r.compare_key;
  j["compare_title"] = r.compare_title;
  j["stop_reasons"] = r.stop_reasons;
  j["plot"] = {{"t_s", vec(r.plot.t_s)}, {"ref_fin_deg", vec(r.plot.ref_fin_deg)}, {"fin_deg", vec(r.plot.fin_deg)},
               {"err_fin_deg", vec(r.plot.err_fin_deg)}, {"u_c_V", vec(r.plot.u_c_V)}, {"V", vec(r.plot.V)}};
  return j;
}

ScoredRun scored_run_from_json(const json& j) {
  try {
    ScoredRun r;
    r.run_id = j.at("run_id").get<std::string>();
    r.suite = j.value("suite", "");
    r.scenario = j.value("scenario", "");
    r.controller = j.value("controller", "");
    r.run_dir = j.value("run_dir", "");
    r.outcome = j.value("outcome", "");
    r.outcome_reason = j.value("outcome_reason", "");
    r.actuator = j.value("actuator", "");
    r.truth = j.value("truth", false);
    r.state_source = enum_from(j.value("state_source", "measured"), {StateSource::truth, StateSource::measured}, "state_source");
    r.state_note = j.value("state_note", "");
    r.velocity_source = j.value("velocity_source", "");
    r.settle_time_s = rd(j, "settle_time_s");
    r.duration_s = rd(j, "duration_s");
    r.wall_s = rd(j, "wall_s");
    r.gear_ratio = rd(j, "gear_ratio");
    r.rows = j.value("rows", std::size_t{0});
    r.expect = enum_from(j.at("expect").get<std::string>(), {Expect::pass, Expect::fail, Expect::outside_certificate}, "expect");
    r.verdict = enum_from(j.at("verdict").get<std::string>(),
                          {Verdict::pass, Verdict::fail, Verdict::error, Verdict::outside_certificate}, "verdict");
    r.criteria_passed = j.value("criteria_passed", false);
    r.met_expect = j.at("met_expect").get<bool>();
    r.bad_records = j.value("bad_records", false);
    r.reasons = j.value("reasons", std::vector<std::string>{});
    r.notes = j.value("notes", std::vector<std::string>{});
    const json& c = j.at("certificate");
    r.certificate.kind = enum_from(c.at("kind").get<std::string>(),
                                   {CertificateKind::lyapunov_ball, CertificateKind::output_ball, CertificateKind::none}, "certificate kind");
    r.certificate.V_bound = rd(c, "V_bound");
    r.certificate.R = rd(c, "R");
    r.certificate.V_bound_source = c.value("V_bound_source", "");
    if (c.contains("P"))
      for (std::size_t a = 0; a < 2; ++a)
        for (std::size_t b = 0; b < 2; ++b) {
          const json& v = c["P"][a][b];
          r.certificate.P[a][b] = v.is_null() ? kNaN : v.get<double>();
        }
    r.certificate.theta_m_bound_deg = rd(c, "theta_m_bound_deg");
    r.certificate.theta_L_bound_deg = rd(c, "theta_L_bound_deg");
    r.certificate.theta_bound_source = c.value("theta_bound_source", "");
    const json& s = j.at("stability");
    r.stability.applicable = s.value("applicable", false);
    r.stability.margin = rd(s, "margin");
    r.stability.sup_ratio = rd(s, "sup_ratio");
    r.stability.entry_time_s = rd(s, "entry_time_s");
    r.stability.first_entry_time_s = rd(s, "first_entry_time_s");
    r.stability.stays_after_settle = s.value("stays_after_settle", false);
    r.stability.ball_ratio_max = rd(s, "ball_ratio_max");
    r.stability.V_max_after_settle = rd(s, "V_max_after_settle");
    r.stability.samples = s.value("samples", std::size_t{0});
    r.stability.samples_after_settle = s.value("samples_after_settle", std::size_t{0});
    const json& a = j.at("assumption");
    r.assumption.status = enum_from(a.at("status").get<std::string>(),
                                    {AssumptionStatus::held, AssumptionStatus::violated, AssumptionStatus::unavailable,
                                     AssumptionStatus::not_applicable}, "assumption status");
    r.assumption.max_ratio = rd(a, "max_ratio");
    r.assumption.violation_fraction = rd(a, "violation_fraction");
    r.assumption.first_violation_t_s = rd(a, "first_violation_t_s");
    r.assumption.samples = a.value("samples", std::size_t{0});
    r.assumption.detail = a.value("detail", "");
    r.assumption.method = a.value("method", "");
    if (a.contains("telemetry_rho") && a["telemetry_rho"].is_object()) {
      const json& tr = a["telemetry_rho"];
      r.assumption.telemetry_max_ratio = rd(tr, "max_ratio");
      r.assumption.telemetry_exceed = tr.value("exceed", std::size_t{0});
      r.assumption.telemetry_samples = tr.value("samples", std::size_t{0});
    }
    const json& m = j.at("metrics");
    Metrics& M = r.metrics;
    M.rms_fin_error_deg = rd(m, "rms_fin_error_deg");
    M.peak_fin_error_deg = rd(m, "peak_fin_error_deg");
    M.rms_motor_error_deg = rd(m, "rms_motor_error_deg");
    M.peak_motor_error_deg = rd(m, "peak_motor_error_deg");
    M.u_rms_V = rd(m, "u_rms_V");
    M.u_peak_V = rd(m, "u_peak_V");
    M.saturation_fraction = rd(m, "saturation_fraction");
    M.saturation_source = m.value("saturation_source", "");
    M.deadline_misses = rd(m, "deadline_misses");
    M.lateness_p99_us = rd(m, "lateness_p99_us");
    M.lateness_max_us = rd(m, "lateness_max_us");
    M.can_errors = rd(m, "can_errors");
    M.e2e_errors = rd(m, "e2e_errors");
    M.watchdog_trips = rd(m, "watchdog_trips");
    M.bus_load_percent = rd(m, "bus_load_percent");
    M.bus_load_percent_max = rd(m, "bus_load_percent_max");
    M.observer_rms_error_deg = rd(m, "observer_rms_error_deg");
    M.observer_peak_error_deg = rd(m, "observer_peak_error_deg");
    M.observer_rms_speed_error_radps = rd(m, "observer_rms_speed_error_radps");
    M.compute_ns_max = rd(m, "compute_ns_max");
    for (const auto& x : j.value("criteria", json::array())) {
      CriterionResult cr;
      cr.name = x.at("name").get<std::string>();
      cr.metric = x.value("metric", "");
      cr.unit = x.value("unit", "");
      cr.is_min = x.value("is_min", false);
      cr.limit = rd(x, "limit");
      cr.value = rd(x, "value");
      cr.applicable = x.value("applicable", true);
      cr.implicit = x.value("implicit", false);
      cr.passed = x.at("passed").get<bool>();
      cr.margin = rd(x, "margin");
      cr.margin_normalized = rd(x, "margin_normalized");
      cr.detail = x.value("detail", "");
      r.criteria.push_back(std::move(cr));
    }
    r.compare_key = j.value("compare_key", "");
    r.compare_title = j.value("compare_title", "");
    r.stop_reasons = j.value("stop_reasons", json::array());
    if (j.contains("plot")) {
      const json& p = j["plot"];
      r.plot.t_s = rdvec(p, "t_s");
      r.plot.ref_fin_deg = rdvec(p, "ref_fin_deg");
      r.plot.fin_deg = rdvec(p, "fin_deg");
      r.plot.err_fin_deg = rdvec(p, "err_fin_deg");
      r.plot.u_c_V = rdvec(p, "u_c_V");
      r.plot.V = rdvec(p, "V");
    }
    return r;
  } catch (const json::exception& e) {
    throw RecordError(std::string("report.json: malformed run entry: ") + e.what());
  }
}

}  // namespace finhil::reports
