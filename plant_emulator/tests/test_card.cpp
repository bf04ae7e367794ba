// Plant card: the reference card, round trip, overrides, and bad cards with their messages.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "finhil/plant/plant_card.hpp"

namespace fp = finhil::plant;

namespace {

const char* kRef = "config/plant/reference_fin.yaml";  // tests run in the source tree

std::string ref_text() {
  std::ifstream in(kRef);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Replace the first occurrence of `from` (must exist) in the reference card.
std::string mutate(const std::string& from, const std::string& to, std::string s = ref_text()) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

void expect_same(const fp::PlantParams& a, const fp::PlantParams& b) {
  EXPECT_EQ(fp::to_yaml(a), fp::to_yaml(b));
}

}  // namespace

TEST(PlantCard, ReferenceCardHasTheIssueValuesAndEqualsTheDefaults) {
  const fp::PlantParams p = fp::load_plant_card(kRef);
  EXPECT_EQ(p.R_c, 0.299);
  EXPECT_EQ(p.L, 0.082e-3);
  EXPECT_EQ(p.K_t, 0.0302);
  EXPECT_EQ(p.K_e, 0.0302);
  EXPECT_EQ(p.K_a, 2.4);
  EXPECT_EQ(p.u_c_max, 10.0);
  EXPECT_EQ(p.V_supply, 24.0);
  EXPECT_EQ(p.I_m, 1.42e-5);
  EXPECT_EQ(p.I_L, 5.0e-3);
  EXPECT_EQ(p.K1, 0.1);
  EXPECT_EQ(p.load.model, fp::LoadModel::kEq14);
  EXPECT_EQ(p.load.d[0], 0.0756);
  EXPECT_EQ(p.load.d[1], -0.6710);
  EXPECT_EQ(p.load.U, 15.0);
  EXPECT_NEAR(p.theta_L_max, 30.0 * 3.14159265358979323846 / 180.0, 1e-15);
  EXPECT_NEAR(p.box.d_min[0], 0.5 * 0.0756, 1e-15);
  EXPECT_NEAR(p.box.d_max[1], 0.5 * -0.6710, 1e-15);
  EXPECT_EQ(p.box.U_min, 10.0);
  EXPECT_EQ(p.box.U_max, 20.0);
  EXPECT_NEAR(p.I_eq(), 1.42e-5 + 2e-6 + 1e-5 * 0.01 + 5.02e-3 * 1e-4, 1e-20);
  expect_same(p, fp::PlantParams{});  // header defaults == reference card
}

TEST(PlantCard, ToYamlRoundTrips) {
  fp::PlantParams p = fp::load_plant_card(kRef);
  p.L = 0.0;
  p.load.model = fp::LoadModel::kEq15;
  p.load.d[2] = 0.00123456789;
  p.pot.shaft = fp::PotentiometerParams::Shaft::kMotor;
  p.pot.range_min = -50;
  p.pot.range_max = 50;
  p.tach.present = false;
  p.extras.end_stops = true;
  const fp::PlantParams q = fp::parse_plant_card(fp::to_yaml(p), "roundtrip");
  expect_same(p, q);
  EXPECT_EQ(q.load.d[2], 0.00123456789);
  EXPECT_EQ(q.pot.shaft, fp::PotentiometerParams::Shaft::kMotor);
}

TEST(PlantCard, OverridesUseDottedKeys) {
  fp::PlantParams p = fp::load_plant_card(kRef);
  fp::apply_overrides(p, {{"load.U", "12"}, {"R_c", "0.3"}, {"extras.end_stops", "true"}, {"pot.adc_bits", "16"},
                          {"load.model", "eq15"}},
                      "--set");
  EXPECT_EQ(p.load.U, 12.0);
  EXPECT_EQ(p.R_c, 0.3);
  EXPECT_TRUE(p.extras.end_stops);
  EXPECT_EQ(p.pot.adc_bits, 16);
  EXPECT_EQ(p.load.model, fp::LoadModel::kEq15);
  // A failing override leaves p unchanged and names the key and value.
  const fp::PlantParams before = p;
  try {
    fp::apply_overrides(p, {{"load.U", "fast"}}, "--set");
    FAIL() << "no exception";
  } catch (const fp::PlantCardError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("load.U"), std::string::npos) << m;
    EXPECT_NE(m.find("fast"), std::string::npos) << m;
  }
  expect_same(p, before);
  EXPECT_THROW(fp::apply_overrides(p, {{"load.Q", "1"}}, "--set"), fp::PlantCardError);
  EXPECT_THROW(fp::apply_overrides(p, {{"R_c", "-1"}}, "--set"), fp::PlantCardError);
}

struct BadCard {
  const char* name;
  std::string text;
  std::vector<std::string> fragments;  // all must appear in the message
};

std::vector<BadCard> bad_cards() {
  return {
      {"unknown_top_key", mutate("R_c: 0.299", "R_c: 0.299\nR_cc: 1"), {"unknown key 'R_cc'", "did you mean 'R_c'", ":8:1"}},
      {"unknown_section_key", mutate("  U: 15.0", "  U: 15.0\n  Ux: 3"), {"unknown key 'load.Ux'", "did you mean 'load.U'"}},
      {"missing_key", mutate("K_a: 2.4", ""), {"missing key 'K_a'"}},
      {"missing_section_key", mutate("  rate_hz: 1000.0\n\ntach:", "\ntach:"), {"missing key 'pot.rate_hz'"}},
      {"wrong_type_number", mutate("R_c: 0.299", "R_c: abc"), {"key 'R_c'", "value 'abc'", "expected a number", ":7:6"}},
      {"wrong_type_int", mutate("  adc_bits: 12\n  offset", "  adc_bits: 12.5\n  offset"), {"key 'pot.adc_bits'", "'12.5'", "expected an integer"}},
      {"wrong_type_bool", mutate("present: true", "present: maybe"), {"key 'tach.present'", "'maybe'", "true or false"}},
      {"wrong_type_sequence", mutate("L: 0.082e-3", "L: [1, 2]"), {"key 'L'", "expected a scalar"}},
      {"negative_inertia", mutate("I_L: 5.0e-3", "I_L: -5.0e-3"), {"key 'I_L'", "value '-0.005'", "out of range", ">= 0"}},
      {"zero_resistance", mutate("R_c: 0.299", "R_c: 0"), {"key 'R_c'", "value '0'", "> 0"}},
      {"adc_bits_too_many", mutate("  adc_bits: 12\n  offset", "  adc_bits: 25\n  offset"), {"key 'pot.adc_bits'", "'25'", "<= 24"}},
      {"adc_bits_zero", mutate("  adc_bits: 12      # signed", "  adc_bits: 0"), {"key 'tach.adc_bits'", "'0'", ">= 1"}},
      {"U_min_above_U_max", mutate("U_min: 10.0", "U_min: 25.0"), {"key 'box.U_min'", "'25'", "greater than box.U_max"}},
      {"box_inverted", mutate("d1_min: 0.0378", "d1_min: 0.2"), {"key 'box.d1_min'", "greater than box.d1_max"}},
      {"bad_model", mutate("model: eq14", "model: eq16"), {"key 'load.model'", "'eq16'", "eq14, eq15"}},
      {"bad_shaft", mutate("shaft: fin", "shaft: rudder"), {"key 'pot.shaft'", "'rudder'"}},
      {"nan", mutate("  rho_f: 1025.0", "  rho_f: .nan"), {"key 'load.rho_f'", "finite"}},
      {"dt_too_large_for_L", mutate("dt: 2.0e-5", "dt: 5.0e-4"), {"key 'dt'", "'5e-04'", "electrical time constant"}},
      {"dt_out_of_range", mutate("dt: 2.0e-5", "dt: 0.01"), {"key 'dt'", "<= 0.001"}},
      {"pot_range_inverted", mutate("  range_max: 0.6108652381980153", "  range_max: -0.7"), {"key 'pot.range_max'", "greater than pot.range_min"}},
      {"coulomb_too_sharp", mutate("coulomb_velocity_scale: 0.1", "coulomb_velocity_scale: 0.0001",
                                  mutate("coulomb_friction: 0.0 ", "coulomb_friction: 0.1 ")),
       {"key 'extras.coulomb_velocity_scale'", "too small for dt"}},
      {"stop_too_stiff", mutate("end_stop_stiffness: 1.0e5", "end_stop_stiffness: 1.0e9", mutate("end_stops: false", "end_stops: true")), {"key 'extras.end_stop_stiffness'", "too stiff"}},
      {"not_a_map", "- 1\n- 2\n", {"must be a YAML map"}},
      {"syntax_error", mutate("R_c: 0.299", "R_c: [0.299"), {"YAML syntax error"}},
      {"section_not_map", mutate("load:               #", "load: 3\nxload:  #"), {"key 'load'", "expected a map"}},
      {"duplicate_key", mutate("K1: 0.1", "K1: 0.1\nK1: 0.2"), {"duplicate key 'K1'"}},
  };
}

TEST(PlantCard, BadCardsAreRejectedWithMessagesNamingFileKeyAndValue) {
  const auto cards = bad_cards();
  ASSERT_GE(cards.size(), 10U);
  for (const auto& c : cards) {
    SCOPED_TRACE(c.name);
    const std::string origin = std::string("cards/") + c.name + ".yaml";
    try {
      (void)fp::parse_plant_card(c.text, origin);
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const fp::PlantCardError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(origin, 0), 0U) << "message does not start with the file name: " << m;
      for (const auto& f : c.fragments) EXPECT_NE(m.find(f), std::string::npos) << "'" << f << "' not in: " << m;
    }
  }
}

TEST(PlantCard, MissingFileIsAnError) {
  try {
    (void)fp::load_plant_card("/nonexistent/card.yaml");
    FAIL();
  } catch (const fp::PlantCardError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/card.yaml"), std::string::npos);
  }
}

TEST(PlantCard, ValidateRejectsBadStructs) {
  fp::PlantParams p;
  EXPECT_NO_THROW(fp::validate(p, "struct"));
  p.I_m = -1.0;
  EXPECT_THROW(fp::validate(p, "struct"), fp::PlantCardError);
  p = fp::PlantParams{};
  p.extras.backlash = 0.01;
  p.I_L = 0.0;
  p.I_s4 = 0.0;
  EXPECT_THROW(fp::validate(p, "struct"), fp::PlantCardError);
}
