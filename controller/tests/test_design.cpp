#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>

#include "finhil/controller/design.hpp"
#include "finhil/controller/linalg.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
namespace plant = finhil::plant;

namespace {
plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }

std::string error_of(const std::string& name, const ParamMap& p) {
  try {
    (void)make_design(name, card(), p, 1e-3);
  } catch (const DesignError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Design, PlantCoefficientsMatchHandComputation) {
  const auto pp = card();
  const double Ieq = 1.42e-5 + 2e-6 + (8e-6 + 2e-6) * 0.01 + (2e-5 + 5e-3) * 1e-4;
  const Design d = make_design("robust_full_state", pp, {}, 1e-3);
  EXPECT_NEAR(d.I_eq, Ieq, 1e-18);
  EXPECT_NEAR(d.a1, -0.0302 * 0.0302 / (0.299 * Ieq), 1e-9);
  EXPECT_NEAR(d.b1, 0.0302 * 2.4 / (0.299 * Ieq), 1e-6);
  EXPECT_NEAR(d.c1, -0.01 / Ieq, 1e-9);
}

TEST(Design, FullStatePolesAndLyapunovByHand) {
  const auto pp = card();
  const Design d = make_design("robust_full_state", pp, {{"poles", "-120,-200"}, {"q11", "1"}}, 1e-3);
  // poles where asked
  const Eigen::Matrix2d Acl = d.A - d.B * d.K;
  EXPECT_NEAR(-Acl.trace(), 320.0, 1e-9);
  EXPECT_NEAR(Acl.determinant(), 24000.0, 1e-6);
  EXPECT_LT(d.lyapunov_residual, 1e-9);
  // P by the companion-form closed form for Q = I: Ā = [[0,1],[−α0,−α1]]
  const double al0 = d.b1 * d.K(0), al1 = d.b1 * d.K(1) - d.a1;
  const double P11 = (al0 * al0 + al0 + al1 * al1) / (2 * al0 * al1), P12 = 1.0 / (2 * al0),
               P22 = (1 + al0) / (2 * al0 * al1);
  EXPECT_NEAR(d.P(0, 0), P11, 1e-9 * P11);
  EXPECT_NEAR(d.P(0, 1), P12, 1e-9 * P12);
  EXPECT_NEAR(d.P(1, 1), P22, 1e-9 * P22);
  // The certificate is the sampled-data ellipse; its projection is what the design reports.
  EXPECT_EQ(d.certificate, CertificateKind::kSampledEllipsoid);
  const auto& E = d.sampled.ellipse;
  EXPECT_NEAR(d.theta_m_bound_rad, std::sqrt(E.c * E.M.inverse()(0, 0)), 1e-12);
  EXPECT_NEAR(d.theta_L_bound_deg, d.theta_m_bound_deg * 0.01, 1e-12);
  EXPECT_NEAR(d.theta_m_bound_deg, d.theta_m_bound_rad * 180.0 / M_PI, 1e-12);
  EXPECT_TRUE(d.spr_holds);
  EXPECT_TRUE(d.uses_tachometer);
}

TEST(Design, DefaultQShape) {
  const Design dflt = make_design("robust_full_state", card(), {}, 1e-3);
  EXPECT_NEAR(dflt.Q(0, 0), 150.0 * 150.0, 1e-6);  // default Q = diag(ω_n², 1)
  EXPECT_NEAR(dflt.P(0, 1) / dflt.P(1, 1), 150.0, 1e-6);  // BᵀP ∝ [α1/2, 1]: sliding-variable weighting
}

TEST(Design, BoundingFunctionIsExactMaxOverTheBox) {
  for (const auto model : {plant::LoadModel::kEq14, plant::LoadModel::kEq15}) {
    auto pp = card();
    pp.load.model = model;
    for (const Lumping l : {Lumping::kPaper, Lumping::kFeedforward}) {
      const BoundingFunction rho(pp, l, 1.0, 0.0);
      std::mt19937 rng(3);
      std::uniform_real_distribution<double> th(-0.6, 0.6), thd(-8.0, 8.0), u01(0.0, 1.0);
      for (int k = 0; k < 200; ++k) {
        const double x1 = th(rng) / pp.gear(), x2 = thd(rng) / pp.gear();
        const RefSample r{x1, 0.3 * x2, 2000.0 * (u01(rng) - 0.5)};
        const double bound = rho.max_abs_e(x1, x2, r);
        // brute force over every corner of the box (the max of an affine-in-each-d function is at a corner)
        double corner_max = 0.0;
        for (int mask = 0; mask < 64; ++mask) {
          std::array<double, 5> d{};
          for (int i = 0; i < 5; ++i) d[static_cast<std::size_t>(i)] = (mask >> i) & 1 ? pp.box.d_max[static_cast<std::size_t>(i)] : pp.box.d_min[static_cast<std::size_t>(i)];
          const double U = (mask >> 5) & 1 ? pp.box.U_max : pp.box.U_min;
          const double TL = plant::load_torque(model, d, pp.gear() * x1, pp.gear() * x2, pp.load.rho_f, pp.load.A_R, U);
          const double kn = l == Lumping::kPaper ? pp.a1() * r.x2 - r.x2_dot : 0.0;
          corner_max = std::max(corner_max, std::abs(kn + pp.c1() * TL) / pp.b1());
          // random interior points never exceed the bound
          std::array<double, 5> di{};
          for (int i = 0; i < 5; ++i)
            di[static_cast<std::size_t>(i)] = pp.box.d_min[static_cast<std::size_t>(i)] + u01(rng) * (pp.box.d_max[static_cast<std::size_t>(i)] - pp.box.d_min[static_cast<std::size_t>(i)]);
          const double Ui = pp.box.U_min + u01(rng) * (pp.box.U_max - pp.box.U_min);
          const double TLi = plant::load_torque(model, di, pp.gear() * x1, pp.gear() * x2, pp.load.rho_f, pp.load.A_R, Ui);
          EXPECT_LE(std::abs(kn + pp.c1() * TLi) / pp.b1(), bound * (1 + 1e-12) + 1e-15);
        }
        EXPECT_NEAR(bound, corner_max, 1e-12 * std::max(1.0, corner_max));
      }
    }
  }
}

TEST(Design, OutputControllerKypSprAndGammaBound) {
  const auto pp = card();
  const Design d = make_design("robust_output", pp, {{"gamma_rule", "cone"}}, 1e-3, paper_reference(RefAxis::kFin));
  EXPECT_TRUE(d.spr_holds) << d.spr_detail;
  EXPECT_LT(d.lyapunov_residual, 1e-9);
  EXPECT_FALSE(d.uses_tachometer);
  ASSERT_TRUE(d.output_part.has_value());
  EXPECT_GE(d.output().gamma, d.output().gamma_min * (1 - 1e-9));
  // C = BᵀP (eq. 38)
  const Eigen::RowVector2d C = d.B.transpose() * d.P;
  EXPECT_NEAR((C - d.C).norm(), 0.0, 1e-12);
  // KYP: ĀᵀP + PĀ = −QᵀQ with Ā = A − BW
  const Eigen::Matrix2d Ab = d.A - d.B * d.output().W;
  EXPECT_LT((Ab.transpose() * d.P + d.P * Ab + d.Q).norm() / d.Q.norm(), 1e-9);
  // (44), componentwise: (m1 + a r1 + b r2)²/(2γ) ≤ C1 (q1 r1² + q2 r2²) + C2 for every r1, r2 ≥ 0
  const double q1 = d.Q(0, 0), q2 = d.Q(1, 1), lq = std::min(q1, q2);
  EXPECT_GT(d.output().m2_theta, 0.0);
  for (double r1 = 0.0; r1 < 50.0; r1 += 0.25)
    for (double r2 = 0.0; r2 < 2000.0; r2 += 20.0) {
      const double rho = d.output().m1 + d.output().m2_theta * r1 + d.output().m2_omega * r2;
      EXPECT_LE(rho * rho / (2.0 * d.output().gamma), (d.output().C1 * (q1 * r1 * r1 + q2 * r2 * r2) + d.output().C2) * (1 + 1e-9));
    }
  EXPECT_NEAR(d.R, std::sqrt(d.output().C2 / ((1 - d.output().C1) * lq)), 1e-12 * d.R);
  // the certified level set contains the ellipse x̃ᵀQᵀQx̃ ≤ C2/(1−C1): check on its boundary
  for (int k = 0; k < 360; ++k) {
    const double c = d.output().C2 / (1 - d.output().C1), a = k * M_PI / 180.0;
    const Eigen::Vector2d x(std::sqrt(c / q1) * std::cos(a), std::sqrt(c / q2) * std::sin(a));
    EXPECT_LE(x.dot(d.P * x), d.V_bound * (1 + 1e-9));
  }
  // velocity gain = shared linear part (−trace = 300 for the double pole at −150) + κ/(b1 T), κ = 0.2
  const Eigen::Matrix2d Acl = d.A - d.B * d.K;
  EXPECT_NEAR(-Acl.trace(), 300.0 + 0.2 / 1e-3, 1e-6);
  // the isotropic (paper-as-printed) rule is far more demanding: the default γ is below its bound
  EXPECT_THROW((void)make_design("robust_output", pp, {{"gamma_rule", "cone_isotropic"}}, 1e-3,
                                 paper_reference(RefAxis::kFin)),
               DesignError);
  // a fixed gamma selects the fixed (cone) rule by default
  EXPECT_EQ(make_design("robust_output", pp, {{"gamma", "0.05"}, {"w1", "2"}}, 1e-3).output().gamma_rule, GammaRule::kCone44);
}

TEST(Design, OutputControllerPointwiseGammaRule) {
  const auto pp = card();
  for (RefAxis axis : {RefAxis::kFin, RefAxis::kMotor}) {
    const Design d = make_design("robust_output", pp, {}, 1e-3, paper_reference(axis));
    EXPECT_EQ(d.output().gamma_rule, GammaRule::kPointwise33);
    EXPECT_TRUE(d.spr_holds) << d.spr_detail;
    EXPECT_FALSE(d.uses_tachometer);
    // the linear part W + γ_lin C is the shared target (double pole at −150): the PID's rule uses the same
    const Eigen::Matrix2d Acl = d.A - d.B * d.K;
    EXPECT_NEAR(-Acl.trace(), 300.0, 1e-6);
    EXPECT_NEAR(Acl.determinant(), 22500.0, 1e-6);
    EXPECT_NEAR(d.output().gamma_lin, d.K(1), 1e-15);
    // KYP with Ā = A − BW, C = BᵀP
    const Eigen::Matrix2d Ab = d.A - d.B * d.output().W;
    EXPECT_LT((Ab.transpose() * d.P + d.P * Ab + d.Q).norm() / d.Q.norm(), 1e-9);
    EXPECT_NEAR((d.B.transpose() * d.P - d.C).norm(), 0.0, 1e-12);
    // C2 rule: Δγ = min(κ/(b1 T), ρ_max/Δy) with κ = 1, ν = 1; γ = γ_lin + ρ_max²/(2 C2)
    const double dg = std::min(1.0 / (d.b1 * 1e-3), d.rho_max / d.output().output_step);
    EXPECT_NEAR(d.output().C2, d.rho_max * d.rho_max / (2.0 * dg), 1e-12 * d.output().C2);
    EXPECT_NEAR(d.output().gamma, d.output().gamma_lin + dg, 1e-12);
    EXPECT_NEAR(d.output().gamma_min, dg, 1e-12);
    // resolution: 12-bit pot over ±35° of fin → motor side / (K1 K2)
    EXPECT_NEAR(d.output().angle_resolution, (70.0 * M_PI / 180.0) / 4095.0 / 0.01, 1e-3 * d.output().angle_resolution);
    EXPECT_LT(d.output().discrete_radius, 1.0);
    EXPECT_GT(d.output().discrete_radius, 0.0);
    // (40) pointwise: γ(x,t) ≥ ρ²/(2(C2 + C1 x̃ᵀQᵀQx̃)) for the law's γ at any error (x̃1, x̃2)
    const double C1 = d.output().C1, C2 = d.output().C2, q1 = d.Q(0, 0), q2 = d.Q(1, 1);
    for (double rho = 0.0; rho < 5.0; rho += 0.25)
      for (double e1 = -1.0; e1 <= 1.0; e1 += 0.05)
        for (double e2 = -200.0; e2 <= 200.0; e2 += 20.0) {
          const double g = d.output().gamma_lin + 0.5 * rho * rho / (C2 + C1 * q1 * e1 * e1);
          EXPECT_GE(g * (1 + 1e-12), rho * rho / (2.0 * (C2 + C1 * (q1 * e1 * e1 + q2 * e2 * e2))));
        }
    EXPECT_NEAR(d.R, std::sqrt(C2 / ((1 - C1) * std::min(q1, q2))), 1e-12 * d.R);
  }
  // fin axis: the discrete-time limit binds (κ/(b1T)); motor axis (ρ_max 100× smaller): the resolution limit
  const Design fin = make_design("robust_output", pp, {}, 1e-3, paper_reference(RefAxis::kFin));
  const Design mot = make_design("robust_output", pp, {}, 1e-3, paper_reference(RefAxis::kMotor));
  EXPECT_NEAR(fin.output().gamma_min, 1.0 / (fin.b1 * 1e-3), 1e-12);
  EXPECT_NEAR(mot.output().gamma_min, mot.rho_max / mot.output().output_step, 1e-12);
  EXPECT_LT(fin.theta_L_bound_deg, 1.5);  // certified fin-angle bound (paper scenario on the fin axis)
  // C2 given: it is used; too small → the sampled loop would be unstable → rejected
  const Design c = make_design("robust_output", pp, {{"C2", "50"}}, 1e-3, paper_reference(RefAxis::kFin));
  EXPECT_DOUBLE_EQ(c.output().C2, 50.0);
  EXPECT_GT(c.R, fin.R);
}

TEST(Design, ObserverPolesPlacedLeftOfController) {
  const auto pp = card();
  const Design d = make_design("robust_observer", pp, {}, 1e-3);
  ASSERT_EQ(d.observer().poles.size(), 2u);
  for (const auto& z : d.observer().poles) EXPECT_LT(z.real(), std::min(d.poles[0].real(), d.poles[1].real()));
  EXPECT_FALSE(d.uses_tachometer);
  const Design r = make_design("robust_observer", pp, {{"variant", "reduced"}, {"observer_poles", "-600"}}, 1e-3);
  EXPECT_NEAR(d.a1 - r.observer().G(1), -600.0, 1e-9);  // eq14: no velocity term in ∂g/∂x
  const Design b = make_design("robust_observer", pp, {{"observer_placement", "butterworth"}, {"observer_radius", "500"}}, 1e-3);
  EXPECT_NEAR(std::abs(b.observer().poles[0]), 500.0, 1e-9);
  EXPECT_NEAR(b.observer().poles[0].real(), -500.0 / std::sqrt(2.0), 1e-9);
}

TEST(Design, EachControllerHasItsOwnPartsAndNoOther) {
  const auto pp = card();
  const Design pid = make_design("pid", pp, {}, 1e-3);
  const Design out = make_design("robust_output", pp, {}, 1e-3);
  const Design obs = make_design("robust_observer", pp, {{"variant", "reduced"}}, 1e-3);
  EXPECT_TRUE(pid.pid_part && !pid.full_state_part && !pid.output_part && !pid.observer_part);
  EXPECT_TRUE(!out.pid_part && !out.full_state_part && out.output_part && !out.observer_part);
  // the observer-based controller runs the full-state law on the estimate: both parts
  EXPECT_TRUE(!obs.pid_part && obs.full_state_part && !obs.output_part && obs.observer_part);
  EXPECT_GT(obs.full_state().epsilon, 0.0);
  EXPECT_EQ(obs.observer().variant, ObserverVariant::kReducedOrder);
  try {
    (void)pid.output();
    ADD_FAILURE() << "a PID design has no output part";
  } catch (const DesignError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'pid'"), std::string::npos) << m;
    EXPECT_NE(m.find("no output part"), std::string::npos) << m;
  }
  EXPECT_THROW((void)out.pid(), DesignError);
  EXPECT_THROW((void)out.full_state(), DesignError);
  EXPECT_THROW((void)pid.observer(), DesignError);
}

TEST(Design, PidTunedToTheSameBandwidth) {
  const auto pp = card();
  const Design d = make_design("pid", pp, {}, 1e-3);
  // s³ + (b1 kd − a1) s² + b1 kp s + b1 ki = (s + 150)³
  EXPECT_NEAR(d.b1 * d.pid().kd - d.a1, 450.0, 1e-6);
  EXPECT_NEAR(d.b1 * d.pid().kp, 3 * 150.0 * 150.0, 1e-4);
  EXPECT_NEAR(d.b1 * d.pid().ki, 150.0 * 150.0 * 150.0, 1e-2);
  EXPECT_FALSE(d.uses_tachometer);
}

TEST(Design, BadParametersRejectedWithClearMessages) {
  auto has = [](const std::string& msg, const std::string& part) {
    EXPECT_NE(msg.find(part), std::string::npos) << "message: '" << msg << "' lacks '" << part << "'";
  };
  has(error_of("robust_full_state", {{"k1", "-1"}, {"k2", "0.001"}}), "Hurwitz");
  has(error_of("robust_full_state", {{"k1", "-1"}, {"k2", "0.001"}}), "k1,k2");
  has(error_of("robust_full_state", {{"epsilon", "0"}}), "'epsilon'");
  has(error_of("robust_full_state", {{"epsilon", "-0.5"}}), "must be > 0");
  has(error_of("robust_observer", {{"observer_poles", "10"}}), "observer_poles");
  has(error_of("robust_observer", {{"observer_poles", "-100+50j,20"}}), "observer_poles");
  has(error_of("robust_output", {{"gamma_rule", "cone"}, {"C2", "1e-9"}}), "below the bound");
  has(error_of("robust_output", {{"C2", "1e-9"}}), "sampled loop unstable");
  has(error_of("robust_output", {{"gamma", "0.05"}, {"gamma_rule", "pointwise"}}), "computes gamma in every cycle");
  has(error_of("robust_output", {{"noise_ratio", "0"}}), "'noise_ratio'");
  has(error_of("robust_output", {{"derivative_of", "tach"}}), "error|angle");
  has(error_of("robust_output", {{"gamma", "1e-7"}, {"w1", "1"}}), "below the bound");
  has(error_of("robust_output", {{"C1", "1.5"}}), "'C1'");
  has(error_of("robust_full_state", {{"bogus", "1"}}), "unknown parameter key");
  has(error_of("robust_full_state", {{"epsilon", "abc"}}), "not a number");
  has(error_of("robust_full_state", {{"poles", "3,-4"}}), "left half plane");
  has(error_of("robust_full_state", {{"lumping", "magic"}}), "feedforward|paper");
  has(error_of("fuzzy", {}), "unknown");
  has(error_of("robust_full_state", {{"q11", "-1"}}), "positive definite");
  has(error_of("robust_full_state", {{"k1", "1"}}), "give both k1 and k2");
}

TEST(Design, JsonHasEveryRecordsKey) {
  const auto pp = card();
  for (const auto& name : controller_names()) {
    const Design d = make_design(name, pp, {}, 1e-3);
    const auto j = nlohmann::json::parse(design_to_json(d));
    for (const char* k : {"controller", "plant", "A", "B", "K", "poles", "Q", "P", "P_eig", "lyapunov_residual",
                          "epsilon", "gamma", "C1", "C2", "W", "G", "observer_poles", "rho", "certificate", "spr",
                          "uses_tachometer"})
      EXPECT_TRUE(j.contains(k)) << name << " lacks " << k;
    for (const char* k : {"I_eq", "a1", "b1", "c1"}) EXPECT_TRUE(j["plant"].contains(k));
    for (const char* k : {"min", "max", "lumping"}) EXPECT_TRUE(j["rho"].contains(k));
    EXPECT_TRUE(j["certificate"].contains("kind"));
    if (j["certificate"]["kind"] == "sampled_ellipsoid") {
      for (const char* k : {"method", "origin", "state", "M", "c", "bound_fin_deg", "bound_motor_deg",
                            "intersample_peak_fin_deg", "assumptions", "inductance"}) {
        EXPECT_TRUE(j["certificate"].contains(k)) << k;
      }
    }
    EXPECT_TRUE(j["spr"].contains("holds"));
    EXPECT_EQ(j["controller"], name);
    EXPECT_EQ(j["uses_tachometer"], d.uses_tachometer);
    EXPECT_FALSE(design_to_text(d).empty());
  }
}

// The bench's tachometer capability comes from this rule; it must say what the design sets.
TEST(Design, NeedsTachometerIsWhatTheDesignSets) {
  const auto pp = plant::load_plant_card("config/plant/reference_fin.yaml");
  for (const auto& [name, params] : std::vector<std::pair<std::string, ParamMap>>{
           {"pid", {}}, {"pid", {{"use_tach", "1"}}}, {"robust_full_state", {}}, {"robust_output", {}},
           {"robust_observer", {}}}) {
    const Design d = make_design(name, pp, params, 1e-3, paper_reference(RefAxis::kFin));
    EXPECT_EQ(needs_tachometer(name, params), d.uses_tachometer) << name;
  }
  EXPECT_THROW((void)needs_tachometer("pid", {{"use_tach", "yes"}}), DesignError);
  EXPECT_FALSE(needs_tachometer("plugin", {}));
}
