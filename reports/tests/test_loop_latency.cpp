// The loop latency (status.json loop_latency, the actuator's ACT_APPLIED echo) and fault resets in scoring and
// the reports: the implicit loop_latency_ms_max of one control period, a late actuator is a FAIL even when an
// assumption is violated too, an explicit criterion without an echo fails, the fault reset in HTML / Markdown.
#include "test_reports_util.hpp"

#include "finhil/reports/report.hpp"

using namespace finhil_reports_test;  // and finhil::reports, fs, json (test_reports_util.hpp)

namespace {

json latency(double p50, double p99, double max) {
  return {{"commands", 2000}, {"echo_frames", 2000}, {"echoed", 1990}, {"p50_ms", p50}, {"p99_ms", p99}, {"max_ms", max}};
}

const CriterionResult* find(const ScoredRun& r, const std::string& name) {
  for (const auto& c : r.criteria)
    if (c.name == name) return &c;
  return nullptr;
}

}  // namespace

TEST(LoopLatency, ImplicitOneControlPeriodWhenTheActuatorEchoes) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.status["loop_latency"] = latency(0.07, 0.13, 0.9);
  const fs::path d = tmpdir("latency_ok");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.metrics.loop_latency_p50_ms, 0.07);
  EXPECT_EQ(r.metrics.loop_latency_max_ms, 0.9);
  const CriterionResult* c = find(r, "loop_latency_ms_max");
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->implicit);
  EXPECT_DOUBLE_EQ(c->limit, 1.0);  // control_period_s 1 ms
  EXPECT_EQ(c->value, 0.13);        // the p99 is judged, not the max
  EXPECT_TRUE(c->passed);
  EXPECT_EQ(r.verdict, Verdict::pass) << (r.reasons.empty() ? "" : r.reasons.front());
  EXPECT_NE(loop_latency_text(r).find("p99 0.13 ms"), std::string::npos) << loop_latency_text(r);
}

TEST(LoopLatency, LateApplicationIsAFailEvenWhenAnAssumptionIsViolated) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  for (auto& row : S.rows)
    if (row["t_s"] > 0.5 && row["t_s"] < 0.6) row["e_true_V"] = 3.0;  // |e| beyond rho: outside the certificate
  S.status["loop_latency"] = latency(5.3, 5.58, 5.75);
  const fs::path d = tmpdir("latency_late");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::violated);
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_EQ(r.certificate_result, "outside_assumptions");
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons.front().find("loop_latency_ms_max: loop_latency_p99_ms = 5.58 ms <= 1 violated"),
            std::string::npos)
      << r.reasons.front();
}

TEST(LoopLatency, NoEchoNoImplicitCriterionAndAnExplicitOneFails) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.status["loop_latency"] = {{"commands", 2000}, {"echo_frames", 0}, {"echoed", 0}, {"p50_ms", nullptr},
                              {"p99_ms", nullptr}, {"max_ms", nullptr}};
  fs::path d = tmpdir("latency_none");
  S.write_to(d);
  ScoredRun r = score_run(d);
  EXPECT_EQ(find(r, "loop_latency_ms_max"), nullptr);
  EXPECT_EQ(loop_latency_text(r), "");
  S.plan["criteria"] = {{"loop_latency_ms_max", 2.0}};
  d = tmpdir("latency_explicit");
  S.write_to(d);
  r = score_run(d);
  const CriterionResult* c = find(r, "loop_latency_ms_max");
  ASSERT_NE(c, nullptr);
  EXPECT_FALSE(c->passed);
  EXPECT_NE(c->detail.find("unavailable"), std::string::npos) << c->detail;
  S.plan["criteria"] = {{"loop_latency_ms_max", nullptr}};  // null: switched off, also when measured
  S.status["loop_latency"] = latency(5.0, 5.0, 5.0);
  d = tmpdir("latency_null");
  S.write_to(d);
  EXPECT_EQ(find(score_run(d), "loop_latency_ms_max"), nullptr);
}

TEST(LoopLatency, FaultResetIsInEveryReport) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.status["fault_resets"] = json::array({{{"at", "2026-12-17T23:42:50.340Z"},
                                           {"fault", "St_State Fault (St_WatchdogTripped, St_SafeState)"},
                                           {"reset_frames", 2}, {"disabled_after_ms", 1.094}, {"enable_after_s", 0.002}}});
  S.status["loop_latency"] = latency(0.2, 0.4, 0.6);
  const fs::path d = tmpdir("fault_reset");
  S.write_to(d);
  const SuiteReport rep = build_report({score_run(d)});
  const auto texts = fault_reset_texts(rep.runs[0]);
  ASSERT_EQ(texts.size(), 1U);
  EXPECT_NE(texts[0].find("St_WatchdogTripped"), std::string::npos) << texts[0];
  EXPECT_NE(texts[0].find("Disabled 1.094 ms after the first"), std::string::npos) << texts[0];
  const std::string md = render_markdown(rep), html = render_html(rep);
  EXPECT_NE(md.find("### Actuator loop latency and fault resets"), std::string::npos);
  EXPECT_NE(md.find("2026-12-17T23:42:50.340Z"), std::string::npos);
  EXPECT_NE(html.find("fault reset"), std::string::npos);
  EXPECT_NE(html.find("loop latency"), std::string::npos);
  const json j = render_json(rep);
  EXPECT_EQ(j["runs"][0]["fault_resets"][0]["reset_frames"], 2);
  EXPECT_EQ(j["runs"][0]["metrics"]["loop_latency_p99_ms"], 0.4);
}
