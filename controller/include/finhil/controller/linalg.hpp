#pragma once
// Small dense linear algebra the designs need (Eigen): Lyapunov equation for general small n (Kronecker form),
// pole placement for the 2-state model, matrix exponential and exact zero-order-hold discretisation.
#include <Eigen/Dense>
#include <array>
#include <complex>

namespace finhil::controller {

/// Solve AᵀP + PA = −Q for P (n ≤ ~8) via (I⊗Aᵀ + Aᵀ⊗I) vec(P) = −vec(Q); symmetrised.
/// Throws DesignError if the Kronecker system is singular (A has eigenvalues λi + λj = 0).
[[nodiscard]] Eigen::MatrixXd solve_lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);

/// Relative residual ‖AᵀP + PA + Q‖_F / ‖Q‖_F.
[[nodiscard]] double lyapunov_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Q);

/// Monic characteristic polynomial s² + c1 s + c0 with the given roots (a conjugate pair or two reals).
/// Throws DesignError if the roots are complex but not conjugate.
struct Poly2 {
  double c1 = 0.0, c0 = 0.0;
};
[[nodiscard]] Poly2 poly_from_roots(const std::array<std::complex<double>, 2>& roots);

/// State feedback K = [k1 k2] with eig(A − BK) = roots for A = [[0,1],[0,a1]], B = [0,b1]ᵀ.
[[nodiscard]] Eigen::RowVector2d place_state_feedback(double a1, double b1, const std::array<std::complex<double>, 2>& roots);

/// Output injection G = [g1 g2]ᵀ with eig(A − G C) = roots for a general 2×2 A and C = [1 0].
[[nodiscard]] Eigen::Vector2d place_observer(const Eigen::Matrix2d& A, const std::array<std::complex<double>, 2>& roots);

/// Eigenvalues of a 2×2 real matrix.
[[nodiscard]] std::array<std::complex<double>, 2> eig2(const Eigen::Matrix2d& M);

/// Matrix exponential (scaling and squaring with a degree-16 Taylor series; for small, well-scaled matrices).
[[nodiscard]] Eigen::MatrixXd expm(const Eigen::MatrixXd& M);

/// Exact ZOH discretisation of ẋ = F x + E w (w held over T): Φ = e^{FT}, Γ = ∫₀ᵀ e^{Fs} ds E.
struct Discrete {
  Eigen::MatrixXd Phi, Gamma;
};
[[nodiscard]] Discrete discretize_zoh(const Eigen::MatrixXd& F, const Eigen::MatrixXd& E, double T);

}  // namespace finhil::controller
