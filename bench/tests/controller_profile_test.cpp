// Tests of controller profiles (docs/controller-contract.md): the shipped profiles load, bad ones are
// refused with file:line:col naming key and value, a profile maps onto a run (builtin / plugin / external),
// certificate criteria need a certificate, `controller: {profile: FILE}` in a suite, plan.json round trip.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/scenario.hpp"

namespace finhil::bench {
namespace {

namespace fs = std::filesystem;
const std::string kSrc = FINHIL_SOURCE_DIR;

std::string error_of(const std::string& yaml) {
  try {
    (void)parse_controller_profile(yaml, "bad.yaml");
  } catch (const ControllerProfileError& e) {
    return e.what();
  }
  return "";
}

fs::path tmpdir() {
  const fs::path d = fs::temp_directory_path() / ("finhil_ctlprofile_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

Suite suite_with(const std::string& controller_yaml, const std::string& criteria = "") {
  const fs::path f = tmpdir() / "s.yaml";
  std::ofstream(f) << "suite: t\ndefaults:\n  plant: {card: " << kSrc << "/config/plant/reference_fin.yaml}\n"
                   << "  duration_s: 1.0\n  reference: {kind: sine, axis: fin, amplitude_deg: 4, frequency_hz: 1}\n"
                   << "scenarios:\n  - name: a\n    controller: " << controller_yaml << "\n"
                   << criteria;
  return load_suite(f.string());
}

TEST(controller_profile, ShippedProfilesLoad) {
  const ControllerProfile pd = load_controller_profile(kSrc + "/config/controllers/python_pd.yaml");
  EXPECT_EQ(pd.name, "python_pd");
  EXPECT_EQ(pd.kind, ControllerKind::kExternal);
  EXPECT_DOUBLE_EQ(pd.answer_deadline_s, 0.2);
  EXPECT_DOUBLE_EQ(pd.prerun_window_s, 1.0);
  EXPECT_TRUE(pd.uses_tachometer && pd.lockstep && pd.realtime);
  EXPECT_FALSE(pd.certificate.has_value());
  const ControllerProfile pid = resolve_controller_profile("pid", kSrc + "/config");
  EXPECT_EQ(pid.kind, ControllerKind::kBuiltin);
  EXPECT_EQ(pid.controller, "pid");
  for (const char* f : {"python_pd_declared_kept.yaml", "python_pd_declared_broken.yaml"}) {
    const ControllerProfile d = load_controller_profile(kSrc + "/tools/controller_sdk/tests/" + f);
    ASSERT_TRUE(d.certificate.has_value()) << f;
    EXPECT_EQ((*d.certificate)["origin"], "declared");
    EXPECT_EQ((*d.certificate)["kind"], "sampled_ellipsoid");
  }
  EXPECT_THROW((void)resolve_controller_profile("no_such_profile", kSrc + "/config"), ControllerProfileError);
}

TEST(controller_profile, BadProfilesNameFileLineColumnKeyAndValue) {
  struct Case {
    const char* yaml;
    const char* needle;
  };
  const Case cases[] = {
      {"kind: external\nanswer_deadline: 1\n", "bad.yaml:2:1: answer_deadline: got 'answer_deadline', expected one of:"},
      {"kind: remote\n", "bad.yaml:1:7: kind: got 'remote', expected builtin, plugin or external"},
      {"name: x\n", "bad.yaml:1:1: kind: got '', expected builtin, plugin or external (required)"},
      {"kind: builtin\ncontroller: lqr\n", "bad.yaml:2:13: controller: got 'lqr', expected one of: pid,"},
      {"kind: plugin\nparams: {a: 1}\n", "library: got '', expected the plugin's shared library"},
      {"kind: external\nparams: {a: 1}\n", "bad.yaml:2:9: params: got '(a map)', expected no entry for kind external"},
      {"kind: external\nlockstep: {answer_deadline_s: -1}\n",
       "bad.yaml:2:31: lockstep.answer_deadline_s: got '-1', expected a number in (0, 60]"},
      {"kind: external\nprerun: {window_s: 0.1}\n", "prerun.window_s: got '0.1', expected >= 0.25 s"},
      {"kind: external\nbus: can0\n", "bad.yaml:2:6: bus: got 'can0', expected slot, socketcan:IFACE or udp://"},
      {"kind: external\ntime_modes: [warp]\n", "time_modes[]: got 'warp', expected lockstep or realtime"},
      {"kind: builtin\ncontroller: pid\nbus: slot\n", "bus: got 'slot', expected no entry for kind builtin"},
      {"kind: external\ncertificate: {kind: sampled_ellipsoid, origin: derived, M: [[1, 0], [0, 1]], c: 1}\n",
       "certificate.origin: got 'derived', expected declared"},
      {"kind: external\ncertificate: {kind: sampled_ellipsoid, M: [[1, 2], [2, 1]], c: 1}\n",
       "certificate.M: got '[[1, 2], [2, 1]]', expected a symmetric positive definite matrix"},
      {"kind: external\ncertificate: {kind: lyapunov_ball, M: [[1, 0], [0, 1]], c: 1}\n",
       "certificate.kind: got 'lyapunov_ball', expected sampled_ellipsoid"},
      {"kind: external\ncertificate: {kind: sampled_ellipsoid, M: [[1, 0], [0, 1]]}\n",
       "certificate.c: got '', expected the level c > 0"},
      {"kind: [external\n", "bad.yaml:2:1: YAML syntax error"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.yaml);
    EXPECT_NE(e.find(c.needle), std::string::npos) << "yaml:\n" << c.yaml << "error:\n" << e;
  }
  // every problem is reported, not just the first
  const std::string two = error_of("kind: external\nfoo: 1\nlockstep: {answer_deadline_s: x}\n");
  EXPECT_NE(two.find("foo"), std::string::npos);
  EXPECT_NE(two.find("answer_deadline_s: got 'x'"), std::string::npos);
}

TEST(controller_profile, AppliesToARun) {
  RunSpec run;
  run.plan.scenario = "s";
  run.plan.controller = {"pid", {}};
  // builtin
  ControllerProfile b = parse_controller_profile("kind: builtin\ncontroller: robust_observer\nparams: {observer_radius: 200}\n", "b.yaml");
  EXPECT_EQ(apply_controller_profile(b, run), "");
  EXPECT_EQ(run.plan.controller.name, "robust_observer");
  ASSERT_EQ(run.plan.controller.params.size(), 1U);
  EXPECT_EQ(run.controller_profile.kind, "builtin");
  // plugin: controller name `plugin`, params library + the plugin's own
  ControllerProfile p = parse_controller_profile("kind: plugin\nlibrary: libpd.so\nparams: {kp: 3}\n", "/opt/x/p.yaml");
  EXPECT_EQ(p.library, "/opt/x/libpd.so");
  EXPECT_EQ(apply_controller_profile(p, run), "");
  EXPECT_EQ(run.plan.controller.name, "plugin");
  ASSERT_EQ(run.plan.controller.params.size(), 2U);
  EXPECT_EQ(run.plan.controller.params[0].key, "kp");
  EXPECT_EQ(run.plan.controller.params[1].key, "library");
  EXPECT_EQ(run.plan.controller.params[1].value, "/opt/x/libpd.so");
  // external: the plan names it `external` with the answer deadline; implies the tachometer capability
  ControllerProfile e = parse_controller_profile("kind: external\nlockstep: {answer_deadline_s: 0.05}\n", "e.yaml");
  EXPECT_EQ(apply_controller_profile(e, run), "");
  EXPECT_EQ(run.plan.controller.name, "external");
  EXPECT_EQ(run.plan.controller.params[0].key, "answer_deadline_s");
  EXPECT_EQ(run.plan.controller.params[0].value, "0.05");
  EXPECT_EQ(run.controller_profile.kind, "external");
  EXPECT_DOUBLE_EQ(run.controller_profile.answer_deadline_s, 0.05);
  EXPECT_NE(std::find(run.requires_caps.begin(), run.requires_caps.end(), "tachometer"), run.requires_caps.end());
  // certificate criteria without a declared certificate: a contradiction naming them
  run.criteria.entered_certificate = true;
  run.criteria.more["certified_bound_deg_max"] = 0.1;
  const std::string why = apply_controller_profile(e, run);
  EXPECT_NE(why.find("uses certificate criteria (entered_certificate, certified_bound_deg_max)"), std::string::npos) << why;
  EXPECT_NE(why.find("declares no certificate"), std::string::npos);
  // ... with one they are fine, and design.json carries it as declared
  ControllerProfile ec = parse_controller_profile(
      "kind: external\ncertificate: {kind: sampled_ellipsoid, M: [[2, 0.1], [0.1, 0.01]], c: 0.5}\n", "ec.yaml");
  EXPECT_EQ(apply_controller_profile(ec, run), "");
  const nlohmann::json d = external_design_json(run, 0.01, 10.0);
  EXPECT_EQ(d["kind"], "external");
  EXPECT_EQ(d["certificate"]["origin"], "declared");
  EXPECT_EQ(d["certificate"]["c"], 0.5);
  EXPECT_EQ(d["plant"]["gear"], 0.01);
  // time modes
  ControllerProfile rt_only = parse_controller_profile("kind: external\ntime_modes: [realtime]\n", "r.yaml");
  run.criteria = {};
  run.plan.time_mode = TimeMode::kLockstep;
  EXPECT_NE(apply_controller_profile(rt_only, run).find("does not follow SYNC"), std::string::npos);
  run.plan.time_mode = TimeMode::kRealtime;
  EXPECT_EQ(apply_controller_profile(rt_only, run), "");
}

TEST(controller_profile, SuiteSelectsAProfileAndPlanJsonKeepsIt) {
  const std::string pd = kSrc + "/config/controllers/python_pd.yaml";
  const Suite s = suite_with("{profile: " + pd + "}");
  ASSERT_EQ(s.runs.size(), 1U);
  const RunSpec& r = s.runs[0];
  EXPECT_EQ(r.plan.controller.name, "external");
  EXPECT_EQ(r.controller_profile.name, "python_pd");
  EXPECT_EQ(r.controller_profile.kind, "external");
  const nlohmann::json j = to_json(r);
  ASSERT_TRUE(j.contains("controller_profile"));
  EXPECT_EQ(j["controller_profile"]["kind"], "external");
  const RunSpec back = run_spec_from_json(j);
  EXPECT_EQ(back.controller_profile.name, "python_pd");
  EXPECT_DOUBLE_EQ(back.controller_profile.answer_deadline_s, 0.2);
  EXPECT_EQ(to_json(back), j);
  // a plain controller writes no controller_profile (plan.json of existing suites unchanged)
  EXPECT_FALSE(to_json(suite_with("{name: pid}").runs[0]).contains("controller_profile"));
}

std::string load_error(const std::string& controller_yaml, const std::string& criteria = "") {
  try {
    (void)suite_with(controller_yaml, criteria);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST(controller_profile, SuiteErrorsNameTheSuiteAndTheProfile) {
  const fs::path bad = tmpdir() / "bad_profile.yaml";
  std::ofstream(bad) << "kind: external\nanswer_deadline: 0.1\n";
  const std::string e1 = load_error("{profile: " + bad.string() + "}");
  EXPECT_NE(e1.find("s.yaml:8:27:"), std::string::npos) << e1;
  EXPECT_NE(e1.find("controller.profile"), std::string::npos) << e1;
  EXPECT_NE(e1.find(bad.string() + ":2:1: answer_deadline"), std::string::npos) << e1;
  const std::string e2 = load_error("{profile: " + kSrc + "/config/controllers/pid.yaml, name: pid}");
  EXPECT_NE(e2.find("either 'profile:' or 'name:'/'params:'"), std::string::npos) << e2;
  const std::string e3 = load_error("{profile: missing_profile.yaml}");
  EXPECT_NE(e3.find("an existing, readable controller profile"), std::string::npos) << e3;
  const std::string e3b = load_error("{profile: /nonexistent/x.yaml}");  // outside the suite's tree
  EXPECT_NE(e3b.find("inside the suite's directory tree"), std::string::npos) << e3b;
  const std::string e4 = load_error("{profile: " + kSrc + "/config/controllers/python_pd.yaml}",
                                    "    criteria: {entered_certificate: true}\n");
  EXPECT_NE(e4.find("declares no certificate"), std::string::npos) << e4;
}

}  // namespace
}  // namespace finhil::bench
