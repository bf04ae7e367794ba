// The criterion names live in three places that must not drift apart: the reporter's criterion table
// (finhil::reports::supported_criteria(), what a run is scored by), the bench's scenario validator
// (finhil::bench::known_criteria(), what a suite may say) and docs/scenario-schema.json ($defs.criteria). The same
// for the `expect` values: the reporter's Expect, the bench's Expect and the schema's enum.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "finhil/reports/score.hpp"

namespace {

nlohmann::json schema() {
  std::ifstream in(FINHIL_SCENARIO_SCHEMA);
  EXPECT_TRUE(in.good()) << FINHIL_SCENARIO_SCHEMA;
  std::stringstream ss;
  ss << in.rdbuf();
  return nlohmann::json::parse(ss.str());
}

std::set<std::string> as_set(const std::vector<std::string>& v) { return {v.begin(), v.end()}; }

}  // namespace

TEST(CriteriaLists, ReporterBenchAndSchemaNameTheSameCriteria) {
  const auto& rep = finhil::reports::supported_criteria();
  const auto& bench = finhil::bench::known_criteria();
  const nlohmann::json doc = schema();
  std::set<std::string> sch;
  for (const auto& item : doc.at("$defs").at("criteria").at("properties").items()) sch.insert(item.key());
  EXPECT_EQ(as_set(rep).size(), rep.size()) << "duplicate name in the reporter's criterion table";
  EXPECT_EQ(as_set(bench).size(), bench.size()) << "duplicate name in the bench's criteria keys";
  EXPECT_EQ(as_set(rep), as_set(bench)) << "reporter criterion_defs vs bench known_criteria()";
  EXPECT_EQ(as_set(rep), sch) << "reporter criterion_defs vs docs/scenario-schema.json $defs.criteria.properties";
  EXPECT_TRUE(as_set(rep).count("certified_bound_deg_max"));
  // The schema is closed: an unknown criterion is rejected there as well.
  EXPECT_EQ(doc.at("$defs").at("criteria").at("additionalProperties"), false);
}

TEST(CriteriaLists, ExpectValuesAgree) {
  using RE = finhil::reports::Expect;
  using BE = finhil::bench::Expect;
  const std::set<std::string> rep{finhil::reports::to_string(RE::pass), finhil::reports::to_string(RE::fail),
                                  finhil::reports::to_string(RE::outside_certificate), finhil::reports::to_string(RE::error)};
  const std::set<std::string> bench{finhil::bench::to_string(BE::kPass), finhil::bench::to_string(BE::kFail),
                                    finhil::bench::to_string(BE::kOutsideCertificate), finhil::bench::to_string(BE::kError)};
  std::set<std::string> sch;
  const nlohmann::json doc = schema();
  const auto& props = doc.at("$defs");
  // The expect enum sits in the scenario definition (and the suite defaults reuse it).
  std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& j) {
    if (j.is_object()) {
      if (j.contains("expect") && j["expect"].is_object() && j["expect"].contains("enum"))
        for (const auto& e : j["expect"]["enum"]) sch.insert(e.get<std::string>());
      for (const auto& item : j.items()) walk(item.value());
    } else if (j.is_array()) {
      for (const auto& v : j) walk(v);
    }
  };
  walk(props);
  EXPECT_EQ(rep, bench);
  EXPECT_EQ(rep, sch);
  EXPECT_TRUE(rep.count("error"));
}

// ---- the bench's side of the same names: parsing, null, plan.json (what the reporter then reads) ----
namespace {

struct TmpSuite {
  std::filesystem::path dir = std::filesystem::temp_directory_path() / ("finhil_criteria_lists_" + std::to_string(::getpid()));
  TmpSuite() { std::filesystem::create_directories(dir); }
  ~TmpSuite() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  std::string write(const std::string& text) const {
    const auto p = dir / "suite.yaml";
    std::ofstream(p) << "suite: lists\ndefaults:\n  plant: {card: " << FINHIL_TEST_PLANT_CARD
                     << "}\n  duration_s: 1.0\n  time_mode: lockstep\n"
                        "  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}\n"
                     << text;
    return p.string();
  }
};

}  // namespace

TEST(CriteriaLists, BenchParsesCertifiedBoundExpectErrorAndNullDropsAnInheritedCriterion) {
  TmpSuite tmp;
  const auto suite = finhil::bench::load_suite(tmp.write(R"(  criteria: {certified_bound_deg_max: 0.25, entered_certificate: true, rms_fin_error_deg_max: 1.0}
scenarios:
  - name: default
    controller: {name: robust_full_state}
  - name: pid
    controller: {name: pid}
    criteria: {entered_certificate: null, certified_bound_deg_max: null, margin_min: null}
    expect: fail
  - name: refused
    controller: {name: robust_full_state, params: {epsilon: 209.481}}
    expect: error
)"));
  ASSERT_EQ(suite.runs.size(), 3u);
  const auto j0 = finhil::bench::to_json(suite.runs[0]);
  EXPECT_EQ(j0["criteria"]["certified_bound_deg_max"], 0.25);
  EXPECT_EQ(j0["criteria"]["entered_certificate"], true);
  const auto j1 = finhil::bench::to_json(suite.runs[1]);
  EXPECT_FALSE(j1["criteria"].contains("certified_bound_deg_max")) << j1["criteria"].dump();
  EXPECT_FALSE(j1["criteria"].contains("entered_certificate")) << j1["criteria"].dump();
  EXPECT_TRUE(j1["criteria"]["margin_min"].is_null());
  EXPECT_EQ(j1["criteria"]["rms_fin_error_deg_max"], 1.0);  // the rest is still inherited
  EXPECT_EQ(suite.runs[2].expect, finhil::bench::Expect::kError);
  EXPECT_EQ(finhil::bench::to_json(suite.runs[2])["expect"], "error");
  EXPECT_EQ(finhil::bench::run_spec_from_json(finhil::bench::to_json(suite.runs[2])).expect, finhil::bench::Expect::kError);
  // A bound must be positive.
  try {
    (void)finhil::bench::load_suite(tmp.write("scenarios:\n  - name: a\n    criteria: {certified_bound_deg_max: 0}\n"));
    ADD_FAILURE() << "certified_bound_deg_max: 0 accepted";
  } catch (const finhil::bench::ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("criteria.certified_bound_deg_max"), std::string::npos) << e.what();
  }
}
