// The exponential integrator (integrator: exponential) against the RK4 reference at dt = 1 µs, its fallback
// to RK4 for non-smooth extras, advance_steps() against step(), and the card key.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/plant_card.hpp"

namespace fp = finhil::plant;

namespace {

struct Traj {
  std::vector<double> th, w, i;
};

// A closed-loop-like run: θ_L0 = 0.3 rad (strong, nonlinear eq. 14/15 load), u_c changes every 1 ms (ZOH,
// as a 1 kHz controller does: a PD-like law on the true state plus a 3 Hz sine, so the current jumps at
// every tick), 0.2 s; sampled at every 1 ms tick.
Traj run(fp::PlantParams p, double dt, fp::Integrator integ) {
  p.dt = dt;
  p.integrator = integ;
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state(0.3);
  const auto d = plant.nominal_disturbance();
  Traj tr;
  const long n = std::lround(1e-3 / dt);
  for (int k = 0; k < 200; ++k) {
    const double t = 1e-3 * k;
    const double u = 3.0 * std::sin(2.0 * 3.14159265358979 * 3.0 * t) - 0.02 * x.theta_m * 100.0 -
                     0.004 * x.omega_m;
    plant.advance_steps(x, n, u, d);
    tr.th.push_back(x.theta_m);
    tr.w.push_back(x.omega_m);
    tr.i.push_back(x.i_a);
  }
  return tr;
}

struct Err {
  double th, w, i;
};
Err rel_err(const Traj& a, const Traj& ref) {
  double sth = 0, sw = 0, si = 0, eth = 0, ew = 0, ei = 0;
  for (std::size_t k = 0; k < ref.w.size(); ++k) {
    sth = std::max(sth, std::fabs(ref.th[k]));
    sw = std::max(sw, std::fabs(ref.w[k]));
    si = std::max(si, std::fabs(ref.i[k]));
  }
  for (std::size_t k = 0; k < ref.w.size(); ++k) {
    eth = std::max(eth, std::fabs(a.th[k] - ref.th[k]));
    ew = std::max(ew, std::fabs(a.w[k] - ref.w[k]));
    ei = std::max(ei, std::fabs(a.i[k] - ref.i[k]));
  }
  return {eth / sth, ew / sw, ei / si};
}

namespace {
// Bitwise equal states (EXPECT_EQ on doubles: exact).
void expect_same_state(const fp::PlantState& a, const fp::PlantState& b, int variant) {
  EXPECT_EQ(a.theta_m, b.theta_m) << variant;
  EXPECT_EQ(a.omega_m, b.omega_m) << variant;
  EXPECT_EQ(a.i_a, b.i_a) << variant;
  EXPECT_EQ(a.u_amp, b.u_amp) << variant;
  EXPECT_EQ(a.theta_L, b.theta_L) << variant;
  EXPECT_EQ(a.omega_L, b.omega_L) << variant;
  EXPECT_EQ(a.t, b.t) << variant;
}
}  // namespace

void check_accuracy(const char* name, const fp::PlantParams& p) {
  const Traj ref = run(p, 1e-6, fp::Integrator::kRk4);
  std::printf("   %-22s dt[µs]  integrator   max|Δθ_m|/max   max|Δω_m|/max   max|Δi_a|/max  (vs RK4 at 1 µs)\n",
              name);
  for (double dt : {20e-6, 10e-6}) {
    const Err r = rel_err(run(p, dt, fp::Integrator::kRk4), ref);
    const Err e = rel_err(run(p, dt, fp::Integrator::kExponential), ref);
    std::printf("   %-22s %5.0f   rk4          %.2e        %.2e        %.2e\n", "", dt * 1e6, r.th, r.w, r.i);
    std::printf("   %-22s %5.0f   exponential  %.2e        %.2e        %.2e\n", "", dt * 1e6, e.th, e.w, e.i);
    // The exponential integrator is exact on the linear part; its error (the Taylor forcing of the slow load)
    // must be at least as small as RK4's at the same step, on every state — down to the round-off floor of
    // 200 000 steps in double (kFloor = 2e-11 relative; RK4 reaches it only without the stiff L > 0 mode).
    constexpr double kFloor = 2e-11;
    EXPECT_LE(e.th, std::max(r.th, kFloor)) << name << " dt " << dt;
    EXPECT_LE(e.w, std::max(r.w, kFloor)) << name << " dt " << dt;
    EXPECT_LE(e.i, std::max(r.i, kFloor)) << name << " dt " << dt;
    EXPECT_LT(e.w, 1e-8) << name << " dt " << dt;
  }
}

}  // namespace

TEST(PlantIntegrators, ExponentialMatchesRk4ReferenceEq14) { check_accuracy("eq14, L > 0", fp::PlantParams{}); }

TEST(PlantIntegrators, ExponentialMatchesRk4ReferenceEq15) {
  fp::PlantParams p;
  p.load.model = fp::LoadModel::kEq15;
  // d4 small: C_Q = d4 θ̇² is one-signed, a large d4 runs away at the test's speeds (ω_m up to ~900 rad/s).
  p.load.d = {0.0756, -0.3, 0.002, 0.0002, 0.001};
  check_accuracy("eq15, L > 0", p);
}

TEST(PlantIntegrators, ExponentialMatchesRk4ReferenceL0) {
  fp::PlantParams p;
  p.L = 0.0;
  check_accuracy("eq14, L = 0", p);
}

TEST(PlantIntegrators, ExponentialMatchesRk4ReferenceLagAndViscous) {
  fp::PlantParams p;
  p.extras.amplifier_lag_tau = 1e-4;
  p.extras.viscous_friction = 1e-5;
  check_accuracy("eq14, lag + viscous", p);
  p.L = 0.0;
  check_accuracy("eq14, L = 0, lag + visc", p);
}

TEST(PlantIntegrators, ExponentialCoefficientsAreTheMatrixExponential) {
  // Φ against a fine RK4-free check: Φ = e^{A dt} satisfies Φ(dt) = Φ(dt/2)², and Γ solves the ZOH response of
  // the linear system (L > 0, no load: then the exponential step is exact) — compare with RK4 at 0.1 µs.
  fp::PlantParams p;
  p.integrator = fp::Integrator::kExponential;
  p.load.U = 0.0;  // no load: purely linear
  const fp::FinActuator e(p);
  ASSERT_TRUE(e.uses_exponential());
  EXPECT_EQ(e.exp_coefficients().m, 3);
  fp::PlantParams q = p;
  q.integrator = fp::Integrator::kRk4;
  q.dt = 1e-7;
  const fp::FinActuator r(q);
  fp::PlantState a = e.initial_state(), b = r.initial_state();
  const auto d = e.nominal_disturbance();
  e.advance_steps(a, 50, 4.0, d);    // 1 ms at 20 µs
  r.advance_steps(b, 10000, 4.0, d);  // 1 ms at 0.1 µs
  EXPECT_NEAR(a.omega_m, b.omega_m, 1e-10 * std::fabs(b.omega_m));
  EXPECT_NEAR(a.i_a, b.i_a, 1e-10 * std::fabs(b.i_a));
  EXPECT_NEAR(a.theta_m, b.theta_m, 1e-10 * std::fabs(b.theta_m));
}

TEST(PlantIntegrators, NonSmoothExtrasFallBackToRk4BitForBit) {
  for (int which = 0; which < 3; ++which) {
    fp::PlantParams p;
    if (which == 0) p.extras.coulomb_friction = 2e-3;
    if (which == 1) p.extras.backlash = 0.005;
    if (which == 2) p.extras.end_stops = true;
    fp::PlantParams q = p;
    q.integrator = fp::Integrator::kExponential;
    const fp::FinActuator a(p), b(q);
    EXPECT_FALSE(b.uses_exponential()) << which;
    fp::PlantState xa = a.initial_state(0.4), xb = b.initial_state(0.4);
    const auto d = a.nominal_disturbance();
    for (int k = 0; k < 300; ++k) {
      a.step(xa, 5.0, d);
      b.step(xb, 5.0, d);
    }
    EXPECT_EQ(xa.theta_m, xb.theta_m) << which;
    EXPECT_EQ(xa.omega_m, xb.omega_m) << which;
    EXPECT_EQ(xa.i_a, xb.i_a) << which;
  }
}

TEST(PlantIntegrators, AdvanceStepsEqualsRepeatedStepBitForBit) {
  for (const auto integ : {fp::Integrator::kRk4, fp::Integrator::kExponential}) {
    for (int variant = 0; variant < 4; ++variant) {
      fp::PlantParams p;
      p.integrator = integ;
      if (variant == 1) p.L = 0.0;
      if (variant == 2) p.extras.amplifier_lag_tau = 1e-4;
      if (variant == 3) p.extras.backlash = 0.004;
      const fp::FinActuator plant(p);
      fp::PlantState a = plant.initial_state(0.1), b = plant.initial_state(0.1);
      fp::Disturbance d = plant.nominal_disturbance();
      d.extra_torque = 1.5;
      for (int tick = 0; tick < 20; ++tick) {
        const double u = tick % 3 == 0 ? 4.0 : -1.5;
        plant.advance_steps(a, 50, u, d);
        for (int k = 0; k < 50; ++k) plant.step(b, u, d);
      }
      expect_same_state(a, b, variant);
      EXPECT_DOUBLE_EQ(a.t, 20 * 50 * p.dt);
      // advance() over whole steps is the same path.
      fp::PlantState c = plant.initial_state(0.1);
      for (int tick = 0; tick < 20; ++tick) plant.advance(c, 50 * p.dt, tick % 3 == 0 ? 4.0 : -1.5, d);
      EXPECT_EQ(c.omega_m, a.omega_m) << variant;
    }
  }
}

// A disturbance that changes every step (a U(t) ramp, then an eq. 14 -> eq. 15 load change inside one call):
// advance_steps_varying() is n calls of step() bit for bit, for both integrators and the model variants.
TEST(PlantIntegrators, AdvanceStepsVaryingEqualsRepeatedStepBitForBit) {
  for (const auto integ : {fp::Integrator::kRk4, fp::Integrator::kExponential}) {
    for (int variant = 0; variant < 3; ++variant) {
      fp::PlantParams p;
      p.integrator = integ;
      if (variant == 1) p.L = 0.0;
      if (variant == 2) p.extras.amplifier_lag_tau = 1e-4;
      const fp::FinActuator plant(p);
      fp::PlantState a = plant.initial_state(0.1), b = plant.initial_state(0.1);
      std::vector<fp::Disturbance> d(150, plant.nominal_disturbance());  // > one 64-step block
      for (int tick = 0; tick < 12; ++tick) {
        for (std::size_t k = 0; k < d.size(); ++k) {
          d[k].U = 10.0 + 0.01 * static_cast<double>(tick * 150 + static_cast<int>(k));
          d[k].extra_torque = 0.2 * static_cast<double>(tick);
          if (tick >= 6 && k >= 70) {
            d[k].model = fp::LoadModel::kEq15;
            d[k].d = {0.07, -0.5, 0.01, 0.002, 0.003};
          }
        }
        const double u = tick % 3 == 0 ? 4.0 : -1.5;
        plant.advance_steps_varying(a, static_cast<long>(d.size()), u, d.data());
        for (const auto& dk : d) plant.step(b, u, dk);
      }
      expect_same_state(a, b, variant);
      EXPECT_NE(a.theta_m, plant.initial_state(0.1).theta_m);
    }
  }
}

TEST(PlantIntegrators, CardKeyIsOptionalAndValidated) {
  const fp::PlantParams ref = fp::load_plant_card("config/plant/reference_fin.yaml");
  EXPECT_EQ(ref.integrator, fp::Integrator::kRk4);  // absent → rk4
  fp::PlantParams p = ref;
  fp::apply_overrides(p, {{"integrator", "exponential"}}, "--set");
  EXPECT_EQ(p.integrator, fp::Integrator::kExponential);
  const fp::PlantParams back = fp::parse_plant_card(fp::to_yaml(p), "roundtrip");
  EXPECT_EQ(back.integrator, fp::Integrator::kExponential);
  try {
    fp::apply_overrides(p, {{"integrator", "euler"}}, "--set");
    FAIL() << "expected a PlantCardError";
  } catch (const fp::PlantCardError& e) {
    EXPECT_NE(std::string(e.what()).find("expected one of: rk4, exponential"), std::string::npos) << e.what();
  }
}
