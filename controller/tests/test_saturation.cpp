// Saturation in closed loop. The paper scenario never saturates (PaperScenario.
// NoSaturationAndBoundedCommands), so nothing else exercises the clipped branch of the laws: a PID with an inverted
// anti-windup condition, or an observer that predicts with the unclipped command, passed every other test.
//
// Here every controller gets a ±20° fin step (quintic edge of 20 ms, ReferenceGenerator::kDefaultEdge) on the
// reference card: the edge asks for ≈ 35 rad of motor travel in 20 ms (peak ≈ 3300 rad/s, the motor's no-load
// speed at u_c,max is ≈ 800 rad/s), so the amplifier input sits at ±u_c,max for ≈ 42–45 control periods.
// Deterministic: the card has no sensor noise and the loop is seeded (LoopConfig::seed = 1).
//
// Measured on the reference card (fin degrees unless stated; the + and − steps agree to 0.005°):
//   controller                saturated periods  overshoot  max |err| t ≥ 0.5 s   max |x̂2 − θ̇_m| while saturated
//   pid                       45                 0.41       0.0047                 (no observer)
//   robust_full_state         39                 0.086      0.086                  (tach out of range: fallback)
//   robust_output             42                 0.040      0.040                  (filtered derivative)
//   robust_observer full      42                 0.017      0.017                  29.8 rad/s, |x̂1 − θ_m| 0.018 rad
//   robust_observer reduced   42                 0.018      0.018                  25.7 rad/s
// (For the robust laws the "overshoot" is their steady offset — about one pot LSB, 0.017° fin, or for the full state
// with its sampled-data certificate design the boundary-layer offset under the 20° hinge load, 0.086° — not a
// transient overshoot.)
// Mutants (controllers.cpp) these tests kill:
//   PID anti-windup inverted  → saturated 947 of 1000 periods, overshoot 1260°, NaN; p moves in 52 outward-
//                               saturated periods (0 with the real law).
//   observer predicts with u_unsat → |x̂2 − θ̇_m| 2535 rad/s (full) / 1936 rad/s (reduced), |x̂1 − θ_m| 2.4 rad (full).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iostream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "finhil/sim/closed_loop.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
using namespace finhil::sim;
namespace plant = finhil::plant;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kStepDeg = 20.0;   // fin step height
constexpr double kStepStart = 0.05; // [s]
constexpr double kDuration = 1.0;   // [s]: 1000 control periods at 1 kHz
// The step transient: every saturated period must fall inside it, and it must be saturated for a large share.
constexpr double kWindowEnd = kStepStart + 0.1;
constexpr double kSettledAfter = 0.5;

plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }

Reference fin_step(double amplitude_deg) {
  Reference r;
  r.kind = RefKind::kStep;
  r.axis = RefAxis::kFin;
  r.amplitude_rad = amplitude_deg * kDeg;
  r.t_start_s = kStepStart;
  r.ramp_s = 0.0;  // → kDefaultEdge (20 ms quintic)
  return r;
}

struct Case {
  std::string label;
  std::string name;
  ParamMap params;
};
const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"pid", "pid", {}},
      // A saturating 20° step has no certificate (the proof assumes no saturation): declined explicitly.
      {"robust_full_state", "robust_full_state", {{"require_certificate", "0"}}},
      {"robust_output", "robust_output", {}},
      {"robust_observer/full", "robust_observer", {{"variant", "full"}}},
      {"robust_observer/reduced", "robust_observer", {{"variant", "reduced"}}},
  };
  return c;
}

struct StepRun {
  Design design;
  LoopResult result;
  double target = 0.0;  // fin angle after the step [rad]
};

StepRun compute_step(const Case& c, double amplitude_deg) {
  const auto pp = card();
  const Reference ref = fin_step(amplitude_deg);
  StepRun s;
  s.design = make_design(c.name, pp, c.params, 1e-3, ref);
  auto ctl = make_controller(s.design);
  LoopConfig cfg;
  cfg.duration = kDuration;
  cfg.seed = 1;
  s.result = run_closed_loop(pp, *ctl, ReferenceGenerator(ref, pp.gear()), cfg);
  s.target = amplitude_deg * kDeg;
  return s;
}

/// The runs are deterministic, so each (controller, step) is designed and simulated once for all tests here (the
/// robust_full_state design searches its sampled-data certificate: seconds, not milliseconds).
const StepRun& run_step(const Case& c, double amplitude_deg) {
  static std::map<std::pair<std::string, double>, StepRun> cache;
  const auto key = std::make_pair(c.label, amplitude_deg);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, compute_step(c, amplitude_deg)).first;
  return it->second;
}

bool finite(const LoopSample& s) {
  return std::isfinite(s.theta_m) && std::isfinite(s.omega_m) && std::isfinite(s.theta_L) &&
         std::isfinite(s.cmd.u_c) && std::isfinite(s.cmd.u_unsat) && std::isfinite(s.cmd.xhat1) &&
         std::isfinite(s.cmd.xhat2) && std::isfinite(s.cmd.p);
}

/// One LSB of the potentiometer, motor side [rad] (fin pot: range / 2^bits / K1K2).
double pot_lsb_motor(const plant::PlantParams& pp) {
  return (pp.pot.range_max - pp.pot.range_min) / std::ldexp(1.0, pp.pot.adc_bits) / pp.gear();
}

}  // namespace

// Bounded overshoot, no NaN, and the loop really saturated (for a large share of the step transient).
//
// Bounds (measured values in the header): the robust laws have no integrator, so once the edge is over they are the
// unsaturated linear loop plus the robust term — their peak past the target is their steady offset (0.017–0.086°);
// 0.2° (≈ 12 pot LSB, 1 % of the step, ≥ 2.3× the measured values) is the bound. The PID keeps the integral it
// accumulates while approaching from the unsaturated side: 0.41° measured; 1° (5 % of the step, ≈ 2.5× measured)
// is the bound. A wound-up integrator overshoots by hundreds of degrees (and turns NaN). Settled: every controller
// within 0.2° of the target from t = 0.5 s on (measured ≤ 0.086°). Saturation: measured 39–45 periods in the
// 100 ms window after the step start; asserted ≥ 30 periods (≥ 30 % of the window) and none after it.
TEST(SaturatedStep, EveryControllerSaturatesWithBoundedOvershootAndNoNaN) {
  const auto pp = card();
  for (const Case& c : cases()) {
    for (const double amp : {kStepDeg, -kStepDeg}) {
      SCOPED_TRACE(c.label + " step " + std::to_string(amp) + " deg");
      const StepRun& s = run_step(c, amp);
      const auto& smp = s.result.samples;
      ASSERT_EQ(smp.size(), 1000u);
      const double sgn = amp > 0.0 ? 1.0 : -1.0;
      long n_sat = 0, n_sat_window = 0, n_sat_outside = 0, n_window = 0;
      double overshoot = 0.0, settled_err = 0.0, peak_fin = 0.0;
      bool all_finite = true;
      for (const auto& x : smp) {
        all_finite = all_finite && finite(x);
        const bool in_window = x.t >= kStepStart - 1e-12 && x.t < kWindowEnd - 1e-12;
        n_window += in_window ? 1 : 0;
        if (x.saturated) {
          ++n_sat;
          (in_window ? n_sat_window : n_sat_outside) += 1;
        }
        overshoot = std::max(overshoot, sgn * (x.theta_L - s.target));
        peak_fin = std::max(peak_fin, std::abs(x.theta_L));
        if (x.t >= kSettledAfter) settled_err = std::max(settled_err, std::abs(x.theta_L - s.target));
      }
      const double frac_window = static_cast<double>(n_sat_window) / static_cast<double>(n_window);
      std::cout << c.label << " step " << amp << " deg: saturated " << n_sat << " periods (" << 100.0 * frac_window
                << " % of the step window, run fraction " << s.result.metrics.saturation_fraction << "), overshoot "
                << overshoot / kDeg << " deg, max |err| after " << kSettledAfter << " s " << settled_err / kDeg
                << " deg, peak |theta_L| " << peak_fin / kDeg << " deg\n";
      // No NaN / Inf anywhere (NaN compares false: the bounds below alone would not catch it).
      ASSERT_TRUE(all_finite);
      // The loop did saturate, for a meaningful share of the transient, and only there.
      EXPECT_EQ(n_window, 100);
      EXPECT_GE(n_sat_window, 30);
      EXPECT_GE(frac_window, 0.3);
      EXPECT_EQ(n_sat_outside, 0);
      EXPECT_GT(s.result.metrics.saturation_fraction, 0.025);
      // Bounded overshoot, settled afterwards, never near the mechanical limit (30°).
      const double bound_deg = c.name == "pid" ? 1.0 : 0.2;
      EXPECT_LT(overshoot / kDeg, bound_deg);
      EXPECT_LT(settled_err / kDeg, 0.2);
      EXPECT_LT(peak_fin, pp.theta_L_max);
    }
  }
}

// The certificates assume no saturation: a saturating run must show it in every recorded sample (Command::result,
// LoopSample::saturated, the loop metrics and the CSV's `saturated` column the reporter reads), consistently with
// the command actually clipped to ±u_c,max.
TEST(SaturatedStep, SaturationIsVisibleInSamplesCommandsMetricsAndCsv) {
  const auto pp = card();
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.label);
    const StepRun& s = run_step(c, kStepDeg);
    const auto& smp = s.result.samples;
    long n_sat = 0, n_clipped = 0;
    for (std::size_t k = 0; k < smp.size(); ++k) {
      const auto& x = smp[k];
      const bool clipped = std::abs(x.cmd.u_unsat) > pp.u_c_max;
      n_clipped += clipped ? 1 : 0;
      n_sat += x.saturated ? 1 : 0;
      ASSERT_EQ(x.saturated, clipped) << "k=" << k;
      ASSERT_EQ(x.saturated, x.cmd.result == ControlResult::kSaturated) << "k=" << k;
      if (clipped) {
        ASSERT_EQ(std::abs(x.cmd.u_c), pp.u_c_max) << "k=" << k;
        ASSERT_EQ(std::signbit(x.cmd.u_c), std::signbit(x.cmd.u_unsat)) << "k=" << k;
      } else {
        ASSERT_EQ(x.cmd.u_c, x.cmd.u_unsat) << "k=" << k;
      }
    }
    EXPECT_GE(n_sat, 30);
    const auto& m = s.result.metrics;
    EXPECT_EQ(m.cycles, smp.size());
    EXPECT_DOUBLE_EQ(m.saturation_fraction, static_cast<double>(n_sat) / static_cast<double>(smp.size()));
    EXPECT_EQ(m.peak_u_c, pp.u_c_max);
    // The CSV (what `finhil loop` writes and the reporter scores): last column `saturated`, one row per sample.
    std::istringstream csv(loop_csv(s.result));
    std::string line;
    ASSERT_TRUE(std::getline(csv, line));
    ASSERT_EQ(line.substr(line.rfind(',') + 1), "saturated");
    long rows = 0, csv_sat = 0;
    while (std::getline(csv, line)) {
      const std::string flag = line.substr(line.rfind(',') + 1);
      ASSERT_TRUE(flag == "0" || flag == "1") << line;
      ASSERT_EQ(flag == "1", smp[static_cast<std::size_t>(rows)].saturated) << "row " << rows;
      csv_sat += flag == "1" ? 1 : 0;
      ++rows;
    }
    EXPECT_EQ(rows, static_cast<long>(smp.size()));
    EXPECT_EQ(csv_sat, n_sat);
  }
}

// Conditional integration: while the output is saturated outwards (|u| > u_c,max and e·u > 0) the integrator is
// held. Observable: Command::p = ki·∫e and Command::mu = e for the PID, and u_unsat is the law's u. If the
// integrator had moved in period k, u_unsat_k is the u_try the condition tested, so an outward-saturated period k
// must have p_k == p_{k−1} exactly. (The inverted condition integrates exactly then: p moved in 52 such periods.)
TEST(SaturatedStep, PidIntegratorIsHeldWhileSaturatedOutwards) {
  const auto pp = card();
  const Case& c = cases().front();
  ASSERT_EQ(c.name, "pid");
  for (const double amp : {kStepDeg, -kStepDeg}) {
    SCOPED_TRACE("step " + std::to_string(amp) + " deg");
    const StepRun& s = run_step(c, amp);
    const auto& smp = s.result.samples;
    ASSERT_GT(s.design.pid().ki, 0.0);
    long n_out = 0, n_out_moved = 0, n_moved_elsewhere = 0;
    double p_max_sat = 0.0, p_at_sat_entry = -1.0;
    for (std::size_t k = 1; k < smp.size(); ++k) {
      const Command& u = smp[k].cmd;
      const bool outward = std::abs(u.u_unsat) > pp.u_c_max && u.mu * u.u_unsat > 0.0;
      const bool moved = u.p != smp[k - 1].cmd.p;
      if (outward) {
        ++n_out;
        n_out_moved += moved ? 1 : 0;
      } else {
        n_moved_elsewhere += moved ? 1 : 0;
      }
      if (smp[k].saturated) {
        if (p_at_sat_entry < 0.0) p_at_sat_entry = std::abs(smp[k - 1].cmd.p);
        p_max_sat = std::max(p_max_sat, std::abs(u.p));
      }
    }
    std::cout << "pid step " << amp << " deg: outward-saturated periods " << n_out << ", integrator moved in "
              << n_out_moved << " of them (" << n_moved_elsewhere << " elsewhere); |ki*integ| at saturation entry "
              << p_at_sat_entry << " V, max while saturated " << p_max_sat << " V\n";
    EXPECT_GE(n_out, 30);           // the check is not vacuous: a long outward-saturated stretch …
    EXPECT_EQ(n_out_moved, 0);      // … during which the integrator does not move,
    EXPECT_GT(n_moved_elsewhere, 0);  // while it does integrate outside it (it is not simply frozen).
    ASSERT_GE(p_at_sat_entry, 0.0);
    EXPECT_LE(p_max_sat, p_at_sat_entry + 1e-12);  // it does not grow while saturated
  }
}

// The observer's model must be driven by the command the plant got (clipped), not by the law's unclipped value:
// while saturated the two differ by up to tens of volts and the prediction diverges by thousands of rad/s.
// Bounds: x̂2 error while saturated measured 29.8 rad/s (full) / 25.7 rad/s (reduced) at motor speeds up to
// ≈ 700 rad/s (the remaining error is the armature inductance the observer model leaves out); asserted 60 rad/s
// (≈ 2× measured; the mutant gives ≥ 1900). x̂1 (full order): measured 0.018 rad motor, i.e. the pot quantisation
// (½ LSB = 0.015 rad motor side); asserted 2 LSB = 0.06 rad (mutant 2.4 rad). Reduced order: x̂1 is the measurement
// (asserted equal to it, and within 1 LSB of the truth).
TEST(SaturatedStep, ObserverPredictsWithTheAppliedCommand) {
  const auto pp = card();
  const double lsb = pot_lsb_motor(pp);
  for (const Case& c : cases()) {
    if (c.name != "robust_observer") continue;
    const bool full = c.params.at("variant") == "full";
    for (const double amp : {kStepDeg, -kStepDeg}) {
      SCOPED_TRACE(c.label + " step " + std::to_string(amp) + " deg");
      const StepRun& s = run_step(c, amp);
      double e1_sat = 0.0, e2_sat = 0.0, e1_all = 0.0, e2_all = 0.0, w_peak = 0.0;
      long n_sat = 0;
      for (const auto& x : s.result.samples) {
        ASSERT_TRUE(finite(x));
        const double e1 = std::abs(x.cmd.xhat1 - x.theta_m), e2 = std::abs(x.cmd.xhat2 - x.omega_m);
        e1_all = std::max(e1_all, e1);
        e2_all = std::max(e2_all, e2);
        w_peak = std::max(w_peak, std::abs(x.omega_m));
        if (x.saturated) {
          ++n_sat;
          e1_sat = std::max(e1_sat, e1);
          e2_sat = std::max(e2_sat, e2);
        }
      }
      std::cout << c.label << " step " << amp << " deg: " << n_sat << " saturated periods, max |xhat1 - theta_m| "
                << e1_sat << " rad (whole run " << e1_all << "), max |xhat2 - omega_m| " << e2_sat
                << " rad/s (whole run " << e2_all << "), peak |omega_m| " << w_peak << " rad/s; pot LSB " << lsb
                << " rad motor\n";
      EXPECT_GE(n_sat, 30);
      EXPECT_GT(w_peak, 300.0);  // the saturated edge really drives the motor fast
      EXPECT_LT(e2_sat, 60.0);
      EXPECT_LT(e2_all, 60.0);
      EXPECT_LT(e1_sat, (full ? 2.0 : 1.0) * lsb);
      EXPECT_LT(e1_all, (full ? 2.0 : 1.0) * lsb);
      if (!full) {
        for (const auto& x : s.result.samples) ASSERT_EQ(x.cmd.xhat1, x.y_theta_m) << "t=" << x.t;
      }
    }
  }
}
