// The real-time methods allocate nothing: finhil::test_alloc's replaced global operator new counts this thread's
// allocations while an AllocGuard lives (Drake LimitMalloc style).
#include <gtest/gtest.h>

#include "finhil/plant/disturbance_schedule.hpp"
#include "finhil/plant/fin_actuator.hpp"
#include "finhil/test/alloc_guard.hpp"

namespace fp = finhil::plant;

TEST(PlantAlloc, CounterWorks) {
  finhil::test::AllocGuard guard;
  auto* v = new int(3);
  EXPECT_EQ(guard.count(), 1u);
  delete v;
}

TEST(PlantAlloc, StepSensorsAndScheduleAllocateNothing) {
  fp::PlantParams p;
  p.extras.viscous_friction = 1e-5;
  p.extras.coulomb_friction = 1e-3;
  p.extras.backlash = 0.005;
  p.extras.end_stops = true;
  p.extras.amplifier_lag_tau = 1e-4;
  p.pot.noise_sigma = 1e-3;
  p.tach.noise_sigma = 1e-2;
  p.tach.ripple_amplitude = 0.01;
  const fp::FinActuator plant(p);
  const fp::FinActuator plant_eq12([] { fp::PlantParams q; q.L = 0.0; return q; }());
  fp::Sensors sensors(p.pot, p.tach, p.gear(), 3);
  const fp::DisturbanceSchedule sched(p.load, {{0.01, fp::LoadModel::kEq15, {0.1, 0, 0.001, 0, 0}, 1.0}},
                                      {{0.005, 18.0, 0.01}});
  fp::PlantState x = plant.initial_state(), y = plant_eq12.initial_state();
  fp::PlantOutputs o;
  fp::SensorFaults f;
  f.pot_noise_burst_sigma = 0.01;
  finhil::test::AllocGuard guard;
  for (int k = 0; k < 2000; ++k) {
    const fp::Disturbance d = sched.at(x.t);
    plant.step(x, 3.0, d, &o);
    plant_eq12.step(y, 3.0, d, nullptr);
    if (k % 50 == 0) {
      if (k == 1000) sensors.set_faults(f);
      const fp::PotReading r = sensors.sample_pot(x);
      const fp::TachReading t = sensors.sample_tach(x);
      ASSERT_GE(r.angle + t.omega_m, -1e9);
    }
  }
  plant.advance(x, 1.05e-3, -2.0, sched.at(x.t), &o);
  (void)plant.evaluate(x, 1.0, sched.at(x.t));
  plant.advance_steps(x, 50, 1.0, sched.at(x.t));
  plant.advance_steps(x, 50, 1.0, sched.at(x.t), &o);
  const auto n = guard.count();
  EXPECT_EQ(n, 0u) << "real-time path allocated " << n << " times";
  EXPECT_GT(x.t, 0.04);
}

TEST(PlantAlloc, ExponentialIntegratorAllocatesNothing) {
  for (int variant = 0; variant < 3; ++variant) {
    fp::PlantParams p;
    p.integrator = fp::Integrator::kExponential;
    if (variant == 1) p.L = 0.0;
    if (variant == 2) {
      p.extras.amplifier_lag_tau = 1e-4;
      p.load.model = fp::LoadModel::kEq15;
    }
    const fp::FinActuator plant(p);  // setup (may allocate)
    ASSERT_TRUE(plant.uses_exponential());
    const fp::Disturbance d = plant.nominal_disturbance();
    fp::PlantState x = plant.initial_state(0.1);
    fp::PlantOutputs o;
    finhil::test::AllocGuard guard;
    for (int k = 0; k < 100; ++k) {
      plant.advance_steps(x, 50, k % 2 ? 2.0 : -1.0, d);
      plant.step(x, 1.0, d);
      plant.advance(x, 1e-3, 0.5, d);
    }
    plant.step(x, 1.0, d, &o);
    const auto n = guard.count();
    EXPECT_EQ(n, 0u) << "exponential path allocated " << n << " times (variant " << variant << ")";
  }
}
