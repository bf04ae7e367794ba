#include <gtest/gtest.h>

#include <cmath>

#include "finhil/test/alloc_guard.hpp"
#include "finhil/controller/controller.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
namespace plant = finhil::plant;

namespace {
plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }

struct Variant {
  std::string name;
  ParamMap params;
};
std::vector<Variant> variants() {
  return {{"pid", {}},
          {"pid", {{"use_tach", "1"}}},
          {"robust_full_state", {}},
          {"robust_full_state", {{"lumping", "paper"}}},
          {"robust_output", {}},
          {"robust_output", {{"lumping", "paper"}}},
          {"robust_observer", {}},
          {"robust_observer", {{"variant", "reduced"}}},
          {"robust_observer", {{"observer_placement", "butterworth"}}}};
}

Measurement meas(int k, bool theta_ok, bool omega_ok, double omega) {
  Measurement m;
  m.t = k * 1e-3;
  m.theta_m = 0.05 * std::sin(0.02 * k) + ((k % 7) - 3) * 1e-3;
  m.theta_m_valid = theta_ok;
  m.omega_m = omega;
  m.omega_m_valid = omega_ok;
  return m;
}
RefSample ref(int k) {
  const double w = 2 * M_PI * 3, t = k * 1e-3, A = 8.7;
  return {A * std::sin(w * t), A * w * std::cos(w * t), -A * w * w * std::sin(w * t)};
}
}  // namespace

TEST(Controllers, UpdateAllocatesNothing) {
  const auto pp = card();
  for (const auto& v : variants()) {
    auto c = make_controller(v.name, pp, v.params, 1e-3);
    c->reset(0.0);
    double acc = 0.0;
    finhil::test::AllocGuard guard;
    for (int k = 0; k < 5000; ++k) {
      const Command cmd = c->update(meas(k, k % 50 != 0, k % 30 != 0, 3.0), ref(k));
      acc += cmd.u_c + cmd.mu + cmd.rho;
    }
    EXPECT_EQ(guard.count(), 0u) << v.name << " allocated in update()";
    EXPECT_TRUE(std::isfinite(acc)) << v.name;
  }
}

TEST(Controllers, GuardDetectsAllocation) {  // the guard itself works
  finhil::test::AllocGuard guard;
  auto* p = new std::vector<double>(10);
  delete p;
  EXPECT_GT(guard.count(), 0u);
}

TEST(Controllers, OutputAndObserverNeverReadTheTachometer) {
  const auto pp = card();
  for (const auto& v : variants()) {
    auto a = make_controller(v.name, pp, v.params, 1e-3);
    auto b = make_controller(v.name, pp, v.params, 1e-3);
    bool differs = false;
    for (int k = 0; k < 500; ++k) {
      const Command ca = a->update(meas(k, true, true, 1234.5), ref(k));
      const Command cb = b->update(meas(k, true, false, -999.0), ref(k));
      if (ca.u_c != cb.u_c) differs = true;
    }
    EXPECT_EQ(differs, a->uses_tachometer()) << v.name << ": uses_tachometer() disagrees with behaviour";
    if (v.name == "robust_output" || v.name == "robust_observer") {
      EXPECT_FALSE(a->uses_tachometer());
    }
    if (v.name == "robust_full_state") {
      EXPECT_TRUE(a->uses_tachometer());
    }
  }
}

TEST(Controllers, ResultCodes) {
  const auto pp = card();
  auto fs = make_controller("robust_full_state", pp, {}, 1e-3);
  EXPECT_EQ(fs->update(meas(1, true, false, 0.0), RefSample{}).result, ControlResult::kNoVelocity);
  EXPECT_EQ(fs->update(meas(2, false, true, 0.0), RefSample{}).result, ControlResult::kStaleAngle);
  auto ob = make_controller("robust_observer", pp, {}, 1e-3);
  EXPECT_EQ(ob->update(meas(1, true, false, 0.0), RefSample{}).result, ControlResult::kOk);
  // A huge error saturates and reports it
  Measurement m;
  m.theta_m = 100.0;
  m.theta_m_valid = true;
  m.omega_m_valid = true;
  const Command c = fs->update(m, RefSample{});
  EXPECT_EQ(c.result, ControlResult::kSaturated);
  EXPECT_DOUBLE_EQ(c.u_c, -pp.u_c_max);
  EXPECT_LT(c.u_unsat, -pp.u_c_max);
}

TEST(Controllers, RobustTermFollowsEq27) {
  const auto pp = card();
  const Design d = make_design("robust_full_state", pp, {{"epsilon", "1e-3"}, {"lumping", "paper"}, {"require_certificate", "0"}}, 1e-3);
  auto c = make_controller(d);
  const RefSample r{0.0, 0.0, 100.0};  // ẍ^d ≠ 0 → ρ > 0 even at θ = 0 (paper lumping)
  // outside the boundary layer |p| = ρ, p opposes μ
  Measurement m;
  m.theta_m = 0.5;
  m.theta_m_valid = true;
  m.omega_m = 0.0;
  m.omega_m_valid = true;
  Command out = c->update(m, r);
  ASSERT_GT(std::abs(out.mu), 1e-3);
  EXPECT_NEAR(std::abs(out.p), out.rho, 1e-12);
  EXPECT_LT(out.p * out.mu, 0.0);
  EXPECT_NEAR(out.mu, (0.5 * d.P(0, 1) * d.b1) * out.rho, 1e-12);
  // inside: p = −μρ/ε
  c->reset(0.0);
  m.theta_m = 1e-9;
  out = c->update(m, r);
  ASSERT_LE(std::abs(out.mu), 1e-3);
  EXPECT_NEAR(out.p, -out.mu * out.rho / 1e-3, 1e-15);
  ASSERT_GT(out.rho, 0.0);
  // control law u = −K x̃ + p (paper lumping: no feed-forward)
  EXPECT_NEAR(out.u_c, -d.K(0) * 1e-9 + out.p, 1e-15);
}
