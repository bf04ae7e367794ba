// Unit tests of finhil::reports on synthetic run directories generated here (analytic trajectories whose
// entry time and margin are known in closed form).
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

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kGear = 0.01;  // K1 K2

fs::path test_root() { return fs::temp_directory_path() / ("finhil_reports_test_" + std::to_string(::getpid())); }

// Removes this process's scratch directory when the tests end.
struct Cleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(test_root(), ec);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);

fs::path tmpdir(const std::string& name) {
  const fs::path d = test_root() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream o(p, std::ios::binary);
  o << s;
}

std::string g17(double v) {
  if (std::isnan(v)) return "";
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

const char* kCols[] = {"t_s", "theta_d_m_rad", "omega_d_m_radps", "alpha_d_m_radps2", "u_c_V", "y_theta_m_rad",
                       "y_omega_m_radps", "xhat1_rad", "xhat2_radps", "mu", "p", "rho", "compute_ns", "theta_m_rad",
                       "omega_m_radps", "i_a_A", "theta_L_rad", "omega_L_radps", "T_L_Nm", "u_V", "u_c_applied_V",
                       "U_mps", "e_true", "saturated", "at_end_stop", "safe_state", "flags"};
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
const double P[2][2] = {{4.0, 0.2}, {0.2, 0.02}};

// The contract's certificate block (design.json), every assumption stated.
json ellipsoid(double c = 0.04, double scale = 1.0) {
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
void unit_direction(double& d1, double& d2) {
  const double a = 1.0, b = 3.0;  // direction (1, 3)
  const double q = P[0][0] * a * a + 2 * P[0][1] * a * b + P[1][1] * b * b;
  d1 = a / std::sqrt(q);
  d2 = b / std::sqrt(q);
}

// s(t) = s0 e^{-t/tau} + c, x~ = s d, plus an optional bump of height h on [tb, tb + 0.01).
Synth decay_run(double s0, double tau, double c, double tb = -1, double h = 0, std::size_t n = 2001, double dt = 1e-3) {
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
    r["rho"] = 2.0;
    r["e_true"] = 1.0 * std::cos(t);
    r["saturated"] = 0;
    r["flags"] = 0;
    r["xhat1_rad"] = r["theta_m_rad"] + 0.001;
    r["xhat2_radps"] = r["omega_m_radps"];
    r["compute_ns"] = 1000 + static_cast<double>(k % 7);
    S.rows.push_back(r);
  }
  return S;
}

double first_sample_at_or_after(double t, double dt) { return std::ceil(t / dt - 1e-9) * dt; }

}  // namespace

TEST(Formats, ParsesListAndRejectsUnknown) {
  const Formats f = Formats::parse("junit,md");
  EXPECT_TRUE(f.junit);
  EXPECT_TRUE(f.md);
  EXPECT_FALSE(f.json);
  EXPECT_FALSE(f.html);
  EXPECT_THROW(Formats::parse("junit,pdf"), std::invalid_argument);
}

TEST(Csv, EmptyCellIsNaNAndErrorsNameFileLineColumn) {
  const Table t = parse_csv("t_s,a,b\n0,1,\n1,,2.5\n", "x.csv");
  ASSERT_EQ(t.rows, 2u);
  EXPECT_TRUE(std::isnan((*t.find("b"))[0]));
  EXPECT_TRUE(std::isnan((*t.find("a"))[1]));
  EXPECT_DOUBLE_EQ((*t.find("b"))[1], 2.5);
  EXPECT_TRUE(t.available("a"));
  EXPECT_EQ(t.find("zzz"), nullptr);
  try {
    parse_csv("t_s,a,b\n0,1,2\n1,abc,2\n", "x.csv");
    FAIL() << "no throw";
  } catch (const RecordError& e) {
    EXPECT_STREQ(e.what(), "x.csv:3:3: column 'a': cannot parse 'abc' as a number");
  }
  try {
    parse_csv("t_s,a\n0,1,2\n", "y.csv");
    FAIL() << "no throw";
  } catch (const RecordError& e) {
    EXPECT_NE(std::string(e.what()).find("y.csv:2:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_csv("t_s,t_s\n", "z.csv"), RecordError);
  // %.17g round trip is exact.
  const double v = 0.1 + 0.2;
  const Table r = parse_csv("t_s\n" + g17(v) + "\n", "r.csv");
  EXPECT_EQ((*r.find("t_s"))[0], v);
}

TEST(Json, SyntaxErrorNamesLineAndColumn) {
  try {
    parse_json("{\n  \"a\": 1,\n  \"b\": ]\n}", "p.json");
    FAIL();
  } catch (const RecordError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("p.json:3:8:", 0), 0u) << e.what();
  }
}

TEST(Score, AnalyticEntryTimeAndMargin) {
  // s(t) = 0.5 e^{-t/0.1} + 0.05; V = s²; V_bound = 0.04 → √V_bound = 0.2; entry at t* = −0.1 ln(0.15/0.5).
  const double s0 = 0.5, tau = 0.1, c = 0.05;
  Synth S = decay_run(s0, tau, c);
  S.plan["criteria"] = {{"rms_fin_error_deg_max", 10.0}, {"deadline_misses_max", 5}};
  const fs::path d = tmpdir("analytic");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  ASSERT_EQ(r.verdict, Verdict::pass) << (r.reasons.empty() ? "" : r.reasons.front());
  EXPECT_TRUE(r.met_expect);
  EXPECT_EQ(r.state_source, StateSource::truth);
  const double t_star = -tau * std::log((0.2 - c) / s0);
  EXPECT_NEAR(r.stability.entry_time_s, first_sample_at_or_after(t_star, 1e-3), 1e-12);
  EXPECT_NEAR(r.stability.first_entry_time_s, first_sample_at_or_after(t_star, 1e-3), 1e-12);
  // sup over t ≥ 1 s is at t = 1 s (monotone decay).
  const double s1 = s0 * std::exp(-1.0 / tau) + c;
  EXPECT_NEAR(r.stability.margin, 1.0 - s1 / 0.2, 1e-9);
  EXPECT_TRUE(r.stability.stays_after_settle);
  // Implicit margin_min criterion added and passed.
  bool has_margin = false;
  for (const auto& cr : r.criteria)
    if (cr.name == "margin_min") {
      has_margin = true;
      EXPECT_TRUE(cr.implicit);
      EXPECT_TRUE(cr.passed);
    }
  EXPECT_TRUE(has_margin);
  // Certified bound translated to degrees: sqrt(c (M^-1)_11), fin = gear × motor.
  const double det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
  EXPECT_NEAR(r.certificate.bound_motor_deg, std::sqrt(0.04 * P[1][1] / det) * 180 / kPi, 1e-9);
  EXPECT_NEAR(r.certificate.bound_fin_deg, kGear * r.certificate.bound_motor_deg, 1e-12);
  EXPECT_EQ(r.certificate.bound_source, "computed sqrt(c (M^-1)_11)");
  EXPECT_NEAR(r.gear_ratio, kGear, 1e-15);
  EXPECT_EQ(r.certificate_result, "contained");
  EXPECT_NEAR(r.stability.V_over_c_max, s1 * s1 / 0.04, 1e-9);
  // Status metrics summed / maxed over nodes.
  EXPECT_EQ(r.metrics.deadline_misses, 2);
  EXPECT_EQ(r.metrics.e2e_errors, 0);
  EXPECT_EQ(r.metrics.lateness_max_us, 40);
  EXPECT_EQ(r.metrics.bus_load_percent, 31.5);
  EXPECT_EQ(r.metrics.saturation_fraction, 0.0);
  EXPECT_NEAR(r.metrics.observer_rms_error_deg, 0.001 * 180 / kPi, 1e-9);
  EXPECT_EQ(r.assumption.status, AssumptionStatus::held);
  EXPECT_NEAR(r.assumption.max_ratio, 0.5, 1e-12);
  // Every certificate assumption is checked and held (deadline misses are not stale samples), except the box
  // check: these records carry no plant card, so the bounding function cannot be evaluated (unavailable).
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::unavailable);
  std::vector<std::string> names;
  for (const auto& a : r.assumptions) {
    names.push_back(a.name);
    if (a.name == "uncertainty_in_box") {
      EXPECT_FALSE(a.held.has_value()) << a.detail;
    } else {
      EXPECT_EQ(a.held, std::optional<bool>(true)) << a.name << ": " << a.detail;
    }
  }
  EXPECT_EQ(names, (std::vector<std::string>{"sample_period", "uncertainty_in_box", "e_within_rho", "noise_theta_m",
                                             "noise_omega_m", "no_can_loss", "no_stale_samples", "saturation_free"}));
}

TEST(Score, ExcursionAfterSettleFailsWithNegativeMarginAndLateEntry) {
  Synth S = decay_run(0.5, 0.1, 0.05, /*tb=*/1.5, /*h=*/0.3);
  const fs::path d = tmpdir("spike");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_FALSE(r.met_expect);
  EXPECT_FALSE(r.stability.stays_after_settle);
  // The bump lasts [1.5, 1.51): the last outside sample is 1.509, entry at 1.510.
  EXPECT_NEAR(r.stability.entry_time_s, 1.51, 1e-9);
  const double s_b = 0.5 * std::exp(-1.5 / 0.1) + 0.05 + 0.3;
  EXPECT_NEAR(r.stability.margin, 1.0 - s_b / 0.2, 1e-9);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons.front().find("margin_min"), std::string::npos);
  // No assumption violated, the error left E: a FAIL whose reason gives the time and V/c of the exit.
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::unavailable);
  EXPECT_EQ(r.certificate_result, "left_set");
  EXPECT_NEAR(r.stability.first_exit_t_s, 1.5, 1e-9);
  EXPECT_NEAR(r.stability.first_exit_V_over_c, s_b * s_b / 0.04, 1e-9);
  EXPECT_NE(r.reasons.front().find("left the certified set E after T_settle: first at t = 1.5 s with V/c = 3.06"), std::string::npos)
      << r.reasons.front();
  // The same run with expect: fail meets its expect.
  S.plan["expect"] = "fail";
  S.write_to(d);
  EXPECT_TRUE(score_run(d).met_expect);
}

TEST(Score, EndsOutsideHasNoEntryTime) {
  Synth S = decay_run(0.5, 0.1, 0.05, /*tb=*/1.995, /*h=*/0.5);
  const fs::path d = tmpdir("ends_out");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_TRUE(std::isnan(r.stability.entry_time_s));
  EXPECT_FALSE(std::isnan(r.stability.first_entry_time_s));
}

TEST(Score, NoTruthScoresFromMeasuredDataWithDerivative) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.run["actuator"] = "external";
  S.run["truth"] = false;
  // Measured angle a linear ramp around the reference 0: the central difference gives the slope exactly.
  const double slope = 0.02;
  for (std::size_t k = 0; k < S.rows.size(); ++k) {
    Row& r = S.rows[k];
    const double t = r["t_s"];
    r["theta_d_m_rad"] = 0;
    r["omega_d_m_radps"] = 0;
    r["y_theta_m_rad"] = 0.01 + slope * t;
    r["y_omega_m_radps"] = std::nan("");
    for (const char* c : {"theta_m_rad", "omega_m_radps", "theta_L_rad", "e_true", "saturated", "xhat1_rad"}) r[c] = std::nan("");
  }
  S.plan["criteria"] = {{"observer_rms_error_deg_max", 1.0}};
  S.design["uses_tachometer"] = false;  // no tachometer readings: a design that needs none
  const fs::path d = tmpdir("measured");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.state_source, StateSource::measured);
  EXPECT_EQ(r.state_note, "measured, not true state");
  EXPECT_EQ(r.assumption.status, AssumptionStatus::unavailable);
  EXPECT_NE(r.velocity_source.find("central difference"), std::string::npos);
  // x~ at t = 2: (0.01 + 0.04, slope)
  const double x1 = 0.01 + slope * 2.0, x2 = slope;
  const double V = P[0][0] * x1 * x1 + 2 * P[0][1] * x1 * x2 + P[1][1] * x2 * x2;
  EXPECT_NEAR(r.stability.margin, 1.0 - std::sqrt(V / 0.04), 1e-9);
  // An unavailable metric never passes: the observer criterion fails, verdict FAIL (not OUTSIDE_CERTIFICATE).
  EXPECT_EQ(r.verdict, Verdict::fail);
  bool found = false;
  for (const auto& c : r.criteria)
    if (c.name == "observer_rms_error_deg_max") {
      found = true;
      EXPECT_FALSE(c.passed);
    }
  EXPECT_TRUE(found);
  // JUnit and Markdown say so.
  const SuiteReport rep = build_report({r});
  EXPECT_NE(render_junit(rep).find("measured, not true state"), std::string::npos);
  EXPECT_NE(render_markdown(rep).find("measured, not true state"), std::string::npos);
  EXPECT_NE(render_html(rep).find("measured, not true state"), std::string::npos);
}

TEST(Score, ErrorRuns) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.run["outcome"] = "error";
  S.run["reason"] = "controller node died";
  fs::path d = tmpdir("err_outcome");
  S.write_to(d);
  ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_FALSE(r.met_expect);
  EXPECT_FALSE(r.bad_records);
  EXPECT_NE(r.reasons.front().find("controller node died"), std::string::npos);
  // Missing time series.
  S.run["outcome"] = "completed";
  d = tmpdir("err_missing");
  S.write_to(d);
  fs::remove(d / "timeseries.csv");
  r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_NE(r.reasons.front().find("missing record timeseries.csv"), std::string::npos);
  // Malformed CSV → ERROR with file:line:col, flagged as bad records.
  d = tmpdir("err_csv");
  S.write_to(d);
  {
    std::ofstream o(d / "timeseries.csv", std::ios::app);
    o << "2.001,0,0,0,1,0,0,0,0,0,0,2,1,0,zz,0,0,0,0,0,0,0,0,0,0,0,0\n";
  }
  r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_TRUE(r.bad_records);
  EXPECT_NE(r.reasons.front().find("timeseries.csv:2003:"), std::string::npos) << r.reasons.front();
  EXPECT_NE(r.reasons.front().find("omega_m_radps"), std::string::npos);
  const SuiteReport rep = build_report({r});
  EXPECT_EQ(exit_code(rep), 2);
  const std::string junit = render_junit(rep);
  EXPECT_NE(junit.find("<error"), std::string::npos);
  EXPECT_EQ(junit.find("<failure"), std::string::npos);
}

TEST(Score, CriteriaFailureGivesPerCriterionMargin) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  // Saturated rows and E2E errors, in a design whose certificate does not assume their absence: not checked.
  for (std::size_t k = 0; k < S.rows.size(); ++k) S.rows[k]["saturated"] = (k % 10 == 0) ? 1 : 0;
  S.status["nodes"][0]["e2e_errors"] = 1;
  S.status["nodes"][1]["e2e_errors"] = 2;
  S.design["certificate"]["assumptions"]["saturation_free"] = false;
  S.design["certificate"]["assumptions"]["no_can_loss"] = false;
  S.plan["criteria"] = {{"rms_fin_error_deg_max", 1e-6}, {"saturation_fraction_max", 0.2}, {"e2e_errors_max", 0}};
  const fs::path d = tmpdir("criteria");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::unavailable);  // none violated (no plant card: box n/a)
  for (const auto& a : r.assumptions) EXPECT_TRUE(a.name != "saturation_free" && a.name != "no_can_loss") << a.name;
  // rms fin error after settle: gear · s(t) · d1 in degrees.
  double d1, d2;
  unit_direction(d1, d2);
  double acc = 0;
  std::size_t n = 0;
  for (std::size_t k = 1000; k <= 2000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    const double e = kGear * (0.5 * std::exp(-t / 0.1) + 0.05) * d1 * 180 / kPi;
    acc += e * e;
    ++n;
  }
  const double rms = std::sqrt(acc / static_cast<double>(n));
  for (const auto& c : r.criteria) {
    if (c.name == "rms_fin_error_deg_max") {
      EXPECT_FALSE(c.passed);
      EXPECT_NEAR(c.value, rms, 1e-9);
      EXPECT_NEAR(c.margin, 1e-6 - rms, 1e-9);
    } else if (c.name == "saturation_fraction_max") {
      EXPECT_TRUE(c.passed);
      EXPECT_NEAR(c.margin, 0.2 - 201.0 / 2001.0, 1e-12);
    } else if (c.name == "e2e_errors_max") {
      EXPECT_FALSE(c.passed);
      EXPECT_EQ(c.margin, -3);
    }
  }
  // Unknown criterion → ERROR, naming it.
  S.plan["criteria"] = {{"rms_fin_eror_deg_max", 1.0}};
  S.write_to(d);
  const ScoredRun u = score_run(d);
  EXPECT_EQ(u.verdict, Verdict::error);
  EXPECT_TRUE(u.bad_records);
  EXPECT_NE(u.reasons.front().find("rms_fin_eror_deg_max"), std::string::npos);
}

TEST(Score, OutsideCertificateIsNotAControllerFailure) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  for (auto& row : S.rows)
    if (row["t_s"] > 0.5 && row["t_s"] < 0.6) row["e_true"] = 3.0;  // ρ = 2
  S.plan["expect"] = "outside_certificate";
  const fs::path d = tmpdir("outside");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::outside_certificate);
  EXPECT_TRUE(r.met_expect);
  EXPECT_EQ(r.assumption.status, AssumptionStatus::violated);
  EXPECT_NEAR(r.assumption.max_ratio, 1.5, 1e-12);
  EXPECT_NEAR(r.assumption.first_violation_t_s, 0.501, 1e-9);
  EXPECT_NE(r.reasons.front().find("outside certificate"), std::string::npos);
  // No plant card: the box check is unavailable, |e| <= telemetry rho is the violated assumption.
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::violated);
  EXPECT_EQ(r.certificate_result, "outside_assumptions");
  for (const auto& a : r.assumptions) {
    if (a.name == "uncertainty_in_box") {
      EXPECT_FALSE(a.held.has_value()) << a.detail;
    }
    if (a.name == "e_within_rho") {
      EXPECT_EQ(a.held, std::optional<bool>(false));
      EXPECT_NEAR(a.value, 3.0 / (2.0 + 0.01), 1e-12);  // |e| / (rho + delta_rho)
      EXPECT_EQ(a.limit, 1.0);
    }
  }
  EXPECT_NE(r.reasons.front().find("e_within_rho"), std::string::npos) << r.reasons.front();
}

TEST(Score, PidWithoutCertificateScoredByCriteriaOnly) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  for (auto& row : S.rows) row["rho"] = std::nan("");
  S.plan["criteria"] = {{"margin_min", 0.0}, {"peak_fin_error_deg_max", 1.0}};
  const fs::path d = tmpdir("pid");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::pass);
  EXPECT_FALSE(r.stability.applicable);
  EXPECT_TRUE(std::isnan(r.stability.margin));
  EXPECT_EQ(r.assumption.status, AssumptionStatus::not_applicable);
  for (const auto& c : r.criteria)
    if (c.name == "margin_min") {
      EXPECT_FALSE(c.applicable);
    }
}

TEST(Score, RetiredCertificateKindsAreRejected) {
  for (const char* kind : {"lyapunov_ball", "output_ball"}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.design["certificate"] = {{"kind", kind}, {"V_bound", 0.04}, {"R", 0.1}};
    const fs::path d = tmpdir(std::string("retired_") + kind);
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.verdict, Verdict::error);
    EXPECT_TRUE(r.bad_records);
    ASSERT_FALSE(r.reasons.empty());
    const std::string& why = r.reasons.front();
    EXPECT_NE(why.find((d / "design.json").string()), std::string::npos) << why;
    EXPECT_NE(why.find("key 'certificate.kind'"), std::string::npos) << why;
    EXPECT_NE(why.find(std::string("\"") + kind + "\""), std::string::npos) << why;
    EXPECT_NE(why.find("expected sampled_ellipsoid|none"), std::string::npos) << why;
    EXPECT_EQ(exit_code(build_report({r})), 2);
  }
}

TEST(Report, JsonRoundTripAndMerge) {
  Synth A = decay_run(0.5, 0.1, 0.05);
  Synth B = decay_run(0.5, 0.1, 0.05, 1.5, 0.3);
  B.run["run_id"] = "r2";
  B.design["controller"] = "pid";
  B.plan["controller"] = {{"name", "pid"}};
  B.plan["run_id"] = "r2";
  const fs::path root = tmpdir("merge");
  A.write_to(root / "shard0/runs/unit/decay/r1");
  B.write_to(root / "shard1/runs/unit/decay/r2");
  const SuiteReport s0 = report_from_run_dirs({root / "shard0"});
  const SuiteReport s1 = report_from_run_dirs({root / "shard1"});
  ASSERT_EQ(s0.runs.size(), 1u);
  write_reports(s0, root / "shard0", Formats::parse("json"));
  write_reports(s1, root / "shard1", Formats::parse("json,junit"));
  // Round trip is lossless.
  const json j0 = to_json(s0.runs[0]);
  EXPECT_EQ(to_json(scored_run_from_json(j0)).dump(), j0.dump());
  const SuiteReport m = merge_reports({root / "shard0", root / "shard1"});
  ASSERT_EQ(m.runs.size(), 2u);
  EXPECT_EQ(m.summary.pass, 1u);
  EXPECT_EQ(m.summary.fail, 1u);
  EXPECT_EQ(exit_code(m), 1);
  // Same conditions, two controllers → one comparison group.
  ASSERT_EQ(m.comparisons.size(), 1u);
  EXPECT_EQ(m.comparisons[0].runs.size(), 2u);
  EXPECT_NE(render_html(m).find("Controller comparison on the same scenario"), std::string::npos);
  // The same shard twice is harmless; a conflicting duplicate is an error.
  EXPECT_EQ(merge_reports({root / "shard0", root / "shard0"}).runs.size(), 1u);
  json bad = read_json(root / "shard1" / kJsonFile);
  bad["runs"][0]["run_id"] = "r1";
  bad["runs"][0]["met_expect"] = true;
  write_file_atomic(root / "shard2" / kJsonFile, bad.dump());
  EXPECT_THROW(merge_reports({root / "shard0", root / "shard2"}), RecordError);
  EXPECT_THROW(merge_reports({root / "nonexistent"}), RecordError);
}

TEST(Report, JunitHasOneTestcasePerRunAndFailureReason) {
  Synth A = decay_run(0.5, 0.1, 0.05);
  Synth B = decay_run(0.5, 0.1, 0.05, 1.5, 0.3);
  B.run["run_id"] = "r2";
  const fs::path root = tmpdir("junit");
  A.write_to(root / "a");
  B.write_to(root / "b");
  const SuiteReport rep = report_from_run_dirs({root});
  const std::string x = render_junit(rep);
  std::size_t n = 0, pos = 0;
  while ((pos = x.find("<testcase ", pos)) != std::string::npos) {
    ++n;
    ++pos;
  }
  EXPECT_EQ(n, 2u);
  EXPECT_NE(x.find("<failure type=\"FAIL\" message=\"verdict FAIL, expected pass: margin_min"), std::string::npos);
  EXPECT_NE(x.find("tests=\"2\" failures=\"1\" errors=\"0\""), std::string::npos);
}

TEST(AtomicWrite, NoPartialFileOnFailure) {
  const fs::path d = tmpdir("atomic");
  const fs::path f = d / "report.json";
  write_file_atomic(f, std::string("old complete content"));
  EXPECT_THROW(write_file_atomic(f,
                                 [](std::ostream& o) {
                                   o << std::string(1 << 20, 'x');  // a large partial write …
                                   throw std::runtime_error("killed mid-write");  // … then failure
                                 }),
               std::runtime_error);
  // Destination unchanged, no temporary left behind.
  std::ifstream in(f);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(s, "old complete content");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(d)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u);
  // A failing first write leaves no file at all.
  EXPECT_THROW(write_file_atomic(d / "new.xml", [](std::ostream&) { throw std::runtime_error("x"); }), std::runtime_error);
  EXPECT_FALSE(fs::exists(d / "new.xml"));
}

TEST(Report, FindRunDirsRecursively) {
  const fs::path root = tmpdir("find");
  Synth A = decay_run(0.5, 0.1, 0.05, -1, 0, 50);
  A.write_to(root / "suite/s1/r1");
  A.write_to(root / "suite/s2/r9");
  write(root / "suite/s3/notarun/plan.json", "{}");
  const auto dirs = find_run_dirs({root});
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0].filename(), "r1");
  EXPECT_THROW(find_run_dirs({root / "missing"}), RecordError);
}

// ---- entered_certificate (bool criterion) ----
TEST(Score, EnteredCertificateTrueAndFalse) {
  // s -> 0.05, V = s^2 <= 0.04 after ~0.2 s: the error enters the region and stays for t >= T_settle = 1 s.
  for (const bool want : {true, false}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.plan["criteria"] = {{"entered_certificate", want}};
    const fs::path d = tmpdir(want ? "entered_true" : "entered_false");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    const CriterionResult* c = nullptr;
    for (const auto& x : r.criteria)
      if (x.name == "entered_certificate") c = &x;
    ASSERT_NE(c, nullptr);
    EXPECT_DOUBLE_EQ(c->value, 1.0);
    EXPECT_EQ(c->passed, want) << c->detail;
    EXPECT_EQ(r.verdict, want ? Verdict::pass : Verdict::fail);
    EXPECT_NEAR(c->margin, want ? r.stability.margin : -r.stability.margin, 1e-15);
  }
  // Never settles inside (s -> 0.5, V = 0.25 > 0.04): true fails, false passes.
  for (const bool want : {true, false}) {
    Synth S = decay_run(0.5, 0.1, 0.5);
    S.plan["criteria"] = {{"entered_certificate", want}, {"margin_min", nullptr}};  // no implicit margin_min
    const fs::path d = tmpdir(want ? "never_true" : "never_false");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    ASSERT_FALSE(r.criteria.empty());
    EXPECT_EQ(r.verdict, want ? Verdict::fail : Verdict::pass);
  }
  // A number is not a bool: malformed plan.
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.plan["criteria"] = {{"entered_certificate", 1}};
  const fs::path d = tmpdir("entered_bad");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_NE(r.reasons.front().find("criteria.entered_certificate"), std::string::npos);
}

// ---- Assumption 2 at the true state ----
namespace {
std::string card_text() {
  std::ifstream in(FINHIL_TEST_PLANT_CARD);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
// A run on the reference card whose true load uses d1_true (box: 0.0378..0.1134); the telemetry rho column is
// the controller's rho scaled by tel_scale (as if evaluated at a state far from the true one).
Synth card_run(double d1_true, double tel_scale, const char* lumping = "feedforward", double tb = -1, double h = 0) {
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
    row["e_true"] = std::fabs(pp.c1() / pp.b1() * TL);
    const finhil::controller::RefSample ref{row["theta_d_m_rad"], row["omega_d_m_radps"], row["alpha_d_m_radps2"]};
    row["rho"] = tel_scale * bf(row["theta_m_rad"], row["omega_m_radps"], ref);
  }
  return S;
}
}  // namespace

namespace {
const AssumptionCheck* find_check(const ScoredRun& r, const std::string& name) {
  for (const auto& a : r.assumptions)
    if (a.name == name) return &a;
  return nullptr;
}
const CriterionResult* find_criterion(const ScoredRun& r, const std::string& name) {
  for (const auto& c : r.criteria)
    if (c.name == name) return &c;
  return nullptr;
}
}  // namespace

TEST(Score, AssumptionUsesBoundingFunctionAtTrueStateNotTelemetryRho) {
  // True load inside the box, telemetry rho 20x too small: the box check (a) at the true state holds; the
  // controller's own rho did not cover e, which is assumption (b), e_within_rho: OUTSIDE_CERTIFICATE.
  Synth S = card_run(0.0756, 0.05);
  const fs::path d = tmpdir("assume_true_state");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_GT(r.assumption.telemetry_exceed, 0u);
  EXPECT_GT(r.assumption.telemetry_max_ratio, 1.0);
  EXPECT_EQ(r.assumption.status, AssumptionStatus::held) << r.assumption.detail;
  EXPECT_NE(r.assumption.method.find("true state"), std::string::npos);
  EXPECT_LE(r.assumption.max_ratio, 1.0);
  EXPECT_GT(r.assumption.max_ratio, 0.3);  // |e| is a sizeable part of rho (the check is not vacuous)
  ASSERT_NE(find_check(r, "uncertainty_in_box"), nullptr);
  EXPECT_EQ(find_check(r, "uncertainty_in_box")->held, std::optional<bool>(true));
  EXPECT_EQ(find_check(r, "e_within_rho")->held, std::optional<bool>(false));
  EXPECT_NEAR(find_check(r, "e_within_rho")->value, r.assumption.telemetry_max_ratio, 1e-15);
  EXPECT_EQ(r.verdict, Verdict::outside_certificate);
  // Round trip keeps the statistic.
  const ScoredRun back = scored_run_from_json(to_json(r));
  EXPECT_EQ(back.assumption.telemetry_exceed, r.assumption.telemetry_exceed);
  EXPECT_EQ(back.assumption.method, r.assumption.method);
  // The same run with the controller's rho equal to the bounding function: every assumption holds, PASS.
  Synth G = card_run(0.0756, 1.0);
  G.write_to(d);
  const ScoredRun g = score_run(d);
  EXPECT_EQ(g.assumptions_status, AssumptionStatus::held);
  for (const auto& a : g.assumptions) EXPECT_EQ(a.held, std::optional<bool>(true)) << a.name << ": " << a.detail;
  EXPECT_EQ(g.verdict, Verdict::pass);
}

TEST(Score, AssumptionFlagsTrueLoadOutsideTheBox) {
  // d1 = 0.25 > d1_max = 0.1134 (x2.2): |e| exceeds margin 1.2 * max_box|e| + extra; telemetry rho generous.
  Synth S = card_run(0.25, 100.0);
  S.plan["expect"] = "outside_certificate";
  const fs::path d = tmpdir("assume_outside_box");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.assumption.telemetry_exceed, 0u);  // the old method would have missed it
  EXPECT_EQ(r.assumption.status, AssumptionStatus::violated) << r.assumption.detail;
  EXPECT_GT(r.assumption.max_ratio, 1.0);
  EXPECT_EQ(r.verdict, Verdict::outside_certificate);
  EXPECT_TRUE(r.met_expect);
}

TEST(Score, AssumptionPaperLumpingComparesFullE) {
  // Paper lumping: e = (a1 x2^d - x2dot^d + c1 T_L)/b1 from T_L_Nm; inside the box -> held; without T_L_Nm the
  // load part e_true is compared with the load part of the bound (also held); outside the box -> violated.
  {
    Synth S = card_run(0.0756, 1.0, "paper");
    const fs::path d = tmpdir("assume_paper");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.assumption.status, AssumptionStatus::held) << r.assumption.detail;
    EXPECT_NE(r.assumption.method.find("T_L_Nm"), std::string::npos);
  }
  {
    Synth S = card_run(0.0756, 1.0, "paper");
    for (auto& row : S.rows) row["T_L_Nm"] = std::nan("");
    const fs::path d = tmpdir("assume_paper_noTL");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.assumption.status, AssumptionStatus::held) << r.assumption.detail;
    EXPECT_NE(r.assumption.method.find("load part"), std::string::npos);
  }
  {
    Synth S = card_run(0.4, 1.0, "paper");
    for (auto& row : S.rows) row["T_L_Nm"] = std::nan("");
    const fs::path d = tmpdir("assume_paper_out");
    S.write_to(d);
    EXPECT_EQ(score_run(d).assumption.status, AssumptionStatus::violated);
  }
}

// ---- the sampled-ellipsoid certificate ----
TEST(Score, EllipsoidScalingOfMAndCGivesTheSameScore) {
  // E = {x~' M x~ <= c} is the same set for (M, c) and (k M, k c): same margin, entry time, V/c, bound.
  const fs::path d = tmpdir("scale");
  Synth A = decay_run(0.5, 0.1, 0.05);
  A.write_to(d);
  const ScoredRun a = score_run(d);
  Synth B = decay_run(0.5, 0.1, 0.05);
  B.design["certificate"] = ellipsoid(2.5, 2.5 / 0.04);  // c = 2.5: the division by c matters
  B.write_to(d);
  const ScoredRun b = score_run(d);
  EXPECT_NEAR(a.stability.margin, b.stability.margin, 1e-12);
  EXPECT_EQ(a.stability.entry_time_s, b.stability.entry_time_s);
  EXPECT_NEAR(a.stability.V_over_c_max, b.stability.V_over_c_max, 1e-12);
  EXPECT_NEAR(a.certificate.bound_motor_deg, b.certificate.bound_motor_deg, 1e-9);
  ASSERT_EQ(a.plot.V_over_c.size(), b.plot.V_over_c.size());
  for (std::size_t k = 0; k < a.plot.V_over_c.size(); k += 97) EXPECT_NEAR(a.plot.V_over_c[k], b.plot.V_over_c[k], 1e-9);
  // c = 0.08 instead of 0.04 (a bigger set): the margin is 1 − s1/sqrt(0.08).
  Synth C = decay_run(0.5, 0.1, 0.05);
  C.design["certificate"] = ellipsoid(0.08);
  C.write_to(d);
  const double s1 = 0.5 * std::exp(-1.0 / 0.1) + 0.05;
  EXPECT_NEAR(score_run(d).stability.margin, 1.0 - s1 / std::sqrt(0.08), 1e-9);
}

TEST(Score, MalformedEllipsoidNamesFileKeyAndValue) {
  struct Case {
    const char* what;
    std::function<void(json&)> edit;
    const char* needle;
  };
  const std::vector<Case> cases = {
      {"no M", [](json& c) { c.erase("M"); }, "key 'certificate.M': missing"},
      {"M not PD", [](json& c) { c["M"] = {{1.0, 2.0}, {2.0, 1.0}}; }, "key 'certificate.M': not positive definite"},
      {"M asymmetric", [](json& c) { c["M"] = {{1.0, 0.1}, {0.2, 1.0}}; }, "key 'certificate.M': not symmetric"},
      {"c zero", [](json& c) { c["c"] = 0.0; }, "key 'certificate.c': expected a positive number"},
      {"c string", [](json& c) { c["c"] = "1"; }, "key 'certificate.c': expected a number, got \"1\""},
      {"origin", [](json& c) { c["origin"] = "guessed"; }, "key 'certificate.origin': expected derived|declared, got \"guessed\""},
      {"state", [](json& c) { c["state"] = {"theta_L_err_rad", "omega_L_err_radps"}; }, "key 'certificate.state'"},
      {"kind", [](json& c) { c["kind"] = "ellipsoid"; }, "expected sampled_ellipsoid|none, got \"ellipsoid\""},
      {"noise", [](json& c) { c["assumptions"]["noise_bound"]["theta_m_rad"] = -1.0; },
       "key 'certificate.assumptions.noise_bound.theta_m_rad': expected a number >= 0"},
  };
  for (const auto& k : cases) {
    Synth S = decay_run(0.5, 0.1, 0.05, -1, 0, 50);
    k.edit(S.design["certificate"]);
    const fs::path d = tmpdir("bad_cert");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.verdict, Verdict::error) << k.what;
    EXPECT_TRUE(r.bad_records) << k.what;
    ASSERT_FALSE(r.reasons.empty()) << k.what;
    EXPECT_NE(r.reasons.front().find("design.json: " + std::string()), std::string::npos) << r.reasons.front();
    EXPECT_NE(r.reasons.front().find(k.needle), std::string::npos) << k.what << ": " << r.reasons.front();
  }
}

TEST(Score, CertificateFieldsAreReadAndRoundTrip) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design["certificate"]["bound_motor_deg"] = 12.5;  // stated (differs from the projection: noted)
  S.design["certificate"]["bound_fin_deg"] = 0.125;
  S.design["certificate"]["full"] = {{"state", {"x1", "x2", "xhat1"}}, {"M", json::array()}, {"c", 3.0}};
  const fs::path d = tmpdir("cert_fields");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  const Certificate& c = r.certificate;
  EXPECT_EQ(c.kind, CertificateKind::kSampledEllipsoid);
  EXPECT_EQ(c.method, "zoh_sampled_invariant_ellipsoid");
  EXPECT_EQ(c.origin, "derived");
  EXPECT_FALSE(c.declared());
  EXPECT_EQ(c.bound_motor_deg, 12.5);
  EXPECT_EQ(c.bound_fin_deg, 0.125);
  EXPECT_EQ(c.bound_source, "design.json");
  EXPECT_EQ(c.intersample_peak_fin_deg, 0.05);
  EXPECT_TRUE(std::isnan(c.entry_time_s));
  EXPECT_EQ(c.inductance.exists, std::optional<bool>(true));
  EXPECT_EQ(c.inductance.bound_fin_deg, 0.3);
  EXPECT_EQ(c.assumptions.quant_theta_m_rad, 1e-4);
  EXPECT_EQ(c.assumptions.box.at("U_max"), 20.0);
  EXPECT_EQ(c.full["c"], 3.0);
  bool noted = false;
  for (const auto& n : r.notes) noted = noted || n.find("bound_motor_deg = 12.5 differs") != std::string::npos;
  EXPECT_TRUE(noted);
  const json j = to_json(r);
  EXPECT_EQ(to_json(scored_run_from_json(j)).dump(), j.dump());
  // report.json: the assumption list with held true/false/null, value and limit.
  ASSERT_TRUE(j["assumptions"].is_array());
  for (const auto& a : j["assumptions"]) {
    for (const char* k : {"name", "held", "value", "limit", "detail"}) EXPECT_TRUE(a.contains(k)) << a.dump();
    if (a["name"] == "uncertainty_in_box") {
      EXPECT_TRUE(a["held"].is_null());
    }
    if (a["name"] == "noise_theta_m") {
      EXPECT_EQ(a["held"], true);
      EXPECT_EQ(a["limit"], 1e-4);
    }
  }
}

TEST(Score, DeclaredEntryTimeIsChecked) {
  // Entry into E at t* = −0.1 ln(0.15/0.5) ≈ 0.12 s. A certificate claiming "inside after 0.5 s" holds; one
  // claiming "inside after 0.05 s" is wrong on this run: FAIL (every assumption kept).
  for (const double te : {0.5, 0.05}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.design["certificate"]["entry_time_s"] = te;
    const fs::path d = tmpdir("claim");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.stability.entry_claim_held, std::optional<bool>(te > 0.12)) << te;
    EXPECT_EQ(r.verdict, te > 0.12 ? Verdict::pass : Verdict::fail) << te;
    if (te < 0.12) {
      EXPECT_NE(r.reasons.front().find("certificate entry time"), std::string::npos) << r.reasons.front();
    }
  }
}

TEST(Score, KeepsEveryAssumptionAndLeavesTheSetIsAFail) {
  // Full records (plant card, telemetry rho = bounding function): every assumption held; a bump after settle
  // takes the error out of E → FAIL with the time and V/c, never OUTSIDE_CERTIFICATE.
  Synth S = card_run(0.0756, 1.0, "feedforward", 1.5, 0.3);
  const fs::path d = tmpdir("held_left");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::held);
  for (const auto& a : r.assumptions) EXPECT_EQ(a.held, std::optional<bool>(true)) << a.name << ": " << a.detail;
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_EQ(r.certificate_result, "left_set");
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons.front().find("first at t = 1.5 s with V/c = "), std::string::npos) << r.reasons.front();
}

// Each assumption, violated on its own, makes the run OUTSIDE_CERTIFICATE — also when the error left E (the
// certificate says nothing about such a run: neither PASS nor FAIL).
TEST(Score, EachViolatedAssumptionGivesOutsideCertificate) {
  struct Case {
    const char* name;
    std::function<void(Synth&)> edit;
  };
  const std::vector<Case> cases = {
      {"sample_period", [](Synth& S) { S.design["certificate"]["assumptions"]["T_s"] = 2e-3; }},
      {"uncertainty_in_box", [](Synth& S) { S = card_run(0.25, 100.0, "feedforward", 1.5, 0.3); }},
      {"e_within_rho", [](Synth& S) { S.rows[1200]["e_true"] = 2.5; }},
      {"noise_theta_m", [](Synth& S) { S.rows[700]["y_theta_m_rad"] += 1.5e-4; }},  // quantisation 1e-4, noise 0
      {"noise_omega_m", [](Synth& S) { S.rows[700]["y_omega_m_radps"] -= 2e-3; }},
      {"no_can_loss", [](Synth& S) { S.status["nodes"][1]["can_errors"] = 1; }},
      {"no_stale_samples", [](Synth& S) { S.rows[900]["flags"] = 1; }},
      {"no_stale_samples", [](Synth& S) {  // a tick without a controller sample inside the run
         for (const char* c : {"u_c_V", "y_theta_m_rad", "y_omega_m_radps", "flags", "rho"}) S.rows[900][c] = std::nan("");
       }},
      {"no_stale_samples", [](Synth& S) { S.rows[900]["y_omega_m_radps"] = std::nan(""); }},  // tach lost
      {"saturation_free", [](Synth& S) { S.rows[300]["saturated"] = 1; }},
      {"saturation_free", [](Synth& S) { S.rows[300]["u_c_V"] = -10.0; }},  // |u_c| >= u_c_max
  };
  for (const auto& k : cases) {
    for (const bool leaves : {false, true}) {
      Synth S = decay_run(0.5, 0.1, 0.05, leaves ? 1.5 : -1, leaves ? 0.3 : 0);
      k.edit(S);
      const fs::path d = tmpdir("violate");
      S.write_to(d);
      const ScoredRun r = score_run(d);
      const AssumptionCheck* a = find_check(r, k.name);
      ASSERT_NE(a, nullptr) << k.name;
      EXPECT_EQ(a->held, std::optional<bool>(false)) << k.name << ": " << a->detail;
      std::size_t n_false = 0;
      for (const auto& x : r.assumptions) n_false += x.held == false ? 1 : 0;
      EXPECT_EQ(n_false, 1u) << k.name;  // only the one violated
      EXPECT_EQ(r.verdict, Verdict::outside_certificate) << k.name << " leaves=" << leaves;
      EXPECT_EQ(r.certificate_result, "outside_assumptions");
      EXPECT_NE(r.reasons.front().find(k.name), std::string::npos) << r.reasons.front();
    }
  }
}

TEST(Score, NoiseCheckUsesQuantisationPlusNoiseBoundAndTheTachometerOnlyWhenUsed) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.rows[700]["y_theta_m_rad"] += 1.5e-4;
  S.design["certificate"]["assumptions"]["noise_bound"]["theta_m_rad"] = 1e-4;  // limit 2e-4 now
  const fs::path d = tmpdir("noise");
  S.write_to(d);
  ScoredRun r = score_run(d);
  const AssumptionCheck* a = find_check(r, "noise_theta_m");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->held, std::optional<bool>(true)) << a->detail;
  EXPECT_NEAR(a->value, 1.5e-4, 1e-12);
  EXPECT_NEAR(a->limit, 2e-4, 1e-15);
  // A design without the tachometer: its noise is not an assumption.
  S.design["uses_tachometer"] = false;
  S.rows[700]["y_omega_m_radps"] += 1.0;
  S.write_to(d);
  r = score_run(d);
  EXPECT_EQ(find_check(r, "noise_omega_m"), nullptr);
  EXPECT_EQ(r.verdict, Verdict::pass);
  // Measured runs (no truth): the noise cannot be checked (unavailable, never held).
  S.run["truth"] = false;
  S.run["actuator"] = "external";
  S.write_to(d);
  r = score_run(d);
  ASSERT_NE(find_check(r, "noise_theta_m"), nullptr);
  EXPECT_FALSE(find_check(r, "noise_theta_m")->held.has_value());
  EXPECT_EQ(find_check(r, "no_can_loss")->held, std::optional<bool>(true));  // status.json still says
}

// ---- certified_bound_deg_max: a requirement on the design ----
TEST(Score, CertifiedBoundCriterion) {
  const double det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
  const double fin_bound = kGear * std::sqrt(0.04 * P[1][1] / det) * 180 / kPi;
  for (const double limit : {2 * fin_bound, 0.5 * fin_bound}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.plan["criteria"] = {{"certified_bound_deg_max", limit}};
    const fs::path d = tmpdir("cbound");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    const CriterionResult* c = find_criterion(r, "certified_bound_deg_max");
    ASSERT_NE(c, nullptr);
    EXPECT_NEAR(c->value, fin_bound, 1e-12);
    EXPECT_EQ(c->passed, limit > fin_bound);
    EXPECT_NEAR(c->margin, limit - fin_bound, 1e-12);
    EXPECT_EQ(r.verdict, limit > fin_bound ? Verdict::pass : Verdict::fail);
  }
  // A controller without a certificate (PID) proves no bound: FAILS.
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  S.plan["criteria"] = {{"certified_bound_deg_max", 100.0}};
  const fs::path d = tmpdir("cbound_pid");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  const CriterionResult* c = find_criterion(r, "certified_bound_deg_max");
  ASSERT_NE(c, nullptr);
  EXPECT_FALSE(c->passed);
  EXPECT_TRUE(c->applicable);
  EXPECT_NE(c->detail.find("no certificate proves a bound"), std::string::npos) << c->detail;
  EXPECT_EQ(r.verdict, Verdict::fail);
}

// ---- expect: error ----
TEST(Score, ExpectErrorIsMetOnlyByAnError) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.plan["expect"] = "error";
  S.run["outcome"] = "rejected";
  S.run["reason"] = "design refused: gamma = 1e-06 below the bound of eq. (44)";
  const fs::path d = tmpdir("expect_error");
  S.rows.clear();  // the bench writes a header-only time series for a run that never started
  S.write_to(d);
  fs::remove(d / "design.json");  // a refused design publishes none
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.expect, Expect::error);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_TRUE(r.met_expect);
  EXPECT_FALSE(r.bad_records);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_EQ(r.reasons.front(), "run rejected: design refused: gamma = 1e-06 below the bound of eq. (44)");
  const SuiteReport rep = build_report({r});
  EXPECT_EQ(exit_code(rep), 0);
  const std::string x = render_junit(rep);
  EXPECT_EQ(x.find("<error"), std::string::npos);  // an expected ERROR is a passing testcase
  EXPECT_NE(x.find("errors=\"0\""), std::string::npos);
  EXPECT_EQ(to_json(scored_run_from_json(to_json(r))).dump(), to_json(r).dump());
  // A completed, passing run does not meet expect: error.
  Synth G = decay_run(0.5, 0.1, 0.05);
  G.plan["expect"] = "error";
  G.write_to(d);
  const ScoredRun g = score_run(d);
  EXPECT_EQ(g.verdict, Verdict::pass);
  EXPECT_FALSE(g.met_expect);
  EXPECT_EQ(exit_code(build_report({g})), 1);
  // An unknown expect is a malformed plan, naming the accepted values.
  G.plan["expect"] = "crash";
  G.write_to(d);
  const ScoredRun b = score_run(d);
  EXPECT_TRUE(b.bad_records);
  EXPECT_NE(b.reasons.front().find("expected pass|fail|outside_certificate|error, got \"crash\""), std::string::npos);
}

// ---- the report: declared certificates, plots ----
namespace {
std::vector<std::string> figure_titles(const std::string& html) {
  std::vector<std::string> out;
  const std::string key = "<figure class=\"plot\" data-title=\"";
  for (std::size_t p = html.find(key); p != std::string::npos; p = html.find(key, p + 1)) {
    const std::size_t b = p + key.size();
    out.push_back(html.substr(b, html.find('"', b) - b));
  }
  return out;
}
}  // namespace

TEST(Report, HtmlPlotsBoundOnTheErrorScaleVOverCAndERho) {
  Synth A = decay_run(0.5, 0.1, 0.05);  // certified, no plant card
  Synth B = card_run(0.0756, 1.0);      // certified, box check available (|e|/rho true state)
  B.run["run_id"] = "r2";
  B.design["certificate"]["origin"] = "declared";
  Synth C = decay_run(0.5, 0.1, 0.05);  // PID: no certificate
  C.run["run_id"] = "r3";
  C.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  const fs::path root = tmpdir("html_plots");
  A.write_to(root / "a");
  B.write_to(root / "b");
  C.write_to(root / "c");
  const SuiteReport rep = report_from_run_dirs({root});
  ASSERT_EQ(rep.runs.size(), 3u);
  // Each run alone, so the titles are that run's.
  auto titles_of = [&](std::size_t i) { return figure_titles(render_html(build_report({rep.runs[i]}))); };
  auto has = [](const std::vector<std::string>& v, const std::string& needle) {
    return std::any_of(v.begin(), v.end(), [&](const std::string& t) { return t.find(needle) != std::string::npos; });
  };
  const auto ta = titles_of(0), tb = titles_of(1), tc = titles_of(2);
  EXPECT_TRUE(has(ta, "Tracking error with certified band ±"));
  EXPECT_TRUE(has(ta, "Lyapunov function V(t) vs bound: V/c, limit 1"));
  EXPECT_TRUE(has(ta, "Uncertainty |e|/rho, limit 1"));  // telemetry ratio
  EXPECT_TRUE(has(ta, "zoom after T_settle"));             // the transient dominates the whole-run scale
  EXPECT_TRUE(has(tb, "(declared, not derived)"));
  EXPECT_FALSE(has(tc, "certified band"));
  EXPECT_TRUE(has(tc, "Tracking error (no certificate)"));
  EXPECT_FALSE(has(tc, "V/c"));
  // The bound (≈ 0.081 deg fin) vs an error up to ≈ 0.14 deg: the bound is drawn as lines on the error's scale.
  const std::string ha = render_html(build_report({rep.runs[0]}));
  EXPECT_NE(ha.find("stroke=\"#2da44e\" stroke-width=\"1.5\" stroke-dasharray=\"4 3\""), std::string::npos);
  // Deterministic: the same report renders to the same bytes (plot ids restart in every report).
  EXPECT_EQ(render_html(rep), render_html(rep));
  // Declared certificates are marked in every format.
  const SuiteReport rb = build_report({rep.runs[1]});
  EXPECT_NE(render_html(rb).find("certificate declared, not derived"), std::string::npos);
  EXPECT_NE(render_markdown(rb).find("declared, not derived"), std::string::npos);
  EXPECT_NE(render_junit(rb).find("declared, not derived"), std::string::npos);
  // The assumption list is in HTML and Markdown.
  EXPECT_NE(render_html(rb).find("<table class=\"assumptions\">"), std::string::npos);
  EXPECT_NE(render_markdown(rb).find("### Certificate assumptions"), std::string::npos);
  EXPECT_NE(render_markdown(rb).find("| noise_theta_m |"), std::string::npos);
}

TEST(Report, HtmlAnnotatesABoundFarOffTheErrorScale) {
  Synth S = decay_run(0.05, 0.1, 0.001);  // a small error
  S.design["certificate"] = ellipsoid(400.0);  // a huge set: bound ≈ 5.7 deg fin vs an error ≈ 1e-3 deg
  S.plan["settle_time_s"] = 0.0;
  const fs::path d = tmpdir("html_offscale");
  S.write_to(d);
  const std::string h = render_html(build_report({score_run(d)}));
  EXPECT_NE(h.find("off scale ("), std::string::npos);
}

TEST(Score, EWithinRhoAllowsTheCertificatesDeltaRho) {
  // rho = 2, delta_rho = 0.01: |e| = 2.005 is covered by the proof (|e| <= rho_k + delta_rho), 2.02 is not; a
  // certificate that states no delta_rho allows none.
  struct Case {
    double e;
    bool with_delta;
    bool held;
  };
  for (const Case k : {Case{2.005, true, true}, Case{2.02, true, false}, Case{2.005, false, false}}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.rows[1200]["e_true"] = k.e;
    if (!k.with_delta) S.design["certificate"]["assumptions"].erase("delta_rho");
    const fs::path d = tmpdir("delta_rho");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    const AssumptionCheck* a = find_check(r, "e_within_rho");
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(a->held, std::optional<bool>(k.held)) << k.e << " " << k.with_delta << ": " << a->detail;
    EXPECT_NEAR(a->value, k.e / (2.0 + (k.with_delta ? 0.01 : 0.0)), 1e-12);
    EXPECT_EQ(r.verdict, k.held ? Verdict::pass : Verdict::outside_certificate);
  }
}

// ---------------------------------------------------------------- baseline diff and stable test identities
namespace {
/// One scored run from a synthetic record tree (run_id and plan hash as the bench names them).
SuiteReport one_run_report(const std::string& tag, const std::string& run_id, Synth S) {
  S.run["run_id"] = run_id;
  S.plan["run_id"] = run_id;
  const fs::path root = tmpdir("diff_" + tag);
  S.write_to(root / run_id);
  return report_from_run_dirs({root});
}
}  // namespace

TEST(Diff, TestIdentityIsSuiteScenarioAndSweepIndexNotThePlanHash) {
  const SuiteReport a = one_run_report("id_a", "decay-003-61627c85", decay_run(0.5, 0.1, 0.05));
  ASSERT_EQ(a.runs.size(), 1u);
  EXPECT_EQ(test_id(a.runs[0]), "unit/decay/003");
  EXPECT_EQ(test_name(a.runs[0]), "decay-003");
  const std::string x = render_junit(a);
  EXPECT_NE(x.find("name=\"decay-003\""), std::string::npos);  // a threshold change keeps the JUnit name
  EXPECT_NE(x.find("run decay-003-61627c85"), std::string::npos);
  // A run_id of another form is used whole.
  const SuiteReport b = one_run_report("id_b", "custom", decay_run(0.5, 0.1, 0.05));
  EXPECT_EQ(test_id(b.runs[0]), "unit/decay/custom");
}

TEST(Diff, VerdictChangesComeFirstAndMakeItWorse) {
  // The same test (index 000) with a new plan hash: the candidate leaves the set (a FAIL where the base passed).
  const SuiteReport base = one_run_report("w_base", "decay-000-61627c85", decay_run(0.5, 0.1, 0.05));
  const SuiteReport cand = one_run_report("w_cand", "decay-000-460e6d4e", decay_run(0.5, 0.1, 0.05, 1.5, 0.3));
  ASSERT_EQ(base.runs[0].verdict, Verdict::pass);
  ASSERT_EQ(cand.runs[0].verdict, Verdict::fail);
  const ReportDiff d = diff_reports(base, cand);
  EXPECT_EQ(d.matched, 1u);
  EXPECT_EQ(d.verdict_worse, 1u);
  EXPECT_TRUE(d.worse());
  ASSERT_EQ(d.runs.size(), 1u);
  EXPECT_EQ(d.runs[0].change, RunChange::verdict_worse);
  bool margin_regressed = false;
  for (const auto& m : d.runs[0].metrics)
    if (m.name == "margin") margin_regressed = m.regressed && m.delta < 0.0;
  EXPECT_TRUE(margin_regressed);
  EXPECT_NE(render_diff_markdown(d).find("| unit/decay/000 | worse | PASS | FAIL (not met) |"), std::string::npos);
  EXPECT_EQ(render_diff_json(d)["summary"]["verdict_worse"], 1);
  // The other way round it is better, not worse (and the margin improved).
  const ReportDiff r = diff_reports(cand, base);
  EXPECT_EQ(r.verdict_better, 1u);
  EXPECT_FALSE(r.worse());
}

TEST(Diff, MetricRegressionsUseTheirTolerance) {
  const SuiteReport base = one_run_report("m_base", "decay-000-61627c85", decay_run(0.5, 0.1, 0.05));
  const SuiteReport cand = one_run_report("m_cand", "decay-000-61627c85", decay_run(0.5, 0.1, 0.06));
  ASSERT_TRUE(base.runs[0].met_expect && cand.runs[0].met_expect);
  const ReportDiff same = diff_reports(base, base);
  EXPECT_FALSE(same.worse());
  EXPECT_EQ(same.metric_regressions, 0u);
  // A larger steady error: the error metrics grow by ~20 %, beyond the default 2 %.
  const ReportDiff d = diff_reports(base, cand);
  EXPECT_GT(d.metric_regressions, 0u);
  EXPECT_TRUE(d.worse());
  // With a loose tolerance on every metric that moved, the same candidate is not worse.
  DiffOptions loose;
  for (const auto& m : d.runs[0].metrics)
    if (m.regressed) parse_tolerance(m.name + "=1,100%", loose);
  EXPECT_FALSE(diff_reports(base, cand, loose).worse());
  // A run missing from the candidate is worse; a new one is not.
  SuiteReport empty;
  EXPECT_TRUE(diff_reports(base, empty).worse());
  EXPECT_EQ(diff_reports(base, empty).only_base, 1u);
  EXPECT_FALSE(diff_reports(empty, base).worse());
}

TEST(Diff, TolerancesFromFlagsAndFilesAndTheirErrors) {
  DiffOptions o;
  parse_tolerance("rms_fin_error_deg=0.01,5%", o);
  EXPECT_DOUBLE_EQ(o.tolerances["rms_fin_error_deg"].abs, 0.01);
  EXPECT_DOUBLE_EQ(o.tolerances["rms_fin_error_deg"].rel, 0.05);
  parse_tolerance("compute_ns_max=info", o);
  EXPECT_TRUE(o.tolerances["compute_ns_max"].informational);
  EXPECT_THROW(parse_tolerance("rms_fin_error_deg=abc", o), std::invalid_argument);
  EXPECT_THROW(parse_tolerance("=1", o), std::invalid_argument);
  EXPECT_TRUE(default_tolerance("lateness_p99_us").informational);
  EXPECT_EQ(default_tolerance("e2e_errors").abs, 0.0);
  const fs::path d = tmpdir("diff_tol");
  write(d / "tol.yaml", "# tolerances\nmargin: {abs: 0.05}\npeak_fin_error_deg: {abs: 0.001, rel: 0.1}\nu_peak_V: info\n");
  DiffOptions f;
  load_tolerances(d / "tol.yaml", f);
  EXPECT_DOUBLE_EQ(f.tolerances["margin"].abs, 0.05);
  EXPECT_DOUBLE_EQ(f.tolerances["peak_fin_error_deg"].rel, 0.1);
  EXPECT_TRUE(f.tolerances["u_peak_V"].informational);
  write(d / "bad.yaml", "margin: {abs: 0.05}\npeak_fin_error_deg: {absolute: 1}\n");
  try {
    load_tolerances(d / "bad.yaml", f);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:2"), std::string::npos) << e.what();
  }
}

TEST(Report, JunitFollowsTheCommonXsd) {
  // Jenkins/xunit JUnit XSD: <properties> only under <testsuite>, testsuite has timestamp and hostname,
  // testcase children only error/failure/system-out.
  const SuiteReport a = one_run_report("xsd", "decay-000-61627c85", decay_run(0.5, 0.1, 0.05, 1.5, 0.3));
  const std::string x = render_junit(a);
  // the report's metadata: one <properties> block, the testsuite's first child, none inside a testcase
  const auto props = x.find("<properties>"), first_case = x.find("<testcase ");
  ASSERT_NE(props, std::string::npos);
  EXPECT_LT(x.find("<testsuite "), props);
  EXPECT_LT(x.find("</properties>"), first_case);
  EXPECT_EQ(x.find("<properties>", props + 1), std::string::npos);
  EXPECT_LT(x.rfind("<property "), first_case);
  EXPECT_NE(x.find("<property name=\"git_revision\" value=\""), std::string::npos);
  EXPECT_NE(x.find("<property name=\"command_line\" value=\""), std::string::npos);
  // and report.json carries the same metadata
  const auto j = render_json(a);
  EXPECT_EQ(j["metadata"]["git_revision"], a.meta.git_revision);
  EXPECT_FALSE(j["metadata"]["date_utc"].get<std::string>().empty());
  EXPECT_FALSE(j["metadata"]["finhil_version"].get<std::string>().empty());
  const auto ts = x.find("timestamp=\"");
  ASSERT_NE(ts, std::string::npos);
  EXPECT_EQ(x[ts + 11 + 4], '-');    // YYYY-
  EXPECT_EQ(x[ts + 11 + 10], 'T');   // …DDT
  EXPECT_NE(x.find("hostname=\""), std::string::npos);
  EXPECT_NE(x.find("<system-out>controller: robust_full_state"), std::string::npos);
  EXPECT_NE(x.find("<failure type=\"FAIL\""), std::string::npos);
  EXPECT_LT(x.find("<failure"), x.find("<system-out>"));
}
