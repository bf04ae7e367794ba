#include "finhil/controller/linalg.hpp"

#include <cmath>
#include <sstream>

#include "finhil/controller/types.hpp"

namespace finhil::controller {

Eigen::MatrixXd solve_lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || Q.rows() != n || Q.cols() != n) throw DesignError("solve_lyapunov: dimension mismatch");
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  // vec(AᵀP) = (I ⊗ Aᵀ) vec(P); vec(PA) = (Aᵀ ⊗ I) vec(P)  (column-major vec)
  Eigen::MatrixXd Kr = Eigen::MatrixXd::Zero(n * n, n * n);
  const Eigen::MatrixXd At = A.transpose();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) {
      Kr.block(i * n, j * n, n, n) += I(i, j) * At;
      Kr.block(i * n, j * n, n, n) += At(i, j) * I;
    }
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(Kr);
  if (!lu.isInvertible()) throw DesignError("Lyapunov equation singular: A has eigenvalues with λi + λj = 0");
  Eigen::VectorXd p = lu.solve(-q);
  Eigen::MatrixXd P = Eigen::Map<Eigen::MatrixXd>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

double lyapunov_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Q) {
  return (A.transpose() * P + P * A + Q).norm() / Q.norm();
}

Poly2 poly_from_roots(const std::array<std::complex<double>, 2>& r) {
  const bool real = r[0].imag() == 0.0 && r[1].imag() == 0.0;
  if (!real) {
    const double tol = 1e-9 * (std::abs(r[0]) + 1.0);
    if (std::abs(r[0] - std::conj(r[1])) > tol) {
      std::ostringstream os;
      os << "poles must be two reals or a conjugate pair, got (" << r[0].real() << "," << r[0].imag() << ") and ("
         << r[1].real() << "," << r[1].imag() << ")";
      throw DesignError(os.str());
    }
  }
  const std::complex<double> s = r[0] + r[1], p = r[0] * r[1];
  return Poly2{-s.real(), p.real()};
}

Eigen::RowVector2d place_state_feedback(double a1, double b1, const std::array<std::complex<double>, 2>& roots) {
  // A − BK = [[0,1],[−b1 k1, a1 − b1 k2]] → s² + (b1 k2 − a1) s + b1 k1
  const Poly2 c = poly_from_roots(roots);
  return Eigen::RowVector2d{c.c0 / b1, (c.c1 + a1) / b1};
}

Eigen::Vector2d place_observer(const Eigen::Matrix2d& A, const std::array<std::complex<double>, 2>& roots) {
  // A − G C with C = [1 0]: [[a11 − g1, a12],[a21 − g2, a22]]
  // char: s² − (a11 − g1 + a22) s + (a11 − g1) a22 − a12 (a21 − g2)
  const Poly2 c = poly_from_roots(roots);
  if (std::abs(A(0, 1)) < 1e-300) throw DesignError("place_observer: (A, C) not observable");
  const double g1 = A(0, 0) + A(1, 1) + c.c1;
  const double g2 = (c.c0 - (A(0, 0) - g1) * A(1, 1)) / A(0, 1) + A(1, 0);
  return Eigen::Vector2d{g1, g2};
}

std::array<std::complex<double>, 2> eig2(const Eigen::Matrix2d& M) {
  const double tr = M.trace(), det = M.determinant();
  const std::complex<double> disc = std::sqrt(std::complex<double>(tr * tr / 4.0 - det, 0.0));
  std::array<std::complex<double>, 2> e{tr / 2.0 + disc, tr / 2.0 - disc};
  if (e[0].imag() < e[1].imag()) std::swap(e[0], e[1]);
  return e;
}

Eigen::MatrixXd expm(const Eigen::MatrixXd& M) {
  const double nrm = M.cwiseAbs().rowwise().sum().maxCoeff();
  int s = 0;
  if (nrm > 0.5) s = static_cast<int>(std::ceil(std::log2(nrm / 0.5)));
  const Eigen::MatrixXd X = M / std::ldexp(1.0, s);
  Eigen::MatrixXd term = Eigen::MatrixXd::Identity(M.rows(), M.cols());
  Eigen::MatrixXd E = term;
  for (int k = 1; k <= 16; ++k) {
    term = term * X / static_cast<double>(k);
    E += term;
  }
  for (int i = 0; i < s; ++i) E = E * E;
  return E;
}

Discrete discretize_zoh(const Eigen::MatrixXd& F, const Eigen::MatrixXd& E, double T) {
  const Eigen::Index n = F.rows(), m = E.cols();
  Eigen::MatrixXd Mx = Eigen::MatrixXd::Zero(n + m, n + m);
  Mx.topLeftCorner(n, n) = F * T;
  Mx.topRightCorner(n, m) = E * T;
  const Eigen::MatrixXd X = expm(Mx);
  return Discrete{X.topLeftCorner(n, n), X.topRightCorner(n, m)};
}

}  // namespace finhil::controller
