#include <gtest/gtest.h>

#include <random>

#include "finhil/controller/linalg.hpp"
#include "finhil/controller/types.hpp"

using namespace finhil::controller;

TEST(Linalg, LyapunovResidualSmallForRandomStableMatrices) {
  std::mt19937 rng(7);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int n = 2; n <= 5; ++n) {
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::MatrixXd M(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) M(i, j) = N(rng);
      // Make it Hurwitz: shift by the spectral abscissa + 1.
      const double shift = M.eigenvalues().real().maxCoeff() + 1.0;
      const Eigen::MatrixXd A = M - shift * Eigen::MatrixXd::Identity(n, n);
      Eigen::MatrixXd R(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) R(i, j) = N(rng);
      const Eigen::MatrixXd Q = R * R.transpose() + Eigen::MatrixXd::Identity(n, n);
      const Eigen::MatrixXd P = solve_lyapunov(A, Q);
      EXPECT_LT(lyapunov_residual(A, P, Q), 1e-9) << "n=" << n;
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().minCoeff(), 0.0);
    }
  }
}

TEST(Linalg, LyapunovHandComputed2x2) {
  // A = [[0,1],[-2,-3]], Q = I: P = [[5/4, 1/4],[1/4, 1/4]] (classic textbook example).
  Eigen::MatrixXd A(2, 2), Q = Eigen::MatrixXd::Identity(2, 2);
  A << 0, 1, -2, -3;
  const Eigen::MatrixXd P = solve_lyapunov(A, Q);
  EXPECT_NEAR(P(0, 0), 1.25, 1e-12);
  EXPECT_NEAR(P(0, 1), 0.25, 1e-12);
  EXPECT_NEAR(P(1, 0), 0.25, 1e-12);
  EXPECT_NEAR(P(1, 1), 0.25, 1e-12);
}

TEST(Linalg, LyapunovSingularRejected) {
  Eigen::MatrixXd A(2, 2);
  A << 0, 1, 0, 0;  // eigenvalues 0, 0
  EXPECT_THROW((void)solve_lyapunov(A, Eigen::MatrixXd::Identity(2, 2)), DesignError);
}

TEST(Linalg, PolePlacementPutsPolesWhereAsked) {
  const double a1 = -181.5, b1 = 14427.0;
  Eigen::Matrix2d A;
  A << 0, 1, 0, a1;
  const Eigen::Vector2d B(0, b1);
  for (const auto& target : {std::array<std::complex<double>, 2>{{{-150, 0}, {-150, 0}}},
                             std::array<std::complex<double>, 2>{{{-80, 60}, {-80, -60}}},
                             std::array<std::complex<double>, 2>{{{-20, 0}, {-500, 0}}}}) {
    const Eigen::RowVector2d K = place_state_feedback(a1, b1, target);
    const Poly2 want = poly_from_roots(target);
    const Eigen::Matrix2d Acl = A - B * K;
    // characteristic polynomial s² − tr s + det
    EXPECT_NEAR(-Acl.trace(), want.c1, 1e-9 * std::abs(want.c1));
    EXPECT_NEAR(Acl.determinant(), want.c0, 1e-9 * std::abs(want.c0));
    if (target[0] != target[1]) {  // distinct: compare eigenvalues directly
      auto ev = eig2(Acl);
      auto t = target;
      auto key = [](std::complex<double> z) { return z.real() * 1e3 + z.imag(); };
      std::sort(ev.begin(), ev.end(), [&](auto x, auto y) { return key(x) < key(y); });
      std::sort(t.begin(), t.end(), [&](auto x, auto y) { return key(x) < key(y); });
      for (int i = 0; i < 2; ++i) EXPECT_NEAR(std::abs(ev[static_cast<std::size_t>(i)] - t[static_cast<std::size_t>(i)]), 0.0, 1e-6);
    }
  }
}

TEST(Linalg, ObserverPlacement) {
  Eigen::Matrix2d A;
  A << 0, 1, -10.4, -181.5;
  const std::array<std::complex<double>, 2> op{{{-300, 100}, {-300, -100}}};
  const Eigen::Vector2d G = place_observer(A, op);
  const Eigen::Matrix2d F = A - G * Eigen::RowVector2d(1, 0);
  EXPECT_NEAR(-F.trace(), 600.0, 1e-9);
  EXPECT_NEAR(F.determinant(), 300.0 * 300.0 + 100.0 * 100.0, 1e-6);
}

TEST(Linalg, ExpmAndZohMatchClosedForm) {
  Eigen::MatrixXd F(2, 2), E(2, 1);
  F << 0, 1, 0, -181.5;
  E << 0, 14427.0;
  const double T = 1e-3;
  const Discrete d = discretize_zoh(F, E, T);
  const double a = -181.5, ea = std::exp(a * T);
  EXPECT_NEAR(d.Phi(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(d.Phi(0, 1), (ea - 1.0) / a, 1e-12);
  EXPECT_NEAR(d.Phi(1, 1), ea, 1e-12);
  EXPECT_NEAR(d.Gamma(1, 0), 14427.0 * (ea - 1.0) / a, 1e-9);
  EXPECT_NEAR(d.Gamma(0, 0), 14427.0 * ((ea - 1.0) / a - T) / a, 1e-9);
}
