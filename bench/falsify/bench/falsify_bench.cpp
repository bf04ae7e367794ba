// In-process speed of `finhil bench falsify`: one 2 s paper-scenario evaluation (reference fin card,
// robust_full_state, 5 deg 3 Hz sine on the fin, 1 kHz control, a 4-point U(t) ramp through the box) per plant
// step choice (counter sim_s_per_cpu_s: simulated seconds per CPU second of the thread; the issue asks >= 1000
// per core), and whole random searches at -j 1 / -j 2 (sim_s_per_wall_s, wall time: -j 2 >= 1.8x -j 1 on a
// machine with two free cores). Numbers quoted in docs/falsify.md.
// Run: build/bin/finhil_falsify_bench [--benchmark_filter=...]   (the designs are made before the timed loops)
#include <benchmark/benchmark.h>

#include <ctime>

#include <map>
#include <memory>
#include <stdexcept>
#include <string>

#include "finhil/bench/scenario.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/falsify/evaluate.hpp"
#include "finhil/falsify/falsify.hpp"

namespace fb = finhil::bench;
namespace ff = finhil::falsify;

namespace {

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const fb::RunSpec& scenario(const std::string& name) {
  static const fb::Suite s = fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/bench/falsify/tests/data/falsify_test.yaml");
  for (const auto& r : s.runs)
    if (r.plan.scenario == name) return r;
  throw std::runtime_error("falsify_test.yaml: no scenario " + name);
}

const ff::Evaluator& evaluator(const std::string& name) {
  static std::map<std::string, std::unique_ptr<ff::Evaluator>> ev;
  auto& e = ev[name];
  if (!e) e = std::make_unique<ff::Evaluator>(scenario(name));
  return *e;
}

// A point with U(t) ramping through the box (10 -> 20 -> 12 -> 18 m/s) and d1, d2 inside it.
fb::RunSpec ramp_point(const std::string& name) {
  const fb::RunSpec& base = scenario(name);
  return fb::apply_search_point(base, *base.search, ff::to_physical(base.search->dims(), {0.7, 0.3, 0.0, 1.0, 0.2, 0.8}));
}

void evaluate(benchmark::State& st, const std::string& name) {
  const ff::Evaluator& ev = evaluator(name);
  const fb::RunSpec run = ramp_point(name);
  double sim = 0.0;
  for (auto _ : st) {
    const ff::Evaluation e = ev.evaluate(run);
    if (!e.ok) st.SkipWithError(e.error.c_str());
    sim += e.simulated_s;
    benchmark::DoNotOptimize(e.cert_margin);
  }
  // Per core: simulated seconds per CPU second of the evaluating thread (not slowed by other processes).
  st.counters["sim_s_per_cpu_s"] = benchmark::Counter(sim, benchmark::Counter::kIsRate);
}
void BM_Evaluate_Rk4_20us(benchmark::State& st) { evaluate(st, "full_state_box_flow"); }
void BM_Evaluate_Exp_100us(benchmark::State& st) { evaluate(st, "full_state_box_flow_exp100"); }
void BM_Evaluate_Exp_250us(benchmark::State& st) { evaluate(st, "full_state_box_flow_exp250"); }

// A whole seeded random search (budget 64: 8 batches of 8) on `-j range(0)` threads; wall time.
void BM_Search_Exp_250us(benchmark::State& st) {
  const std::string name = "full_state_box_flow_exp250";
  const fb::RunSpec& base = scenario(name);
  const ff::Evaluator& ev = evaluator(name);
  ff::Options o;
  o.search = "random";
  o.budget = 64;
  o.seed = 3;
  o.jobs = static_cast<unsigned>(st.range(0));
  double sim = 0.0, cpu = 0.0, wall = 0.0;
  for (auto _ : st) {
    const double c0 = process_cpu_s();
    const ff::Result r = ff::falsify(base, *base.search, ev, o);
    cpu += process_cpu_s() - c0;
    wall += r.wall_s;
    sim += r.simulated_s;
  }
  st.counters["sim_s_per_wall_s"] = benchmark::Counter(sim, benchmark::Counter::kIsRate);
  // CPU seconds of all threads per simulated second (the code's cost: equal at -j 1 and -j 2 when nothing is
  // serialised) and CPU / wall (the cores the search really got: < 2 at -j 2 on a loaded machine).
  st.counters["cpu_s_per_sim_s"] = cpu / sim;
  st.counters["cores_used"] = cpu / wall;
}

}  // namespace

BENCHMARK(BM_Evaluate_Rk4_20us)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evaluate_Exp_100us)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Evaluate_Exp_250us)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Search_Exp_250us)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
