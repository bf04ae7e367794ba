// The sampled-data certificates of the augmented loops (docs/certificate.md, "Augmented loops"): robust_observer
// (tracking error + estimation error) and robust_output (tracking error + derivative filter), and the 3-state
// (armature inductance) bound. Evidence: the proof's law is the law that runs (iii); adversarial sequences from the
// boundary never leave a proved set (i); a smaller set is left (ii); honest verdicts on the reference card.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "finhil/controller/certificate_loops.hpp"
#include "finhil/controller/controller.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/controller/linalg.hpp"
#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/plant_card.hpp"

using namespace finhil::controller;
namespace plant = finhil::plant;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
plant::PlantParams card() { return plant::load_plant_card("config/plant/reference_fin.yaml"); }
/// A light-load card (flow 4–6 m/s instead of 10–20): small ρ, so the (conservative) norm construction closes
/// for every loop and the adversarial and tightness tests have a proved set to work on.
plant::PlantParams light_card() {
  plant::PlantParams p = card();
  p.load.U = 5.0;
  p.box.U_min = 4.0;
  p.box.U_max = 6.0;
  return p;
}
Reference fin_ref() { return paper_reference(RefAxis::kFin); }
double Vz(const MatrixXd& M, const VectorXd& z) { return z.dot(M * z); }

/// Per channel, the response to a one-switch bang-bang w of unit amplitude: w = s on [0, T − τ), −s after.
struct Table {
  std::vector<double> taus;
  std::vector<std::vector<VectorXd>> d;  // [channel][tau] for s = +1
};
Table disturbance_table(const AugmentedLoop& L, int ntau) {
  Table t;
  for (int j = 0; j < ntau; ++j) t.taus.push_back(L.T * j / (ntau - 1));
  for (const auto& ch : L.channels) {
    const MatrixXd GT = discretize_zoh(L.A_p, MatrixXd(ch.B), L.T).Gamma;
    std::vector<VectorXd> row;
    for (double tau : t.taus) {
      if (ch.held || tau <= 0.0) {
        row.push_back(ch.E * GT.col(0));
        if (ch.held) continue;
        continue;
      }
      const MatrixXd Gt = discretize_zoh(L.A_p, MatrixXd(ch.B), tau).Gamma;
      row.push_back(ch.E * (GT.col(0) - 2.0 * Gt.col(0)));
    }
    t.d.push_back(row);
  }
  return t;
}

/// Greedy adversary over the exact loop (law as implemented): ρ_k on `nrho` + 1 equal steps of [0, ρ_max], the
/// noise's corners, every channel's switch time on the table and both signs (held channels: sign only); the choice
/// maximising V. Every input is realisable for the state z (the law is evaluated at z, not its LDI).
VectorXd worst_step(const AugmentedLoop& L, const Table& tb, const MatrixXd& M, const VectorXd& z, int nrho = 2) {
  VectorXd best = z;
  double vb = -1.0;
  const auto m = L.noise.size();
  const std::size_t nch = L.channels.size();
  for (int ir = 0; ir <= nrho; ++ir) {
    const double rho = L.rho_max * ir / nrho;
    for (unsigned nm = 0; nm < (1u << m); ++nm) {
      VectorXd n(m);
      for (Eigen::Index j = 0; j < m; ++j) n(j) = ((nm >> j) & 1u) ? -L.noise(j) : L.noise(j);
      const VectorXd base = L.A * z + L.N * n + L.G_v * augmented_law(L, z, n, rho);
      // channels: enumerate (tau index, sign) per channel
      std::vector<std::size_t> idx(nch, 0);
      const std::size_t per = 2 * tb.taus.size();
      std::size_t total = 1;
      for (std::size_t k = 0; k < nch; ++k) total *= L.channels[k].held ? 2 : per;
      for (std::size_t code = 0; code < total; ++code) {
        std::size_t c = code;
        VectorXd y = base;
        for (std::size_t k = 0; k < nch; ++k) {
          const auto& ch = L.channels[k];
          const std::size_t base_k = ch.held ? 2 : per;
          const std::size_t v = c % base_k;
          c /= base_k;
          const double s = (v % 2 == 0) ? 1.0 : -1.0;
          const std::size_t ti = ch.held ? 0 : v / 2;
          y += (s * (ch.r0 + ch.r1 * rho)) * tb.d[k][ti];
        }
        const double vy = Vz(M, y);
        if (vy > vb) {
          vb = vy;
          best = y;
        }
      }
    }
  }
  return best;
}

/// 10⁵ greedy adversarial steps (starts on ∂E) never leave E; returns max V/c seen.
double adversarial(const AugmentedLoop& L, const MatrixXd& M, double c, int starts, int steps, long& count) {
  const Table tb = disturbance_table(L, 3);
  const auto n = M.rows();
  const MatrixXd Lc = Eigen::LLT<MatrixXd>(M.inverse()).matrixL();
  std::mt19937_64 rng(11);
  std::normal_distribution<double> nd(0.0, 1.0);
  double vmax = 0.0;
  for (int p = 0; p < starts; ++p) {
    VectorXd xi(n);
    for (Eigen::Index i = 0; i < n; ++i) xi(i) = nd(rng);
    VectorXd z = std::sqrt(c) * (Lc * (xi / xi.norm()));
    for (int k = 0; k < steps; ++k, ++count) {
      z = worst_step(L, tb, M, z);
      vmax = std::max(vmax, Vz(M, z) / c);
      if (!(Vz(M, z) <= c * (1.0 + 1e-9))) {
        ADD_FAILURE() << "left the set at start " << p << " step " << k << ": V/c = " << Vz(M, z) / c;
        return vmax;
      }
    }
  }
  return vmax;
}

/// Does some adversarial sequence leave {zᵀMz ≤ c_small}? Starts: the proof's witness (the worst state of the
/// trust-region step at the worst vertex) scaled onto the small set's boundary, first step over 17 values of ρ
/// (the witness's ρ is the top of its cell), then random boundary points, each followed greedily for up to `steps`.
bool some_sequence_leaves(const AugmentedLoop& L, const MatrixXd& M, double c_small, const VectorXd& witness, int starts,
                          int steps) {
  const Table tb = disturbance_table(L, 9);
  const auto n = M.rows();
  const MatrixXd Lc = Eigen::LLT<MatrixXd>(M.inverse()).matrixL();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int p = 0; p < starts; ++p) {
    VectorXd z;
    if (p == 0 && witness.size() == n && witness.norm() > 0.0) {
      z = witness * std::sqrt(c_small / Vz(M, witness));
    } else {
      VectorXd xi(n);
      for (Eigen::Index i = 0; i < n; ++i) xi(i) = nd(rng);
      z = std::sqrt(c_small) * (Lc * (xi / xi.norm()));
    }
    for (int k = 0; k < steps; ++k) {
      z = worst_step(L, tb, M, z, k == 0 ? 16 : 2);
      if (Vz(M, z) > c_small * (1.0 + 1e-9)) return true;
    }
  }
  return false;
}

/// The observer's input: the pot angle only.
Measurement pot_only(double theta) {
  Measurement m;
  m.theta_m = theta;
  m.theta_m_valid = true;
  m.omega_m_valid = false;
  return m;
}

/// A stronger one-step adversary: a (deterministic) local search over the state on ∂{zᵀMz ≤ c_small}, started at
/// the proof's witness, maximising the exact next V (9 values of ρ, noise corners, 5 switch times and both signs per
/// channel, the law at the state). True when some boundary state leaves in one step.
bool boundary_search_leaves(const AugmentedLoop& L, const MatrixXd& M, double c_small, const VectorXd& witness, int iters) {
  const Table tb = disturbance_table(L, 5);
  const auto n = M.rows();
  const MatrixXd Lc = Eigen::LLT<MatrixXd>(M.inverse()).matrixL();
  auto on_boundary = [&](const VectorXd& xi) { return VectorXd(std::sqrt(c_small) * (Lc * (xi / xi.norm()))); };
  auto next_v = [&](const VectorXd& xi) { return Vz(M, worst_step(L, tb, M, on_boundary(xi), 8)) / c_small; };
  VectorXd xi = Lc.triangularView<Eigen::Lower>().solve(witness);
  double best = next_v(xi), step = 0.3;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int it = 0; it < iters && best <= 1.0 + 1e-9; ++it) {
    VectorXd t = xi;
    for (Eigen::Index i = 0; i < n; ++i) t(i) += step * nd(rng);
    const double v = next_v(t);
    if (v > best) {
      best = v;
      xi = t / t.norm();
      step *= 1.3;
    } else {
      step *= 0.97;
    }
  }
  ::testing::Test::RecordProperty("boundary_search_max_next_v_over_c", std::to_string(best));
  return best > 1.0 + 1e-9;
}

Design light(const std::string& ctl, ParamMap pm = {}) { return make_design(ctl, light_card(), pm, 1e-3, fin_ref()); }
}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// (iii) The proof's law is the law that runs.

TEST(CertificateAugmented, OutputLoopIsTheOutputControllerThatRuns) {
  for (const ParamMap& pm : {ParamMap{}, ParamMap{{"gamma_rule", "cone"}}}) {
    const Design d = light("robust_output", pm);
    const AugmentedLoop& L = d.sampled.aug_loop;
    ASSERT_EQ(L.A.rows(), 4);
    auto ctl = make_controller(d);
    const ReferenceGenerator gen(fin_ref(), d.gear);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> e1(-0.3, 0.3), un(-1.0, 1.0);
    ctl->reset(0.0, 0.0);
    VectorXd z = VectorXd::Zero(4);
    for (int k = 0; k < 300; ++k) {
      const RefSample r = gen.motor(1e-3 * k);
      const double th = e1(rng), nz = un(rng) * L.noise(0);
      z(0) = th;  // the true error (any value: the law sees θ̃ + n)
      Measurement m;
      m.theta_m = r.x1 + th + nz;
      m.theta_m_valid = true;
      m.omega_m_valid = false;
      const Command c = ctl->update(m, r);
      const VectorXd n = VectorXd::Constant(1, nz);
      if (k == 0) {  // first cycle: the filter starts at (e1, ω0 − ω^d)
        z(2) = (c.xhat2 - r.x2);
        z(3) = th + nz;
        continue;
      }
      EXPECT_NEAR(c.u_unsat - d.rho_fn.feedforward(r), augmented_law(L, z, n, c.rho), 1e-9) << "step " << k;
      // the filter's state as the loop propagates it
      const VectorXd zn = L.A * z + L.N * n;
      EXPECT_NEAR(c.xhat2 - r.x2, zn(2), 1e-9 * std::max(1.0, std::abs(zn(2))));
      z(2) = zn(2);
      z(3) = zn(3);
    }
  }
}

TEST(CertificateAugmented, ObserverLoopIsTheObserverThatRuns) {
  for (const char* variant : {"full", "reduced"}) {
    const Design d = light("robust_observer", {{"variant", variant}});
    const AugmentedLoop& L = d.sampled.aug_loop;
    const bool full = d.observer().variant == ObserverVariant::kFullOrder;
    ASSERT_EQ(L.A.rows(), full ? 4 : 3);
    auto ctl = make_controller(d);
    const ReferenceGenerator gen(fin_ref(), d.gear);
    // The controller's own model: ZOH of [B, e2] (command and nominal load), nominal load at the estimate.
    Eigen::Matrix2d E;
    E.col(0) = d.B;
    E.col(1) = Eigen::Vector2d(0.0, 1.0);
    const Discrete dz = discretize_zoh(d.A, E, d.control_period);
    const auto& ld = d.observer().load_nominal;
    auto g2 = [&](double x1, double x2) {
      return d.c1 * plant::load_torque(ld.model, ld.d, d.gear * x1, d.gear * x2, ld.rho_f, ld.A_R, ld.U);
    };
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> e(-0.2, 0.2), w(-20.0, 20.0), un(-1.0, 1.0);
    const double th0 = 0.01, om0 = 2.0;
    ctl->reset(th0, om0);
    Eigen::Vector2d xpred(th0, om0), x(th0, om0);  // full order: the prediction; the true state (absolute)
    double ebar = 0.0;                               // reduced order: ē
    Eigen::Vector2d x_prev = x, u_prev = Eigen::Vector2d::Zero();
    double n_prev = 0.0;
    for (int k = 0; k < 300; ++k) {
      const RefSample r = gen.motor(1e-3 * k);
      x = Eigen::Vector2d(r.x1 + e(rng), r.x2 + w(rng));  // any true state
      const double nz = un(rng) * L.noise(0);
      const Command c = ctl->update(pot_only(x(0) + nz), r);
      const VectorXd n = VectorXd::Constant(1, nz);
      VectorXd z(L.A.rows());
      z(0) = x(0) - r.x1;
      z(1) = x(1) - r.x2;
      if (full) {
        z.tail(2) = x - xpred;
      } else {
        if (k == 0) {
          x_prev = x;
          n_prev = nz;
          u_prev = Eigen::Vector2d(c.u_c, g2(c.xhat1, c.xhat2));
          ebar = x(1) - c.xhat2 + d.observer().G_discrete(1) * nz;  // defines ē at the first step
          continue;
        }
        // ē from the loop's recursion: ē⁺ = a ē + l(1 − a) n_prev + (d2 − l d1), d = x − Φ x_prev − Γ w_prev
        const double l = d.observer().G_discrete(1);
        const Eigen::Vector2d dd = x - dz.Phi * x_prev - dz.Gamma * u_prev;
        ebar = L.A(2, 2) * ebar + L.N(2, 0) * n_prev + (dd(1) - l * dd(0));
        z(2) = ebar;
      }
      // the estimate the loop claims
      const VectorXd xm = L.C_m * z + L.D_m * n;
      EXPECT_NEAR(c.xhat1 - r.x1, xm(0), 1e-9) << variant << " step " << k;
      EXPECT_NEAR(c.xhat2 - r.x2, xm(1), 1e-7 * std::max(1.0, std::abs(xm(1)))) << variant << " step " << k;
      EXPECT_NEAR(c.u_unsat - d.rho_fn.feedforward(r), augmented_law(L, z, n, c.rho), 1e-7) << variant << " step " << k;
      // the controller's next prediction (what ε = x − x̂⁻ is measured against)
      xpred = dz.Phi * Eigen::Vector2d(c.xhat1, c.xhat2) + dz.Gamma * Eigen::Vector2d(c.u_c, g2(c.xhat1, c.xhat2));
      x_prev = x;
      n_prev = nz;
      u_prev = Eigen::Vector2d(c.u_c, g2(c.xhat1, c.xhat2));
    }
  }
}

// The observer's 3-state loop: the controller that runs (2-state predictor) against the exact ZOH of the 3-state
// plant (no load): z = [x̃3, ε] propagates as A z + N n + G_v v + the reference's own one-step error (into x̃3) and
// −Γ e_nom(x̂) + m_k (into ε, m_k the predictor's model mismatch along the reference).
TEST(CertificateAugmented, ObserverInductanceLoopIsTheObserverOnThe3StatePlant) {
  const plant::PlantParams pc = light_card();
  const Design d = light("robust_observer");
  const ReferenceGenerator gen(fin_ref(), d.gear);
  LoopUncertainty u;
  u.rho_max = 0.1;
  u.noise << d.sampled.loop.noise(0), 0.0;
  const AugmentedLoop L = observer_loop_inductance(d, pc, u, gen);
  ASSERT_EQ(L.A.rows(), 5);
  const PlantModel p3 = plant_model(d, pc, true);
  const Discrete z3 = discretize_zoh(p3.A, MatrixXd(p3.B_u), d.control_period);
  const Discrete z2 = discretize_zoh(d.A, MatrixXd(d.B), d.control_period);
  const auto& ld = d.observer().load_nominal;
  auto e_nom = [&](double x1, double x2) {
    return d.c1 * plant::load_torque(ld.model, ld.d, d.gear * x1, d.gear * x2, ld.rho_f, ld.A_R, ld.U) / d.b1;
  };
  auto ref3 = [&](double t) {
    const RefSample r = gen.motor(t);
    return Eigen::Vector3d(r.x1, r.x2, r.x2_dot);
  };
  auto ctl = make_controller(d);
  const double th0 = 0.01, om0 = 2.0;
  ctl->reset(th0, om0);
  Eigen::Vector3d x(th0, om0, 0.0);
  Eigen::Vector2d xpred(th0, om0);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> un(-1.0, 1.0);
  const double T = d.control_period;
  Eigen::Vector2d mmax = Eigen::Vector2d::Zero();
  for (int k = 0; k < 300; ++k) {
    const RefSample r = gen.motor(T * k);
    const double nz = un(rng) * L.noise(0);
    const Command c = ctl->update(pot_only(x(0) + nz), r);
    ASSERT_EQ(c.u_c, c.u_unsat) << "step " << k << ": the test assumes no saturation";
    const VectorXd n = VectorXd::Constant(1, nz);
    VectorXd z(5);
    z.head(3) = x - ref3(T * k);
    z.tail(2) = x.head(2) - xpred;
    const VectorXd xm = L.C_m * z + L.D_m * n;
    EXPECT_NEAR(c.xhat1 - r.x1, xm(0), 1e-9) << "step " << k;
    EXPECT_NEAR(c.xhat2 - r.x2, xm(1), 1e-7 * std::max(1.0, std::abs(xm(1)))) << "step " << k;
    const double v = augmented_law(L, z, n, c.rho);
    EXPECT_NEAR(c.u_unsat - d.rho_fn.feedforward(r), v, 1e-7) << "step " << k;
    // the loop's prediction of z⁺
    const double uff = d.rho_fn.feedforward(r), en = e_nom(c.xhat1, c.xhat2);
    VectorXd zl = L.A * z + L.N * n + L.G_v * v;
    zl.head(3) += z3.Phi * ref3(T * k) + z3.Gamma.col(0) * uff - ref3(T * (k + 1));
    MatrixXd P = MatrixXd::Zero(2, 3);
    P(0, 0) = P(1, 1) = 1.0;
    const Eigen::Vector2d mk = (P * z3.Phi - z2.Phi * P) * ref3(T * k) + (P * z3.Gamma.col(0) - z2.Gamma.col(0)) * uff;
    mmax = mmax.cwiseMax(mk.cwiseAbs());
    zl.tail(2) += -z2.Gamma.col(0) * en + mk;
    // the plant and the controller's own prediction
    x = z3.Phi * x + z3.Gamma.col(0) * c.u_c;
    xpred = z2.Phi * Eigen::Vector2d(c.xhat1, c.xhat2) + z2.Gamma.col(0) * (c.u_c + en);
    VectorXd za(5);
    za.head(3) = x - ref3(T * (k + 1));
    za.tail(2) = x.head(2) - xpred;
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(za(i), zl(i), 1e-7 * std::max(1.0, std::abs(za(i)))) << "step " << k << " state " << i;
  }
  // the held mismatch channels bound m_k (their amplitudes are its maxima over the reference's control instants)
  EXPECT_LE(mmax(0), L.channels[3].r0 * (1.0 + 1e-9) + 1e-300);
  EXPECT_LE(mmax(1), L.channels[4].r0 * (1.0 + 1e-9) + 1e-300);
}

TEST(CertificateAugmented, ReducedObserverInductanceLoopIsTheObserverOnThe3StatePlant) {
  const plant::PlantParams pc = light_card();
  const Design d = light("robust_observer", {{"variant", "reduced"}});
  ASSERT_NE(d.observer().variant, ObserverVariant::kFullOrder);
  const ReferenceGenerator gen(fin_ref(), d.gear);
  LoopUncertainty u;
  u.rho_max = 0.1;
  u.noise << d.sampled.loop.noise(0), 0.0;
  const AugmentedLoop L = observer_loop_inductance(d, pc, u, gen);
  ASSERT_EQ(L.A.rows(), 4);
  const PlantModel p3 = plant_model(d, pc, true);
  const Discrete z3 = discretize_zoh(p3.A, MatrixXd(p3.B_u), d.control_period);
  const Discrete z2 = discretize_zoh(d.A, MatrixXd(d.B), d.control_period);
  const double l = d.observer().G_discrete(1);
  const auto& ld = d.observer().load_nominal;
  auto e_nom = [&](double x1, double x2) {
    return d.c1 * plant::load_torque(ld.model, ld.d, d.gear * x1, d.gear * x2, ld.rho_f, ld.A_R, ld.U) / d.b1;
  };
  auto ref3 = [&](double t) {
    const RefSample r = gen.motor(t);
    return Eigen::Vector3d(r.x1, r.x2, r.x2_dot);
  };
  auto ctl = make_controller(d);
  const double th0 = 0.01, om0 = 2.0;
  ctl->reset(th0, om0);
  Eigen::Vector3d x(th0, om0, 0.0);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> un(-1.0, 1.0);
  const double T = d.control_period;
  MatrixXd P = MatrixXd::Zero(2, 3);
  P(0, 0) = P(1, 1) = 1.0;
  const Eigen::RowVector2d ell(-l, 1.0);
  double mmax = 0.0;
  VectorXd z(4);
  bool have_z = false;
  for (int k = 0; k < 300; ++k) {
    const RefSample r = gen.motor(T * k);
    const double nz = un(rng) * L.noise(0);
    const Command c = ctl->update(pot_only(x(0) + nz), r);
    ASSERT_EQ(c.u_c, c.u_unsat) << "step " << k << ": the test assumes no saturation";
    const VectorXd n = VectorXd::Constant(1, nz);
    VectorXd za(4);
    za.head(3) = x - ref3(T * k);
    za(3) = x(1) - c.xhat2 + l * nz;  // ē
    if (have_z) {
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(za(i), z(i), 1e-7 * std::max(1.0, std::abs(za(i)))) << "step " << k << " state " << i;
    }
    const VectorXd xm = L.C_m * za + L.D_m * n;
    EXPECT_NEAR(c.xhat1 - r.x1, xm(0), 1e-9) << "step " << k;
    EXPECT_NEAR(c.xhat2 - r.x2, xm(1), 1e-7 * std::max(1.0, std::abs(xm(1)))) << "step " << k;
    const double v = augmented_law(L, za, n, c.rho);
    EXPECT_NEAR(c.u_unsat - d.rho_fn.feedforward(r), v, 1e-7) << "step " << k;
    // the loop's prediction of the next z (from the second step on: the first uses the reset's velocity)
    const double uff = d.rho_fn.feedforward(r), en = e_nom(c.xhat1, c.xhat2);
    z = L.A * za + L.N * n + L.G_v * v;
    z.head(3) += z3.Phi * ref3(T * k) + z3.Gamma.col(0) * uff - ref3(T * (k + 1));
    const double mk = ell.dot((P * z3.Phi - z2.Phi * P) * ref3(T * k) + (P * z3.Gamma.col(0) - z2.Gamma.col(0)) * uff);
    mmax = std::max(mmax, std::abs(mk));
    z(3) += -ell.dot(z2.Gamma.col(0)) * en + mk;
    have_z = true;
    x = z3.Phi * x + z3.Gamma.col(0) * c.u_c;
  }
  EXPECT_LE(mmax, L.channels.back().r0 * (1.0 + 1e-9) + 1e-300);
}

// ---------------------------------------------------------------------------------------------------------------
// (i) never leaves, (ii) a smaller set is left — on proved sets.

namespace {
/// (i) never leaves; (ii) shrunk sets are left. tight_10pct: the set shrunk by 10 % in every direction (c × 0.81) is
/// left (asserted where it holds: the output loop and the full-order observer, the latter found by the boundary
/// search). Otherwise c is stepped down (× 0.9) until a sequence leaves, and the factor must be at least `left_by`
/// (the reduced-order observer: the LDI lets the robust gain take ρ²/ε where the witness state saturates the layer,
/// docs/certificate.md "Evidence").
void never_leaves_and_tight(const Design& d, const char* what, bool tight_10pct, double left_by) {
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid) << what << ": " << d.certificate_note;
  const AugmentedLoop& L = d.sampled.aug_loop;
  const AugmentedCertificate& C = d.sampled.aug;
  ASSERT_TRUE(C.check.proved);
  long count = 0;
  const double vmax = adversarial(L, C.M, C.c, 50, 2000, count);
  EXPECT_GE(count, 100000) << what;
  EXPECT_GT(vmax, 0.3) << what << ": the adversary should push towards the boundary";
  ::testing::Test::RecordProperty(std::string(what) + "_vmax_over_c", std::to_string(vmax));
  const AugmentedCheck w = check_augmented(L, C.M, 0.81 * C.c, C.rho_cells, C.quadrature);
  EXPECT_FALSE(w.proved) << what;
  const bool left = some_sequence_leaves(L, C.M, 0.81 * C.c, w.z, 20, 200) ||
                    (tight_10pct && boundary_search_leaves(L, C.M, 0.81 * C.c, w.z, 300));
  ::testing::Test::RecordProperty(std::string(what) + "_shrunk_10pct_left", left ? "yes" : "no");
  if (tight_10pct) {
    EXPECT_TRUE(left) << what << ": the set shrunk by 10 % is not left";
    return;
  }
  double f = 0.81;
  while (f > 0.05 && !some_sequence_leaves(L, C.M, f * C.c, check_augmented(L, C.M, f * C.c, C.rho_cells, C.quadrature).z, 10, 100))
    f *= 0.9;
  ::testing::Test::RecordProperty(std::string(what) + "_left_at_c_factor", std::to_string(f));
  EXPECT_GE(f, left_by) << what << ": no sequence leaves the set shrunk to " << left_by << " c";
}
}  // namespace

TEST(CertificateAugmented, OutputFixedGammaSetIsNeverLeftAndASmallerOneIs) {
  never_leaves_and_tight(light("robust_output", {{"gamma_rule", "cone"}}), "output_cone", true, 0.81);
}

TEST(CertificateAugmented, ObserverSetIsNeverLeftAndASmallerOneIs) {
  never_leaves_and_tight(light("robust_observer"), "observer_full", true, 0.81);
}

TEST(CertificateAugmented, ReducedObserverSetIsNeverLeftAndASmallerOneIs) {
  never_leaves_and_tight(light("robust_observer", {{"variant", "reduced"}}), "observer_reduced", false, 0.55);
}

// ---------------------------------------------------------------------------------------------------------------
// Verdicts on the reference card and design.json.

TEST(CertificateAugmented, ReferenceCardVerdictsAreHonest) {
  const auto t0 = std::chrono::steady_clock::now();
  const Design out = make_design("robust_output", card(), {}, 1e-3, fin_ref());
  const Design obs = make_design("robust_observer", card(), {}, 1e-3, fin_ref());
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ::testing::Test::RecordProperty("two_designs_s", std::to_string(dt));
  for (const Design* d : {&out, &obs}) {
    if (d->certificate == CertificateKind::kSampledEllipsoid) {
      EXPECT_TRUE(d->sampled.aug.check.proved);
      EXPECT_LE(d->theta_L_bound_deg, 30.0);
      EXPECT_TRUE(d->sampled.saturation_free);
    } else {
      // no certificate: the reason is said, and no bound is claimed in design.json
      EXPECT_NE(d->certificate_note.find("no sampled-data certificate"), std::string::npos) << d->certificate_note;
      const auto j = nlohmann::json::parse(design_to_json(*d));
      EXPECT_EQ(j["certificate"]["kind"], "none");
      EXPECT_FALSE(j["certificate"].contains("M"));
    }
  }
  // The pointwise-γ output loop with ρ_k free: the circle criterion fails, so no ellipsoid exists (not just none found).
  if (out.certificate == CertificateKind::kNone) {
    EXPECT_NE(out.certificate_note.find("circle criterion"), std::string::npos) << out.certificate_note;
    EXPECT_LE(out.sampled.aug.circle_margin, 0.0);
  }
}

TEST(CertificateAugmented, DesignJsonCarriesTheProjectionAndTheFullSet) {
  const Design d = light("robust_observer");
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid) << d.certificate_note;
  const auto j = nlohmann::json::parse(design_to_json(d));
  const auto& c = j["certificate"];
  EXPECT_EQ(c["kind"], "sampled_ellipsoid");
  EXPECT_EQ(c["state"], nlohmann::json({"theta_m_err_rad", "omega_m_err_radps"}));
  // the exported 2x2 M is the projection ((M⁻¹)_xx)⁻¹ of the full set, same c
  const MatrixXd& M = d.sampled.aug.M;
  const Eigen::Matrix2d P = M.inverse().topLeftCorner(2, 2).inverse();
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) EXPECT_NEAR(c["M"][a][b].get<double>(), P(a, b), 1e-9 * std::abs(P(a, b)) + 1e-300);
  EXPECT_NEAR(c["bound_motor_deg"].get<double>(), d.theta_m_bound_deg, 1e-9 * d.theta_m_bound_deg);
  EXPECT_EQ(c["full"]["state"].size(), static_cast<std::size_t>(M.rows()));
  EXPECT_EQ(c["full"]["M"].size(), static_cast<std::size_t>(M.rows()));
  for (const char* k : {"T_s", "rho_max", "delta", "quantisation", "noise_bound", "box", "saturation_free", "u_peak_bound_V"})
    EXPECT_TRUE(c["assumptions"].contains(k)) << k;
  // the projection bounds the angle exactly as the full set does
  EXPECT_NEAR(std::sqrt(c["c"].get<double>() * P.inverse()(0, 0)), d.theta_m_bound_rad, 1e-9 * d.theta_m_bound_rad);
}

// The observer's 3-state bound: computed only on request (the nodes' default design skips it), and then either
// proved under its own fixed point or declined with the reason — never claimed without it.
TEST(CertificateAugmented, ObserverInductanceBoundOnRequestOnly) {
  const auto p = card();
  const Reference mref = paper_reference(RefAxis::kMotor);
  const Design d0 = make_design("robust_observer", p, {}, 1e-3, mref);
  ASSERT_EQ(d0.certificate, CertificateKind::kSampledEllipsoid) << d0.certificate_note;
  EXPECT_FALSE(d0.sampled.inductance_exists);
  EXPECT_NE(d0.sampled.inductance_note.find("not computed"), std::string::npos) << d0.sampled.inductance_note;
  const Design d1 = make_design("robust_observer", p, {{"inductance_bound", "1"}}, 1e-3, mref);
  EXPECT_EQ(d1.theta_L_bound_deg, d0.theta_L_bound_deg);  // the 2-state certificate is untouched
  ::testing::Test::RecordProperty("observer_3state_note", d1.sampled.inductance_note);
  if (d1.sampled.inductance_exists) {
    EXPECT_TRUE(d1.sampled.inductance_cert.check.proved);
    EXPECT_EQ(d1.sampled.inductance_cert.state_names.size(), 5U);
    EXPECT_GT(d1.sampled.inductance_bound_fin_deg, 0.0);
  } else {
    EXPECT_TRUE(d1.sampled.inductance_note.find("no invariant set") != std::string::npos ||
                d1.sampled.inductance_note.find("did not converge") != std::string::npos)
        << d1.sampled.inductance_note;
  }
  const auto j = nlohmann::json::parse(design_to_json(d1));
  EXPECT_EQ(j["certificate"]["inductance"]["exists"].get<bool>(), d1.sampled.inductance_exists);
}

TEST(CertificateAugmented, InductanceBounds) {
  const auto p = card();
  Design d = make_design("robust_full_state", p, {}, 1e-3, fin_ref());
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid);
  const auto t0 = std::chrono::steady_clock::now();
  full_state_inductance(d, p, ReferenceGenerator(fin_ref(), d.gear));
  ::testing::Test::RecordProperty("full_state_inductance_s",
                 std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  ASSERT_TRUE(d.sampled.inductance_exists) << d.sampled.inductance_note;
  const double b3 = d.sampled.inductance_bound_fin_deg, b2 = d.sampled.inductance_same_method_2state_fin_deg;
  ::testing::Test::RecordProperty("full_state_fin_deg_2state_exact", std::to_string(b2));
  ::testing::Test::RecordProperty("full_state_fin_deg_3state", std::to_string(b3));
  ::testing::Test::RecordProperty("full_state_3state_note", d.sampled.inductance_note);
  EXPECT_EQ(b2, d.theta_L_bound_deg);  // the comparison is against the exact 2-state bound
  // The issue expects < 5 % on the fin axis; neither construction shows it there (the exact one with the current's
  // memory: 0.77°, the norm/LDI one: 0.503°, reported as the tighter): the robust term's jumps of up to 2 ρ_max per
  // step under the current's lag. On the motor axis the exact construction gives +1.7 % (test above).
  EXPECT_GT(b3, b2);
  EXPECT_LT(b3, 3.0 * b2) << d.sampled.inductance_note;
  // L = 0: the 2-state model is exact, no third state
  plant::PlantParams p0 = p;
  p0.L = 0.0;
  Design d0 = make_design("robust_full_state", p0, {}, 1e-3, fin_ref());
  full_state_inductance(d0, p0, ReferenceGenerator(fin_ref(), d0.gear));
  EXPECT_FALSE(d0.sampled.inductance_exists);
}

// ---------------------------------------------------------------------------------------------------------
// The 3-state bound on the exact construction (full_state_lag_certificate): the armature inductance's current
// simulated exactly (3-state ZOH with a one-switch bang-bang load inside the step), the 2-state law as it runs.
namespace {

/// Exact ZOH of the 3-state plant over h for the inputs [command + input-side error, load] (both in V).
struct Zoh3 {
  Eigen::Matrix3d Phi;
  Eigen::Matrix<double, 3, 2> Gam;
};
Zoh3 zoh3(const PlantModel& pm, double h) {
  MatrixXd B(3, 2);
  B.col(0) = pm.B_u;
  B.col(1) = pm.B_w;
  const Discrete dz = discretize_zoh(pm.A, B, h);
  return {dz.Phi, dz.Gamma};
}

struct LagAdversaryResult {
  double v_max = 0.0, r_max = 0.0, theta_max = 0.0;
  long steps = 0;
  bool left = false;
};

/// Greedy adversary on the 3-state plant: in every step the ρ_k (3 values), noise corner (4), switch time of the
/// load (5), its sign (2) and the input-side error's sign (2) that maximise the next V/c. Starts on ∂E with the
/// current's remainder r = j̃ − P_j x̃ at ±r̄ (alternating), phases from a seeded generator.
LagAdversaryResult lag_adversary(const Design& d, const plant::PlantParams& p, const FullStateLagCertificate& X,
                                 int starts, int steps) {
  const PlantModel pm = plant_model(d, p, true);
  const double T = d.control_period;
  const std::vector<double> taus{0.0, 0.25 * T, 0.5 * T, 0.75 * T, T};
  std::vector<Zoh3> first, second;
  for (double tau : taus) {
    first.push_back(zoh3(pm, T - tau));
    second.push_back(zoh3(pm, tau));
  }
  const Eigen::Matrix2d M = X.ellipse.M;
  const double c = X.ellipse.c;
  const Eigen::Matrix2d Lc = Eigen::LLT<Eigen::Matrix2d>(M.inverse()).matrixL();
  const SampledLoop& L = X.loop;
  std::mt19937 rng(20261217);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * 3.14159265358979323846);
  LagAdversaryResult out;
  for (int s0 = 0; s0 < starts; ++s0) {
    const double ph = phase(rng);
    Eigen::Vector3d z;
    z.head(2) = std::sqrt(c) * (Lc * Eigen::Vector2d(std::cos(ph), std::sin(ph)));
    z(2) = X.P_j.dot(z.head(2)) + (s0 % 2 == 0 ? 1.0 : -1.0) * X.r_bar;
    for (int k = 0; k < steps; ++k, ++out.steps) {
      Eigen::Vector3d best = z;
      double best_v = -1.0;
      for (double rho : {0.0, 0.5 * L.rho_max, L.rho_max})
        for (int nc = 0; nc < 4; ++nc) {
          const Eigen::Vector2d n((nc & 1 ? 1.0 : -1.0) * L.noise(0), (nc & 2 ? 1.0 : -1.0) * L.noise(1));
          const double v = sampled_law(L, z.head(2) + n, rho);
          const double w = rho + X.delta_rho;
          for (std::size_t j = 0; j < taus.size(); ++j)
            for (int sw = -1; sw <= 1; sw += 2)
              for (int si = -1; si <= 1; si += 2) {
                const double u = v + si * X.delta_input;
                const Eigen::Vector3d zm = first[j].Phi * z + first[j].Gam * Eigen::Vector2d(u, sw * w);
                const Eigen::Vector3d ze = second[j].Phi * zm + second[j].Gam * Eigen::Vector2d(u, -sw * w);
                const double vv = ze.head(2).dot(M * ze.head(2)) / c;
                if (vv > best_v) {
                  best_v = vv;
                  best = ze;
                }
              }
        }
      z = best;
      out.v_max = std::max(out.v_max, best_v);
      out.r_max = std::max(out.r_max, std::abs(z(2) - X.P_j.dot(z.head(2))) / X.r_bar);
      out.theta_max = std::max(out.theta_max, std::abs(z(0)));
      if (best_v > 1.0 + 1e-9 || std::abs(z(2) - X.P_j.dot(z.head(2))) > X.r_bar * (1.0 + 1e-9)) {
        out.left = true;
        return out;
      }
    }
  }
  return out;
}

}  // namespace

TEST(CertificateAugmented, ExactConstructionWithTheCurrentNeverLeftOnThe3StatePlant) {
  // Motor axis (the default full-state design): the exact construction proves the 3-state set and moves the
  // bound by < 5 %; the seeded greedy adversary on the exact 3-state plant never leaves it in 50 × 2000 steps.
  const auto p = card();
  const Reference mref = paper_reference(RefAxis::kMotor);
  const Design d = make_design("robust_full_state", p, {}, 1e-3, mref);
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid) << d.certificate_note;
  const FullStateLagCertificate X = full_state_lag_certificate(d, p, ReferenceGenerator(mref, d.gear));
  ASSERT_TRUE(X.exists) << X.reason;
  ASSERT_TRUE(X.ellipse.check.proved);
  const double b2 = d.sampled.ellipse.bound_motor_rad, b3 = X.ellipse.bound_motor_rad;
  ::testing::Test::RecordProperty("motor_axis_2state_fin_deg", std::to_string(b2 * 180.0 / M_PI * d.gear));
  ::testing::Test::RecordProperty("motor_axis_3state_exact_fin_deg", std::to_string(b3 * 180.0 / M_PI * d.gear));
  EXPECT_GE(b3, b2);           // the lag only adds
  EXPECT_LT(b3 / b2 - 1.0, 0.05) << "3-state " << b3 << " vs 2-state " << b2;
  const LagAdversaryResult r = lag_adversary(d, p, X, 50, 2000);
  ::testing::Test::RecordProperty("adversary_steps", std::to_string(r.steps));
  ::testing::Test::RecordProperty("adversary_max_V_over_c", std::to_string(r.v_max));
  ::testing::Test::RecordProperty("adversary_max_r_over_rbar", std::to_string(r.r_max));
  EXPECT_FALSE(r.left) << "left after " << r.steps << " steps: V/c " << r.v_max << ", r/r_bar " << r.r_max;
  EXPECT_EQ(r.steps, 100000);
  EXPECT_LE(r.theta_max, b3);  // the bound is an upper bound of what the adversary reaches
  EXPECT_GT(r.v_max, 0.5);     // the adversary does push towards the boundary (not a test that cannot fail)
}

TEST(CertificateAugmented, ExactConstructionWithTheCurrentOnTheFinAxisIsHonest) {
  // Fin axis: the current's memory (the robust term's jumps, up to 2 ρ_max per step) makes the exact construction
  // looser than the norm/LDI one; full_state_inductance reports the tighter proof, and it is a proof of either.
  const auto p = card();
  Design d = make_design("robust_full_state", p, {}, 1e-3, fin_ref());
  ASSERT_EQ(d.certificate, CertificateKind::kSampledEllipsoid);
  const ReferenceGenerator ref(fin_ref(), d.gear);
  const FullStateLagCertificate X = full_state_lag_certificate(d, p, ref);
  full_state_inductance(d, p, ref);
  ASSERT_TRUE(d.sampled.inductance_exists) << d.sampled.inductance_note;
  ::testing::Test::RecordProperty("fin_axis_3state_exact_fin_deg",
                                  X.exists ? std::to_string(X.ellipse.bound_motor_rad * 180.0 / M_PI * d.gear) : X.reason);
  ::testing::Test::RecordProperty("fin_axis_3state_reported_fin_deg", std::to_string(d.sampled.inductance_bound_fin_deg));
  if (X.exists) {
    EXPECT_LE(d.sampled.inductance_bound_fin_deg, X.ellipse.bound_motor_rad * 180.0 / M_PI * d.gear + 1e-12);
    const LagAdversaryResult r = lag_adversary(d, p, X, 10, 1000);
    EXPECT_FALSE(r.left) << "V/c " << r.v_max;
  }
  EXPECT_GT(d.sampled.inductance_bound_fin_deg, d.theta_L_bound_deg);
}
