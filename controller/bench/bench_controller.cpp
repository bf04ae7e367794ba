// Controller update cost and in-process closed-loop speed (Google Benchmark).
#include <benchmark/benchmark.h>

#include <cmath>

#include "finhil/controller/certificate.hpp"
#include "finhil/sim/closed_loop.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
using namespace finhil::sim;
namespace plant = finhil::plant;

namespace {
plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }

void BM_Update(benchmark::State& st, const std::string& name, const ParamMap& params) {
  const auto pp = card();
  auto c = make_controller(name, pp, params, 1e-3, paper_reference(RefAxis::kFin));
  const ReferenceGenerator gen(paper_reference(RefAxis::kFin), pp.gear());
  int k = 0;
  for (auto _ : st) {
    const double t = (k % 2000) * 1e-3;
    Measurement m{t, 8.0 * std::sin(18.85 * t), true, 150.0 * std::cos(18.85 * t), true};
    const RefSample r = gen.motor(t);
    benchmark::DoNotOptimize(c->update(m, r));
    ++k;
  }
}

void BM_PaperLoop(benchmark::State& st, const std::string& name, plant::Integrator integ) {
  auto pp = card();
  pp.dt = 1e-5;  // 10 µs plant step
  pp.integrator = integ;
  const Reference ref = paper_reference(RefAxis::kFin);
  const ReferenceGenerator gen(ref, pp.gear());
  auto c = make_controller(name, pp, {}, 1e-3, ref);
  LoopConfig cfg;
  cfg.duration = 2.0;
  cfg.record = false;
  double sim = 0.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(run_closed_loop(pp, *c, gen, cfg));
    sim += cfg.duration;
  }
  st.counters["sim_s_per_wall_s"] = benchmark::Counter(sim, benchmark::Counter::kIsRate);
}
}  // namespace

// The sampled-data certificate of the default full-state design (fin axis, reference card): the proof alone,
// without the design-time memo (the requirement: < 2 s per design).
void BM_CertifyFullState(benchmark::State& st) {
  const plant::PlantParams pp = plant::load_plant_card("config/plant/reference_fin.yaml");
  const Design d = make_design("robust_full_state", pp, {}, 1e-3, paper_reference(RefAxis::kFin));
  const double limit = pp.theta_L_max / d.gear;
  double bound = 0.0;
  for (auto _ : st) {
    const EllipseCertificate E = detail::certify_full_state_uncached(d.sampled.loop, limit);
    bound = E.bound_motor_rad;
    st.SetLabel(E.exists ? "proved" : E.reason);
    benchmark::DoNotOptimize(bound);
  }
  st.counters["bound_fin_deg"] = bound * d.gear * 180.0 / 3.14159265358979323846;
  st.counters["design_bound_fin_deg"] = d.theta_L_bound_deg;
}
BENCHMARK(BM_CertifyFullState)->Unit(benchmark::kMillisecond)->Iterations(3);

// The augmented certificates (observer: tracking + prediction error; output: tracking error + derivative filter)
// on the motor axis of the reference card, where both are proved: the whole design, i.e. the fixed point between
// the set's extent and the rho range it assumes, every round a shape search and a proof (not memoised).
void BM_CertifyAugmented(benchmark::State& st, const std::string& name, const ParamMap& params) {
  const plant::PlantParams pp = plant::load_plant_card("config/plant/reference_fin.yaml");
  double bound = 0.0, compute = 0.0;
  for (auto _ : st) {
    const Design d = make_design(name, pp, params, 1e-3, paper_reference(RefAxis::kMotor));
    bound = d.certificate == CertificateKind::kSampledEllipsoid ? d.theta_L_bound_deg : -1.0;
    compute = d.sampled.compute_s;
    st.SetLabel(d.certificate == CertificateKind::kSampledEllipsoid ? "proved" : d.certificate_note.substr(0, 60));
    benchmark::DoNotOptimize(bound);
  }
  st.counters["bound_fin_deg"] = bound;
  st.counters["compute_s"] = compute;
}
void BM_CertifyObserver(benchmark::State& st) { BM_CertifyAugmented(st, "robust_observer", {}); }
void BM_CertifyObserverReduced(benchmark::State& st) { BM_CertifyAugmented(st, "robust_observer", {{"variant", "reduced"}}); }
void BM_CertifyOutput(benchmark::State& st) { BM_CertifyAugmented(st, "robust_output", {}); }
// With the 3-state (inductance) bound's own fixed point, as `finhil design --param inductance_bound=1` computes it.
void BM_CertifyObserverInductance(benchmark::State& st) {
  BM_CertifyAugmented(st, "robust_observer", {{"inductance_bound", "1"}});
}
BENCHMARK(BM_CertifyObserver)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_CertifyObserverReduced)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_CertifyOutput)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_CertifyObserverInductance)->Unit(benchmark::kMillisecond)->Iterations(3);

BENCHMARK_CAPTURE(BM_Update, pid, std::string("pid"), ParamMap{});
BENCHMARK_CAPTURE(BM_Update, robust_full_state, std::string("robust_full_state"), ParamMap{});
BENCHMARK_CAPTURE(BM_Update, robust_output, std::string("robust_output"), ParamMap{});
BENCHMARK_CAPTURE(BM_Update, robust_observer_full, std::string("robust_observer"), ParamMap{});
BENCHMARK_CAPTURE(BM_Update, robust_observer_reduced, std::string("robust_observer"), ParamMap{{"variant", "reduced"}});
BENCHMARK_CAPTURE(BM_PaperLoop, pid_rk4, std::string("pid"), plant::Integrator::kRk4)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, pid_exponential, std::string("pid"), plant::Integrator::kExponential)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, robust_full_state_rk4, std::string("robust_full_state"), plant::Integrator::kRk4)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, robust_full_state_exponential, std::string("robust_full_state"), plant::Integrator::kExponential)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, robust_output_rk4, std::string("robust_output"), plant::Integrator::kRk4)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, robust_output_exponential, std::string("robust_output"), plant::Integrator::kExponential)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, robust_observer_rk4, std::string("robust_observer"), plant::Integrator::kRk4)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperLoop, robust_observer_exponential, std::string("robust_observer"), plant::Integrator::kExponential)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
