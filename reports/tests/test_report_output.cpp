// finhil::reports output: JSON round trip, JUnit (one testcase per run, the common XSD), atomic writes, run
// discovery, the HTML plots.
#include "test_reports_util.hpp"

using namespace finhil_reports_test;  // and finhil::reports, fs, json (test_reports_util.hpp)

TEST(Report, JunitHasOneTestcasePerRunAndFailureReason) {
  Synth A = decay_run(0.5, 0.1, 0.05);
  Synth B = decay_run(0.5, 0.1, 0.05, 1.5, 0.3);
  B.run["run_id"] = "r2";
  const fs::path root = tmpdir("junit");
  A.write_to(root / "a");
  B.write_to(root / "b");
  const SuiteReport rep = report_from_run_dirs({root});
  const std::string x = render_junit(rep);
  std::size_t n = 0, pos = 0;
  while ((pos = x.find("<testcase ", pos)) != std::string::npos) {
    ++n;
    ++pos;
  }
  EXPECT_EQ(n, 2u);
  EXPECT_NE(x.find("<failure type=\"FAIL\" message=\"verdict FAIL, expected pass: margin_min"), std::string::npos);
  EXPECT_NE(x.find("tests=\"2\" failures=\"1\" errors=\"0\""), std::string::npos);
}

TEST(AtomicWrite, NoPartialFileOnFailure) {
  const fs::path d = tmpdir("atomic");
  const fs::path f = d / "report.json";
  write_file_atomic(f, std::string("old complete content"));
  EXPECT_THROW(write_file_atomic(f,
                                 [](std::ostream& o) {
                                   o << std::string(1 << 20, 'x');  // a large partial write …
                                   throw std::runtime_error("killed mid-write");  // … then failure
                                 }),
               std::runtime_error);
  // Destination unchanged, no temporary left behind.
  std::ifstream in(f);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(s, "old complete content");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(d)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u);
  // A failing first write leaves no file at all.
  EXPECT_THROW(write_file_atomic(d / "new.xml", [](std::ostream&) { throw std::runtime_error("x"); }), std::runtime_error);
  EXPECT_FALSE(fs::exists(d / "new.xml"));
}

TEST(Report, FindRunDirsRecursively) {
  const fs::path root = tmpdir("find");
  Synth A = decay_run(0.5, 0.1, 0.05, -1, 0, 50);
  A.write_to(root / "suite/s1/r1");
  A.write_to(root / "suite/s2/r9");
  write(root / "suite/s3/notarun/plan.json", "{}");
  const auto dirs = find_run_dirs({root});
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0].filename(), "r1");
  EXPECT_THROW(find_run_dirs({root / "missing"}), RecordError);
}


TEST(Report, HtmlPlotsBoundOnTheErrorScaleVOverCAndERho) {
  Synth A = decay_run(0.5, 0.1, 0.05);  // certified, no plant card
  Synth B = card_run(0.0756, 1.0);      // certified, box check available (|e|/rho true state)
  B.run["run_id"] = "r2";
  B.design["certificate"]["origin"] = "declared";
  Synth C = decay_run(0.5, 0.1, 0.05);  // PID: no certificate
  C.run["run_id"] = "r3";
  C.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  const fs::path root = tmpdir("html_plots");
  A.write_to(root / "a");
  B.write_to(root / "b");
  C.write_to(root / "c");
  const SuiteReport rep = report_from_run_dirs({root});
  ASSERT_EQ(rep.runs.size(), 3u);
  // Each run alone, so the titles are that run's.
  auto titles_of = [&](std::size_t i) { return figure_titles(render_html(build_report({rep.runs[i]}))); };
  auto has = [](const std::vector<std::string>& v, const std::string& needle) {
    return std::any_of(v.begin(), v.end(), [&](const std::string& t) { return t.find(needle) != std::string::npos; });
  };
  const auto ta = titles_of(0), tb = titles_of(1), tc = titles_of(2);
  EXPECT_TRUE(has(ta, "Tracking error with certified band ±"));
  EXPECT_TRUE(has(ta, "Lyapunov function V(t) vs bound: V/c, limit 1"));
  EXPECT_TRUE(has(ta, "Uncertainty |e|/rho, limit 1"));  // telemetry ratio
  EXPECT_TRUE(has(ta, "zoom after T_settle"));             // the transient dominates the whole-run scale
  EXPECT_TRUE(has(tb, "(declared, not derived)"));
  EXPECT_FALSE(has(tc, "certified band"));
  EXPECT_TRUE(has(tc, "Tracking error (no certificate)"));
  EXPECT_FALSE(has(tc, "V/c"));
  // The bound (≈ 0.081 deg fin) vs an error up to ≈ 0.14 deg: the bound is drawn as lines on the error's scale.
  const std::string ha = render_html(build_report({rep.runs[0]}));
  EXPECT_NE(ha.find("stroke=\"#2da44e\" stroke-width=\"1.5\" stroke-dasharray=\"4 3\""), std::string::npos);
  // Deterministic: the same report renders to the same bytes (plot ids restart in every report).
  EXPECT_EQ(render_html(rep), render_html(rep));
  // Declared certificates are marked in every format.
  const SuiteReport rb = build_report({rep.runs[1]});
  EXPECT_NE(render_html(rb).find("certificate declared, not derived"), std::string::npos);
  EXPECT_NE(render_markdown(rb).find("declared, not derived"), std::string::npos);
  EXPECT_NE(render_junit(rb).find("declared, not derived"), std::string::npos);
  // The assumption list is in HTML and Markdown.
  EXPECT_NE(render_html(rb).find("<table class=\"assumptions\">"), std::string::npos);
  EXPECT_NE(render_markdown(rb).find("### Certificate assumptions"), std::string::npos);
  EXPECT_NE(render_markdown(rb).find("| noise_theta_m |"), std::string::npos);
}

TEST(Report, HtmlAnnotatesABoundFarOffTheErrorScale) {
  Synth S = decay_run(0.05, 0.1, 0.001);  // a small error
  S.design["certificate"] = ellipsoid(400.0);  // a huge set: bound ≈ 5.7 deg fin vs an error ≈ 1e-3 deg
  S.plan["settle_time_s"] = 0.0;
  const fs::path d = tmpdir("html_offscale");
  S.write_to(d);
  const std::string h = render_html(build_report({score_run(d)}));
  EXPECT_NE(h.find("off scale ("), std::string::npos);
}


TEST(Report, JunitFollowsTheCommonXsd) {
  // Jenkins/xunit JUnit XSD: <properties> only under <testsuite>, testsuite has timestamp and hostname,
  // testcase children only error/failure/system-out.
  const SuiteReport a = one_run_report("xsd", "decay-000-61627c85", decay_run(0.5, 0.1, 0.05, 1.5, 0.3));
  const std::string x = render_junit(a);
  // the report's metadata: one <properties> block, the testsuite's first child, none inside a testcase
  const auto props = x.find("<properties>"), first_case = x.find("<testcase ");
  ASSERT_NE(props, std::string::npos);
  EXPECT_LT(x.find("<testsuite "), props);
  EXPECT_LT(x.find("</properties>"), first_case);
  EXPECT_EQ(x.find("<properties>", props + 1), std::string::npos);
  EXPECT_LT(x.rfind("<property "), first_case);
  EXPECT_NE(x.find("<property name=\"git_revision\" value=\""), std::string::npos);
  EXPECT_NE(x.find("<property name=\"command_line\" value=\""), std::string::npos);
  // and report.json carries the same metadata
  const auto j = render_json(a);
  EXPECT_EQ(j["metadata"]["git_revision"], a.meta.git_revision);
  EXPECT_FALSE(j["metadata"]["date_utc"].get<std::string>().empty());
  EXPECT_FALSE(j["metadata"]["finhil_version"].get<std::string>().empty());
  const auto ts = x.find("timestamp=\"");
  ASSERT_NE(ts, std::string::npos);
  EXPECT_EQ(x[ts + 11 + 4], '-');    // YYYY-
  EXPECT_EQ(x[ts + 11 + 10], 'T');   // …DDT
  EXPECT_NE(x.find("hostname=\""), std::string::npos);
  EXPECT_NE(x.find("<system-out>controller: robust_full_state"), std::string::npos);
  EXPECT_NE(x.find("<failure type=\"FAIL\""), std::string::npos);
  EXPECT_LT(x.find("<failure"), x.find("<system-out>"));
}
