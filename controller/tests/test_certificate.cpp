// The sampled-data certificate of the robust full-state loop (docs/certificate.md): its size on the reference
// card, honest refusals, and evidence that the set is invariant (adversarial sequences never leave it) and
// tight (a smaller set is left).
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "finhil/controller/certificate.hpp"
#include "finhil/controller/controller.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
namespace plant = finhil::plant;

namespace {
plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }
double fin_deg(const Design& d) { return d.theta_L_bound_deg; }
const Design& fin_design() {
  static const Design d = make_design("robust_full_state", card(), {}, 1e-3, paper_reference(RefAxis::kFin));
  return d;
}
double V(const EllipseCertificate& E, const Eigen::Vector2d& x) { return x.dot(E.M * x); }

/// Greedy adversary: among the extreme choices (ρ_k ∈ {0, ρ_max/2, ρ_max}, measurement-error corners, one-switch
/// bang-bang disturbance with 9 switch times and both signs) take the one that maximises the next V.
Eigen::Vector2d worst_step(const SampledLoop& L, const EllipseCertificate& E, const Eigen::Vector2d& x) {
  Eigen::Vector2d best = x;
  double vb = -1.0;
  for (double rho : {0.0, 0.5 * L.rho_max, L.rho_max})
    for (int a = -1; a <= 1; a += 2)
      for (int b = -1; b <= 1; b += 2)
        for (int j = 0; j <= 8; ++j)
          for (int s = -1; s <= 1; s += 2) {
            const Eigen::Vector2d n(a * L.noise(0), b * L.noise(1));
            const Eigen::Vector2d y = sampled_step(L, x, n, rho, L.T * j / 8.0, s);
            const double v = V(E, y);
            if (v > vb) {
              vb = v;
              best = y;
            }
          }
  return best;
}
}  // namespace

TEST(Certificate, DefaultFinAxisDesignCertifiesAFractionOfADegree) {
  const Design& d = fin_design();
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid) << d.certificate_note;
  EXPECT_GT(fin_deg(d), 0.15);
  EXPECT_LT(fin_deg(d), 0.25);
  EXPECT_GE(d.sampled.ellipse.intersample_motor_rad, d.sampled.ellipse.bound_motor_rad);
  EXPECT_TRUE(d.sampled.saturation_free);
  EXPECT_TRUE(d.sampled.ellipse.check.proved);
  EXPECT_LE(d.sampled.ellipse.check.ratio + d.sampled.ellipse.check.closure, 1.0);
  // design.json carries the certificate and its assumptions
  const auto j = nlohmann::json::parse(design_to_json(d));
  EXPECT_EQ(j["certificate"]["kind"], "sampled_ellipsoid");
  EXPECT_NEAR(j["certificate"]["bound_fin_deg"].get<double>(), fin_deg(d), 1e-12);
  for (const char* k : {"T_s", "rho_max", "delta", "quantisation", "noise_bound", "box", "saturation_free"})
    EXPECT_TRUE(j["certificate"]["assumptions"].contains(k)) << k;
}

TEST(Certificate, DetunedDesignsCertifyLessAndUnstableOnesAreRefused) {
  const Design& d = fin_design();
  const auto ref = paper_reference(RefAxis::kFin);
  const double eps = d.full_state().epsilon;
  const Design wide = make_design("robust_full_state", card(), {{"epsilon", std::to_string(eps * 100.0)}}, 1e-3, ref);
  const Design soft = make_design("robust_full_state", card(),
                                  {{"k1", std::to_string(d.K(0) / 2)}, {"k2", std::to_string(d.K(1) / 2)}}, 1e-3, ref);
  EXPECT_GT(fin_deg(wide), 0.2);
  EXPECT_GT(fin_deg(soft), 0.2);
  EXPECT_GT(fin_deg(wide), 2.0 * fin_deg(d));
  try {
    (void)make_design("robust_full_state", card(), {{"epsilon", std::to_string(eps / 10.0)}}, 1e-3, ref);
    FAIL() << "epsilon / 10 must be refused";
  } catch (const DesignError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'epsilon'"), std::string::npos) << m;
    EXPECT_NE(m.find("unstable"), std::string::npos) << m;
  }
}

TEST(Certificate, LawOfTheProofIsTheLawThatRuns) {
  const Design& d = fin_design();
  const SampledLoop& L = d.sampled.loop;
  auto ctl = make_controller(d);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> e1(-0.5, 0.5), e2(-30.0, 30.0);
  const ReferenceGenerator gen(paper_reference(RefAxis::kFin), d.gear);
  for (int k = 0; k < 200; ++k) {
    const RefSample r = gen.motor(1e-3 * k);
    Measurement m;
    m.theta_m = r.x1 + e1(rng);
    m.omega_m = r.x2 + e2(rng);
    m.theta_m_valid = m.omega_m_valid = true;
    const Command c = ctl->update(m, r);
    const double v = sampled_law(L, Eigen::Vector2d(m.theta_m - r.x1, m.omega_m - r.x2), c.rho);
    EXPECT_NEAR(c.u_unsat - d.rho_fn.feedforward(r), v, 1e-9);
  }
}

TEST(Certificate, AdversarialSequencesNeverLeaveTheSet) {
  const Design& d = fin_design();
  const SampledLoop& L = d.sampled.loop;
  const EllipseCertificate& E = d.sampled.ellipse;
  const Eigen::Matrix2d Lc = Eigen::LLT<Eigen::Matrix2d>(E.M.inverse()).matrixL();
  long steps = 0;
  double vmax = 0.0;
  for (int p = 0; p < 50; ++p) {  // 50 start points on the boundary × 2000 steps = 10⁵ steps
    const double ph = 2.0 * M_PI * p / 50;
    Eigen::Vector2d x = std::sqrt(E.c) * (Lc * Eigen::Vector2d(std::cos(ph), std::sin(ph)));
    for (int k = 0; k < 2000; ++k, ++steps) {
      x = worst_step(L, E, x);
      vmax = std::max(vmax, V(E, x) / E.c);
      ASSERT_LE(V(E, x), E.c * (1.0 + 1e-9)) << "left at start " << p << " step " << k;
    }
  }
  EXPECT_EQ(steps, 100000);
  EXPECT_GT(vmax, 0.5);  // the adversary does push towards the boundary
  RecordProperty("vmax_over_c", std::to_string(vmax));
}

TEST(Certificate, ASmallerSetIsLeft) {
  const Design& d = fin_design();
  const SampledLoop& L = d.sampled.loop;
  const EllipseCertificate& E = d.sampled.ellipse;
  // The grid analysis is tight: its level shrunk by 10 % (c × 0.81) is left in one step from the witness.
  const double c_small = 0.81 * E.c_grid;
  const InvarianceCheck w = check_invariance(L, E.M, c_small, CertificateGrid{256, 17, 17});
  ASSERT_GT(w.ratio, 1.0);
  double vbest = 0.0;
  for (int a = -1; a <= 1; a += 2)
    for (int b = -1; b <= 1; b += 2) {
      const Eigen::Vector2d nn(a * L.noise(0), b * L.noise(1));
      vbest = std::max(vbest, V(E, sampled_step(L, w.x, nn, w.rho, w.tau, w.sign_w)));
    }
  EXPECT_GT(vbest, c_small);
  // and the proof's closure costs less than a factor 2 in c (√2 in the angle bound)
  EXPECT_LT(E.c / E.c_grid, 2.0);
}

TEST(Certificate, EarlyStopGivesTheSameVerdictAsTheFullCheck) {
  const Design& d = fin_design();
  const SampledLoop& L = d.sampled.loop;
  const EllipseCertificate& E = d.sampled.ellipse;
  for (double f : {0.5, 0.9, 1.0, 1.3}) {
    const InvarianceCheck full = check_invariance(L, E.M, f * E.c, E.grid);
    const InvarianceCheck fast =
        finhil::controller::detail::check_invariance_until(L, E.M, f * E.c, E.grid,
                                                           finhil::controller::detail::StopAt::kProofFails);
    EXPECT_EQ(full.proved, fast.proved) << "c x " << f;
    EXPECT_TRUE(full.complete);
    if (fast.complete) {  // a proof ran to the end: the grid maximum and its witness are exactly the full check's
      EXPECT_EQ(full.ratio, fast.ratio);
      EXPECT_EQ(full.x, fast.x);
    } else {
      EXPECT_LE(fast.ratio, full.ratio);  // stopped early: a lower bound that already decides the failure
    }
  }
  // The design's c is proved and c/2 is not, so both branches ran.
  EXPECT_TRUE(check_invariance(L, E.M, E.c, E.grid).proved);
  EXPECT_FALSE(check_invariance(L, E.M, 0.5 * E.c, E.grid).proved);
}

TEST(Certificate, SameLoopIsProvedOncePerProcessByDesignHash) {
  const Design& d = fin_design();
  const SampledLoop& L = d.sampled.loop;
  const double limit = card().theta_L_max / d.gear;
  const std::uint64_t key = finhil::controller::certificate_key(L, limit);
  EXPECT_EQ(key, finhil::controller::certificate_key(L, limit));
  const EllipseCertificate again = finhil::controller::certify_full_state(L, limit);
  EXPECT_TRUE(again.cache_hit);
  EXPECT_EQ(again.key, key);
  EXPECT_EQ(again.c, d.sampled.ellipse.c);
  EXPECT_EQ(again.M, d.sampled.ellipse.M);
  // Any input bit changes the key; a changed loop is proved anew.
  SampledLoop L2 = L;
  L2.delta = std::nextafter(L.delta, 1.0);
  EXPECT_NE(finhil::controller::certificate_key(L2, limit), key);
  L2.epsilon = 2.0 * L.epsilon;
  const EllipseCertificate other = finhil::controller::certify_full_state(L2, limit);
  EXPECT_FALSE(other.cache_hit);
  EXPECT_NE(other.c, again.c);
}
