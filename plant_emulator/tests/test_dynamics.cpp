// Dynamics of finhil::plant::FinActuator: eq. (12) closed form, L → 0 convergence, RK4 order, energy
// balance, and each extra (friction, backlash, end stops, amplifier lag, saturation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "finhil/plant/fin_actuator.hpp"

namespace fp = finhil::plant;

namespace {

fp::Disturbance no_load() {
  fp::Disturbance d;
  d.d = {0.0, 0.0, 0.0, 0.0, 0.0};
  d.U = 15.0;
  return d;
}

fp::PlantParams ideal_L0() {
  fp::PlantParams p;
  p.L = 0.0;
  return p;
}

// ω(t) of eq. (12) with T_L = 0 and a constant u_c from rest: first order, τ = I_eq R_c / (K_t K_e).
struct FirstOrder {
  double w_ss, tau;
  explicit FirstOrder(const fp::PlantParams& p, double u_c)
      : w_ss(p.K_a * u_c / p.K_e), tau(p.I_eq() * p.R_c / (p.K_t * p.K_e)) {}
  [[nodiscard]] double omega(double t) const { return w_ss * (1.0 - std::exp(-t / tau)); }
  [[nodiscard]] double theta(double t) const { return w_ss * (t - tau * (1.0 - std::exp(-t / tau))); }
};

}  // namespace

TEST(PlantDynamics, Eq12StepMatchesClosedFormFirstOrderResponse) {
  const fp::PlantParams p = ideal_L0();
  const fp::FinActuator plant(p);
  const double u_c = 3.0;
  const FirstOrder ref(p, u_c);
  fp::PlantState x = plant.initial_state();
  const auto d = no_load();
  double max_rel = 0.0;
  for (int k = 1; k <= 2500; ++k) {  // 50 ms ≈ 9 τ
    plant.step(x, u_c, d);
    const double t = k * p.dt;
    EXPECT_DOUBLE_EQ(x.t, t) << k;
    max_rel = std::max(max_rel, std::fabs(x.omega_m - ref.omega(t)) / ref.w_ss);
    // Algebraic current of eq. (12): i_a = (u − K_e ω)/R_c exactly.
    ASSERT_EQ(x.i_a, (p.K_a * u_c - p.K_e * x.omega_m) / p.R_c);
    ASSERT_EQ(x.theta_L, p.gear() * x.theta_m);
  }
  EXPECT_LT(max_rel, 1e-6);
  EXPECT_NEAR(x.theta_m, ref.theta(x.t), 1e-6 * std::fabs(ref.theta(x.t)));
  std::printf("eq.(12) step: max |ω − ω_ref| / ω_ss = %.3e over 50 ms at dt = 20 µs\n", max_rel);
}

TEST(PlantDynamics, InductanceConvergesToEq12AsLGoesToZero) {
  const double u_c = 3.0;
  const FirstOrder ref(ideal_L0(), u_c);
  std::vector<double> errs;
  for (double L : {1e-4, 1e-5, 1e-6, 1e-7}) {
    fp::PlantParams p;
    p.L = L;
    p.dt = std::min(2e-5, L / p.R_c / 20.0);  // resolve τ_e
    const fp::FinActuator plant(p);
    fp::PlantState x = plant.initial_state();
    const auto d = no_load();
    double err = 0.0;
    const double T = 0.02;
    while (x.t < T - 0.5 * p.dt) {
      plant.step(x, u_c, d);
      err = std::max(err, std::fabs(x.omega_m - ref.omega(x.t)) / ref.w_ss);
    }
    std::printf("L = %.0e H: max |ω − ω_eq12| / ω_ss = %.3e\n", L, err);
    errs.push_back(err);
  }
  for (std::size_t i = 1; i < errs.size(); ++i) {
    EXPECT_LT(errs[i], errs[i - 1] / 5.0) << "not converging at index " << i;
  }
  EXPECT_LT(errs.back(), 1e-4);
}

TEST(PlantDynamics, Rk4IsFourthOrderAndDefaultDtIsAccurate) {
  // Reference: dt = 1 µs. Nonlinear run: L > 0, eq. (14) load, command +4 V then −2 V at 10 ms; compared on a
  // common 80 µs grid over the whole run, transients included (the current rises with τ_e = L/R_c = 274 µs).
  struct Traj {
    std::vector<double> w, i;
  };
  auto run = [](double dt) {
    fp::PlantParams p;
    p.dt = dt;
    const fp::FinActuator plant(p);
    fp::PlantState x = plant.initial_state();
    const auto d = plant.nominal_disturbance();
    Traj tr;
    for (int k = 0; k < 250; ++k) {
      plant.advance(x, 80e-6, k < 125 ? 4.0 : -2.0, d);
      tr.w.push_back(x.omega_m);
      tr.i.push_back(x.i_a);
    }
    return tr;
  };
  const Traj ref = run(1e-6);
  double w_scale = 0.0, i_scale = 0.0;
  for (std::size_t k = 0; k < ref.w.size(); ++k) {
    w_scale = std::max(w_scale, std::fabs(ref.w[k]));
    i_scale = std::max(i_scale, std::fabs(ref.i[k]));
  }
  std::vector<double> errs;
  std::printf("   dt [µs]  dt/τ_e   max|Δω_m|/max|ω_m|   max|Δi_a|/max|i_a|   (vs dt = 1 µs, 20 ms run)\n");
  for (double dt : {80e-6, 40e-6, 20e-6, 10e-6}) {
    const Traj tr = run(dt);
    double ew = 0.0, ei = 0.0;
    for (std::size_t k = 0; k < ref.w.size(); ++k) {
      ew = std::max(ew, std::fabs(tr.w[k] - ref.w[k]) / w_scale);
      ei = std::max(ei, std::fabs(tr.i[k] - ref.i[k]) / i_scale);
    }
    std::printf("   %6.1f   %5.3f      %.3e            %.3e\n", dt * 1e6, dt / (0.082e-3 / 0.299), ew, ei);
    errs.push_back(ei);
  }
  for (std::size_t i = 1; i < errs.size(); ++i) {
    const double ratio = errs[i - 1] / errs[i];
    EXPECT_GT(ratio, 10.0) << "halving dt should gain ~16x (RK4); got " << ratio;
  }
  EXPECT_LT(errs[2], 1e-5);  // dt = 20 µs: current within 10 ppm of full scale
}

TEST(PlantDynamics, AdvanceDoesWholeStepsAndShortensOnlyTheRemainder) {
  const fp::PlantParams p;
  const fp::FinActuator plant(p);
  const auto d = plant.nominal_disturbance();
  fp::PlantState a = plant.initial_state(), b = plant.initial_state();
  plant.advance(a, 1e-3, 2.0, d);  // 50 steps
  for (int k = 0; k < 50; ++k) plant.step(b, 2.0, d);
  EXPECT_EQ(a.omega_m, b.omega_m);
  EXPECT_EQ(a.i_a, b.i_a);
  EXPECT_DOUBLE_EQ(a.t, 1e-3);
  // A non-multiple duration lands exactly on t0 + duration.
  fp::PlantState c = plant.initial_state();
  plant.advance(c, 1.05e-4, 2.0, d);
  EXPECT_DOUBLE_EQ(c.t, 1.05e-4);
  fp::PlantState e = plant.initial_state();
  for (int k = 0; k < 5; ++k) plant.step(e, 2.0, d);
  plant.step_h(e, 2.0, d, 5e-6, nullptr);
  EXPECT_NEAR(c.omega_m, e.omega_m, 1e-12);
}

TEST(PlantDynamics, LoadTorqueFollowsEq13To15AndOpposesMotion) {
  const double q = 0.5 * 1025.0 * 0.02 * 15.0 * 15.0;
  const std::array<double, 5> d{0.0756, -0.6710, 0.01, 0.02, 0.003};
  EXPECT_DOUBLE_EQ(fp::load_torque(fp::LoadModel::kEq14, d, 0.1, 5.0, 1025.0, 0.02, 15.0),
                   (0.0756 * 0.1 - 0.6710 * 0.001) * q);
  EXPECT_DOUBLE_EQ(fp::load_torque(fp::LoadModel::kEq15, d, 0.1, 2.0, 1025.0, 0.02, 15.0),
                   (0.0756 * 0.1 - 0.6710 * 0.01 + 0.01 * 2.0 + 0.02 * 4.0 + 0.003) * q);
  // Sign per eq. (12): a positive fin angle gives a positive T_L that decelerates the motor.
  fp::PlantParams p = ideal_L0();
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state(0.1);
  const auto dist = plant.nominal_disturbance();
  const fp::PlantOutputs o = plant.evaluate(x, 0.0, dist);
  EXPECT_GT(o.T_L, 0.0);
  plant.step(x, 0.0, dist);
  EXPECT_LT(x.omega_m, 0.0);
  // I_eq ω̇ = −K1 K2 T_L at rest with u_c = 0 (first step; back-EMF braking changes it by ~0.2 %).
  EXPECT_NEAR(x.omega_m / p.dt, -p.gear() * o.T_L / p.I_eq(), 5e-3 * std::fabs(p.gear() * o.T_L / p.I_eq()));
  // Extra torque adds to the load.
  fp::Disturbance d2 = dist;
  d2.extra_torque = 3.0;
  EXPECT_DOUBLE_EQ(plant.evaluate(x, 0.0, d2).T_L - plant.evaluate(x, 0.0, dist).T_L, 3.0);
}

namespace {

struct EnergyTotals {
  double el = 0, cu = 0, fr = 0, load = 0, stop = 0, gear = 0;
};

// Runs a varying command with the plant's integrals and, independently, trapezoidal sums of the powers.
void energy_run(const fp::PlantParams& p, double T, EnergyTotals& plant_e, EnergyTotals& trap, double& dE,
                bool check_stop_contact = false) {
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state();
  const fp::Disturbance d = plant.nominal_disturbance();
  const double E0 = plant.stored_energy(x);
  auto powers = [&](const fp::PlantState& s, double u_c, EnergyTotals& pw) {
    const fp::PlantOutputs o = plant.evaluate(s, u_c, d);
    // With L = 0 the current is algebraic: it jumps with the held command at the step boundary.
    const double i = p.L > 0.0 ? s.i_a : (o.u - p.K_e * s.omega_m) / p.R_c;
    pw.el = o.u * i;
    pw.cu = p.R_c * i * i;
    const double Tf = p.extras.viscous_friction * s.omega_m +
                      p.extras.coulomb_friction * std::tanh(s.omega_m / p.extras.coulomb_velocity_scale);
    pw.fr = Tf * s.omega_m;
    pw.load = fp::load_torque(d.model, d.d, s.theta_L, s.omega_L, p.load.rho_f, p.load.A_R, d.U) * s.omega_L;
  };
  bool touched = false;
  const auto n = static_cast<long>(std::llround(T / p.dt));
  for (long k = 0; k < n; ++k) {
    const double t = x.t;
    const double u_c = 6.0 * std::sin(2.0 * 3.14159265358979 * 10.0 * t) + 2.0;  // ZOH within the step
    EnergyTotals p0{}, p1{};
    fp::PlantState x0 = x;
    if (!p.extras.end_stops) {  // lag/stops make the endpoint powers not step-local; skip the trapezoid
      powers(x0, u_c, p0);
    }
    fp::PlantOutputs o;
    plant.step(x, u_c, d, &o);
    touched = touched || o.at_end_stop;
    if (!p.extras.end_stops) {
      powers(x, u_c, p1);
      trap.el += 0.5 * p.dt * (p0.el + p1.el);
      trap.cu += 0.5 * p.dt * (p0.cu + p1.cu);
      trap.fr += 0.5 * p.dt * (p0.fr + p1.fr);
      trap.load += 0.5 * p.dt * (p0.load + p1.load);
    }
    plant_e.el += o.e_electrical;
    plant_e.cu += o.e_copper;
    plant_e.fr += o.e_friction;
    plant_e.load += o.e_load;
    plant_e.stop += o.e_stop;
    plant_e.gear += o.e_backlash;
  }
  if (check_stop_contact) {
    EXPECT_TRUE(touched) << "the run never reached an end stop";
  }
  dE = plant.stored_energy(x) - E0;
}

}  // namespace

TEST(PlantEnergy, BalanceClosesWithLoadAndFriction) {
  fp::PlantParams p;  // L > 0, eq. (14) load
  p.extras.viscous_friction = 2.0e-5;
  p.extras.coulomb_friction = 5.0e-3;
  EnergyTotals e, tr;
  double dE = 0.0;
  energy_run(p, 0.3, e, tr, dE);
  const double residual = e.el - (e.cu + e.fr + e.load + dE);
  std::printf("energy [J]: in %.9g = copper %.9g + friction %.9g + load %.9g + Δstored %.9g; residual %.3e\n", e.el,
              e.cu, e.fr, e.load, dE, residual);
  EXPECT_GT(e.fr, 1e-3 * e.el);
  EXPECT_GT(std::fabs(e.load), 1e-4 * e.el);
  EXPECT_LT(std::fabs(residual), 1e-8 * e.el);
  // The test's own trapezoidal integrals of the powers agree with the plant's RK4 quadratures (O(dt²)).
  EXPECT_NEAR(tr.el, e.el, 1e-4 * e.el);
  EXPECT_NEAR(tr.cu, e.cu, 1e-4 * e.el);
  EXPECT_NEAR(tr.fr, e.fr, 1e-4 * e.el);
  EXPECT_NEAR(tr.load, e.load, 1e-4 * e.el);
  EXPECT_LT(std::fabs(tr.el - (tr.cu + tr.fr + tr.load + dE)), 1e-4 * e.el);
}

TEST(PlantEnergy, BalanceClosesWithEq12) {
  fp::PlantParams p = ideal_L0();
  p.extras.viscous_friction = 1.0e-5;
  EnergyTotals e, tr;
  double dE = 0.0;
  energy_run(p, 0.2, e, tr, dE);
  EXPECT_LT(std::fabs(e.el - (e.cu + e.fr + e.load + dE)), 1e-8 * e.el);
  EXPECT_LT(std::fabs(tr.el - (tr.cu + tr.fr + tr.load + dE)), 1e-4 * e.el);
}

TEST(PlantEnergy, BalanceClosesWithBacklashEndStopsAndLag) {
  fp::PlantParams p;
  p.extras.backlash = 0.01;
  p.extras.end_stops = true;
  p.theta_L_max = 0.05;  // reached by the ±8 V command
  p.extras.amplifier_lag_tau = 2e-4;
  p.extras.viscous_friction = 1e-5;
  EnergyTotals e, tr;
  double dE = 0.0;
  energy_run(p, 0.3, e, tr, dE, /*check_stop_contact=*/true);
  const double residual = e.el - (e.cu + e.fr + e.load + e.stop + e.gear + dE);
  std::printf("energy [J] (backlash+stops): in %.9g, stop %.3g, gear %.3g, residual %.3e\n", e.el, e.stop, e.gear,
              residual);
  EXPECT_GT(e.stop, 0.0);
  EXPECT_GT(e.gear, 0.0);
  EXPECT_LT(std::fabs(residual), 3e-6 * e.el);  // contacts are C0 in the force: lower order locally
}

TEST(PlantExtras, ViscousFrictionSetsTheSteadySpeed) {
  fp::PlantParams p;
  p.extras.viscous_friction = 1e-4;
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state();
  plant.advance(x, 0.2, 2.0, no_load());
  const double w_ss = p.K_t * p.K_a * 2.0 / (p.K_t * p.K_e + p.R_c * p.extras.viscous_friction);
  EXPECT_NEAR(x.omega_m, w_ss, 1e-6 * w_ss);
  EXPECT_LT(x.omega_m, p.K_a * 2.0 / p.K_e * 0.99);  // it does slow the motor
}

TEST(PlantExtras, CoulombFrictionSteadySpeedAndBreakaway) {
  fp::PlantParams p;
  p.extras.coulomb_friction = 0.02;
  const fp::FinActuator plant(p);
  // Running: K_t (u − K_e ω)/R_c = T_c tanh(ω/ω_s) → solve by bisection.
  const double u = p.K_a * 2.0;
  double lo = 0.0, hi = u / p.K_e;
  for (int i = 0; i < 200; ++i) {
    const double m = 0.5 * (lo + hi);
    const double f = p.K_t * (u - p.K_e * m) / p.R_c - p.extras.coulomb_friction * std::tanh(m / p.extras.coulomb_velocity_scale);
    (f > 0 ? lo : hi) = m;
  }
  fp::PlantState x = plant.initial_state();
  plant.advance(x, 0.2, 2.0, no_load());
  EXPECT_NEAR(x.omega_m, lo, 1e-6 * lo);
  EXPECT_LT(x.omega_m, u / p.K_e - 0.5);  // differs from the frictionless speed
  // Below breakaway (stall torque < T_c) the motor creeps at a speed below ω_s (smooth stiction).
  const double uc_small = 0.5 * p.extras.coulomb_friction * p.R_c / p.K_t / p.K_a;
  fp::PlantState y = plant.initial_state();
  plant.advance(y, 0.2, uc_small, no_load());
  EXPECT_LT(std::fabs(y.omega_m), p.extras.coulomb_velocity_scale);
  EXPECT_GT(y.omega_m, 0.0);
}

TEST(PlantExtras, NoBacklashMeansRigidGearExactly) {
  const fp::PlantParams p;
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state(0.02);
  for (int k = 0; k < 1000; ++k) {
    plant.step(x, 5.0 * std::sin(k * 0.01), plant.nominal_disturbance());
    ASSERT_EQ(x.theta_L, p.gear() * x.theta_m);
    ASSERT_EQ(x.omega_L, p.gear() * x.omega_m);
  }
}

TEST(PlantExtras, BacklashDeadZoneAndMeshCompliance) {
  fp::PlantParams p;
  p.extras.backlash = 0.02;  // 1.15° at the fin
  const fp::FinActuator plant(p);
  fp::Disturbance d = no_load();
  // 1) Inside the dead zone the fin does not move: slowly turn the motor by less than b/2 at the fin.
  fp::PlantState x = plant.initial_state();
  while (p.gear() * x.theta_m < 0.4 * p.extras.backlash) {
    plant.step(x, 0.05, d);
    ASSERT_EQ(x.theta_L, 0.0);
  }
  // 2) Against a static fin torque (d1 spring) at equilibrium: g θ_m − θ_L = b/2 + T_L / k_mesh.
  d.d = {0.0756, 0.0, 0.0, 0.0, 0.0};
  fp::PlantParams p2 = p;
  p2.extras.viscous_friction = 1e-4;  // settle quickly
  const fp::FinActuator plant2(p2);
  fp::PlantState y = plant2.initial_state();
  plant2.advance(y, 3.0, 1.0, d);
  const double T_L = fp::load_torque(d.model, d.d, y.theta_L, 0.0, p.load.rho_f, p.load.A_R, d.U);
  EXPECT_NEAR(y.omega_L, 0.0, 1e-7);
  EXPECT_NEAR(p.gear() * y.theta_m - y.theta_L, 0.5 * p.extras.backlash + T_L / p.extras.backlash_stiffness, 1e-9);
  // 3) Reversal: lost motion. Drive negative: the fin lags the reflected motor angle by +b/2 now.
  plant2.advance(y, 3.0, -1.0, d);
  const double T2 = fp::load_torque(d.model, d.d, y.theta_L, 0.0, p.load.rho_f, p.load.A_R, d.U);
  EXPECT_LT(T2, 0.0);
  EXPECT_NEAR(p.gear() * y.theta_m - y.theta_L, -0.5 * p.extras.backlash + T2 / p.extras.backlash_stiffness, 1e-9);
}

TEST(PlantExtras, EndStopsHoldTheFinAtThetaLMax) {
  fp::PlantParams p;
  p.extras.end_stops = true;
  const fp::FinActuator plant(p);
  const fp::Disturbance d = no_load();
  fp::PlantState x = plant.initial_state();
  bool at_stop = false;
  fp::PlantOutputs o;
  for (int k = 0; k < 25000; ++k) {  // 0.5 s at full command
    plant.step(x, 10.0, d, &o);
    at_stop = at_stop || o.at_end_stop;
  }
  EXPECT_TRUE(at_stop);
  EXPECT_TRUE(o.at_end_stop);
  // Static: stall torque at the fin = k_stop · penetration.
  const double stall_fin = p.K_t * p.V_supply / p.R_c / p.gear();
  EXPECT_NEAR(x.theta_L, p.theta_L_max + stall_fin / p.extras.end_stop_stiffness, 1e-6);
  EXPECT_LT(x.theta_L - p.theta_L_max, 0.005);
  // Without stops the fin runs far past the limit.
  fp::PlantParams q;
  const fp::FinActuator free_plant(q);
  fp::PlantState y = free_plant.initial_state();
  free_plant.advance(y, 0.5, 10.0, d);
  EXPECT_GT(y.theta_L, 2.0 * q.theta_L_max);
  // And with backlash the stop acts on the fin-side state.
  fp::PlantParams r = p;
  r.extras.backlash = 0.01;
  const fp::FinActuator bl(r);
  fp::PlantState z = bl.initial_state();
  bl.advance(z, 0.5, -10.0, d);
  EXPECT_NEAR(z.theta_L, -r.theta_L_max - stall_fin / r.extras.end_stop_stiffness, 1e-5);
}

TEST(PlantExtras, AmplifierLagIsFirstOrder) {
  fp::PlantParams p;
  p.extras.amplifier_lag_tau = 5e-4;
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state();
  fp::PlantOutputs o;
  double max_err = 0.0;
  for (int k = 1; k <= 200; ++k) {
    plant.step(x, 4.0, no_load(), &o);
    const double ref = p.K_a * 4.0 * (1.0 - std::exp(-x.t / p.extras.amplifier_lag_tau));
    max_err = std::max(max_err, std::fabs(x.u_amp - ref));
    EXPECT_DOUBLE_EQ(o.u, x.u_amp);
  }
  EXPECT_LT(max_err, 1e-6 * p.K_a * 4.0);
  // Without lag u_amp is the clamped target at once.
  const fp::FinActuator nolag{fp::PlantParams{}};
  fp::PlantState y = nolag.initial_state();
  nolag.step(y, 4.0, no_load());
  EXPECT_EQ(y.u_amp, 2.4 * 4.0);
}

TEST(PlantExtras, AmplifierSaturatesOnCommandAndSupply) {
  fp::PlantParams p;
  p.V_supply = 12.0;
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state();
  fp::PlantOutputs o;
  plant.step(x, 20.0, no_load(), &o);
  EXPECT_EQ(o.u_c_applied, 10.0);
  EXPECT_EQ(o.u, 12.0);
  EXPECT_TRUE(o.saturated);
  plant.step(x, -3.0, no_load(), &o);  // 7.2 V: inside both limits
  EXPECT_EQ(o.u, -3.0 * 2.4);
  EXPECT_FALSE(o.saturated);
  plant.step(x, -6.0, no_load(), &o);  // u_c inside, supply clamps
  EXPECT_EQ(o.u, -12.0);
  EXPECT_TRUE(o.saturated);
}
