// finhil::reports scoring on synthetic records: formats, CSV/JSON errors, entry time and margin, error runs,
// criteria, certificate kinds, entered_certificate.
#include "test_reports_util.hpp"

using namespace finhil_reports_test;  // and finhil::reports, fs, json (test_reports_util.hpp)

TEST(Formats, ParsesListAndRejectsUnknown) {
  const Formats f = Formats::parse("junit,md");
  EXPECT_TRUE(f.junit);
  EXPECT_TRUE(f.md);
  EXPECT_FALSE(f.json);
  EXPECT_FALSE(f.html);
  EXPECT_THROW(Formats::parse("junit,pdf"), std::invalid_argument);
}

TEST(Csv, EmptyCellIsNaNAndErrorsNameFileLineColumn) {
  const Table t = parse_csv("t_s,a,b\n0,1,\n1,,2.5\n", "x.csv");
  ASSERT_EQ(t.rows, 2u);
  EXPECT_TRUE(std::isnan((*t.find("b"))[0]));
  EXPECT_TRUE(std::isnan((*t.find("a"))[1]));
  EXPECT_DOUBLE_EQ((*t.find("b"))[1], 2.5);
  EXPECT_TRUE(t.available("a"));
  EXPECT_EQ(t.find("zzz"), nullptr);
  try {
    parse_csv("t_s,a,b\n0,1,2\n1,abc,2\n", "x.csv");
    FAIL() << "no throw";
  } catch (const RecordError& e) {
    EXPECT_STREQ(e.what(), "x.csv:3:3: column 'a': cannot parse 'abc' as a number");
  }
  try {
    parse_csv("t_s,a\n0,1,2\n", "y.csv");
    FAIL() << "no throw";
  } catch (const RecordError& e) {
    EXPECT_NE(std::string(e.what()).find("y.csv:2:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_csv("t_s,t_s\n", "z.csv"), RecordError);
  // %.17g round trip is exact.
  const double v = 0.1 + 0.2;
  const Table r = parse_csv("t_s\n" + g17(v) + "\n", "r.csv");
  EXPECT_EQ((*r.find("t_s"))[0], v);
}

TEST(Json, SyntaxErrorNamesLineAndColumn) {
  try {
    parse_json("{\n  \"a\": 1,\n  \"b\": ]\n}", "p.json");
    FAIL();
  } catch (const RecordError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("p.json:3:8:", 0), 0u) << e.what();
  }
}

TEST(Score, AnalyticEntryTimeAndMargin) {
  // s(t) = 0.5 e^{-t/0.1} + 0.05; V = s²; V_bound = 0.04 → √V_bound = 0.2; entry at t* = −0.1 ln(0.15/0.5).
  const double s0 = 0.5, tau = 0.1, c = 0.05;
  Synth S = decay_run(s0, tau, c);
  S.plan["criteria"] = {{"rms_fin_error_deg_max", 10.0}, {"deadline_misses_max", 5}};
  const fs::path d = tmpdir("analytic");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  ASSERT_EQ(r.verdict, Verdict::pass) << (r.reasons.empty() ? "" : r.reasons.front());
  EXPECT_TRUE(r.met_expect);
  EXPECT_EQ(r.state_source, StateSource::truth);
  const double t_star = -tau * std::log((0.2 - c) / s0);
  EXPECT_NEAR(r.stability.entry_time_s, first_sample_at_or_after(t_star, 1e-3), 1e-12);
  EXPECT_NEAR(r.stability.first_entry_time_s, first_sample_at_or_after(t_star, 1e-3), 1e-12);
  // sup over t ≥ 1 s is at t = 1 s (monotone decay).
  const double s1 = s0 * std::exp(-1.0 / tau) + c;
  EXPECT_NEAR(r.stability.margin, 1.0 - s1 / 0.2, 1e-9);
  EXPECT_TRUE(r.stability.stays_after_settle);
  // Implicit margin_min criterion added and passed.
  bool has_margin = false;
  for (const auto& cr : r.criteria)
    if (cr.name == "margin_min") {
      has_margin = true;
      EXPECT_TRUE(cr.implicit);
      EXPECT_TRUE(cr.passed);
    }
  EXPECT_TRUE(has_margin);
  // Certified bound translated to degrees: sqrt(c (M^-1)_11), fin = gear × motor.
  const double det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
  EXPECT_NEAR(r.certificate.bound_motor_deg, std::sqrt(0.04 * P[1][1] / det) * 180 / kPi, 1e-9);
  EXPECT_NEAR(r.certificate.bound_fin_deg, kGear * r.certificate.bound_motor_deg, 1e-12);
  EXPECT_EQ(r.certificate.bound_source, "computed sqrt(c (M^-1)_11)");
  EXPECT_NEAR(r.gear_ratio, kGear, 1e-15);
  EXPECT_EQ(r.certificate_result, "contained");
  EXPECT_NEAR(r.stability.V_over_c_max, s1 * s1 / 0.04, 1e-9);
  // Status metrics summed / maxed over nodes.
  EXPECT_EQ(r.metrics.deadline_misses, 2);
  EXPECT_EQ(r.metrics.e2e_errors, 0);
  EXPECT_EQ(r.metrics.lateness_max_us, 40);
  EXPECT_EQ(r.metrics.bus_load_percent, 31.5);
  EXPECT_EQ(r.metrics.saturation_fraction, 0.0);
  EXPECT_NEAR(r.metrics.observer_rms_error_deg, 0.001 * 180 / kPi, 1e-9);
  EXPECT_EQ(r.assumption.status, AssumptionStatus::held);
  EXPECT_NEAR(r.assumption.max_ratio, 0.5, 1e-12);
  // Every certificate assumption is checked and held (deadline misses are not stale samples), except the box
  // check: these records carry no plant card, so the bounding function cannot be evaluated (unavailable).
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::unavailable);
  std::vector<std::string> names;
  for (const auto& a : r.assumptions) {
    names.push_back(a.name);
    if (a.name == "uncertainty_in_box") {
      EXPECT_FALSE(a.held.has_value()) << a.detail;
    } else {
      EXPECT_EQ(a.held, std::optional<bool>(true)) << a.name << ": " << a.detail;
    }
  }
  EXPECT_EQ(names, (std::vector<std::string>{"sample_period", "uncertainty_in_box", "e_within_rho", "noise_theta_m",
                                             "noise_omega_m", "no_can_loss", "no_stale_samples", "saturation_free"}));
}

TEST(Score, ExcursionAfterSettleFailsWithNegativeMarginAndLateEntry) {
  Synth S = decay_run(0.5, 0.1, 0.05, /*tb=*/1.5, /*h=*/0.3);
  const fs::path d = tmpdir("spike");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_FALSE(r.met_expect);
  EXPECT_FALSE(r.stability.stays_after_settle);
  // The bump lasts [1.5, 1.51): the last outside sample is 1.509, entry at 1.510.
  EXPECT_NEAR(r.stability.entry_time_s, 1.51, 1e-9);
  const double s_b = 0.5 * std::exp(-1.5 / 0.1) + 0.05 + 0.3;
  EXPECT_NEAR(r.stability.margin, 1.0 - s_b / 0.2, 1e-9);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons.front().find("margin_min"), std::string::npos);
  // No assumption violated, the error left E: a FAIL whose reason gives the time and V/c of the exit.
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::unavailable);
  EXPECT_EQ(r.certificate_result, "left_set");
  EXPECT_NEAR(r.stability.first_exit_t_s, 1.5, 1e-9);
  EXPECT_NEAR(r.stability.first_exit_V_over_c, s_b * s_b / 0.04, 1e-9);
  EXPECT_NE(r.reasons.front().find("left the certified set E after T_settle: first at t = 1.5 s with V/c = 3.06"), std::string::npos)
      << r.reasons.front();
  // The same run with expect: fail meets its expect.
  S.plan["expect"] = "fail";
  S.write_to(d);
  EXPECT_TRUE(score_run(d).met_expect);
}

TEST(Score, EndsOutsideHasNoEntryTime) {
  Synth S = decay_run(0.5, 0.1, 0.05, /*tb=*/1.995, /*h=*/0.5);
  const fs::path d = tmpdir("ends_out");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_TRUE(std::isnan(r.stability.entry_time_s));
  EXPECT_FALSE(std::isnan(r.stability.first_entry_time_s));
}

TEST(Score, NoTruthScoresFromMeasuredDataWithDerivative) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.run["actuator"] = "external";
  S.run["truth"] = false;
  // Measured angle a linear ramp around the reference 0: the central difference gives the slope exactly.
  const double slope = 0.02;
  for (std::size_t k = 0; k < S.rows.size(); ++k) {
    Row& r = S.rows[k];
    const double t = r["t_s"];
    r["theta_d_m_rad"] = 0;
    r["omega_d_m_radps"] = 0;
    r["y_theta_m_rad"] = 0.01 + slope * t;
    r["y_omega_m_radps"] = std::nan("");
    for (const char* c : {"theta_m_rad", "omega_m_radps", "theta_L_rad", "e_true_V", "saturated", "xhat1_rad"}) r[c] = std::nan("");
  }
  S.plan["criteria"] = {{"observer_rms_error_deg_max", 1.0}};
  S.design["uses_tachometer"] = false;  // no tachometer readings: a design that needs none
  const fs::path d = tmpdir("measured");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.state_source, StateSource::measured);
  EXPECT_EQ(r.state_note, "measured, not true state");
  EXPECT_EQ(r.assumption.status, AssumptionStatus::unavailable);
  EXPECT_NE(r.velocity_source.find("central difference"), std::string::npos);
  // x~ at t = 2: (0.01 + 0.04, slope)
  const double x1 = 0.01 + slope * 2.0, x2 = slope;
  const double V = P[0][0] * x1 * x1 + 2 * P[0][1] * x1 * x2 + P[1][1] * x2 * x2;
  EXPECT_NEAR(r.stability.margin, 1.0 - std::sqrt(V / 0.04), 1e-9);
  // An unavailable metric never passes: the observer criterion fails, verdict FAIL (not OUTSIDE_CERTIFICATE).
  EXPECT_EQ(r.verdict, Verdict::fail);
  bool found = false;
  for (const auto& c : r.criteria)
    if (c.name == "observer_rms_error_deg_max") {
      found = true;
      EXPECT_FALSE(c.passed);
    }
  EXPECT_TRUE(found);
  // JUnit and Markdown say so.
  const SuiteReport rep = build_report({r});
  EXPECT_NE(render_junit(rep).find("measured, not true state"), std::string::npos);
  EXPECT_NE(render_markdown(rep).find("measured, not true state"), std::string::npos);
  EXPECT_NE(render_html(rep).find("measured, not true state"), std::string::npos);
}

TEST(Score, ErrorRuns) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.run["outcome"] = "error";
  S.run["reason"] = "controller node died";
  fs::path d = tmpdir("err_outcome");
  S.write_to(d);
  ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_FALSE(r.met_expect);
  EXPECT_FALSE(r.bad_records);
  EXPECT_NE(r.reasons.front().find("controller node died"), std::string::npos);
  // Missing time series.
  S.run["outcome"] = "completed";
  d = tmpdir("err_missing");
  S.write_to(d);
  fs::remove(d / "timeseries.csv");
  r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_NE(r.reasons.front().find("missing record timeseries.csv"), std::string::npos);
  // Malformed CSV → ERROR with file:line:col, flagged as bad records.
  d = tmpdir("err_csv");
  S.write_to(d);
  {
    std::ofstream o(d / "timeseries.csv", std::ios::app);
    o << "2.001,0,0,0,1,0,0,0,0,0,0,2,1,0,zz,0,0,0,0,0,0,0,0,0,0,0,0\n";
  }
  r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_TRUE(r.bad_records);
  EXPECT_NE(r.reasons.front().find("timeseries.csv:2003:"), std::string::npos) << r.reasons.front();
  EXPECT_NE(r.reasons.front().find("omega_m_radps"), std::string::npos);
  const SuiteReport rep = build_report({r});
  EXPECT_EQ(exit_code(rep), 2);
  const std::string junit = render_junit(rep);
  EXPECT_NE(junit.find("<error"), std::string::npos);
  EXPECT_EQ(junit.find("<failure"), std::string::npos);
}

TEST(Score, CriteriaFailureGivesPerCriterionMargin) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  // Saturated rows and E2E errors, in a design whose certificate does not assume their absence: not checked.
  for (std::size_t k = 0; k < S.rows.size(); ++k) S.rows[k]["saturated"] = (k % 10 == 0) ? 1 : 0;
  S.status["nodes"][0]["e2e_errors"] = 1;
  S.status["nodes"][1]["e2e_errors"] = 2;
  S.design["certificate"]["assumptions"]["saturation_free"] = false;
  S.design["certificate"]["assumptions"]["no_can_loss"] = false;
  S.plan["criteria"] = {{"rms_fin_error_deg_max", 1e-6}, {"saturation_fraction_max", 0.2}, {"e2e_errors_max", 0}};
  const fs::path d = tmpdir("criteria");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::unavailable);  // none violated (no plant card: box n/a)
  for (const auto& a : r.assumptions) EXPECT_TRUE(a.name != "saturation_free" && a.name != "no_can_loss") << a.name;
  // rms fin error after settle: gear · s(t) · d1 in degrees.
  double d1, d2;
  unit_direction(d1, d2);
  double acc = 0;
  std::size_t n = 0;
  for (std::size_t k = 1000; k <= 2000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    const double e = kGear * (0.5 * std::exp(-t / 0.1) + 0.05) * d1 * 180 / kPi;
    acc += e * e;
    ++n;
  }
  const double rms = std::sqrt(acc / static_cast<double>(n));
  for (const auto& c : r.criteria) {
    if (c.name == "rms_fin_error_deg_max") {
      EXPECT_FALSE(c.passed);
      EXPECT_NEAR(c.value, rms, 1e-9);
      EXPECT_NEAR(c.margin, 1e-6 - rms, 1e-9);
    } else if (c.name == "saturation_fraction_max") {
      EXPECT_TRUE(c.passed);
      EXPECT_NEAR(c.margin, 0.2 - 201.0 / 2001.0, 1e-12);
    } else if (c.name == "e2e_errors_max") {
      EXPECT_FALSE(c.passed);
      EXPECT_EQ(c.margin, -3);
    }
  }
  // Unknown criterion → ERROR, naming it.
  S.plan["criteria"] = {{"rms_fin_eror_deg_max", 1.0}};
  S.write_to(d);
  const ScoredRun u = score_run(d);
  EXPECT_EQ(u.verdict, Verdict::error);
  EXPECT_TRUE(u.bad_records);
  EXPECT_NE(u.reasons.front().find("rms_fin_eror_deg_max"), std::string::npos);
}

TEST(Score, E2eTimeoutsAreJudgedApartFromE2eErrors) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design["certificate"]["assumptions"]["no_can_loss"] = false;
  S.status["nodes"][0]["e2e_errors"] = 0;
  S.status["nodes"][1]["e2e_errors"] = 0;
  S.status["nodes"][0]["e2e_timeouts"] = 3;  // stale episodes: counted, not errors
  S.status["nodes"][1]["e2e_timeouts"] = 4;
  S.plan["criteria"] = {{"e2e_errors_max", 0}, {"e2e_timeouts_max", 5}};
  const fs::path d = tmpdir("e2e_timeouts");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.metrics.e2e_errors, 0);
  EXPECT_EQ(r.metrics.e2e_timeouts, 7);
  bool saw_errors = false, saw_timeouts = false;
  for (const auto& c : r.criteria) {
    if (c.name == "e2e_errors_max") {
      saw_errors = true;
      EXPECT_TRUE(c.passed) << "timeouts do not count against e2e_errors_max";
    } else if (c.name == "e2e_timeouts_max") {
      saw_timeouts = true;
      EXPECT_FALSE(c.passed);
      EXPECT_EQ(c.value, 7);
      EXPECT_EQ(c.margin, -2);
    }
  }
  EXPECT_TRUE(saw_errors && saw_timeouts);
  EXPECT_EQ(r.verdict, Verdict::fail);
}

TEST(Score, OutsideCertificateIsNotAControllerFailure) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  for (auto& row : S.rows)
    if (row["t_s"] > 0.5 && row["t_s"] < 0.6) row["e_true_V"] = 3.0;  // ρ = 2
  S.plan["expect"] = "outside_certificate";
  const fs::path d = tmpdir("outside");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::outside_certificate);
  EXPECT_TRUE(r.met_expect);
  EXPECT_EQ(r.assumption.status, AssumptionStatus::violated);
  EXPECT_NEAR(r.assumption.max_ratio, 1.5, 1e-12);
  EXPECT_NEAR(r.assumption.first_violation_t_s, 0.501, 1e-9);
  EXPECT_NE(r.reasons.front().find("outside certificate"), std::string::npos);
  // No plant card: the box check is unavailable, |e| <= telemetry rho is the violated assumption.
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::violated);
  EXPECT_EQ(r.certificate_result, "outside_assumptions");
  for (const auto& a : r.assumptions) {
    if (a.name == "uncertainty_in_box") {
      EXPECT_FALSE(a.held.has_value()) << a.detail;
    }
    if (a.name == "e_within_rho") {
      EXPECT_EQ(a.held, std::optional<bool>(false));
      EXPECT_NEAR(a.value, 3.0 / (2.0 + 0.01), 1e-12);  // |e| / (rho + delta_rho)
      EXPECT_EQ(a.limit, 1.0);
    }
  }
  EXPECT_NE(r.reasons.front().find("e_within_rho"), std::string::npos) << r.reasons.front();
}

TEST(Score, PidWithoutCertificateScoredByCriteriaOnly) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  for (auto& row : S.rows) row["rho_V"] = std::nan("");
  S.plan["criteria"] = {{"margin_min", 0.0}, {"peak_fin_error_deg_max", 1.0}};
  const fs::path d = tmpdir("pid");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::pass);
  EXPECT_FALSE(r.stability.applicable);
  EXPECT_TRUE(std::isnan(r.stability.margin));
  EXPECT_EQ(r.assumption.status, AssumptionStatus::not_applicable);
  for (const auto& c : r.criteria)
    if (c.name == "margin_min") {
      EXPECT_FALSE(c.applicable);
    }
}

TEST(Score, RetiredCertificateKindsAreRejected) {
  for (const char* kind : {"lyapunov_ball", "output_ball"}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.design["certificate"] = {{"kind", kind}, {"V_bound", 0.04}, {"R", 0.1}};
    const fs::path d = tmpdir(std::string("retired_") + kind);
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.verdict, Verdict::error);
    EXPECT_TRUE(r.bad_records);
    ASSERT_FALSE(r.reasons.empty());
    const std::string& why = r.reasons.front();
    EXPECT_NE(why.find((d / "design.json").string()), std::string::npos) << why;
    EXPECT_NE(why.find("key 'certificate.kind'"), std::string::npos) << why;
    EXPECT_NE(why.find(std::string("\"") + kind + "\""), std::string::npos) << why;
    EXPECT_NE(why.find("expected sampled_ellipsoid|none"), std::string::npos) << why;
    EXPECT_EQ(exit_code(build_report({r})), 2);
  }
}

// ---- entered_certificate (bool criterion) ----
TEST(Score, EnteredCertificateTrueAndFalse) {
  // s -> 0.05, V = s^2 <= 0.04 after ~0.2 s: the error enters the region and stays for t >= T_settle = 1 s.
  for (const bool want : {true, false}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.plan["criteria"] = {{"entered_certificate", want}};
    const fs::path d = tmpdir(want ? "entered_true" : "entered_false");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    const CriterionResult* c = nullptr;
    for (const auto& x : r.criteria)
      if (x.name == "entered_certificate") c = &x;
    ASSERT_NE(c, nullptr);
    EXPECT_DOUBLE_EQ(c->value, 1.0);
    EXPECT_EQ(c->passed, want) << c->detail;
    EXPECT_EQ(r.verdict, want ? Verdict::pass : Verdict::fail);
    EXPECT_NEAR(c->margin, want ? r.stability.margin : -r.stability.margin, 1e-15);
  }
  // Never settles inside (s -> 0.5, V = 0.25 > 0.04): true fails, false passes.
  for (const bool want : {true, false}) {
    Synth S = decay_run(0.5, 0.1, 0.5);
    S.plan["criteria"] = {{"entered_certificate", want}, {"margin_min", nullptr}};  // no implicit margin_min
    const fs::path d = tmpdir(want ? "never_true" : "never_false");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    ASSERT_FALSE(r.criteria.empty());
    EXPECT_EQ(r.verdict, want ? Verdict::fail : Verdict::pass);
  }
  // A number is not a bool: malformed plan.
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.plan["criteria"] = {{"entered_certificate", 1}};
  const fs::path d = tmpdir("entered_bad");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_NE(r.reasons.front().find("criteria.entered_certificate"), std::string::npos);
}

// ---- timeseries column names: units in every name; records from before keep scoring the same ----
TEST(Score, OldColumnNamesWithoutUnitsScoreLikeTheNewOnes) {
  EXPECT_EQ(current_column_name("rho"), "rho_V");
  EXPECT_EQ(current_column_name("e_true"), "e_true_V");
  EXPECT_EQ(current_column_name("mu"), "mu_au");
  EXPECT_EQ(current_column_name("p"), "p_V");
  EXPECT_EQ(current_column_name("u_c_V"), "u_c_V");
  const fs::path root = tmpdir("old_columns");
  Synth S = card_run(0.0756, 1.0);
  S.write_to(root / "new");
  S.write_to(root / "old");
  std::string csv = read_text(root / "old" / "timeseries.csv");
  const std::string header = csv.substr(0, csv.find('\n'));
  std::string old_header = header;
  for (const auto& [now, was] : {std::pair<std::string, std::string>{"mu_au", "mu"}, {"p_V", "p"}, {"rho_V", "rho"},
                                 {"e_true_V", "e_true"}}) {
    const auto at = old_header.find("," + now + ",");
    ASSERT_NE(at, std::string::npos) << now;
    old_header.replace(at + 1, now.size(), was);
  }
  write(root / "old" / "timeseries.csv", old_header + csv.substr(csv.find('\n')));
  const ScoredRun a = score_run(root / "new"), b = score_run(root / "old");
  ASSERT_EQ(a.assumptions.size(), b.assumptions.size());
  bool e_within_rho_checked = false;
  for (std::size_t i = 0; i < a.assumptions.size(); ++i) {
    EXPECT_EQ(a.assumptions[i].held, b.assumptions[i].held) << a.assumptions[i].name;
    EXPECT_EQ(a.assumptions[i].detail, b.assumptions[i].detail);
    e_within_rho_checked = e_within_rho_checked || (a.assumptions[i].name == "e_within_rho" && a.assumptions[i].held);
  }
  EXPECT_TRUE(e_within_rho_checked);  // the renamed columns were found, not merely absent in both
  EXPECT_EQ(a.verdict, b.verdict);
  EXPECT_EQ(a.assumption.detail, b.assumption.detail);
}
