// finhil::reports: baseline diff and stable test identities.
#include "test_reports_util.hpp"

using namespace finhil_reports_test;  // and finhil::reports, fs, json (test_reports_util.hpp)

TEST(Diff, TestIdentityIsSuiteScenarioAndSweepIndexNotThePlanHash) {
  const SuiteReport a = one_run_report("id_a", "decay-003-61627c85", decay_run(0.5, 0.1, 0.05));
  ASSERT_EQ(a.runs.size(), 1u);
  EXPECT_EQ(test_id(a.runs[0]), "unit/decay/003");
  EXPECT_EQ(test_name(a.runs[0]), "decay-003");
  const std::string x = render_junit(a);
  EXPECT_NE(x.find("name=\"decay-003\""), std::string::npos);  // a threshold change keeps the JUnit name
  EXPECT_NE(x.find("run decay-003-61627c85"), std::string::npos);
  // A run_id of another form is used whole.
  const SuiteReport b = one_run_report("id_b", "custom", decay_run(0.5, 0.1, 0.05));
  EXPECT_EQ(test_id(b.runs[0]), "unit/decay/custom");
}

TEST(Diff, VerdictChangesComeFirstAndMakeItWorse) {
  // The same test (index 000) with a new plan hash: the candidate leaves the set (a FAIL where the base passed).
  const SuiteReport base = one_run_report("w_base", "decay-000-61627c85", decay_run(0.5, 0.1, 0.05));
  const SuiteReport cand = one_run_report("w_cand", "decay-000-460e6d4e", decay_run(0.5, 0.1, 0.05, 1.5, 0.3));
  ASSERT_EQ(base.runs[0].verdict, Verdict::pass);
  ASSERT_EQ(cand.runs[0].verdict, Verdict::fail);
  const ReportDiff d = diff_reports(base, cand);
  EXPECT_EQ(d.matched, 1u);
  EXPECT_EQ(d.verdict_worse, 1u);
  EXPECT_TRUE(d.worse());
  ASSERT_EQ(d.runs.size(), 1u);
  EXPECT_EQ(d.runs[0].change, RunChange::verdict_worse);
  bool margin_regressed = false;
  for (const auto& m : d.runs[0].metrics)
    if (m.name == "margin") margin_regressed = m.regressed && m.delta < 0.0;
  EXPECT_TRUE(margin_regressed);
  EXPECT_NE(render_diff_markdown(d).find("| unit/decay/000 | worse | PASS | FAIL (not met) |"), std::string::npos);
  EXPECT_EQ(render_diff_json(d)["summary"]["verdict_worse"], 1);
  // The other way round it is better, not worse (and the margin improved).
  const ReportDiff r = diff_reports(cand, base);
  EXPECT_EQ(r.verdict_better, 1u);
  EXPECT_FALSE(r.worse());
}

TEST(Diff, MetricRegressionsUseTheirTolerance) {
  const SuiteReport base = one_run_report("m_base", "decay-000-61627c85", decay_run(0.5, 0.1, 0.05));
  const SuiteReport cand = one_run_report("m_cand", "decay-000-61627c85", decay_run(0.5, 0.1, 0.06));
  ASSERT_TRUE(base.runs[0].met_expect && cand.runs[0].met_expect);
  const ReportDiff same = diff_reports(base, base);
  EXPECT_FALSE(same.worse());
  EXPECT_EQ(same.metric_regressions, 0u);
  // A larger steady error: the error metrics grow by ~20 %, beyond the default 2 %.
  const ReportDiff d = diff_reports(base, cand);
  EXPECT_GT(d.metric_regressions, 0u);
  EXPECT_TRUE(d.worse());
  // With a loose tolerance on every metric that moved, the same candidate is not worse.
  DiffOptions loose;
  for (const auto& m : d.runs[0].metrics)
    if (m.regressed) parse_tolerance(m.name + "=1,100%", loose);
  EXPECT_FALSE(diff_reports(base, cand, loose).worse());
  // A run missing from the candidate is worse; a new one is not.
  SuiteReport empty;
  EXPECT_TRUE(diff_reports(base, empty).worse());
  EXPECT_EQ(diff_reports(base, empty).only_base, 1u);
  EXPECT_FALSE(diff_reports(empty, base).worse());
}

TEST(Diff, TolerancesFromFlagsAndFilesAndTheirErrors) {
  DiffOptions o;
  parse_tolerance("rms_fin_error_deg=0.01,5%", o);
  EXPECT_DOUBLE_EQ(o.tolerances["rms_fin_error_deg"].abs, 0.01);
  EXPECT_DOUBLE_EQ(o.tolerances["rms_fin_error_deg"].rel, 0.05);
  parse_tolerance("compute_ns_max=info", o);
  EXPECT_TRUE(o.tolerances["compute_ns_max"].informational);
  EXPECT_THROW(parse_tolerance("rms_fin_error_deg=abc", o), std::invalid_argument);
  EXPECT_THROW(parse_tolerance("=1", o), std::invalid_argument);
  EXPECT_TRUE(default_tolerance("lateness_p99_us").informational);
  EXPECT_EQ(default_tolerance("e2e_errors").abs, 0.0);
  const fs::path d = tmpdir("diff_tol");
  write(d / "tol.yaml", "# tolerances\nmargin: {abs: 0.05}\npeak_fin_error_deg: {abs: 0.001, rel: 0.1}\nu_peak_V: info\n");
  DiffOptions f;
  load_tolerances(d / "tol.yaml", f);
  EXPECT_DOUBLE_EQ(f.tolerances["margin"].abs, 0.05);
  EXPECT_DOUBLE_EQ(f.tolerances["peak_fin_error_deg"].rel, 0.1);
  EXPECT_TRUE(f.tolerances["u_peak_V"].informational);
  write(d / "bad.yaml", "margin: {abs: 0.05}\npeak_fin_error_deg: {absolute: 1}\n");
  try {
    load_tolerances(d / "bad.yaml", f);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bad.yaml:2"), std::string::npos) << e.what();
  }
}
