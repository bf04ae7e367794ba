#pragma once
// Helpers of finhil::reports' unit tests: synthetic run directories (analytic trajectories whose entry time and
// margin are known in closed form), the reference plant card, lookups in a scored run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <unistd.h>

#include "finhil/controller/bounding.hpp"
#include "finhil/plant/plant_card.hpp"
#include "finhil/reports/atomic_file.hpp"
#include "finhil/reports/diff.hpp"
#include "finhil/reports/records.hpp"
#include "finhil/reports/report.hpp"
#include "finhil/reports/score.hpp"

using namespace finhil::reports;
namespace fs = std::filesystem;
using nlohmann::json;

namespace finhil_reports_test {


constexpr double kPi = std::numbers::pi;
constexpr double kGear = 0.01;  // K1 K2

inline fs::path test_root() { return fs::temp_directory_path() / ("finhil_reports_test_" + std::to_string(::getpid())); }

// Removes this process's scratch directory when the tests end.
struct Cleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(test_root(), ec);
  }
};
inline const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);

inline fs::path tmpdir(const std::string& name) {
  const fs::path d = test_root() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline void write(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream o(p, std::ios::binary);
  o << s;
}

inline std::string g17(double v) {
  if (std::isnan(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

inline const char* kCols[] = {"t_s", "theta_d_m_rad", "omega_d_m_radps", "alpha_d_m_radps2", "u_c_V", "y_theta_m_rad",
                       "y_omega_m_radps", "xhat1_rad", "xhat2_radps", "mu_au", "p_V", "rho_V", "compute_ns", "theta_m_rad",
                       "omega_m_radps", "i_a_A", "theta_L_rad", "omega_L_radps", "T_L_Nm", "u_V", "u_c_applied_V",
                       "U_mps", "e_true_V", "saturated", "at_end_stop", "safe_state", "flags"};
constexpr std::size_t kNCols = sizeof(kCols) / sizeof(kCols[0]);

struct Row {
  double v[kNCols];
  Row() {
    for (double& x : v) x = std::nan("");
  }
  double& operator[](const std::string& n) {
    for (std::size_t i = 0; i < kNCols; ++i)
      if (n == kCols[i]) return v[i];
    throw std::runtime_error("no column " + n);
  }
};

// P with a known direction d (dᵀPd = 1) so that x~ = s(t) d gives x~ᵀ P x~ = s². The certificate is
// E = {x~ᵀ M x~ <= c} with M = P, c = 0.04, so V/c = s²/0.04 and E is reached when s <= 0.2.
inline const double P[2][2] = {{4.0, 0.2}, {0.2, 0.02}};

// The contract's certificate block (design.json), every assumption stated.
inline json ellipsoid(double c = 0.04, double scale = 1.0) {
  return {{"kind", "sampled_ellipsoid"},
          {"method", "zoh_sampled_invariant_ellipsoid"},
          {"origin", "derived"},
          {"state", {"theta_m_err_rad", "omega_m_err_radps"}},
          {"M", {{scale * P[0][0], scale * P[0][1]}, {scale * P[1][0], scale * P[1][1]}}},
          {"c", c},
          {"intersample_peak_fin_deg", 0.05},
          {"entry_time_s", nullptr},
          {"inductance", {{"exists", true}, {"bound_fin_deg", 0.3}, {"bound_motor_deg", 30.0}, {"note", "informative"}}},
          {"assumptions",
           {{"T_s", 1e-3}, {"rho_max", 3.0}, {"delta", 0.1}, {"delta_feedforward", 0.0}, {"delta_rho", 0.01},
            {"quantisation", {{"theta_m_rad", 1e-4}, {"omega_m_radps", 1e-3}}},
            {"noise_bound", {{"theta_m_rad", 0.0}, {"omega_m_radps", 0.0}}},
            {"u_c_max_V", 10.0}, {"saturation_free", true},
            {"box", {{"d1_min", 0.03}, {"d1_max", 0.12}, {"U_min", 5.0}, {"U_max", 20.0}}},
            {"no_can_loss", true}, {"no_stale_samples", true}}},
          {"note", "unit-test certificate"}};
}

struct Synth {
  json run = {{"run_id", "r1"}, {"suite", "unit"}, {"scenario", "decay"}, {"outcome", "completed"}, {"reason", ""},
              {"wall_s", 1.5}, {"actuator", "emulator"}, {"truth", true}};
  json plan = {{"run_id", "r1"}, {"suite", "unit"}, {"scenario", "decay"}, {"duration_s", 2.0}, {"settle_time_s", 1.0},
               {"control_period_s", 1e-3}, {"controller", {{"name", "robust_full_state"}}}, {"expect", "pass"},
               {"reference", {{"kind", "REF_SINE"}, {"amplitude_rad", 1.0}}}, {"criteria", json::object()}};
  json design = {{"controller", "robust_full_state"},
                 {"plant", {{"I_eq", 0.5}, {"a1", -10.0}, {"b1", 100.0}, {"c1", -kGear / 0.5}}},
                 {"uses_tachometer", true},
                 {"certificate", ellipsoid()}};
  json status = {{"nodes",
                  {{{"node_name", "plant"}, {"deadline_misses", 0}, {"lateness_p99_us", 12.0}, {"lateness_max_us", 40.0},
                    {"can_errors", 0}, {"e2e_errors", 0}, {"watchdog_trips", 0}},
                   {{"node_name", "controller"}, {"deadline_misses", 2}, {"lateness_p99_us", 20.0},
                    {"lateness_max_us", 30.0}, {"can_errors", 0}, {"e2e_errors", 0}, {"watchdog_trips", 0}}}},
                 {"bus", {{"load_percent", 31.5}, {"load_percent_max", 40.0}}},
                 {"stop_reasons", json::array()}};
  std::vector<Row> rows;

  void write_to(const fs::path& d) const {
    write(d / "run.json", run.dump(1));
    write(d / "plan.json", plan.dump(1));
    write(d / "design.json", design.dump(1));
    write(d / "status.json", status.dump(1));
    std::ostringstream o;
    for (std::size_t i = 0; i < kNCols; ++i) o << (i ? "," : "") << kCols[i];
    o << "\n";
    for (const auto& r : rows) {
      for (std::size_t i = 0; i < kNCols; ++i) o << (i ? "," : "") << g17(r.v[i]);
      o << "\n";
    }
    write(d / "timeseries.csv", o.str());
  }
};

// d = (d1, d2) with dᵀPd = 1.
inline void unit_direction(double& d1, double& d2) {
  const double a = 1.0, b = 3.0;  // direction (1, 3)
  const double q = P[0][0] * a * a + 2 * P[0][1] * a * b + P[1][1] * b * b;
  d1 = a / std::sqrt(q);
  d2 = b / std::sqrt(q);
}

// s(t) = s0 e^{-t/tau} + c, x~ = s d, plus an optional bump of height h on [tb, tb + 0.01).
inline Synth decay_run(double s0, double tau, double c, double tb = -1, double h = 0, std::size_t n = 2001, double dt = 1e-3) {
  Synth S;
  double d1, d2;
  unit_direction(d1, d2);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    double s = s0 * std::exp(-t / tau) + c;
    if (tb >= 0 && t >= tb && t < tb + 0.01) s += h;
    Row r;
    const double thd = std::sin(2 * kPi * t), omd = 2 * kPi * std::cos(2 * kPi * t);
    r["t_s"] = t;
    r["theta_d_m_rad"] = thd;
    r["omega_d_m_radps"] = omd;
    r["alpha_d_m_radps2"] = 0;
    r["u_c_V"] = 3.0 * std::sin(5 * t);
    r["theta_m_rad"] = thd + s * d1;
    r["omega_m_radps"] = omd + s * d2;
    r["theta_L_rad"] = kGear * r["theta_m_rad"];
    r["y_theta_m_rad"] = r["theta_m_rad"];
    r["y_omega_m_radps"] = r["omega_m_radps"];
    r["rho_V"] = 2.0;
    r["e_true_V"] = 1.0 * std::cos(t);
    r["saturated"] = 0;
    r["flags"] = 0;
    r["xhat1_rad"] = r["theta_m_rad"] + 0.001;
    r["xhat2_radps"] = r["omega_m_radps"];
    r["compute_ns"] = 1000 + static_cast<double>(k % 7);
    S.rows.push_back(r);
  }
  return S;
}

inline double first_sample_at_or_after(double t, double dt) { return std::ceil(t / dt - 1e-9) * dt; }


inline std::string card_text() {
  std::ifstream in(FINHIL_TEST_PLANT_CARD);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
// A run on the reference card whose true load uses d1_true (box: 0.0378..0.1134); the telemetry rho column is
// the controller's rho scaled by tel_scale (as if evaluated at a state far from the true one).
inline Synth card_run(double d1_true, double tel_scale, const char* lumping = "feedforward", double tb = -1, double h = 0) {
  Synth S = decay_run(0.5, 0.1, 0.05, tb, h);
  const std::string card = card_text();
  finhil::plant::PlantParams pp = finhil::plant::parse_plant_card(card, FINHIL_TEST_PLANT_CARD);
  const auto lump = std::string(lumping) == "paper" ? finhil::controller::Lumping::kPaper : finhil::controller::Lumping::kFeedforward;
  const finhil::controller::BoundingFunction bf(pp, lump, 1.2, 0.001);
  S.plan["plant_card_yaml"] = card;
  S.plan["plant_overrides"] = json::array({{{"key", "load.d1"}, {"value", std::to_string(d1_true)}}});
  S.design["rho"] = {{"lumping", lumping}, {"margin", 1.2}, {"extra", 0.001}};
  const double q = 0.5 * pp.load.rho_f * pp.load.A_R, U = pp.load.U, g = pp.gear();
  for (auto& row : S.rows) {
    const double thL = g * row["theta_m_rad"];
    const double TL = (d1_true * thL + pp.load.d[1] * thL * thL * thL) * q * U * U;
    row["T_L_Nm"] = TL;
    row["e_true_V"] = std::fabs(pp.c1() / pp.b1() * TL);
    const finhil::controller::RefSample ref{row["theta_d_m_rad"], row["omega_d_m_radps"], row["alpha_d_m_radps2"]};
    row["rho_V"] = tel_scale * bf(row["theta_m_rad"], row["omega_m_radps"], ref);
  }
  return S;
}

inline const AssumptionCheck* find_check(const ScoredRun& r, const std::string& name) {
  for (const auto& a : r.assumptions)
    if (a.name == name) return &a;
  return nullptr;
}
inline const CriterionResult* find_criterion(const ScoredRun& r, const std::string& name) {
  for (const auto& c : r.criteria)
    if (c.name == name) return &c;
  return nullptr;
}

inline std::vector<std::string> figure_titles(const std::string& html) {
  std::vector<std::string> out;
  const std::string key = "<figure class=\"plot\" data-title=\"";
  for (std::size_t p = html.find(key); p != std::string::npos; p = html.find(key, p + 1)) {
    const std::size_t b = p + key.size();
    out.push_back(html.substr(b, html.find('"', b) - b));
  }
  return out;
}

/// One scored run from a synthetic record tree (run_id and plan hash as the bench names them).
inline SuiteReport one_run_report(const std::string& tag, const std::string& run_id, Synth S) {
  S.run["run_id"] = run_id;
  S.plan["run_id"] = run_id;
  const fs::path root = tmpdir("diff_" + tag);
  S.write_to(root / run_id);
  return report_from_run_dirs({root});
}

}  // namespace finhil_reports_test
