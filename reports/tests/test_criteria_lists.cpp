// The criterion names live in three places that must not drift apart: the reporter's criterion table
// (finhil::reports::supported_criteria(), what a run is scored by), the bench's scenario validator
// (finhil::bench::known_criteria(), what a suite may say) and docs/scenario-schema.json ($defs.criteria). The same
// for the `expect` values: the reporter's Expect, the bench's Expect and the schema's enum.
#include <gtest/gtest.h>

#include <algorithm>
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
