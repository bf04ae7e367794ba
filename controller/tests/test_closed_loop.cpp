#include <gtest/gtest.h>

#include "finhil/sim/closed_loop.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
using namespace finhil::sim;
namespace plant = finhil::plant;

namespace {
plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }

const std::vector<ScenarioRow>& paper_rows() {
  static const std::vector<ScenarioRow> rows = [] {
    LoopConfig cfg;
    return run_paper_scenario(card(), cfg);
  }();
  return rows;
}
const ScenarioRow& row(RefAxis axis, const std::string& name) {
  for (const auto& r : paper_rows())
    if (r.axis == axis && r.controller == name) return r;
  throw std::runtime_error("no row");
}
}  // namespace

TEST(PaperScenario, RobustControllersBeatPidOnRmsFinError) {
  for (RefAxis axis : {RefAxis::kMotor, RefAxis::kFin}) {
    const double pid = row(axis, "pid").metrics.rms_err_fin_deg;
    EXPECT_GT(pid, 0.0);
    for (const char* n : {"robust_full_state", "robust_output", "robust_observer"})
      EXPECT_LT(row(axis, n).metrics.rms_err_fin_deg, pid) << to_string(axis) << " " << n;
  }
  std::cout << scenario_table(paper_rows());
}

TEST(PaperScenario, RobustControllersClearlyBeatPidOnTheFinAxis) {
  // fin axis (the load matters): each robust controller at most 0.6x the PID's RMS fin error
  const double pid = row(RefAxis::kFin, "pid").metrics.rms_err_fin_deg;
  for (const char* n : {"robust_full_state", "robust_output", "robust_observer"})
    EXPECT_LT(row(RefAxis::kFin, n).metrics.rms_err_fin_deg, 0.6 * pid) << n;
}

TEST(PaperScenario, AugmentedCertificatesWhereTheyExistAndNoneElsewhere) {
  // Motor axis (0.05 deg of fin): the observer (tracking + estimation error) and output (tracking error +
  // derivative filter) loops have proved sets, and the paper run enters and keeps them.
  for (const char* name : {"robust_output", "robust_observer"}) {
    const auto& m = row(RefAxis::kMotor, name).metrics;
    EXPECT_TRUE(m.has_certificate) << name;
    EXPECT_TRUE(m.entered) << name;
    EXPECT_TRUE(m.stayed) << name;
    EXPECT_LE(m.V_final, m.bound) << name;
  }
  // Fin axis (5 deg of fin): no invariant set exists for them (the output loop fails the circle criterion,
  // the observer's set does not close inside the range): no certificate, never a vacuous one. The PID has none.
  EXPECT_FALSE(row(RefAxis::kFin, "robust_output").metrics.has_certificate);
  EXPECT_FALSE(row(RefAxis::kFin, "robust_observer").metrics.has_certificate);
  for (RefAxis axis : {RefAxis::kMotor, RefAxis::kFin}) EXPECT_FALSE(row(axis, "pid").metrics.has_certificate);
}

TEST(PaperScenario, FullStateEntersAndStaysInItsCertifiedRegion) {
  for (RefAxis axis : {RefAxis::kMotor, RefAxis::kFin}) {
    const auto& m = row(axis, "robust_full_state").metrics;
    EXPECT_TRUE(m.has_certificate);
    EXPECT_TRUE(m.entered) << to_string(axis);
    EXPECT_TRUE(m.stayed) << to_string(axis);
    EXPECT_GE(m.entry_time, 0.0);
    EXPECT_LT(m.entry_time, 1.0);
    EXPECT_LE(m.V_final, m.bound);
  }
}

TEST(PaperScenario, NoSaturationAndBoundedCommands) {
  for (const auto& r : paper_rows()) {
    EXPECT_LE(r.metrics.peak_u_c, card().u_c_max + 1e-12);
    EXPECT_EQ(r.result.samples.size(), 2000u);
  }
}

TEST(ClosedLoop, ObserverEstimationErrorDecays) {
  const auto pp = card();
  for (const char* variant : {"full", "reduced"}) {
    const Design d = make_design("robust_observer", pp, {{"variant", variant}}, 1e-3, paper_reference(RefAxis::kFin));
    auto c = make_controller(d);
    LoopConfig cfg;
    cfg.duration = 1.0;
    cfg.estimate_offset = 0.5;          // the observer starts 0.5 rad (motor) off …
    cfg.estimate_omega_offset = 100.0;  // … and 100 rad/s off
    const LoopResult r = run_closed_loop(pp, *c, ReferenceGenerator(paper_reference(RefAxis::kFin), pp.gear()), cfg);
    const auto& m = r.metrics;
    std::cout << variant << ": theta err first " << m.est_err_theta_first << " last " << m.est_err_theta_last
              << "; omega err first " << m.est_err_omega_first << " last " << m.est_err_omega_last << "\n";
    if (std::string(variant) == "full") {
      EXPECT_GT(m.est_err_theta_first, 0.2);
      EXPECT_LT(m.est_err_theta_last, 0.1 * m.est_err_theta_first);
    }
    EXPECT_GT(m.est_err_omega_first, 50.0) << variant;
    EXPECT_LT(m.est_err_omega_last, 0.05 * m.est_err_omega_first) << variant;
    // and it stays small to the end (decay, not a lucky crossing)
    double late = 0.0;
    for (std::size_t k = r.samples.size() - 100; k < r.samples.size(); ++k)
      late = std::max(late, std::abs(r.samples[k].omega_m - r.samples[k].cmd.xhat2));
    EXPECT_LT(late, 0.1 * m.est_err_omega_first) << variant;
  }
}

TEST(ClosedLoop, TachometerAbsentOutputAndObserverRunUnchanged) {
  auto pp = card();
  const ReferenceGenerator gen(paper_reference(RefAxis::kFin), pp.gear());
  for (const char* name : {"robust_output", "robust_observer"}) {
    LoopConfig with, without;
    with.duration = without.duration = 1.0;
    without.tach_absent = true;
    auto a = make_controller(name, pp, {}, 1e-3, paper_reference(RefAxis::kFin));
    auto b = make_controller(name, pp, {}, 1e-3, paper_reference(RefAxis::kFin));
    const LoopResult ra = run_closed_loop(pp, *a, gen, with), rb = run_closed_loop(pp, *b, gen, without);
    ASSERT_EQ(ra.samples.size(), rb.samples.size());
    for (std::size_t k = 0; k < ra.samples.size(); ++k) {
      ASSERT_FALSE(rb.samples[k].y_omega_valid);
      ASSERT_EQ(ra.samples[k].cmd.u_c, rb.samples[k].cmd.u_c) << name << " k=" << k;
    }
    EXPECT_LT(rb.metrics.rms_err_fin_deg, 1.0) << name;
  }
  // The card's own switch: tach.present = false
  pp.tach.present = false;
  for (const char* name : {"robust_output", "robust_observer"}) {
    auto c = make_controller(name, pp, {}, 1e-3, paper_reference(RefAxis::kFin));
    LoopConfig cfg;
    cfg.duration = 1.0;
    const LoopResult r = run_closed_loop(pp, *c, gen, cfg);
    for (const auto& s : r.samples) ASSERT_FALSE(s.y_omega_valid);
    EXPECT_LT(r.metrics.rms_err_fin_deg, 1.0) << name;
  }
}

TEST(ClosedLoop, FullStateWithoutTachometerFallsBackAndReportsIt) {
  const auto pp = card();
  const ReferenceGenerator gen(paper_reference(RefAxis::kFin), pp.gear());
  auto c = make_controller("robust_full_state", pp, {}, 1e-3, paper_reference(RefAxis::kFin));
  LoopConfig cfg;
  cfg.duration = 0.5;
  cfg.tach_absent = true;
  const LoopResult r = run_closed_loop(pp, *c, gen, cfg);
  for (const auto& s : r.samples) ASSERT_NE(s.cmd.result, ControlResult::kOk);
}

TEST(ClosedLoop, DeterministicForASeedAndCsvShape) {
  auto pp = card();
  pp.pot.noise_sigma = 1e-4;
  pp.tach.noise_sigma = 0.01;
  const ReferenceGenerator gen(paper_reference(RefAxis::kMotor), pp.gear());
  LoopConfig cfg;
  cfg.duration = 0.3;
  auto a = make_controller("robust_full_state", pp, {}, 1e-3);
  auto b = make_controller("robust_full_state", pp, {}, 1e-3);
  const std::string ca = loop_csv(run_closed_loop(pp, *a, gen, cfg)), cb = loop_csv(run_closed_loop(pp, *b, gen, cfg));
  EXPECT_EQ(ca, cb);
  cfg.seed = 2;
  auto c = make_controller("robust_full_state", pp, {}, 1e-3);
  EXPECT_NE(loop_csv(run_closed_loop(pp, *c, gen, cfg)), ca);
  EXPECT_EQ(ca.substr(0, ca.find('\n')).find("t_s,theta_m_rad,omega_m_radps,theta_d_m_rad,omega_d_m_radps"), 0u);
  EXPECT_EQ(std::count(ca.begin(), ca.end(), '\n'), 301);
}

TEST(ClosedLoop, RejectsPeriodNotMultipleOfPlantStep) {
  const auto pp = card();
  auto c = make_controller("pid", pp, {}, 1.00001e-3);
  LoopConfig cfg;
  cfg.duration = 0.01;
  EXPECT_THROW((void)run_closed_loop(pp, *c, ReferenceGenerator(paper_reference(RefAxis::kMotor), pp.gear()), cfg),
               DesignError);
}
