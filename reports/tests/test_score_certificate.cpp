// finhil::reports: the certificate's assumptions at the true state (Assumption 2, noise, e within rho), the
// sampled-ellipsoid certificate fields, certified_bound_deg_max and expect: error.
#include "test_reports_util.hpp"

using namespace finhil_reports_test;  // and finhil::reports, fs, json (test_reports_util.hpp)

TEST(Score, AssumptionUsesBoundingFunctionAtTrueStateNotTelemetryRho) {
  // True load inside the box, telemetry rho 20x too small: the box check (a) at the true state holds; the
  // controller's own rho did not cover e, which is assumption (b), e_within_rho: OUTSIDE_CERTIFICATE.
  Synth S = card_run(0.0756, 0.05);
  const fs::path d = tmpdir("assume_true_state");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_GT(r.assumption.telemetry_exceed, 0u);
  EXPECT_GT(r.assumption.telemetry_max_ratio, 1.0);
  EXPECT_EQ(r.assumption.status, AssumptionStatus::held) << r.assumption.detail;
  EXPECT_NE(r.assumption.method.find("true state"), std::string::npos);
  EXPECT_LE(r.assumption.max_ratio, 1.0);
  EXPECT_GT(r.assumption.max_ratio, 0.3);  // |e| is a sizeable part of rho (the check is not vacuous)
  ASSERT_NE(find_check(r, "uncertainty_in_box"), nullptr);
  EXPECT_EQ(find_check(r, "uncertainty_in_box")->held, std::optional<bool>(true));
  EXPECT_EQ(find_check(r, "e_within_rho")->held, std::optional<bool>(false));
  EXPECT_NEAR(find_check(r, "e_within_rho")->value, r.assumption.telemetry_max_ratio, 1e-15);
  EXPECT_EQ(r.verdict, Verdict::outside_certificate);
  // Round trip keeps the statistic.
  const ScoredRun back = scored_run_from_json(to_json(r));
  EXPECT_EQ(back.assumption.telemetry_exceed, r.assumption.telemetry_exceed);
  EXPECT_EQ(back.assumption.method, r.assumption.method);
  // The same run with the controller's rho equal to the bounding function: every assumption holds, PASS.
  Synth G = card_run(0.0756, 1.0);
  G.write_to(d);
  const ScoredRun g = score_run(d);
  EXPECT_EQ(g.assumptions_status, AssumptionStatus::held);
  for (const auto& a : g.assumptions) EXPECT_EQ(a.held, std::optional<bool>(true)) << a.name << ": " << a.detail;
  EXPECT_EQ(g.verdict, Verdict::pass);
}

TEST(Score, AssumptionFlagsTrueLoadOutsideTheBox) {
  // d1 = 0.25 > d1_max = 0.1134 (x2.2): |e| exceeds margin 1.2 * max_box|e| + extra; telemetry rho generous.
  Synth S = card_run(0.25, 100.0);
  S.plan["expect"] = "outside_certificate";
  const fs::path d = tmpdir("assume_outside_box");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.assumption.telemetry_exceed, 0u);  // the old method would have missed it
  EXPECT_EQ(r.assumption.status, AssumptionStatus::violated) << r.assumption.detail;
  EXPECT_GT(r.assumption.max_ratio, 1.0);
  EXPECT_EQ(r.verdict, Verdict::outside_certificate);
  EXPECT_TRUE(r.met_expect);
}

TEST(Score, AssumptionPaperLumpingComparesFullE) {
  // Paper lumping: e = (a1 x2^d - x2dot^d + c1 T_L)/b1 from T_L_Nm; inside the box -> held; without T_L_Nm the
  // load part e_true is compared with the load part of the bound (also held); outside the box -> violated.
  {
    Synth S = card_run(0.0756, 1.0, "paper");
    const fs::path d = tmpdir("assume_paper");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.assumption.status, AssumptionStatus::held) << r.assumption.detail;
    EXPECT_NE(r.assumption.method.find("T_L_Nm"), std::string::npos);
  }
  {
    Synth S = card_run(0.0756, 1.0, "paper");
    for (auto& row : S.rows) row["T_L_Nm"] = std::nan("");
    const fs::path d = tmpdir("assume_paper_noTL");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.assumption.status, AssumptionStatus::held) << r.assumption.detail;
    EXPECT_NE(r.assumption.method.find("load part"), std::string::npos);
  }
  {
    Synth S = card_run(0.4, 1.0, "paper");
    for (auto& row : S.rows) row["T_L_Nm"] = std::nan("");
    const fs::path d = tmpdir("assume_paper_out");
    S.write_to(d);
    EXPECT_EQ(score_run(d).assumption.status, AssumptionStatus::violated);
  }
}

// ---- the sampled-ellipsoid certificate ----
TEST(Score, EllipsoidScalingOfMAndCGivesTheSameScore) {
  // E = {x~' M x~ <= c} is the same set for (M, c) and (k M, k c): same margin, entry time, V/c, bound.
  const fs::path d = tmpdir("scale");
  Synth A = decay_run(0.5, 0.1, 0.05);
  A.write_to(d);
  const ScoredRun a = score_run(d);
  Synth B = decay_run(0.5, 0.1, 0.05);
  B.design["certificate"] = ellipsoid(2.5, 2.5 / 0.04);  // c = 2.5: the division by c matters
  B.write_to(d);
  const ScoredRun b = score_run(d);
  EXPECT_NEAR(a.stability.margin, b.stability.margin, 1e-12);
  EXPECT_EQ(a.stability.entry_time_s, b.stability.entry_time_s);
  EXPECT_NEAR(a.stability.V_over_c_max, b.stability.V_over_c_max, 1e-12);
  EXPECT_NEAR(a.certificate.bound_motor_deg, b.certificate.bound_motor_deg, 1e-9);
  ASSERT_EQ(a.plot.V_over_c.size(), b.plot.V_over_c.size());
  for (std::size_t k = 0; k < a.plot.V_over_c.size(); k += 97) EXPECT_NEAR(a.plot.V_over_c[k], b.plot.V_over_c[k], 1e-9);
  // c = 0.08 instead of 0.04 (a bigger set): the margin is 1 − s1/sqrt(0.08).
  Synth C = decay_run(0.5, 0.1, 0.05);
  C.design["certificate"] = ellipsoid(0.08);
  C.write_to(d);
  const double s1 = 0.5 * std::exp(-1.0 / 0.1) + 0.05;
  EXPECT_NEAR(score_run(d).stability.margin, 1.0 - s1 / std::sqrt(0.08), 1e-9);
}

TEST(Score, MalformedEllipsoidNamesFileKeyAndValue) {
  struct Case {
    const char* what;
    std::function<void(json&)> edit;
    const char* needle;
  };
  const std::vector<Case> cases = {
      {"no M", [](json& c) { c.erase("M"); }, "key 'certificate.M': missing"},
      {"M not PD", [](json& c) { c["M"] = {{1.0, 2.0}, {2.0, 1.0}}; }, "key 'certificate.M': not positive definite"},
      {"M asymmetric", [](json& c) { c["M"] = {{1.0, 0.1}, {0.2, 1.0}}; }, "key 'certificate.M': not symmetric"},
      {"c zero", [](json& c) { c["c"] = 0.0; }, "key 'certificate.c': expected a positive number"},
      {"c string", [](json& c) { c["c"] = "1"; }, "key 'certificate.c': expected a number, got \"1\""},
      {"origin", [](json& c) { c["origin"] = "guessed"; }, "key 'certificate.origin': expected derived|declared, got \"guessed\""},
      {"state", [](json& c) { c["state"] = {"theta_L_err_rad", "omega_L_err_radps"}; }, "key 'certificate.state'"},
      {"kind", [](json& c) { c["kind"] = "ellipsoid"; }, "expected sampled_ellipsoid|none, got \"ellipsoid\""},
      {"noise", [](json& c) { c["assumptions"]["noise_bound"]["theta_m_rad"] = -1.0; },
       "key 'certificate.assumptions.noise_bound.theta_m_rad': expected a number >= 0"},
  };
  for (const auto& k : cases) {
    Synth S = decay_run(0.5, 0.1, 0.05, -1, 0, 50);
    k.edit(S.design["certificate"]);
    const fs::path d = tmpdir("bad_cert");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.verdict, Verdict::error) << k.what;
    EXPECT_TRUE(r.bad_records) << k.what;
    ASSERT_FALSE(r.reasons.empty()) << k.what;
    EXPECT_NE(r.reasons.front().find("design.json: " + std::string()), std::string::npos) << r.reasons.front();
    EXPECT_NE(r.reasons.front().find(k.needle), std::string::npos) << k.what << ": " << r.reasons.front();
  }
}

TEST(Score, CertificateFieldsAreReadAndRoundTrip) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design["certificate"]["bound_motor_deg"] = 12.5;  // stated (differs from the projection: noted)
  S.design["certificate"]["bound_fin_deg"] = 0.125;
  S.design["certificate"]["full"] = {{"state", {"x1", "x2", "xhat1"}}, {"M", json::array()}, {"c", 3.0}};
  const fs::path d = tmpdir("cert_fields");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  const Certificate& c = r.certificate;
  EXPECT_EQ(c.kind, CertificateKind::kSampledEllipsoid);
  EXPECT_EQ(c.method, "zoh_sampled_invariant_ellipsoid");
  EXPECT_EQ(c.origin, "derived");
  EXPECT_FALSE(c.declared());
  EXPECT_EQ(c.bound_motor_deg, 12.5);
  EXPECT_EQ(c.bound_fin_deg, 0.125);
  EXPECT_EQ(c.bound_source, "design.json");
  EXPECT_EQ(c.intersample_peak_fin_deg, 0.05);
  EXPECT_TRUE(std::isnan(c.entry_time_s));
  EXPECT_EQ(c.inductance.exists, std::optional<bool>(true));
  EXPECT_EQ(c.inductance.bound_fin_deg, 0.3);
  EXPECT_EQ(c.assumptions.quant_theta_m_rad, 1e-4);
  EXPECT_EQ(c.assumptions.box.at("U_max"), 20.0);
  EXPECT_EQ(c.full["c"], 3.0);
  bool noted = false;
  for (const auto& n : r.notes) noted = noted || n.find("bound_motor_deg = 12.5 differs") != std::string::npos;
  EXPECT_TRUE(noted);
  const json j = to_json(r);
  EXPECT_EQ(to_json(scored_run_from_json(j)).dump(), j.dump());
  // report.json: the assumption list with held true/false/null, value and limit.
  ASSERT_TRUE(j["assumptions"].is_array());
  for (const auto& a : j["assumptions"]) {
    for (const char* k : {"name", "held", "value", "limit", "detail"}) EXPECT_TRUE(a.contains(k)) << a.dump();
    if (a["name"] == "uncertainty_in_box") {
      EXPECT_TRUE(a["held"].is_null());
    }
    if (a["name"] == "noise_theta_m") {
      EXPECT_EQ(a["held"], true);
      EXPECT_EQ(a["limit"], 1e-4);
    }
  }
}

TEST(Score, DeclaredEntryTimeIsChecked) {
  // Entry into E at t* = −0.1 ln(0.15/0.5) ≈ 0.12 s. A certificate claiming "inside after 0.5 s" holds; one
  // claiming "inside after 0.05 s" is wrong on this run: FAIL (every assumption kept).
  for (const double te : {0.5, 0.05}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.design["certificate"]["entry_time_s"] = te;
    const fs::path d = tmpdir("claim");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    EXPECT_EQ(r.stability.entry_claim_held, std::optional<bool>(te > 0.12)) << te;
    EXPECT_EQ(r.verdict, te > 0.12 ? Verdict::pass : Verdict::fail) << te;
    if (te < 0.12) {
      EXPECT_NE(r.reasons.front().find("certificate entry time"), std::string::npos) << r.reasons.front();
    }
  }
}

TEST(Score, KeepsEveryAssumptionAndLeavesTheSetIsAFail) {
  // Full records (plant card, telemetry rho = bounding function): every assumption held; a bump after settle
  // takes the error out of E → FAIL with the time and V/c, never OUTSIDE_CERTIFICATE.
  Synth S = card_run(0.0756, 1.0, "feedforward", 1.5, 0.3);
  const fs::path d = tmpdir("held_left");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.assumptions_status, AssumptionStatus::held);
  for (const auto& a : r.assumptions) EXPECT_EQ(a.held, std::optional<bool>(true)) << a.name << ": " << a.detail;
  EXPECT_EQ(r.verdict, Verdict::fail);
  EXPECT_EQ(r.certificate_result, "left_set");
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons.front().find("first at t = 1.5 s with V/c = "), std::string::npos) << r.reasons.front();
}

// Each assumption, violated on its own, makes the run OUTSIDE_CERTIFICATE — also when the error left E (the
// certificate says nothing about such a run: neither PASS nor FAIL).
TEST(Score, EachViolatedAssumptionGivesOutsideCertificate) {
  struct Case {
    const char* name;
    std::function<void(Synth&)> edit;
  };
  const std::vector<Case> cases = {
      {"sample_period", [](Synth& S) { S.design["certificate"]["assumptions"]["T_s"] = 2e-3; }},
      {"uncertainty_in_box", [](Synth& S) { S = card_run(0.25, 100.0, "feedforward", 1.5, 0.3); }},
      {"e_within_rho", [](Synth& S) { S.rows[1200]["e_true_V"] = 2.5; }},
      {"noise_theta_m", [](Synth& S) { S.rows[700]["y_theta_m_rad"] += 1.5e-4; }},  // quantisation 1e-4, noise 0
      {"noise_omega_m", [](Synth& S) { S.rows[700]["y_omega_m_radps"] -= 2e-3; }},
      {"no_can_loss", [](Synth& S) { S.status["nodes"][1]["can_errors"] = 1; }},
      {"no_stale_samples", [](Synth& S) { S.rows[900]["flags"] = 1; }},
      {"no_stale_samples", [](Synth& S) {  // a tick without a controller sample inside the run
         for (const char* c : {"u_c_V", "y_theta_m_rad", "y_omega_m_radps", "flags", "rho_V"}) S.rows[900][c] = std::nan("");
       }},
      {"no_stale_samples", [](Synth& S) { S.rows[900]["y_omega_m_radps"] = std::nan(""); }},  // tach lost
      {"saturation_free", [](Synth& S) { S.rows[300]["saturated"] = 1; }},
      {"saturation_free", [](Synth& S) { S.rows[300]["u_c_V"] = -10.0; }},  // |u_c| >= u_c_max
  };
  for (const auto& k : cases) {
    for (const bool leaves : {false, true}) {
      Synth S = decay_run(0.5, 0.1, 0.05, leaves ? 1.5 : -1, leaves ? 0.3 : 0);
      k.edit(S);
      const fs::path d = tmpdir("violate");
      S.write_to(d);
      const ScoredRun r = score_run(d);
      const AssumptionCheck* a = find_check(r, k.name);
      ASSERT_NE(a, nullptr) << k.name;
      EXPECT_EQ(a->held, std::optional<bool>(false)) << k.name << ": " << a->detail;
      std::size_t n_false = 0;
      for (const auto& x : r.assumptions) n_false += x.held == false ? 1 : 0;
      EXPECT_EQ(n_false, 1u) << k.name;  // only the one violated
      EXPECT_EQ(r.verdict, Verdict::outside_certificate) << k.name << " leaves=" << leaves;
      EXPECT_EQ(r.certificate_result, "outside_assumptions");
      EXPECT_NE(r.reasons.front().find(k.name), std::string::npos) << r.reasons.front();
    }
  }
}

TEST(Score, NoiseCheckUsesQuantisationPlusNoiseBoundAndTheTachometerOnlyWhenUsed) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.rows[700]["y_theta_m_rad"] += 1.5e-4;
  S.design["certificate"]["assumptions"]["noise_bound"]["theta_m_rad"] = 1e-4;  // limit 2e-4 now
  const fs::path d = tmpdir("noise");
  S.write_to(d);
  ScoredRun r = score_run(d);
  const AssumptionCheck* a = find_check(r, "noise_theta_m");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->held, std::optional<bool>(true)) << a->detail;
  EXPECT_NEAR(a->value, 1.5e-4, 1e-12);
  EXPECT_NEAR(a->limit, 2e-4, 1e-15);
  // A design without the tachometer: its noise is not an assumption.
  S.design["uses_tachometer"] = false;
  S.rows[700]["y_omega_m_radps"] += 1.0;
  S.write_to(d);
  r = score_run(d);
  EXPECT_EQ(find_check(r, "noise_omega_m"), nullptr);
  EXPECT_EQ(r.verdict, Verdict::pass);
  // Measured runs (no truth): the noise cannot be checked (unavailable, never held).
  S.run["truth"] = false;
  S.run["actuator"] = "external";
  S.write_to(d);
  r = score_run(d);
  ASSERT_NE(find_check(r, "noise_theta_m"), nullptr);
  EXPECT_FALSE(find_check(r, "noise_theta_m")->held.has_value());
  EXPECT_EQ(find_check(r, "no_can_loss")->held, std::optional<bool>(true));  // status.json still says
}

// ---- certified_bound_deg_max: a requirement on the design ----
TEST(Score, CertifiedBoundCriterion) {
  const double det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
  const double fin_bound = kGear * std::sqrt(0.04 * P[1][1] / det) * 180 / kPi;
  for (const double limit : {2 * fin_bound, 0.5 * fin_bound}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.plan["criteria"] = {{"certified_bound_deg_max", limit}};
    const fs::path d = tmpdir("cbound");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    const CriterionResult* c = find_criterion(r, "certified_bound_deg_max");
    ASSERT_NE(c, nullptr);
    EXPECT_NEAR(c->value, fin_bound, 1e-12);
    EXPECT_EQ(c->passed, limit > fin_bound);
    EXPECT_NEAR(c->margin, limit - fin_bound, 1e-12);
    EXPECT_EQ(r.verdict, limit > fin_bound ? Verdict::pass : Verdict::fail);
  }
  // A controller without a certificate (PID) proves no bound: FAILS.
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.design = {{"controller", "pid"}, {"plant", {{"gear_ratio", kGear}}}, {"certificate", {{"kind", "none"}}}};
  S.plan["criteria"] = {{"certified_bound_deg_max", 100.0}};
  const fs::path d = tmpdir("cbound_pid");
  S.write_to(d);
  const ScoredRun r = score_run(d);
  const CriterionResult* c = find_criterion(r, "certified_bound_deg_max");
  ASSERT_NE(c, nullptr);
  EXPECT_FALSE(c->passed);
  EXPECT_TRUE(c->applicable);
  EXPECT_NE(c->detail.find("no certificate proves a bound"), std::string::npos) << c->detail;
  EXPECT_EQ(r.verdict, Verdict::fail);
}

// ---- expect: error ----
TEST(Score, ExpectErrorIsMetOnlyByAnError) {
  Synth S = decay_run(0.5, 0.1, 0.05);
  S.plan["expect"] = "error";
  S.run["outcome"] = "rejected";
  S.run["reason"] = "design refused: gamma = 1e-06 below the bound of eq. (44)";
  const fs::path d = tmpdir("expect_error");
  S.rows.clear();  // the bench writes a header-only time series for a run that never started
  S.write_to(d);
  fs::remove(d / "design.json");  // a refused design publishes none
  const ScoredRun r = score_run(d);
  EXPECT_EQ(r.expect, Expect::error);
  EXPECT_EQ(r.verdict, Verdict::error);
  EXPECT_TRUE(r.met_expect);
  EXPECT_FALSE(r.bad_records);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_EQ(r.reasons.front(), "run rejected: design refused: gamma = 1e-06 below the bound of eq. (44)");
  const SuiteReport rep = build_report({r});
  EXPECT_EQ(exit_code(rep), 0);
  const std::string x = render_junit(rep);
  EXPECT_EQ(x.find("<error"), std::string::npos);  // an expected ERROR is a passing testcase
  EXPECT_NE(x.find("errors=\"0\""), std::string::npos);
  EXPECT_EQ(to_json(scored_run_from_json(to_json(r))).dump(), to_json(r).dump());
  // A completed, passing run does not meet expect: error.
  Synth G = decay_run(0.5, 0.1, 0.05);
  G.plan["expect"] = "error";
  G.write_to(d);
  const ScoredRun g = score_run(d);
  EXPECT_EQ(g.verdict, Verdict::pass);
  EXPECT_FALSE(g.met_expect);
  EXPECT_EQ(exit_code(build_report({g})), 1);
  // An unknown expect is a malformed plan, naming the accepted values.
  G.plan["expect"] = "crash";
  G.write_to(d);
  const ScoredRun b = score_run(d);
  EXPECT_TRUE(b.bad_records);
  EXPECT_NE(b.reasons.front().find("expected pass|fail|outside_certificate|error, got \"crash\""), std::string::npos);
}


TEST(Score, EWithinRhoAllowsTheCertificatesDeltaRho) {
  // rho = 2, delta_rho = 0.01: |e| = 2.005 is covered by the proof (|e| <= rho_k + delta_rho), 2.02 is not; a
  // certificate that states no delta_rho allows none.
  struct Case {
    double e;
    bool with_delta;
    bool held;
  };
  for (const Case k : {Case{2.005, true, true}, Case{2.02, true, false}, Case{2.005, false, false}}) {
    Synth S = decay_run(0.5, 0.1, 0.05);
    S.rows[1200]["e_true_V"] = k.e;
    if (!k.with_delta) S.design["certificate"]["assumptions"].erase("delta_rho");
    const fs::path d = tmpdir("delta_rho");
    S.write_to(d);
    const ScoredRun r = score_run(d);
    const AssumptionCheck* a = find_check(r, "e_within_rho");
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(a->held, std::optional<bool>(k.held)) << k.e << " " << k.with_delta << ": " << a->detail;
    EXPECT_NEAR(a->value, k.e / (2.0 + (k.with_delta ? 0.01 : 0.0)), 1e-12);
    EXPECT_EQ(r.verdict, k.held ? Verdict::pass : Verdict::outside_certificate);
  }
}
