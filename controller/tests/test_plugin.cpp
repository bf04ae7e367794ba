// Controller plugins (docs/controller-plugins.md): the loader's setup errors, the built-in controllers through
// the C ABI against the direct path, the real-time path's allocations, design.json of a plugin.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "finhil/test/alloc_guard.hpp"
#include "finhil/sim/closed_loop.hpp"
#include "finhil/controller/plugin.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
using namespace finhil::sim;
namespace plant = finhil::plant;

namespace {

const char* const kCard = "config/plant/reference_fin.yaml";

std::string card_text() {
  std::ifstream f(kCard);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
plant::PlantParams card() { return plant::load_plant_card(kCard); }

std::unique_ptr<PluginController> load(const std::string& lib, ParamMap extra = {},
                                       const std::optional<Reference>& ref = paper_reference(RefAxis::kMotor)) {
  extra["library"] = lib;
  return load_plugin(extra, card(), card_text(), 1e-3, ref);
}

// The setup error's message, or "" when load_plugin did not throw PluginError.
std::string error_of(const std::string& lib, ParamMap extra = {}) {
  try {
    auto c = load(lib, std::move(extra));
    return "";
  } catch (const PluginError& e) {
    return e.what();
  }
}

// Default parameters, or require_certificate=0 for a design that (in this build) finds no certificate for
// the defaults: the comparison is about the command path, not about the certificate.
ParamMap params_for(const std::string& name, const Reference& ref = paper_reference(RefAxis::kMotor)) {
  try {
    (void)make_design(name, card(), {}, 1e-3, ref);
    return {};
  } catch (const DesignError&) {
    return {{"require_certificate", "0"}};
  }
}

}  // namespace

// ---- bad plugins: rejected at setup, with the file and the reason; nothing is created -----------------------

TEST(PluginLoader, MissingFileIsNamed) {
  const std::string m = error_of("/nonexistent/dir/libnope.so");
  EXPECT_NE(m.find("/nonexistent/dir/libnope.so"), std::string::npos) << m;
  EXPECT_NE(m.find("no such file"), std::string::npos) << m;
}

TEST(PluginLoader, FileThatIsNotASharedLibrary) {
  const std::string m = error_of(kCard);  // a YAML file
  EXPECT_NE(m.find("reference_fin.yaml"), std::string::npos) << m;
  EXPECT_NE(m.find("not a loadable shared library"), std::string::npos) << m;
}

TEST(PluginLoader, LibraryWithoutTheEntrySymbolIsNotAPlugin) {
  const std::string m = error_of(FINHIL_TEST_PLUGIN_NOT_A_PLUGIN);
  EXPECT_NE(m.find(FINHIL_TEST_PLUGIN_NOT_A_PLUGIN), std::string::npos) << m;
  EXPECT_NE(m.find("not a finhil plugin"), std::string::npos) << m;
  EXPECT_NE(m.find(FINHIL_PLUGIN_ENTRY_SYMBOL), std::string::npos) << m;
}

TEST(PluginLoader, AbiVersionMismatch) {
  const std::string m = error_of(FINHIL_TEST_PLUGIN_ABI_MISMATCH);
  EXPECT_NE(m.find(FINHIL_TEST_PLUGIN_ABI_MISMATCH), std::string::npos) << m;
  EXPECT_NE(m.find("ABI version mismatch: the plugin was built for finhil plugin ABI " +
                   std::to_string(FINHIL_PLUGIN_ABI_VERSION + 1)),
            std::string::npos)
      << m;
}

TEST(PluginLoader, MissingFunctionPointer) {
  const std::string m = error_of(FINHIL_TEST_PLUGIN_MISSING_UPDATE);
  EXPECT_NE(m.find("no function pointer 'update'"), std::string::npos) << m;
}

TEST(PluginLoader, CreateFailureCarriesThePluginsMessage) {
  const std::string m = error_of(FINHIL_TEST_PLUGIN_CREATE_FAILS, {{"gain", "-3"}});
  EXPECT_NE(m.find("create() of plugin 'bad_plugin' failed: parameter 'gain': value '-3' must be > 0"), std::string::npos) << m;
  const std::string b = error_of(FINHIL_BUILTIN_PLUGIN, {{"controller", "robust_full_state"}, {"epsilon", "-1"}});
  EXPECT_NE(b.find("failed: "), std::string::npos) << b;
  EXPECT_NE(b.find("epsilon"), std::string::npos) << b;
  const std::string u = error_of(FINHIL_PD_PLUGIN, {{"bogus", "1"}});
  EXPECT_NE(u.find("unknown parameter 'bogus'"), std::string::npos) << u;
}

TEST(PluginLoader, NoLibraryParameter) {
  try {
    (void)load_plugin({{"controller", "pid"}}, card(), card_text(), 1e-3);
    FAIL() << "no exception";
  } catch (const DesignError& e) {
    EXPECT_NE(std::string(e.what()).find("'library' missing"), std::string::npos) << e.what();
  }
}

TEST(PluginLoader, CheckOnlyOpensAndNamesTheTable) {
  EXPECT_EQ(check_plugin_library(FINHIL_BUILTIN_PLUGIN).name, "finhil_builtin");
  EXPECT_TRUE(check_plugin_library(FINHIL_BUILTIN_PLUGIN).exports_certificate);
  EXPECT_EQ(check_plugin_library(FINHIL_PD_PLUGIN).name, "pd_plugin");
  EXPECT_FALSE(check_plugin_library(FINHIL_TEST_PLUGIN_C_ZERO).exports_certificate);
  EXPECT_THROW((void)check_plugin_library(FINHIL_TEST_PLUGIN_NOT_A_PLUGIN), PluginError);
}

// ---- the four built-ins through the ABI: the same commands as the direct path ------------------------------

TEST(PluginBuiltin, SameCommandsAsTheDirectPathForEveryController) {
  const plant::PlantParams pp = card();
  for (RefAxis axis : {RefAxis::kMotor, RefAxis::kFin}) {
    const Reference ref = paper_reference(axis);
    for (const auto& name : controller_names()) {
      ParamMap params = params_for(name, ref);
      auto direct = make_controller(name, pp, params, 1e-3, ref);
      params["controller"] = name;
      auto plug = load(FINHIL_BUILTIN_PLUGIN, params, ref);
      EXPECT_EQ(plug->uses_tachometer(), direct->uses_tachometer()) << name;
      LoopConfig cfg;
      cfg.duration = 0.6;
      cfg.seed = 7;
      const ReferenceGenerator gen(ref, pp.gear());
      const LoopResult a = run_closed_loop(pp, *direct, gen, cfg);
      const LoopResult b = run_closed_loop(pp, *plug, gen, cfg);
      ASSERT_EQ(a.samples.size(), b.samples.size());
      ASSERT_GT(a.samples.size(), 500U);
      std::size_t differ = 0;
      for (std::size_t k = 0; k < a.samples.size(); ++k) {
        const Command &x = a.samples[k].cmd, &y = b.samples[k].cmd;
        if (x.u_c != y.u_c || x.xhat1 != y.xhat1 || x.xhat2 != y.xhat2 || x.mu != y.mu || x.p != y.p ||
            x.rho != y.rho || x.u_unsat != y.u_unsat || x.result != y.result)
          ++differ;
      }
      EXPECT_EQ(differ, 0U) << name << " on the " << to_string(axis) << " axis: commands differ in " << differ << " of "
                            << a.samples.size() << " cycles";
      EXPECT_EQ(plug->error_cycles(), 0U);
    }
  }
}

TEST(PluginBuiltin, DerivedCertificateIsExportedAsDeclared) {
  const Reference ref = paper_reference(RefAxis::kMotor);
  const Design d = make_design("robust_full_state", card(), {}, 1e-3, ref);
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid);
  auto plug = load(FINHIL_BUILTIN_PLUGIN, {{"controller", "robust_full_state"}}, ref);
  ASSERT_TRUE(plug->declared_certificate().has_value());
  const auto j = nlohmann::json::parse(plugin_design_json(*plug));
  EXPECT_EQ(j["controller"], "plugin");
  EXPECT_EQ(j["kind"], "plugin");
  EXPECT_EQ(j["plugin"]["name"], "finhil_builtin");
  EXPECT_EQ(j["uses_tachometer"], true);
  const auto& c = j["certificate"];
  EXPECT_EQ(c["kind"], "sampled_ellipsoid");
  EXPECT_EQ(c["origin"], "declared");
  EXPECT_EQ(c["M"][0][0].get<double>(), d.sampled.ellipse.M(0, 0));
  EXPECT_EQ(c["M"][1][1].get<double>(), d.sampled.ellipse.M(1, 1));
  EXPECT_EQ(c["c"].get<double>(), d.sampled.ellipse.c);
  EXPECT_NEAR(c["bound_fin_deg"].get<double>(), d.theta_L_bound_deg, 1e-9 * d.theta_L_bound_deg);
  EXPECT_EQ(c["assumptions"]["T_s"].get<double>(), 1e-3);
  EXPECT_EQ(c["assumptions"]["delta_rho"].get<double>(), d.sampled.delta_rho);
  EXPECT_EQ(c["assumptions"]["box"]["U_max"].get<double>(), d.sampled.box.U_max);
  // PID has no certificate: none (and declare_certificate=0 suppresses the export)
  auto pid = load(FINHIL_BUILTIN_PLUGIN, {{"controller", "pid"}});
  EXPECT_EQ(nlohmann::json::parse(plugin_design_json(*pid))["certificate"]["kind"], "none");
  auto quiet = load(FINHIL_BUILTIN_PLUGIN, {{"controller", "robust_full_state"}, {"declare_certificate", "0"}}, ref);
  EXPECT_FALSE(quiet->declared_certificate().has_value());
}

// ---- real time: update() through the ABI allocates nothing --------------------------------------------------

TEST(PluginRealtime, UpdateAllocatesNothing) {
  finhil::test::AllocGuard create_guard;
  ParamMap op = params_for("robust_observer");
  op["controller"] = "robust_observer";
  auto obs = load(FINHIL_BUILTIN_PLUGIN, op);
  // the guard sees the plugin's own allocations (make_design inside the .so), so a zero below is meaningful
  EXPECT_GT(create_guard.count(), 10u);
  auto pd = load(FINHIL_PD_PLUGIN, {{"declare_fin_bound_deg", "0.1"}});
  auto full = load(FINHIL_BUILTIN_PLUGIN, {{"controller", "robust_full_state"}});
  const ReferenceGenerator gen(paper_reference(RefAxis::kMotor), card().gear());
  for (PluginController* c : {obs.get(), pd.get(), full.get()}) {
    c->reset(0.0, 0.0);
    Measurement m;
    m.theta_m_valid = true;
    m.omega_m_valid = true;
    finhil::test::AllocGuard guard;
    double sum = 0.0;
    for (int k = 0; k < 2000; ++k) {
      m.t = k * 1e-3;
      m.theta_m = 0.9 * gen.motor(m.t).x1;
      m.theta_m_valid = k % 7 != 3;  // stale samples take the other branches
      m.omega_m = gen.motor(m.t).x2;
      sum += c->update(m, gen.motor(m.t)).u_c;
    }
    c->reset(0.1, 0.0);
    EXPECT_EQ(guard.count(), 0u) << c->plugin_name() << " allocated in update()/reset()";
    EXPECT_TRUE(std::isfinite(sum));
  }
}

// ---- a plain-C plugin; the loader clips and counts bad commands ---------------------------------------------

TEST(PluginLoader, PlainCPluginRunsAndCommandsAreClipped) {
  auto c = load(FINHIL_TEST_PLUGIN_C_ZERO);
  EXPECT_EQ(c->plugin_name(), "bad_plugin");
  EXPECT_EQ(c->name(), "plugin");
  EXPECT_FALSE(c->uses_tachometer());
  Measurement m;
  m.theta_m_valid = true;
  EXPECT_EQ(c->update(m, {}).u_c, 0.0);
  m.theta_m_valid = false;  // this test plugin then commands 1e9 V
  const Command big = c->update(m, {});
  EXPECT_EQ(big.u_c, card().u_c_max);
  EXPECT_EQ(big.result, ControlResult::kSaturated);
  EXPECT_EQ(nlohmann::json::parse(plugin_design_json(*c))["certificate"]["kind"], "none");
}

TEST(PluginLoader, FailedUpdateCommandsZeroAndIsCounted) {
  auto c = load(FINHIL_TEST_PLUGIN_C_ERROR);
  Measurement m;
  m.theta_m_valid = false;  // this test plugin then returns FINHIL_PLUGIN_ERROR (with 1e9 V in the struct)
  for (int k = 0; k < 3; ++k) EXPECT_EQ(c->update(m, {}).u_c, 0.0);
  m.theta_m_valid = true;
  EXPECT_EQ(c->update(m, {}).u_c, 0.0);
  EXPECT_EQ(c->error_cycles(), 3U);
}

// ---- the PD example: closed loop in process, declared fin bound in design.json ------------------------------

TEST(PluginPd, TracksThePaperReferenceInProcess) {
  const plant::PlantParams pp = card();
  auto pd = load(FINHIL_PD_PLUGIN);
  LoopConfig cfg;
  cfg.duration = 2.0;
  const LoopResult r = run_closed_loop(pp, *pd, ReferenceGenerator(paper_reference(RefAxis::kMotor), pp.gear()), cfg);
  std::cout << "pd_plugin in process, paper reference (motor axis): rms fin error " << r.metrics.rms_err_fin_deg
            << " deg, peak " << r.metrics.peak_err_fin_deg << " deg, peak u " << r.metrics.peak_u_c << " V\n";
  EXPECT_LT(r.metrics.rms_err_fin_deg, 0.02);
  EXPECT_GT(r.metrics.rms_err_fin_deg, 0.0);
}

TEST(PluginPd, DeclaredFinBoundBecomesADeclaredEllipsoid) {
  auto pd = load(FINHIL_PD_PLUGIN, {{"declare_fin_bound_deg", "0.05"}, {"declare_entry_time_s", "0.3"}});
  const auto j = nlohmann::json::parse(plugin_design_json(*pd));
  const auto& c = j["certificate"];
  EXPECT_EQ(c["kind"], "sampled_ellipsoid");
  EXPECT_EQ(c["origin"], "declared");
  EXPECT_EQ(c["method"], "declared_fin_bound");
  EXPECT_NEAR(c["bound_fin_deg"].get<double>(), 0.05, 1e-12);
  EXPECT_EQ(c["entry_time_s"].get<double>(), 0.3);
  EXPECT_EQ(c["assumptions"]["T_s"].get<double>(), 1e-3);
  EXPECT_TRUE(c["assumptions"]["rho_max"].is_null());
  EXPECT_EQ(j["plugin"]["reports_rho"], false);
  auto none = load(FINHIL_PD_PLUGIN);
  EXPECT_EQ(nlohmann::json::parse(plugin_design_json(*none))["certificate"]["kind"], "none");
}
