// design.json's certificate: the writer (certificate_to_json) and the reader (certificate_from_json) are one
// schema — what is written is read back field for field, for every certificate kind, and a malformed object is
// refused with the file and the key.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "finhil/controller/certificate_record.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
using nlohmann::json;

namespace {

constexpr double kR2D = 180.0 / 3.14159265358979323846;

finhil::plant::PlantParams card() { return finhil::plant::load_plant_card("config/plant/reference_fin.yaml"); }

Design design(const std::string& controller, const ParamMap& params) {
  return make_design(controller, card(), params, 1e-3, paper_reference(RefAxis::kFin));
}

// Through text, as the reporter reads it from disk.
CertificateRecord round_trip(const Design& d, std::vector<std::string>& notes) {
  const json written = json::parse(design_to_json(d));
  return certificate_from_json(written.at("certificate"), "design.json", d.gear, notes);
}

void expect_same(double read, double written, const char* what) {
  if (std::isnan(written)) {
    EXPECT_TRUE(std::isnan(read)) << what;
  } else {
    EXPECT_DOUBLE_EQ(read, written) << what;
  }
}

// Every field the record carries equals the design's own value.
void expect_record_of(const Design& d, const CertificateRecord& r) {
  EXPECT_EQ(r.kind, d.certificate);
  EXPECT_EQ(r.note, d.certificate_note);
  if (d.certificate == CertificateKind::kNone) {
    EXPECT_TRUE(r.method.empty());
    EXPECT_TRUE(std::isnan(r.c));
    EXPECT_FALSE(r.assumptions.given);
    return;
  }
  const Design::SampledCertificate& s = d.sampled;
  const EllipseCertificate& E = s.ellipse;
  EXPECT_EQ(r.method, s.augmented ? "zoh_sampled_invariant_ellipsoid_projection" : "zoh_sampled_invariant_ellipsoid");
  EXPECT_EQ(r.origin, "derived");
  EXPECT_FALSE(r.declared());
  EXPECT_EQ(r.state, (std::vector<std::string>{"theta_m_err_rad", "omega_m_err_radps"}));
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) EXPECT_DOUBLE_EQ(r.M[i][j], E.M(i, j)) << i << j;
  EXPECT_DOUBLE_EQ(r.c, E.c);
  EXPECT_DOUBLE_EQ(r.bound_motor_deg, E.bound_motor_rad * kR2D);
  EXPECT_DOUBLE_EQ(r.bound_fin_deg, E.bound_motor_rad * kR2D * d.gear);
  EXPECT_EQ(r.bound_source, "design.json");
  EXPECT_DOUBLE_EQ(r.intersample_peak_fin_deg, E.intersample_motor_rad * kR2D * d.gear);
  EXPECT_TRUE(std::isnan(r.entry_time_s));
  const CertificateAssumptions& a = r.assumptions;
  ASSERT_TRUE(a.given);
  EXPECT_DOUBLE_EQ(a.T_s, s.loop.T);
  EXPECT_DOUBLE_EQ(a.rho_max, s.loop.rho_max);
  EXPECT_DOUBLE_EQ(a.delta, s.loop.delta);
  EXPECT_DOUBLE_EQ(a.delta_feedforward, s.delta_feedforward);
  EXPECT_DOUBLE_EQ(a.delta_rho, s.delta_rho);
  EXPECT_DOUBLE_EQ(a.quant_theta_m_rad, s.quantisation(0));
  EXPECT_DOUBLE_EQ(a.quant_omega_m_radps, s.quantisation(1));
  EXPECT_DOUBLE_EQ(a.noise_theta_m_rad, s.noise_bound(0));
  EXPECT_DOUBLE_EQ(a.noise_omega_m_radps, s.noise_bound(1));
  EXPECT_DOUBLE_EQ(a.u_c_max_V, d.u_c_max);
  EXPECT_EQ(a.saturation_free, std::optional<bool>(s.saturation_free));
  EXPECT_EQ(a.no_can_loss, std::optional<bool>(true));
  EXPECT_EQ(a.no_stale_samples, std::optional<bool>(true));
  ASSERT_EQ(a.box.size(), 12u);
  EXPECT_DOUBLE_EQ(a.box.at("d1_min"), s.box.d_min[0]);
  EXPECT_DOUBLE_EQ(a.box.at("d5_max"), s.box.d_max[4]);
  EXPECT_DOUBLE_EQ(a.box.at("U_max"), s.box.U_max);
  ASSERT_TRUE(r.inductance.given);
  EXPECT_EQ(r.inductance.exists, std::optional<bool>(s.inductance_exists));
  EXPECT_EQ(r.inductance.note, s.inductance_note);
  expect_same(r.inductance.bound_fin_deg, s.inductance_exists ? s.inductance_bound_fin_deg : std::nan(""), "3-state fin");
  if (s.augmented) {
    ASSERT_TRUE(r.full.is_object());
    EXPECT_EQ(r.full.at("state").get<std::vector<std::string>>(), s.aug.state_names);
    EXPECT_DOUBLE_EQ(r.full.at("c").get<double>(), s.aug.c);
    const auto n = static_cast<std::size_t>(s.aug.M.rows());
    ASSERT_EQ(r.full.at("M").size(), n);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = 0; j < n; ++j)
        EXPECT_DOUBLE_EQ(r.full.at("M")[i][j].get<double>(),
                         s.aug.M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)));
  } else {
    EXPECT_TRUE(r.full.is_null());
  }
}

}  // namespace

TEST(CertificateRecord, WrittenAndReadBackForEveryKind) {
  struct Case {
    const char* controller;
    ParamMap params;
    CertificateKind kind;
    bool augmented;
  };
  const std::vector<Case> cases{
      {"pid", {}, CertificateKind::kNone, false},                                             // no certificate
      {"robust_output", {{"derivative_of", "angle"}}, CertificateKind::kNone, false},           // declined, with a note
      {"robust_full_state", {}, CertificateKind::kSampledEllipsoid, false},                   // 2-state ellipse
      {"robust_observer", {{"variant", "reduced"}}, CertificateKind::kSampledEllipsoid, true},  // augmented
      {"robust_output", {{"gamma_rule", "cone"}}, CertificateKind::kSampledEllipsoid, true},    // augmented
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.controller) + (c.params.empty() ? "" : " " + c.params.begin()->second));
    const Design d = design(c.controller, c.params);
    ASSERT_EQ(d.certificate, c.kind);
    ASSERT_EQ(d.sampled.augmented, c.augmented);
    std::vector<std::string> notes;
    expect_record_of(d, round_trip(d, notes));
    EXPECT_TRUE(notes.empty()) << notes.front();  // the stated bound is √(c (M⁻¹)₁₁) exactly
  }
}

TEST(CertificateRecord, MalformedCertificatesNameTheFileAndTheKey) {
  const Design d = design("robust_full_state", {{"inductance_bound", "0"}});
  const json good = json::parse(design_to_json(d)).at("certificate");
  std::vector<std::string> notes;
  const auto error_of = [&](json c) {
    try {
      (void)certificate_from_json(c, "runs/x/design.json", d.gear, notes);
    } catch (const CertificateFormatError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  json c = good;
  c["c"] = -1.0;
  EXPECT_EQ(error_of(c).rfind("runs/x/design.json: key 'certificate.c': expected a positive number", 0), 0u) << error_of(c);
  c = good;
  c["M"] = {{1.0, 2.0}, {3.0, 1.0}};
  EXPECT_NE(error_of(c).find("key 'certificate.M': not symmetric"), std::string::npos) << error_of(c);
  c = good;
  c["assumptions"]["quantisation"]["theta_m_rad"] = -1e-6;
  EXPECT_NE(error_of(c).find("key 'certificate.assumptions.quantisation.theta_m_rad': expected a number >= 0"),
            std::string::npos) << error_of(c);
  c = good;
  c["kind"] = "lyapunov_ball";
  EXPECT_NE(error_of(c).find("retired certificate kind"), std::string::npos) << error_of(c);
  c = good;
  c["assumptions"]["saturation_free"] = "yes";
  EXPECT_NE(error_of(c).find("key 'certificate.assumptions.saturation_free': expected true|false"), std::string::npos)
      << error_of(c);
  // A stated bound that disagrees with M and c is read, with a note; null reads as no certificate.
  c = good;
  c["bound_motor_deg"] = 2.0 * good["bound_motor_deg"].get<double>();
  EXPECT_EQ(certificate_from_json(c, "design.json", d.gear, notes).bound_motor_deg, c["bound_motor_deg"].get<double>());
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("differs from sqrt(c (M^-1)_11)"), std::string::npos) << notes[0];
  EXPECT_EQ(certificate_from_json(json(nullptr), "design.json", d.gear, notes).kind, CertificateKind::kNone);
}
