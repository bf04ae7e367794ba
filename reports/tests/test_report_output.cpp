// finhil::reports output: JSON round trip, JUnit (one testcase per run, the common XSD), atomic writes, run
// discovery, the HTML plots.
#include <cstdlib>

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

// ---------------------------------------------------------------- interactive plots, legends, summary table
namespace {

// Sets FINHIL_DYGRAPHS_DIR for one scope (the library's directory render_html reads).
struct DygraphsDir {
  explicit DygraphsDir(const fs::path& d) { ::setenv("FINHIL_DYGRAPHS_DIR", d.c_str(), 1); }
  ~DygraphsDir() { ::unsetenv("FINHIL_DYGRAPHS_DIR"); }
};

std::size_t count(const std::string& s, const std::string& needle) {
  std::size_t n = 0;
  for (auto p = s.find(needle); p != std::string::npos; p = s.find(needle, p + 1)) ++n;
  return n;
}

// A stand-in for Debian's dygraph.min.js / .css with the parts inline_ready must handle.
fs::path fake_dygraphs(const std::string& tag) {
  const fs::path d = tmpdir("dygraphs_" + tag);
  write(d / "dygraph.min.js",
        "/*! @license https://github.com/danvk/dygraphs/blob/v2.2.1/LICENSE.txt (MIT) */\n"
        "!function(){window.Dygraph=function FAKE_DYGRAPH_LIB(){};var s='</script>';}();\n"
        "//# sourceMappingURL=dygraph.min.js.map\n");
  write(d / "dygraph.min.css", ".dygraph-legend{position:absolute}\n/*# sourceMappingURL=dygraph.min.css.map */\n");
  return d;
}

SuiteReport two_runs() {
  Synth A = decay_run(0.5, 0.1, 0.05);
  Synth C = decay_run(0.5, 0.1, 0.05);
  C.run["run_id"] = "r3";
  C.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  const fs::path root = tmpdir("html_interactive");
  A.write_to(root / "a");
  C.write_to(root / "c");
  return report_from_run_dirs({root});
}

}  // namespace

TEST(ReportHtml, DygraphsInlinedWithOneDataBlockPerPlotAndNoExternalReference) {
  const DygraphsDir env(fake_dygraphs("present"));
  const std::string h = render_html(two_runs());
  EXPECT_NE(h.find("FAKE_DYGRAPH_LIB"), std::string::npos);           // the library, inlined
  EXPECT_NE(h.find(".dygraph-legend{position:absolute}"), std::string::npos);
  EXPECT_EQ(h.find("<script src"), std::string::npos);
  EXPECT_EQ(h.find("<link"), std::string::npos);
  EXPECT_EQ(h.find("sourceMappingURL"), std::string::npos);
  EXPECT_EQ(count(h, "</script>"), count(h, "<script"));  // the library's "</script" text does not end its element
  const std::size_t figures = count(h, "<figure class=\"plot\"");
  ASSERT_GE(figures, 6u);
  EXPECT_EQ(count(h, "<script type=\"application/json\" class=\"plot-data\">"), figures);
  EXPECT_EQ(count(h, "<svg class=\"static\""), figures);  // the print fallback stays
  // Every "http" in the report is the SVG namespace name, none a resource.
  EXPECT_EQ(count(h, "http"), count(h, "http://www.w3.org/2000/svg"));
  EXPECT_EQ(count(h, "http://www.w3.org/2000/svg"), figures);
  // A data block: labels (x + one per series), colours, the band of a certified run, rows of x + series values.
  const std::string open = "class=\"plot-data\">";
  const auto b = h.find(open) + open.size();
  const json block = json::parse(h.substr(b, h.find("</script>", b) - b));
  ASSERT_EQ(block["labels"].size(), block["colors"].size() + 1);
  EXPECT_EQ(block["labels"][0], "t [s]");
  ASSERT_FALSE(block["data"].empty());
  EXPECT_EQ(block["data"][0].size(), block["labels"].size());
  EXPECT_NE(h.find("\"band\":{"), std::string::npos);
}

TEST(ReportHtml, WithoutTheLibraryTheReportIsStaticAndSaysSo) {
  const DygraphsDir env(test_root() / "no-dygraphs-here");
  const std::string h = render_html(two_runs());
  EXPECT_EQ(h.find("class=\"plot-data\""), std::string::npos);
  EXPECT_NE(h.find("Static plots only: the interactive plots need Debian's libjs-dygraphs"), std::string::npos);
  EXPECT_NE(h.find("no-dygraphs-here/dygraph.min.js not found"), std::string::npos);
  EXPECT_GE(count(h, "<svg class=\"static\""), 6u);
}

TEST(ReportHtml, LegendsSitAboveThePlotAreaNotOverTheTraces) {
  const std::string h = render_html(two_runs());
  std::size_t plots = 0;
  for (auto f = h.find("<svg class=\"static\""); f != std::string::npos; f = h.find("<svg class=\"static\"", f + 1)) {
    const std::string svg = h.substr(f, h.find("</svg>", f) - f);
    const std::string ax = "<rect class=\"axis\" x=\"72\" y=\"";
    const auto a = svg.find(ax);
    ASSERT_NE(a, std::string::npos);
    const double top = std::stod(svg.substr(a + ax.size()));
    std::size_t items = 0;
    for (auto t = svg.find("<text class=\"legend"); t != std::string::npos; t = svg.find("<text class=\"legend", t + 1)) {
      const auto y = svg.find(" y=\"", t);
      EXPECT_LT(std::stod(svg.substr(y + 4)), top) << "a legend entry inside the plot area";
      ++items;
    }
    EXPECT_GE(items, 1u);
    ++plots;
  }
  EXPECT_GE(plots, 6u);
}

TEST(ReportHtml, SummaryCellsAreShortLongReasonsFoldIntoDetails) {
  SuiteReport rep = two_runs();
  const std::string long_reason(400, 'x');
  rep.runs[0].reasons = {"criterion rms_fin_error_deg_max: " + long_reason, "second reason"};
  const std::string h = render_html(rep);
  const auto t0 = h.find("<table class=\"summary\">"), t1 = h.find("</table>", t0);
  ASSERT_NE(t0, std::string::npos);
  const std::string table = h.substr(t0, t1 - t0);
  EXPECT_NE(table.find("<details><summary>criterion rms_fin_error_deg_max:"), std::string::npos);
  EXPECT_NE(table.find(long_reason), std::string::npos);  // the whole reason is still there, folded
  // Each cell's visible text (tags and folded <details> bodies removed) stays short.
  std::size_t cells = 0;
  for (auto c = table.find("<td"); c != std::string::npos; c = table.find("<td", c + 1)) {
    std::string cell = table.substr(c, table.find("</td>", c) - c);
    for (auto d = cell.find("</summary>"); d != std::string::npos; d = cell.find("</summary>"))
      cell.erase(d, cell.find("</details>", d) - d);
    std::string text;
    bool tag = false;
    for (char ch : cell) {
      if (ch == '<') tag = true;
      else if (ch == '>') tag = false;
      else if (!tag) text += ch;
    }
    EXPECT_LE(text.size(), 90u) << text;
    ++cells;
  }
  EXPECT_EQ(cells, 2u * 15u);
  // the run cell names the test, the whole run in its title
  EXPECT_NE(table.find("title=\"" + rep.runs[0].suite + "/" + rep.runs[0].scenario + "/" + rep.runs[0].run_id + "\""),
            std::string::npos);
}
