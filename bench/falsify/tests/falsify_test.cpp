// finhil bench falsify: the search block's validation, the algorithms, the evaluator and replay.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <cstring>
#include <new>
#include <fstream>
#include <unistd.h>

#include "finhil/bench/scenario.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/falsify/evaluate.hpp"
#include "finhil/falsify/falsify.hpp"
#include "finhil/falsify/search.hpp"
#include "finhil/test/alloc_guard.hpp"

namespace fb = finhil::bench;
namespace ff = finhil::falsify;
namespace fs = std::filesystem;

namespace {
const std::string kSuite = std::string(FINHIL_SOURCE_DIR) + "/bench/falsify/tests/data/falsify_test.yaml";

const fb::Suite& suite() {
  static const fb::Suite s = fb::load_suite(kSuite);
  return s;
}
const fb::RunSpec& run(const std::string& name) {
  for (const auto& r : suite().runs)
    if (r.plan.scenario == name) return r;
  throw std::runtime_error("no scenario " + name);
}

fs::path tmpdir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("finhil_falsify_test_" + std::to_string(::getpid())) / name;
  fs::create_directories(d);
  return d;
}

/// A one-scenario suite with the given search block (YAML flow text), written to a temporary file.
std::string suite_with(const std::string& name, const std::string& search_lines) {
  const fs::path p = tmpdir("bad") / (name + ".yaml");
  std::ofstream o(p);
  o << "suite: bad\nscenarios:\n  - name: s\n    plant: {card: " << FINHIL_SOURCE_DIR << "/config/plant/reference_fin.yaml}\n"
    << "    controller: {name: robust_full_state}\n    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 3}\n"
    << "    duration_s: 2.0\n    search:\n" << search_lines;
  return p.string();
}

std::vector<fb::Diagnostic> diags_of(const std::string& path) {
  try {
    (void)fb::load_suite(path);
  } catch (const fb::ScenarioError& e) {
    return e.diagnostics();
  }
  return {};
}
}  // namespace

TEST(FalsifySearchBlock, ParsesTheDimensionsInOrder) {
  const fb::RunSpec& r = run("full_state_box_flow");
  ASSERT_TRUE(r.search);
  const auto dims = r.search->dims();
  ASSERT_EQ(dims.size(), 6u);
  EXPECT_EQ(dims[0].name, "d1");
  EXPECT_EQ(dims[1].name, "d2");
  EXPECT_EQ(dims[2].name, "U(t)[0]");
  EXPECT_EQ(dims[5].name, "U(t)[3]");
  EXPECT_DOUBLE_EQ(dims[2].lo, 10.0);
  EXPECT_DOUBLE_EQ(dims[2].hi, 20.0);
  // U(t) through 4 points: a step to U0 at 0, then three ramps ending at T/3, 2T/3, T.
  const fb::RunSpec w = fb::apply_search_point(r, *r.search, {0.05, -0.5, 11, 19, 12, 18});
  ASSERT_EQ(w.plan.flow.size(), 4u);
  EXPECT_DOUBLE_EQ(w.plan.flow[0].u_mps, 11);
  EXPECT_DOUBLE_EQ(w.plan.flow[3].u_mps, 18);
  EXPECT_NEAR(w.plan.flow[3].t_start_s + w.plan.flow[3].ramp_s, 2.0, 1e-12);
  for (const auto& l : w.plan.load) EXPECT_DOUBLE_EQ(l.d[0], 0.05);
}

struct BadCase {
  const char* name;
  const char* lines;
  int line, column;
  const char* key;
  const char* expected_part;
};
class FalsifyBadSearch : public ::testing::TestWithParam<BadCase> {};

TEST_P(FalsifyBadSearch, RejectedWithFileLineColumn) {
  const BadCase& c = GetParam();
  const std::string path = suite_with(c.name, c.lines);
  const auto d = diags_of(path);
  ASSERT_FALSE(d.empty()) << c.name << ": accepted";
  bool found = false;
  for (const auto& x : d)
    if (x.key == c.key && x.line == c.line && x.column == c.column && x.expected.find(c.expected_part) != std::string::npos)
      found = true;
  std::string all;
  for (const auto& x : d) all += x.message() + "\n";
  EXPECT_TRUE(found) << c.name << ":\n" << all;
  EXPECT_EQ(d.front().file, path);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, FalsifyBadSearch,
    ::testing::Values(
        BadCase{"unknown_parameter", "      d1: box\n      d7: box\n", 10, 7, "scenarios[0](s).search.d7", "a known search key"},
        BadCase{"outside_box", "      d1: [0.01, 0.1]\n", 9, 11, "scenarios[0](s).search.d1", "inside the plant card's box"},
        BadCase{"U_outside_box", "      U: [5, 15]\n", 9, 10, "scenarios[0](s).search.U", "inside the plant card's box"},
        BadCase{"k_zero", "      flow: {points: 0}\n", 9, 22, "scenarios[0](s).search.flow.points", "k with 1 <= k"},
        BadCase{"budget_zero", "      d1: box\n      budget: 0\n", 10, 15, "scenarios[0](s).search.budget", "a budget of 0 runs nothing"},
        BadCase{"steps_zero", "      load_steps: {count: 0, amplitude_nm: [-1, 1]}\n", 9, 27, "scenarios[0](s).search.load_steps.count", "k with 1 <= k"},
        BadCase{"eq14_d3", "      d3: box\n", 9, 11, "scenarios[0](s).search.d3", "eq14 uses d1, d2 only"},
        BadCase{"empty", "      budget: 5\n", 9, 7, "scenarios[0](s).search", "at least one search dimension"}),
    [](const ::testing::TestParamInfo<BadCase>& p) { return std::string(p.param.name); });

TEST(FalsifySearchBlock, NotInDefaultsAndNotWithASweep) {
  const fs::path p = tmpdir("bad") / "sweep_and_search.yaml";
  {
    std::ofstream o(p);
    o << "suite: bad\nscenarios:\n  - name: s\n    plant: {card: " << FINHIL_SOURCE_DIR << "/config/plant/reference_fin.yaml}\n"
      << "    controller: {name: robust_full_state}\n    reference: {kind: sine, amplitude_deg: 5, frequency_hz: 3}\n"
      << "    duration_s: 2.0\n    sweep: {grid: {d1: [box_min, box_max]}}\n    search: {d1: box}\n";
  }
  const auto d = diags_of(p.string());
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NE(d[0].expected.find("not both"), std::string::npos);
}

// The PID is a linear law; the worst peak error over the box is at a corner. The vertices search (8 corners)
// finds it, an interior grid is never worse, and CMA-ES and random reach it within a small tolerance.
namespace {
/// pid_box (criteria objective): the 8 corners by the vertices search; the worst one is records[best].
ff::Result pid_box_vertices(const ff::Evaluator& ev, ff::Options& o) {
  const fb::RunSpec& base = run("pid_box");
  o.objective = ff::Objective::kCriteria;
  o.search = "vertices";
  o.budget = 8;
  return ff::falsify(base, *base.search, ev, o);
}
}  // namespace

TEST(FalsifySearch, FindsTheKnownWorstVertex) {
  const fb::RunSpec& base = run("pid_box");
  const fb::SearchSpace& sp = *base.search;
  const ff::Evaluator ev(base);
  ff::Options o;
  o.jobs = 2;
  const ff::Result v = pid_box_vertices(ev, o);
  ASSERT_GE(v.best, 0);
  const double worst_vertex = v.records[static_cast<std::size_t>(v.best)].robustness;
  // Interior grid (3 x 3 x 3 without the corners' values being lower): no interior point is worse.
  const auto dims = sp.dims();
  double interior = INFINITY;
  for (double a : {0.25, 0.5, 0.75})
    for (double b : {0.25, 0.5, 0.75})
      for (double c : {0.25, 0.5, 0.75}) {
        const auto x = ff::to_physical(dims, {a, b, c});
        interior = std::min(interior, ev.evaluate(fb::apply_search_point(base, sp, x)).criteria_margin);
      }
  EXPECT_LT(worst_vertex, interior);
  o.search = "cmaes";
  o.budget = 60;
  const ff::Result c = ff::falsify(base, sp, ev, o);
  ASSERT_GE(c.best, 0);
  EXPECT_LE(c.records[static_cast<std::size_t>(c.best)].robustness, worst_vertex + 0.02 * std::abs(worst_vertex) + 1e-3);
  EXPECT_LT(c.records[static_cast<std::size_t>(c.best)].robustness, interior);
}

namespace {
/// The search `algo` at -j 1 and -j 2 (same seed): the same evaluations, bit for bit. Returns the -j 1 result.
ff::Result same_at_jobs_1_and_2(const fb::RunSpec& base, const ff::Evaluator& ev, const std::string& algo,
                                std::size_t budget, std::uint64_t seed) {
  ff::Options o;
  o.search = algo;
  o.budget = budget;
  o.seed = seed;
  o.jobs = 1;
  ff::Result a = ff::falsify(base, *base.search, ev, o);
  o.jobs = 2;
  const ff::Result b = ff::falsify(base, *base.search, ev, o);
  EXPECT_EQ(a.records.size(), budget) << algo;
  EXPECT_EQ(a.records.size(), b.records.size()) << algo;
  for (std::size_t i = 0; i < std::min(a.records.size(), b.records.size()); ++i) {
    EXPECT_EQ(a.records[i].x, b.records[i].x) << algo << " evaluation " << i;
    EXPECT_EQ(std::memcmp(&a.records[i].robustness, &b.records[i].robustness, sizeof(double)), 0) << algo << " " << i;
  }
  EXPECT_EQ(a.best, b.best) << algo;
  return a;
}
}  // namespace

TEST(FalsifySearch, DeterministicAtAnyJobs) {
  const fb::RunSpec& base = run("full_state_box_flow");
  const ff::Evaluator ev(base);
  for (const char* algo : {"cmaes", "random", "vertices"}) (void)same_at_jobs_1_and_2(base, ev, algo, 20, 7);
}

// worst.yaml goes through the suite loader and gives the same robustness bit for bit (in process).
TEST(FalsifySearch, WorstYamlReplaysToTheSameRobustness) {
  const fb::RunSpec& base = run("full_state_box_flow");
  const ff::Evaluator ev(base);
  ff::Options o;
  o.search = "random";
  o.budget = 6;
  const ff::Result r = ff::falsify(base, *base.search, ev, o);
  ASSERT_GE(r.best, 0);
  const ff::Record& b = r.records[static_cast<std::size_t>(r.best)];
  fb::RunSpec w = fb::apply_search_point(base, *base.search, b.x);
  w.plant_card_path = fs::absolute(base.plant_card_path).lexically_normal().string();
  const std::string y = ff::worst_yaml(w, "worst", r.falsified, "test", "ref.csv", nullptr);
  const fs::path p = tmpdir("replay") / "worst.yaml";
  std::ofstream(p) << y;
  const fb::Suite s = fb::load_suite(p.string());
  ASSERT_EQ(s.runs.size(), 1u);
  EXPECT_FALSE(s.runs[0].search);
  EXPECT_EQ(s.runs[0].plan.seed, base.plan.seed);
  const ff::Evaluation e = ff::Evaluator(s.runs[0]).evaluate(s.runs[0]);
  EXPECT_EQ(std::memcmp(&e.cert_margin, &b.robustness, sizeof(double)), 0) << e.cert_margin << " vs " << b.robustness;
  EXPECT_EQ(s.runs[0].expect, r.falsified ? fb::Expect::kFail : fb::Expect::kPass);
}

// Seeded faulty controllers are falsified: K halved against the 0.2 deg requirement, the PID against the
// robust controllers' RMS criterion.
TEST(FalsifySearch, FaultyControllersAreFalsified) {
  for (const char* sc : {"k_halved_bound", "pid_vs_robust_rms"}) {
    const fb::RunSpec& base = run(sc);
    const ff::Evaluator ev(base);
    ff::Options o;
    o.objective = ff::Objective::kCriteria;
    o.budget = 10;
    const ff::Result r = ff::falsify(base, *base.search, ev, o);
    EXPECT_TRUE(r.falsified) << sc;
  }
}

// Noise beyond the design's declared bound and load steps are outside the certificate's assumptions: they
// never count for the certificate objective, they do for the criteria.
TEST(FalsifySearch, OutsideAssumptionsCountOnlyForCriteria) {
  const fb::RunSpec& base = run("full_state_steps_noise");
  const ff::Evaluator ev(base);
  ff::Options o;
  o.search = "random";
  o.budget = 4;
  const ff::Result r = ff::falsify(base, *base.search, ev, o);
  EXPECT_EQ(r.outside, r.records.size());
  for (const auto& rc : r.records) EXPECT_FALSE(rc.counted);
  EXPECT_EQ(r.best, -1);
  EXPECT_FALSE(r.falsified);
  o.objective = ff::Objective::kCriteria;
  const ff::Result c = ff::falsify(base, *base.search, ev, o);
  for (const auto& rc : c.records) EXPECT_TRUE(rc.counted);
}

TEST(FalsifySearch, BadOptionsThrow) {
  const fb::RunSpec& base = run("pid_box");
  const ff::Evaluator ev(base);
  ff::Options o;
  o.budget = 0;
  EXPECT_THROW((void)ff::falsify(base, *base.search, ev, o), std::invalid_argument);
  o.budget = 5;
  EXPECT_THROW((void)ff::falsify(base, *base.search, ev, o), std::invalid_argument);  // PID: no certificate
  o.objective = ff::Objective::kCriteria;
  o.search = "nlopt:DIRECT";
  EXPECT_THROW((void)ff::falsify(base, *base.search, ev, o), std::invalid_argument);
  // Faults the in-process loop does not apply are refused, not searched as another system.
  fb::RunSpec with_fault = base;
  with_fault.plan.sensor_faults.push_back(fb::SensorFault{});
  EXPECT_THROW(ff::Evaluator{with_fault}, std::runtime_error);
  fb::RunSpec with_can = base;
  with_can.plan.can_faults.push_back(fb::CanFault{});
  EXPECT_THROW(ff::Evaluator{with_can}, std::runtime_error);
}

TEST(FalsifyCmaes, MinimisesAQuadraticInsideTheBox) {
  auto s = ff::make_search("cmaes", 4, 3);
  double best = INFINITY;
  for (int it = 0; it < 60; ++it) {
    const auto xs = s->ask(100);
    std::vector<double> f;
    for (const auto& x : xs) {
      double v = 0;
      for (std::size_t i = 0; i < x.size(); ++i) v += (x[i] - 0.2 - 0.1 * static_cast<double>(i)) * (x[i] - 0.2 - 0.1 * static_cast<double>(i));
      f.push_back(v);
      best = std::min(best, v);
    }
    s->tell(xs, f);
  }
  EXPECT_LT(best, 1e-8);
}

// nlopt:ALG (NLopt in its own thread behind ask/tell). DIRECT and CRS2 find the PID's worst vertex of pid_box
// (FindsTheKnownWorstVertex: a corner of d1 x d2 x U, worse than every interior grid point).
TEST(FalsifyNlopt, DirectAndCrs2FindTheKnownWorstVertex) {
  const fb::RunSpec& base = run("pid_box");
  const fb::SearchSpace& sp = *base.search;
  const ff::Evaluator ev(base);
  ff::Options o;
  const ff::Result v = pid_box_vertices(ev, o);
  ASSERT_GE(v.best, 0);
  const double worst_vertex = v.records[static_cast<std::size_t>(v.best)].robustness;
  for (const char* algo : {"nlopt:GN_DIRECT", "nlopt:GN_DIRECT_L", "nlopt:GN_CRS2_LM"}) {
    o.search = algo;
    o.budget = 80;
    o.seed = 3;
    const ff::Result r = ff::falsify(base, sp, ev, o);
    ASSERT_EQ(r.records.size(), 80u) << algo;
    ASSERT_GE(r.best, 0) << algo;
    const ff::Record& b = r.records[static_cast<std::size_t>(r.best)];
    EXPECT_LE(b.robustness, worst_vertex + 0.02 * std::abs(worst_vertex) + 1e-3) << algo;
    // ... at the same corner in d1 and U (within 10 % of the box); d2, the cubic coefficient, barely moves the
    // peak error at 5 deg, so the methods leave it anywhere.
    const ff::Record& wv = v.records[static_cast<std::size_t>(v.best)];
    for (std::size_t i : {std::size_t{0}, std::size_t{2}}) EXPECT_NEAR(b.unit[i], wv.unit[i], 0.1) << algo << " dim " << i;
  }
}

TEST(FalsifyNlopt, DeterministicAtAnyJobsAndSeeded) {
  const fb::RunSpec& base = run("full_state_box_flow_exp250");
  const ff::Evaluator ev(base);
  for (const char* algo : {"nlopt:GN_ISRES", "nlopt:GN_DIRECT_L", "nlopt:LN_BOBYQA"})
    (void)same_at_jobs_1_and_2(base, ev, algo, 24, 11);
  // A random method: the same seed, the same points; another seed, other points (after the start x0).
  const ff::Result a = same_at_jobs_1_and_2(base, ev, "nlopt:GN_CRS2_LM", 24, 11);
  const ff::Result c = same_at_jobs_1_and_2(base, ev, "nlopt:GN_CRS2_LM", 24, 12);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.records.size(); ++i) differ += a.records[i].unit != c.records[i].unit ? 1 : 0;
  EXPECT_GT(differ, a.records.size() / 2);
}

// A local method that converges before the budget is restarted (seeded random start): every ask gets a point.
TEST(FalsifyNlopt, LocalMethodRestartsUntilTheBudgetIsSpent) {
  auto s = ff::make_search("nlopt:LN_NELDERMEAD", 3, 5);
  double best = INFINITY;
  std::size_t told = 0;
  std::vector<ff::Point> starts;
  for (int it = 0; it < 3000; ++it) {
    const auto xs = s->ask(3000 - static_cast<std::size_t>(it));
    ASSERT_EQ(xs.size(), 1u);
    double v = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      ASSERT_GE(xs[0][i], 0.0);
      ASSERT_LE(xs[0][i], 1.0);
      v += (xs[0][i] - 0.3) * (xs[0][i] - 0.3);
    }
    best = std::min(best, v);
    s->tell(xs, {v});
    ++told;
  }
  EXPECT_EQ(told, 3000u);
  EXPECT_LT(best, 1e-10);
  EXPECT_EQ(s->name(), "nlopt:LN_NELDERMEAD");
}

TEST(FalsifyNlopt, BadNamesAreRejectedWithTheValidNames) {
  for (const char* bad : {"nlopt:DIRECT", "nlopt:", "nlopt:GD_STOGO", "nlopt:gn_direct"}) {
    try {
      (void)ff::make_search(bad, 3, 1);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(std::string("'") + bad + "'"), std::string::npos) << m;
      for (const char* valid : {"cmaes", "nlopt:GN_DIRECT_L", "nlopt:GN_CRS2_LM", "nlopt:LN_BOBYQA"})
        EXPECT_NE(m.find(valid), std::string::npos) << m;
    }
  }
  for (const auto& a : ff::nlopt_algorithm_names()) EXPECT_NO_THROW((void)ff::make_search("nlopt:" + a, 3, 1)) << a;
}

// The evaluation loop allocates nothing: an evaluation of 4 s makes as many operator-new calls as one of 2 s
// (the setup's allocations — controller, schedule, the Evaluation's map — do not depend on the duration; a loop
// that allocated would add thousands). Counted by finhil::test_alloc on this thread.
TEST(FalsifyEvaluate, TheLoopAllocatesNothing) {
  for (const char* sc : {"full_state_box_flow_exp250", "full_state_box_flow", "pid_box"}) {
    const fb::RunSpec& base = run(sc);
    const ff::Evaluator ev(base);
    std::vector<double> mid(base.search->dims().size(), 0.3);
    const fb::RunSpec r2 = fb::apply_search_point(base, *base.search, ff::to_physical(base.search->dims(), mid));
    fb::RunSpec r4 = r2;
    r4.plan.duration_s = 4.0;
    (void)ev.evaluate(r2);  // warm: the design cache, lazily built statics
    auto news = [&](const fb::RunSpec& r) {
      std::uint64_t n = 0;
      ff::Evaluation e;
      {
        finhil::test::AllocGuard guard;
        e = ev.evaluate(r);
        n = guard.count();
      }
      EXPECT_TRUE(e.ok) << sc << ": " << e.error;
      return n;
    };
    const std::uint64_t n2 = news(r2), n4 = news(r4);
    EXPECT_EQ(n4, n2) << sc;
    EXPECT_GT(n2, 0u) << sc << ": the counter counts (the setup allocates)";
  }
}
