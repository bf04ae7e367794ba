// finhil bench falsify on controllers the bench did not design (docs/falsify.md "Controllers the
// bench did not design"): plugins in process (the example PD plugin with a declared fin-error bound, the built-in
// controllers' plugin), declared certificates as the objective, determinism at -j 1 / -j 2, and the pieces of the
// external (bench) path that need no bus: the concrete suite of an external run and the report's scoring.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/falsify/evaluate.hpp"
#include "finhil/falsify/evaluate_bench.hpp"
#include "finhil/falsify/falsify.hpp"

namespace fb = finhil::bench;
namespace ff = finhil::falsify;
namespace fs = std::filesystem;

namespace {
fs::path tmpdir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("finhil_falsify_plugin_test_" + std::to_string(::getpid())) / name;
  fs::create_directories(d);
  return d;
}

std::string replace_all(std::string s, const std::string& a, const std::string& b) {
  for (std::size_t p = s.find(a); p != std::string::npos; p = s.find(a, p + b.size())) s.replace(p, a.size(), b);
  return s;
}

/// The template suite with the paths filled in (the plugin libraries of this build).
const fb::Suite& suite() {
  static const fb::Suite s = [] {
    std::ifstream in(std::string(FINHIL_SOURCE_DIR) + "/bench/falsify/tests/data/falsify_plugin_test.yaml");
    std::stringstream b;
    b << in.rdbuf();
    std::string t = replace_all(b.str(), "@SOURCE_DIR@", FINHIL_SOURCE_DIR);
    t = replace_all(t, "@PD_PLUGIN@", FINHIL_PD_PLUGIN);
    t = replace_all(t, "@BUILTIN_PLUGIN@", FINHIL_BUILTIN_PLUGIN);
    const fs::path p = tmpdir("suite") / "falsify_plugin_test.yaml";
    std::ofstream(p) << t;
    return fb::load_suite(p.string());
  }();
  return s;
}
const fb::RunSpec& run(const std::string& name) {
  for (const auto& r : suite().runs)
    if (r.plan.scenario == name) return r;
  throw std::runtime_error("no scenario " + name);
}

ff::Result search(const std::string& scenario, const std::string& algo, std::size_t budget, unsigned jobs,
                  ff::Objective obj = ff::Objective::kCertificate) {
  const fb::RunSpec& b = run(scenario);
  const ff::Evaluator ev(b);
  ff::Options o;
  o.search = algo;
  o.budget = budget;
  o.seed = 7;
  o.jobs = jobs;
  o.objective = obj;
  return ff::falsify(b, *b.search, ev, o);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

TEST(FalsifyPlugin, DeclaredCertificateIsTheObjective) {
  const ff::Evaluator ev(run("pd_claim_broken"));
  EXPECT_TRUE(ev.has_certificate());
  EXPECT_TRUE(ev.certificate_declared());
  EXPECT_FALSE(ev.on_bench());
  EXPECT_NEAR(ev.certified_bound_fin_deg(), 0.05, 1e-12);  // the fin bound the plugin declares
  EXPECT_NE(ev.nominal_design().certificate_note.find("declared, not derived"), std::string::npos);
  // A built-in controller's derived certificate is not "declared".
  const ff::Evaluator bi(run("builtin_full_state"));
  EXPECT_TRUE(bi.has_certificate());
  EXPECT_FALSE(bi.certificate_declared());
}

TEST(FalsifyPlugin, ABrokenClaimIsFalsifiedAKeptOneIsNot) {
  const ff::Result broken = search("pd_claim_broken", "vertices", 6, 1);
  ASSERT_GE(broken.best, 0);
  EXPECT_TRUE(broken.falsified);
  const ff::Record& w = broken.records[static_cast<std::size_t>(broken.best)];
  EXPECT_LT(w.robustness, 0.0);
  // margin = 1 − sup √(V/c) with V/c = (Δθ_L / b)² (the fin-bound form): so the peak error after the settle time
  // is (1 − margin) · b, b = 0.05° (the speed term of M is 1e-12 of the angle's).
  EXPECT_NEAR((1.0 - w.robustness) * 0.05, w.ev.peak_fin_error_deg, 1e-6 * w.ev.peak_fin_error_deg);
  EXPECT_GT(w.ev.peak_fin_error_deg, 0.05);

  const ff::Result kept = search("pd_claim_kept", "vertices", 6, 1);
  ASSERT_GE(kept.best, 0);
  EXPECT_FALSE(kept.falsified);
  EXPECT_GT(kept.records[static_cast<std::size_t>(kept.best)].robustness, 0.0);
  // The same points: the two claims see the same runs (the claim does not change the controller).
  ASSERT_EQ(kept.records.size(), broken.records.size());
  for (std::size_t i = 0; i < kept.records.size(); ++i)
    EXPECT_TRUE(same_bits(kept.records[i].ev.peak_fin_error_deg, broken.records[i].ev.peak_fin_error_deg)) << i;
}

TEST(FalsifyPlugin, DeterministicAtAnyJobs) {
  for (const char* algo : {"random", "cmaes"}) {
    const ff::Result a = search("pd_claim_broken", algo, 16, 1), b = search("pd_claim_broken", algo, 16, 2);
    ASSERT_EQ(a.records.size(), b.records.size()) << algo;
    for (std::size_t i = 0; i < a.records.size(); ++i) {
      EXPECT_TRUE(same_bits(a.records[i].robustness, b.records[i].robustness)) << algo << " " << i;
      EXPECT_TRUE(same_bits(a.records[i].ev.rms_fin_error_deg, b.records[i].ev.rms_fin_error_deg)) << algo << " " << i;
      EXPECT_EQ(a.records[i].x, b.records[i].x) << algo << " " << i;
    }
  }
}

TEST(FalsifyPlugin, APooledInstanceGivesTheSameRunAsAFreshOne) {
  // The evaluator leases plugin instances from a pool and resets them at the run's start: evaluating a point after
  // other points must give the run a fresh instance gives.
  const fb::RunSpec& b = run("pd_claim_broken");
  const ff::Evaluator used(b);
  const auto dims = b.search->dims();
  const fb::RunSpec p1 = fb::apply_search_point(b, *b.search, ff::to_physical(dims, {1.0, 0.0, 1.0}));
  const fb::RunSpec p2 = fb::apply_search_point(b, *b.search, ff::to_physical(dims, {0.3, 0.6, 0.2}));
  (void)used.evaluate(p1);
  (void)used.evaluate(p2);
  const ff::Evaluation again = used.evaluate(p1);
  const ff::Evaluation fresh = ff::Evaluator(b).evaluate(p1);
  ASSERT_TRUE(again.ok && fresh.ok) << again.error << fresh.error;
  EXPECT_TRUE(same_bits(again.cert_margin, fresh.cert_margin));
  EXPECT_TRUE(same_bits(again.u_rms_V, fresh.u_rms_V));
}

TEST(FalsifyPlugin, WithoutADeclaredCertificateOnlyCriteria) {
  const fb::RunSpec& b = run("pd_no_claim");
  const ff::Evaluator ev(b);
  EXPECT_FALSE(ev.has_certificate());
  EXPECT_FALSE(ev.certificate_declared());
  ff::Options o;
  o.search = "random";
  o.budget = 4;
  try {
    (void)ff::falsify(b, *b.search, ev, o);
    ADD_FAILURE() << "the certificate objective was accepted for a plugin without a declared certificate";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("use --objective criteria"), std::string::npos) << e.what();
  }
  const ff::Result r = search("pd_no_claim", "random", 4, 1, ff::Objective::kCriteria);
  ASSERT_EQ(r.records.size(), 4u);
  for (const auto& rc : r.records) {
    EXPECT_TRUE(rc.counted);
    EXPECT_TRUE(std::isfinite(rc.robustness));
    EXPECT_EQ(rc.ev.criteria.count("peak_fin_error_deg_max"), 1u);
    EXPECT_EQ(rc.ev.criteria.count("margin_min"), 0u);  // no certificate: no implicit margin criterion
    EXPECT_DOUBLE_EQ(rc.ev.criteria.at("peak_fin_error_deg_max"), (0.5 - rc.ev.peak_fin_error_deg) / 0.5);
  }
}

TEST(FalsifyPlugin, TheBuiltinPluginGivesTheBuiltinControllersRunsBitForBit) {
  // robust_full_state through the plugin ABI (its derived certificate exported as a declared one) against the
  // built-in controller in process: the same robustness and errors, bit for bit.
  const ff::Result p = search("builtin_plugin_full_state", "random", 4, 2);
  const ff::Result b = search("builtin_full_state", "random", 4, 1);
  ASSERT_EQ(p.records.size(), b.records.size());
  for (std::size_t i = 0; i < p.records.size(); ++i) {
    ASSERT_TRUE(p.records[i].ev.ok) << p.records[i].ev.error;
    EXPECT_TRUE(same_bits(p.records[i].robustness, b.records[i].robustness)) << i;
    EXPECT_TRUE(same_bits(p.records[i].ev.peak_fin_error_deg, b.records[i].ev.peak_fin_error_deg)) << i;
  }
  EXPECT_TRUE(same_bits(ff::Evaluator(run("builtin_plugin_full_state")).certified_bound_fin_deg(),
                        ff::Evaluator(run("builtin_full_state")).certified_bound_fin_deg()));
}

TEST(FalsifyPlugin, APluginThatDoesNotLoadIsRejectedAtSetup) {
  fb::RunSpec b = run("pd_no_claim");
  for (auto& kv : b.plan.controller.params)
    if (kv.key == "library") kv.value = "/nonexistent/libnothing.so";
  try {
    const ff::Evaluator ev(b);
    ADD_FAILURE() << "a missing plugin library was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/libnothing.so"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos) << e.what();
  }
  fb::RunSpec bad = run("pd_no_claim");
  bad.plan.controller.params.push_back({"kp_typo", "1"});
  EXPECT_THROW(ff::Evaluator{bad}, std::exception);  // create() refuses an unknown parameter
}

TEST(FalsifyExternal, TheInProcessLoopRefusesAnExternalController) {
  const fb::Suite s = fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/tools/controller_sdk/tests/declared.yaml");
  const fb::RunSpec& r = s.runs.at(0);
  ASSERT_EQ(r.controller_profile.kind, "external");
  try {
    const ff::Evaluator ev(r);
    ADD_FAILURE() << "the in-process evaluator accepted an external controller";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bench run"), std::string::npos) << e.what();
  }
  ff::BenchEvalOptions bo;
  bo.dir = tmpdir("external").string();
  const ff::Evaluator ev(r, bo);  // nothing runs until evaluate()
  EXPECT_TRUE(ev.on_bench());
  EXPECT_EQ(ev.has_certificate(), !r.controller_profile.certificate_json.empty());
  EXPECT_EQ(ev.certificate_declared(), ev.has_certificate());
}

TEST(FalsifyExternal, AnExternalRunIsWrittenAsASuiteThatReachesItsProfile) {
  const fb::Suite s = fb::load_suite(std::string(FINHIL_SOURCE_DIR) + "/tools/controller_sdk/tests/declared.yaml");
  const fb::RunSpec& r = s.runs.at(0);
  const std::string y = ff::concrete_suite_yaml(r, "one", false, "test", "ref.csv", nullptr);
  EXPECT_NE(y.find("      profile: \"" + fs::absolute(r.controller_profile.path).lexically_normal().string() + "\"\n"),
            std::string::npos)
      << y;
  EXPECT_EQ(y.find("name: external"), std::string::npos) << y;
  const fs::path p = tmpdir("external") / "one.yaml";
  std::ofstream(p) << y;
  const fb::Suite back = fb::load_suite(p.string());
  ASSERT_EQ(back.runs.size(), 1u);
  const fb::RunSpec& b = back.runs[0];
  EXPECT_EQ(b.controller_profile.kind, "external");
  EXPECT_EQ(b.controller_profile.name, r.controller_profile.name);
  EXPECT_EQ(b.controller_profile.certificate_json, r.controller_profile.certificate_json);
  EXPECT_EQ(b.plan.seed, r.plan.seed);
  EXPECT_EQ(b.plan.load.size(), r.plan.load.size());
}

TEST(FalsifyExternal, ABenchRunIsScoredFromTheReport) {
  const nlohmann::json run = {
      {"verdict", "FAIL"},
      {"run_dir", "/x/run"},
      {"duration_s", 2.0},
      {"certificate_result", "left_set"},
      {"stability", {{"margin", -0.25}, {"sup_ratio", 1.25}}},
      {"metrics", {{"peak_fin_error_deg", 0.07}, {"rms_fin_error_deg", 0.03}, {"saturation_fraction", 0.0}}},
      {"criteria",
       {{{"name", "peak_fin_error_deg_max"}, {"applicable", true}, {"margin_normalized", 0.3}},
        {{"name", "margin_min"}, {"applicable", true}, {"margin_normalized", -0.25}},
        {{"name", "deadline_misses_max"}, {"applicable", false}, {"margin_normalized", nullptr}}}}};
  const ff::Evaluation e = ff::evaluation_from_report(run);
  EXPECT_TRUE(e.ok);
  EXPECT_EQ(e.cert_margin, -0.25);
  EXPECT_EQ(e.criteria_margin, -0.25);
  EXPECT_EQ(e.worst_criterion, "margin_min");
  EXPECT_EQ(e.criteria.size(), 2u);
  EXPECT_EQ(e.peak_fin_error_deg, 0.07);
  EXPECT_EQ(e.simulated_s, 2.0);
  EXPECT_EQ(e.bench_run_dir, "/x/run");
  EXPECT_FALSE(e.outside_assumptions);
  nlohmann::json err = run;
  err["verdict"] = "ERROR";
  err["reasons"] = {"controller timeout at tick 500"};
  const ff::Evaluation x = ff::evaluation_from_report(err);
  EXPECT_FALSE(x.ok);
  EXPECT_NE(x.error.find("controller timeout at tick 500"), std::string::npos);
}

TEST(FalsifyPlugin, SaturationIsOutsideADeclaredClaimOnlyWhenItAssumesNone) {
  // The example PD's export does not assume saturation_free (the reporter then does not check it): a PD with gains
  // that saturate most of the run is scored against its claim, not set aside as outside the assumptions.
  fb::RunSpec b = run("pd_claim_kept");
  for (auto& kv : b.plan.controller.params)
    if (kv.key == "wn_hz") kv.value = "120";
  const ff::Evaluator ev(b);
  ASSERT_TRUE(ev.certificate_declared());
  EXPECT_FALSE(ev.nominal_design().sampled.saturation_free);
  const ff::Evaluation e = ev.evaluate(b);
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_GT(e.saturation_fraction, 0.5);
  EXPECT_FALSE(e.outside_assumptions) << e.outside_why;
  EXPECT_TRUE(std::isfinite(e.cert_margin));
}
