// ns per RK4 step of finhil::plant::FinActuator (L > 0 and L = 0, with and without extras) and per sensor
// sample. Run: build/bin/finhil_plant_bench  (numbers quoted in docs/plant.md).
#include <benchmark/benchmark.h>

#include "finhil/plant/disturbance_schedule.hpp"
#include "finhil/plant/fin_actuator.hpp"

namespace fp = finhil::plant;

namespace {

fp::PlantParams with_extras(fp::PlantParams p) {
  p.extras.viscous_friction = 1e-5;
  p.extras.coulomb_friction = 2e-3;
  p.extras.end_stops = true;
  p.extras.amplifier_lag_tau = 1e-4;
  return p;
}

void run_steps(benchmark::State& st, const fp::PlantParams& p, bool outputs) {
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state();
  const fp::Disturbance d = plant.nominal_disturbance();
  fp::PlantOutputs o;
  double u = 2.0;  // NOLINT
  for (auto _ : st) {
    plant.step(x, u, d, outputs ? &o : nullptr);
    u = x.theta_L > 0.1 ? -2.0 : 2.0;  // bang-bang around 0.1 rad so the state stays bounded
    benchmark::DoNotOptimize(x);
  }
  st.SetItemsProcessed(st.iterations());
}

void BM_Step_L(benchmark::State& st) { run_steps(st, fp::PlantParams{}, false); }
void BM_Step_L_Outputs(benchmark::State& st) { run_steps(st, fp::PlantParams{}, true); }
void BM_Step_L0(benchmark::State& st) {
  fp::PlantParams p;
  p.L = 0.0;
  run_steps(st, p, false);
}
void BM_Step_L_Extras(benchmark::State& st) { run_steps(st, with_extras(fp::PlantParams{}), false); }
void BM_Step_L0_Extras(benchmark::State& st) {
  fp::PlantParams p;
  p.L = 0.0;
  run_steps(st, with_extras(p), false);
}
void BM_Step_L_Extras_Backlash(benchmark::State& st) {
  fp::PlantParams p = with_extras(fp::PlantParams{});
  p.extras.backlash = 0.005;
  run_steps(st, p, false);
}

// 100 steps per call through advance_steps() (one 1 ms control period at dt = 10 µs); reported per step.
void run_period(benchmark::State& st, fp::PlantParams p) {
  p.dt = 1e-5;
  const fp::FinActuator plant(p);
  fp::PlantState x = plant.initial_state();
  const fp::Disturbance d = plant.nominal_disturbance();
  double u = 2.0;  // NOLINT
  for (auto _ : st) {
    plant.advance_steps(x, 100, u, d);
    u = x.theta_L > 0.1 ? -2.0 : 2.0;
    benchmark::DoNotOptimize(x);
  }
  st.SetItemsProcessed(st.iterations() * 100);
  st.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(st.iterations()) * 100.0,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
fp::PlantParams expo(fp::PlantParams p) {
  p.integrator = fp::Integrator::kExponential;
  return p;
}
void BM_Step_Exp_L(benchmark::State& st) { run_steps(st, expo(fp::PlantParams{}), false); }
void BM_Step_Exp_L0(benchmark::State& st) {
  fp::PlantParams p;
  p.L = 0.0;
  run_steps(st, expo(p), false);
}
void BM_Period_Rk4_L(benchmark::State& st) { run_period(st, fp::PlantParams{}); }
void BM_Period_Exp_L(benchmark::State& st) { run_period(st, expo(fp::PlantParams{})); }
void BM_Period_Exp_L0(benchmark::State& st) {
  fp::PlantParams p;
  p.L = 0.0;
  run_period(st, expo(p));
}
void BM_Period_Exp_L_Eq15_Lag(benchmark::State& st) {
  fp::PlantParams p;
  p.load.model = fp::LoadModel::kEq15;
  p.load.d = {0.0756, -0.3, 0.002, 0.0002, 0.001};
  p.extras.amplifier_lag_tau = 1e-4;
  p.extras.viscous_friction = 1e-5;
  run_period(st, expo(p));
}

void BM_SamplePot(benchmark::State& st) {
  fp::PotentiometerParams pot;
  pot.noise_sigma = 1e-3;
  fp::Sensors s(pot, {}, 0.01, 1);
  fp::PlantState x;
  x.theta_L = 0.1;
  for (auto _ : st) benchmark::DoNotOptimize(s.sample_pot(x));
}
void BM_SampleTach(benchmark::State& st) {
  fp::TachometerParams tach;
  tach.noise_sigma = 1e-2;
  tach.ripple_amplitude = 0.02;
  fp::Sensors s({}, tach, 0.01, 1);
  fp::PlantState x;
  x.omega_m = 50.0;
  x.theta_m = 1.0;
  for (auto _ : st) {
    x.theta_m += 1e-3;
    benchmark::DoNotOptimize(s.sample_tach(x));
  }
}
void BM_ScheduleAt(benchmark::State& st) {
  std::vector<fp::LoadSegment> load(8);
  std::vector<fp::FlowSegment> flow(8);
  for (int i = 0; i < 8; ++i) {
    load[static_cast<std::size_t>(i)].t_start = 0.25 * i;
    flow[static_cast<std::size_t>(i)] = {0.25 * i, 10.0 + i, 0.1};
  }
  const fp::DisturbanceSchedule s(fp::LoadParams{}, load, flow);
  double t = 0.0;
  for (auto _ : st) {
    t = t > 2.0 ? 0.0 : t + 1e-5;
    benchmark::DoNotOptimize(s.at(t));
  }
}

}  // namespace

BENCHMARK(BM_Step_L);
BENCHMARK(BM_Step_L_Outputs);
BENCHMARK(BM_Step_L0);
BENCHMARK(BM_Step_L_Extras);
BENCHMARK(BM_Step_L0_Extras);
BENCHMARK(BM_Step_L_Extras_Backlash);
BENCHMARK(BM_Step_Exp_L);
BENCHMARK(BM_Step_Exp_L0);
BENCHMARK(BM_Period_Rk4_L);
BENCHMARK(BM_Period_Exp_L);
BENCHMARK(BM_Period_Exp_L0);
BENCHMARK(BM_Period_Exp_L_Eq15_Lag);
BENCHMARK(BM_SamplePot);
BENCHMARK(BM_SampleTach);
BENCHMARK(BM_ScheduleAt);
BENCHMARK_MAIN();
