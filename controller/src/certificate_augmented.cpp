// Sampled-data invariant ellipsoids of augmented loops by a norm (LDI) bound (docs/certificate.md, "Augmented
// loops"). Pure math: no I/O.
#include "finhil/controller/certificate_augmented.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <sstream>

#include "finhil/controller/linalg.hpp"

namespace finhil::controller {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

/// The robust gain's interval for ρ ∈ [ρa, ρb] given the extents of the law's signals over E.
void gain_interval(const AugmentedLoop& L, double ra, double rb, double s_max, double e_max, double& glo, double& ghi) {
  switch (L.gain) {
    case AugmentedLoop::Gain::kBoundaryLayer:
      ghi = rb * rb / L.epsilon;
      glo = ra > 0.0 ? std::min(ra * ra / L.epsilon, s_max > 0.0 ? ra / s_max : ra * ra / L.epsilon) : 0.0;
      return;
    case AugmentedLoop::Gain::kPointwise:
      ghi = rb * rb / (2.0 * L.C2);
      glo = ra * ra / (2.0 * (L.C2 + L.c1q1 * e_max * e_max));
      return;
    case AugmentedLoop::Gain::kConstant:
      glo = ghi = L.g_const;
      return;
  }
}

double g_top(const AugmentedLoop& L) {
  double lo = 0.0, hi = 0.0;
  gain_interval(L, L.rho_max, L.rho_max, 0.0, 0.0, lo, hi);
  return hi;
}

MatrixXd closed(const AugmentedLoop& L, double g) { return L.A - L.G_v * ((L.K + g * L.S) * L.C_m); }
MatrixXd noise_map(const AugmentedLoop& L, double g) { return L.N - L.G_v * ((L.K + g * L.S) * L.D_m); }

double spectral_radius(const MatrixXd& A) { return Eigen::EigenSolver<MatrixXd>(A).eigenvalues().cwiseAbs().maxCoeff(); }

/// The disturbance channels' data that does not depend on the ellipsoid: Γ_c = ∫₀ᵀ e^{A_p u} B_c du, and for
/// the residual integral the samples R_j = E_c (e^{A_p u_j} B_c − Γ_c/T), F_j = E_c e^{A_p u_j} D⁻¹ (D balances
/// A_p) and the closure factor (e^{‖A'‖h} − 1)‖D B_c‖ (A' = D A_p D⁻¹).
struct ChannelPrep {
  std::vector<VectorXd> gens;   ///< E_c ∫ over each of the channel's pieces of [0, T] (per unit amplitude)
  MatrixXd R;                   ///< n×N: column j = R_j
  MatrixXd F;                   ///< n×(pN): block j = F_j
  MatrixXd K1;                  ///< n×N: column j = E_c e^{A_p u_j} A_p B_c (the kernel's derivative)
  double h = 0.0, cf = 0.0;
};

std::vector<ChannelPrep> prepare(const AugmentedLoop& L, int quad) {
  const auto p = L.A_p.rows();
  // Osborne balancing of A_p: A' = D A_p D⁻¹ with a smaller norm (the closure uses ‖A'‖).
  MatrixXd Ab = L.A_p;
  VectorXd d = VectorXd::Ones(p);
  for (int sweep = 0; sweep < 20; ++sweep)
    for (Eigen::Index i = 0; i < p; ++i) {
      double r = 0.0, c = 0.0;
      for (Eigen::Index j = 0; j < p; ++j)
        if (j != i) {
          r += std::abs(Ab(i, j));
          c += std::abs(Ab(j, i));
        }
      if (r > 0.0 && c > 0.0) {
        const double f = std::sqrt(r / c);
        Ab.row(i) /= f;
        Ab.col(i) *= f;
        d(i) /= f;
      }
    }
  const MatrixXd Dinv = d.cwiseInverse().asDiagonal();
  const double normA = Eigen::JacobiSVD<MatrixXd>(Ab).singularValues()(0);
  std::vector<ChannelPrep> out;
  for (const auto& ch : L.channels) {
    ChannelPrep cp;
    const int K = ch.held ? 1 : std::max(1, ch.pieces);
    const int per = std::max(1, quad / K);
    const double hk = L.T / K;
    const Discrete dz = discretize_zoh(L.A_p, MatrixXd(ch.B), hk);
    const MatrixXd ek = expm(L.A_p * hk);
    VectorXd Gi = dz.Gamma.col(0);  // ∫ over the first piece [0, T/K)
    for (int i = 0; i < K; ++i) {
      cp.gens.push_back(ch.E * Gi);
      Gi = ek * Gi;
    }
    cp.h = hk / per;
    if (!ch.held) {
      const MatrixXd ehh = expm(Ab * cp.h);
      const VectorXd DB = d.cwiseProduct(ch.B), ADB = Ab * DB;
      cp.cf = std::expm1(normA * cp.h) * ADB.norm();
      MatrixXd P = MatrixXd::Identity(p, p);  // e^{A' u_j}
      const auto nz = ch.E.rows(), N = static_cast<Eigen::Index>(K) * per;
      cp.R.resize(nz, N);
      cp.K1.resize(nz, N);
      cp.F.resize(nz, p * N);
      Eigen::Index col = 0;
      for (int i = 0; i < K; ++i)
        for (int j = 0; j < per; ++j, ++col) {
          cp.F.middleCols(col * p, p) = ch.E * Dinv * P;
          cp.R.col(col) = ch.E * (Dinv * (P * DB)) - cp.gens[static_cast<std::size_t>(i)] / hk;
          cp.K1.col(col) = ch.E * (Dinv * (P * ADB));
          P = P * ehh;
        }
    }
    out.push_back(std::move(cp));
  }
  return out;
}

/// ∫₀ᵀ ‖U E_c (e^{A_p u}B_c − Γ_c/T)‖ du per unit amplitude of channel c. On [u_j, u_j + h]:
/// ‖U R(u)‖ ≤ ‖U R_j‖ + h sup‖U E e^{A_p s} A_p B‖ ≤ ‖U R_j‖ + h (‖U K1_j‖ + ‖U F_j‖_F (e^{‖A'‖h} − 1) ‖A' D B‖).
std::vector<double> residuals(const std::vector<ChannelPrep>& prep, const MatrixXd& U) {
  std::vector<double> out;
  for (const auto& cp : prep) {
    double s = 0.0;
    const auto N = cp.R.cols();
    if (N > 0) {
      const MatrixXd UR = U * cp.R, UK = U * cp.K1, UF = U * cp.F;
      const auto p = cp.F.cols() / N;
      for (Eigen::Index j = 0; j < N; ++j)
        s += cp.h * (UR.col(j).norm() + cp.h * (UK.col(j).norm() + cp.cf * UF.middleCols(j * p, p).norm()));
    }
    out.push_back(s);
  }
  return out;
}

/// max over ‖ξ‖ ≤ 1 of ‖Ã ξ + b‖² (upper bound through the trust-region dual, which has no gap): with
/// H = ÃᵀÃ = V diag(λ) Vᵀ (λ ascending) and β = VᵀÃᵀb, φ(μ) = μ + bᵀb + Σ β_i²/(μ − λ_i) ≥ the maximum for every
/// μ > λ_max. The minimiser solves s(μ) = Σ β_i²/(μ − λ_i)² = 1; f(μ) = s(μ)^(−1/2) − 1 is increasing and concave
/// on (λ_max, ∞) (Moré–Sorensen), so Newton's method started left of the root (μ0 = λ_max + |β_max|, where the
/// top term alone gives s ≥ 1) climbs monotonically to it without overshooting, in a few steps. When β has
/// (almost) no component along the top eigenvector (the "hard case") the bracket [λ_max, λ_max + ‖β‖] is bisected
/// instead. Either way φ is evaluated at a point > λ_max, so the result is a bound; the iteration's inexactness
/// only loosens it (second order, φ'(μ*) = 0).
struct Trs {
  double value = 0.0;  ///< bound of the maximum
  double mu = 0.0;     ///< the dual point it was evaluated at (+inf: β = 0, the maximum is λ_max + bᵀb)
};
Trs trs_bound(const VectorXd& lam, const VectorXd& beta, double bb) {
  const auto n = lam.size();
  const double lmax = lam(n - 1), nb = beta.norm();
  if (!(nb > 1e-300)) return {(lmax + bb) + 1e-12 * std::abs(lmax + bb), std::numeric_limits<double>::infinity()};
  double mu = 0.0;
  const double btop = std::abs(beta(n - 1));
  if (btop > 1e-6 * nb) {
    mu = lmax + btop;
    for (int it = 0; it < 60; ++it) {
      double s = 0.0, s3 = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) {
        const double r = 1.0 / (mu - lam(i)), b2 = beta(i) * beta(i) * r * r;
        s += b2;
        s3 += b2 * r;
      }
      if (!(s > 1.0)) break;  // at (or numerically past) the root
      // f = s^(−1/2) − 1, f' = s^(−3/2) Σ β²/(μ − λ)³ =: s^(−3/2) s3, so the Newton step −f/f' = s (√s − 1)/s3.
      const double step = s * (std::sqrt(s) - 1.0) / s3;
      if (!(step > 1e-13 * (mu - lmax))) break;
      mu += step;
    }
  } else {
    // φ'(μ) = 1 − s(μ): < 0 near λ_max, ≥ 0 at λ_max + ‖β‖.
    double lo = lmax, hi = lmax + nb;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      double sum = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) sum += beta(i) * beta(i) / ((mid - lam(i)) * (mid - lam(i)));
      if (sum > 1.0) lo = mid; else hi = mid;
      if (hi - lo <= 1e-12 * std::max(1e-300, hi - lmax)) break;
    }
    mu = hi;
  }
  double phi = mu + bb;
  for (Eigen::Index i = 0; i < n; ++i) phi += beta(i) * beta(i) / (mu - lam(i));
  return {phi + 1e-12 * std::abs(phi), mu};
}

double rho_amp(const AugmentedLoop::Channel& ch, double rho) { return ch.r0 + ch.r1 * rho; }

/// The extents over E of the law's switching signal s = S x_m and (pointwise γ) of e1.
void signal_extents(const AugmentedLoop& L, const MatrixXd& Uinv, double sc, double& s_max, double& e_max) {
  const Eigen::RowVectorXd sz = (L.S * L.C_m) * Uinv, sn = L.S * L.D_m;
  s_max = sc * sz.norm();
  for (Eigen::Index i = 0; i < sn.size(); ++i) s_max += std::abs(sn(i)) * L.noise(i);
  e_max = 0.0;
  if (L.e_row.size() == L.A.rows()) {
    e_max = sc * (L.e_row * Uinv).norm();
    for (Eigen::Index i = 0; i < L.e_noise.size(); ++i) e_max += std::abs(L.e_noise(i)) * L.noise(i);
  }
}

/// The worst vertex of the loop at one gain: z⁺ = A_g z + N_g n + d over E. Generators: the noise columns, then
/// the channels; the set of vertices is symmetric, so the first generator's sign is fixed.
struct Piece {
  const MatrixXd* At = nullptr;
  VectorXd lam;
  MatrixXd V;
  std::vector<VectorXd> gens;  ///< in ξ coordinates
};

/// For a sign pattern σ, b = Σ σ_j g_j: β = VᵀÃᵀb = (VᵀÃᵀG) σ and bᵀb = σᵀ(GᵀG)σ are linear/quadratic in σ, so
/// both are formed once per piece and each vertex costs O(n·ng) plus the dual's few Newton steps.
double piece_value(const Piece& P, VectorXd& xi_out, unsigned& pat_out) {
  const std::size_t ng = P.gens.size();
  const auto n = P.lam.size();
  const unsigned patterns = ng == 0 ? 1u : (1u << (ng - 1));
  MatrixXd Gm(n, static_cast<Eigen::Index>(ng));
  for (std::size_t j = 0; j < ng; ++j) Gm.col(static_cast<Eigen::Index>(j)) = P.gens[j];
  const MatrixXd Cb = P.V.transpose() * (P.At->transpose() * Gm);
  const MatrixXd Gram = Gm.transpose() * Gm;
  VectorXd sg(static_cast<Eigen::Index>(ng)), beta(n), beta_best(n);
  double worst = -std::numeric_limits<double>::infinity(), mu_best = 0.0;
  for (unsigned pat = 0; pat < patterns; ++pat) {
    for (std::size_t j = 0; j < ng; ++j) sg(static_cast<Eigen::Index>(j)) = (j == 0 || !((pat >> (j - 1)) & 1u)) ? 1.0 : -1.0;
    beta.noalias() = Cb * sg;
    const double bb = ng == 0 ? 0.0 : sg.dot(Gram * sg);
    const Trs t = trs_bound(P.lam, beta, bb);
    if (t.value > worst) {
      worst = t.value;
      mu_best = t.mu;
      beta_best = beta;
      pat_out = pat;
    }
  }
  // The witness: the maximiser ξ = V (β/(μ − λ)) normalised (the top eigenvector when β = 0).
  if (std::isinf(mu_best)) {
    xi_out = P.V.col(n - 1);
  } else {
    VectorXd y(n);
    for (Eigen::Index i = 0; i < n; ++i) y(i) = beta_best(i) / (mu_best - P.lam(i));
    xi_out = P.V * y;
    if (xi_out.norm() > 0.0) xi_out /= xi_out.norm();
  }
  return worst;
}

AugmentedCheck check_with(const AugmentedLoop& L, const MatrixXd& U, const MatrixXd& Uinv, const std::vector<ChannelPrep>& prep,
                          const std::vector<double>& res, double c, int cells) {
  AugmentedCheck out;
  const double sc = std::sqrt(c);
  double s_max = 0.0, e_max = 0.0;
  signal_extents(L, Uinv, sc, s_max, e_max);
  const auto m = L.noise.size();
  const std::size_t nch = L.channels.size();
  double worst = -1.0;
  // kept[i]: generator i (noise columns with a bound, then every channel's pieces) is a zonotope generator; the
  // others are covered by the ball (sign 0 in the witness).
  std::vector<char> kept;
  auto record = [&](double v, double resid, const VectorXd& xi, unsigned pat, double rho, double g) {
    if (!(v > worst)) return;
    worst = v;
    out.residual = resid;
    out.z = sc * (Uinv * xi);
    out.rho = rho;
    out.g = g;
    out.signs.clear();
    std::size_t gi = 0, all = 0;
    auto sign_of = [&]() {
      if (!kept[all++]) return 0;
      const std::size_t j = gi++;
      return (j == 0 || !((pat >> (j - 1)) & 1u)) ? 1 : -1;
    };
    for (Eigen::Index j = 0; j < m; ++j) out.signs.push_back(L.noise(j) > 0.0 ? sign_of() : 1);
    for (std::size_t k = 0; k < nch; ++k)
      for (std::size_t q = 0; q < prep[k].gens.size(); ++q) out.signs.push_back(sign_of());
  };
  for (int i = 0; i < cells; ++i) {
    const double ra = L.rho_max * i / cells, rb = L.rho_max * (i + 1) / cells;
    double resid = 0.0;
    for (std::size_t k = 0; k < nch; ++k) resid += rho_amp(L.channels[k], rb) * res[k] / sc;
    // The gain interval of the cell (boundary layer: ρ sat(ρ s/ε) = g s with g ∈ [min(ρ_a²/ε, ρ_a/s_max), ρ_b²/ε],
    // the saturated part included; pointwise γ; constant γ): the worst g is an end point (convexity in g).
    double glo = 0.0, ghi = 0.0;
    gain_interval(L, ra, rb, s_max, e_max, glo, ghi);
    for (double g : {glo, ghi}) {
      const MatrixXd At = U * closed(L, g) * Uinv;
      Eigen::SelfAdjointEigenSolver<MatrixXd> es(At.transpose() * At);
      Piece P;
      P.At = &At;
      P.lam = es.eigenvalues();
      P.V = es.eigenvectors();
      const MatrixXd Ng = noise_map(L, g);
      std::vector<VectorXd> gens;
      for (Eigen::Index j = 0; j < m; ++j)
        if (L.noise(j) > 0.0) gens.push_back(U * Ng.col(j) * (L.noise(j) / sc));
      for (std::size_t k = 0; k < nch; ++k)
        for (const VectorXd& gk : prep[k].gens) gens.push_back(U * gk * (rho_amp(L.channels[k], rb) / sc));
      // A generator below 0.1 % of their total length is covered by a ball of its length instead (triangle
      // inequality: ±g ⊂ ‖g‖·ball); it halves the vertices per such generator and loosens the bound by ‖g‖.
      double total = 0.0, ball = 0.0;
      for (const VectorXd& gv : gens) total += gv.norm();
      kept.assign(gens.size(), 1);
      for (std::size_t j = 0; j < gens.size(); ++j)
        if (gens[j].norm() < 1e-3 * total) {
          kept[j] = 0;
          ball += gens[j].norm();
        } else {
          P.gens.push_back(gens[j]);
        }
      VectorXd xi;
      unsigned pat = 0;
      const double v = std::sqrt(std::max(piece_value(P, xi, pat), 0.0)) + resid + ball;
      record(v, resid + ball, xi, pat, rb, g);
      if (glo == ghi) break;
    }
  }
  out.ratio = worst;
  out.proved = out.ratio <= 1.0;
  return out;
}

struct Shape {
  MatrixXd M, U, Uinv;
  std::vector<double> res;
};

Shape make_shape(const MatrixXd& M, const std::vector<ChannelPrep>& prep) {
  Shape s;
  s.M = 0.5 * (M + M.transpose());
  s.U = Eigen::LLT<MatrixXd>(s.M).matrixU();
  s.Uinv = s.U.inverse();
  s.res = residuals(prep, s.U);
  return s;
}

/// X = Σ_k Ãᵏ W Ãᵏᵀ (Ã = A/√α, spectral radius < 1) by doubling; M = X⁻¹.
bool shape_from(const AugmentedLoop& L, const std::vector<ChannelPrep>& prep, double t_g, double a, const VectorXd& logw,
                MatrixXd& M) {
  const double g = t_g * g_top(L);
  const MatrixXd Acl = closed(L, g);
  const double sr = spectral_radius(Acl);
  if (!(sr < 1.0)) return false;
  const double sig = 1.0 / (1.0 + std::exp(-a));
  const double alpha = sr * sr + (1.0 - sr * sr) * sig;
  const auto n = L.A.rows();
  MatrixXd W = MatrixXd::Zero(n, n);
  const MatrixXd Ng = noise_map(L, g);
  int j = 0;
  auto add = [&](const VectorXd& v) {
    const double w = std::exp(logw(j++));
    W += w * v * v.transpose();
  };
  for (Eigen::Index i = 0; i < L.noise.size(); ++i) add(Ng.col(i) * std::max(L.noise(i), 1e-300));
  for (std::size_t k = 0; k < L.channels.size(); ++k) {
    VectorXd gsum = VectorXd::Zero(n);
    for (const VectorXd& gk : prep[k].gens) gsum += gk;
    add(gsum * std::max(rho_amp(L.channels[k], L.rho_max), 1e-300));
  }
  // Regularisation: every state at least 1e-6 of its own largest response.
  MatrixXd X = W;
  MatrixXd Ap = Acl / std::sqrt(alpha);
  for (int it = 0; it < 40; ++it) {
    X += Ap * X * Ap.transpose();
    Ap = Ap * Ap;
    if (Ap.norm() < 1e-14) break;
  }
  VectorXd dg = X.diagonal();
  const double dmax = dg.maxCoeff();
  if (!(dmax > 0.0) || !std::isfinite(dmax)) return false;
  for (Eigen::Index i = 0; i < n; ++i) X(i, i) += 1e-6 * std::max(dg(i), 1e-12 * dmax);
  M = X.inverse();
  M = 0.5 * (M + M.transpose());
  return Eigen::LLT<MatrixXd>(M).info() == Eigen::Success && M.allFinite();
}

double angle_of(const AugmentedLoop& L, const MatrixXd& Minv, double c) { return std::sqrt(c * Minv(L.angle, L.angle)); }

/// Smallest level c passing the check (geometric bisection); +inf when c_hi fails.
double smallest(const AugmentedLoop& L, const Shape& s, const std::vector<ChannelPrep>& prep, double c_hi, int cells) {
  if (!check_with(L, s.U, s.Uinv, prep, s.res, c_hi, cells).proved) return std::numeric_limits<double>::infinity();
  double lo = c_hi * 1e-14, hi = c_hi;
  for (int it = 0; it < 40 && hi / lo > 1.004; ++it) {
    const double mid = std::sqrt(lo * hi);
    if (check_with(L, s.U, s.Uinv, prep, s.res, mid, cells).proved) hi = mid; else lo = mid;
  }
  return hi;
}

/// The loop as the fine proof sees it: the ρ-dependent channels (the load) split into at least 4 pieces per step.
/// Each piece's mean is a generator, so the residual ball (the within-step variation the generators miss, a
/// triangle-inequality bound) shrinks about 4×; the shape search keeps the coarse channels (fewer vertices).
AugmentedLoop proof_loop(const AugmentedLoop& L) {
  AugmentedLoop Lp = L;
  for (auto& ch : Lp.channels)
    if (!ch.held && ch.r1 > 0.0) ch.pieces = std::max(ch.pieces, 4);
  return Lp;
}

}  // namespace

double augmented_law(const AugmentedLoop& L, const VectorXd& z, const VectorXd& n, double rho) {
  const VectorXd xm = L.C_m * z + L.D_m * n;
  const double s = L.S.dot(xm), k = L.K.dot(xm);
  switch (L.gain) {
    case AugmentedLoop::Gain::kBoundaryLayer: return -k - rho * std::clamp(rho * s / L.epsilon, -1.0, 1.0);
    case AugmentedLoop::Gain::kPointwise: {
      const double e = L.e_row.dot(z) + L.e_noise.dot(n);
      return -k - 0.5 * rho * rho / (L.C2 + L.c1q1 * e * e) * s;
    }
    case AugmentedLoop::Gain::kConstant: return -k - L.g_const * s;
  }
  return 0.0;
}

VectorXd augmented_step(const AugmentedLoop& L, const VectorXd& z, const VectorXd& n, double rho, const std::vector<double>& tau,
                        const std::vector<int>& s) {
  VectorXd out = L.A * z + L.N * n + L.G_v * augmented_law(L, z, n, rho);
  for (std::size_t k = 0; k < L.channels.size(); ++k) {
    const auto& ch = L.channels[k];
    const double r = rho_amp(ch, rho) * s[k];
    const MatrixXd GT = discretize_zoh(L.A_p, MatrixXd(ch.B), L.T).Gamma;
    if (ch.held || tau[k] <= 0.0) {
      out += ch.E * (GT.col(0) * r);
      continue;
    }
    // w = r on [0, T − τ), −r on [T − τ, T): d = r (Γ(T) − 2 ∫₀^τ e^{A_p u} B du).
    const MatrixXd Gt = discretize_zoh(L.A_p, MatrixXd(ch.B), std::min(tau[k], L.T)).Gamma;
    out += ch.E * (r * (GT.col(0) - 2.0 * Gt.col(0)));
  }
  return out;
}

double augmented_spectral_radius(const AugmentedLoop& L, double* g_at) {
  const double gmax = g_top(L);
  double worst = 0.0, at = 0.0;
  const int ng = L.gain == AugmentedLoop::Gain::kConstant ? 0 : 400;
  for (int i = 0; i <= ng; ++i) {
    const double g = L.gain == AugmentedLoop::Gain::kConstant ? L.g_const : gmax * i / ng;
    const double sr = spectral_radius(closed(L, g));
    if (sr > worst) {
      worst = sr;
      at = g;
    }
  }
  if (g_at) *g_at = at;
  return worst;
}

AugmentedCheck check_augmented(const AugmentedLoop& L, const MatrixXd& M, double c, int rho_cells, int quadrature) {
  const AugmentedLoop Lp = proof_loop(L);
  const auto prep = prepare(Lp, std::max(quadrature, 1));
  const Shape s = make_shape(M, prep);
  return check_with(Lp, s.U, s.Uinv, prep, s.res, c, std::max(rho_cells, 1));
}

namespace {

// The shape search of certify_augmented in normalised coordinates (D = diag(√(M0⁻¹)_ii), M = D⁻¹ Lf Lfᵀ D⁻¹):
// the candidate M = Lf Lfᵀ is scored by its worst contraction over the two gain vertices, perturbed by a seeded
// random search over its Cholesky factor, and (stage 2) by the angle projection of its smallest passing level.
class ShapeSearch {
 public:
  ShapeSearch(const AugmentedLoop& L, const std::vector<ChannelPrep>& prep_coarse, const MatrixXd& A_lo,
              const MatrixXd& A_hi, const MatrixXd& M0, double angle_limit, AugmentedCertificate& out)
      : L_(L), prep_(prep_coarse), n_(L.A.rows()), angle_limit_(angle_limit), out_(out) {
    const VectorXd dsc = M0.inverse().diagonal().cwiseSqrt();
    Dm_ = dsc.asDiagonal();
    Dinv_ = dsc.cwiseInverse().asDiagonal();
    Ah_lo_ = Dinv_ * A_lo * Dm_;
    Ah_hi_ = Dinv_ * A_hi * Dm_;
    Lf_ = Eigen::LLT<MatrixXd>(Dm_ * M0 * Dm_).matrixL();
  }

  // Stage 1: make M contract both gain vertices (max_g ‖U A(g) U⁻¹‖ < 1, the condition as c → ∞). Returns the
  // best max-norm reached.
  double contract() {
    double jc = contraction(Lf_);
    double step = 0.3;
    for (int it = 0; it < 3000 && jc > 0.995 && step > 1e-4; ++it) {
      const MatrixXd Lc = perturb(Lf_, step);
      const double j = contraction(Lc);
      ++out_.shapes_tried;
      if (j < jc) {
        jc = j;
        Lf_ = Lc;
        step = std::min(0.5, step * 1.5);
      } else {
        step *= 0.97;
      }
    }
    return jc;
  }

  // Stage 2: the smallest angle projection of a passing level, from the current factor and the warm start.
  // Returns the projection (∞ when no shape passes); level() and shape() give the best one.
  double minimise_angle(const Eigen::MatrixXd* warm) {
    best_ = eval(Lf_, c_best_, M_best_);
    if (warm && warm->rows() == n_ && warm->cols() == n_) {
      const Eigen::LLT<MatrixXd> lw(Dm_ * (*warm) * Dm_);
      if (lw.info() == Eigen::Success) (void)try_shape(MatrixXd(lw.matrixL()));
    }
    double step = 0.2;
    for (int it = 0; it < 250 && step > 2e-3; ++it) {
      if (try_shape(perturb(Lf_, step))) step = std::min(0.4, step * 1.3);
      else step *= 0.95;
    }
    return best_;
  }
  [[nodiscard]] double level() const { return c_best_; }
  [[nodiscard]] const MatrixXd& shape() const { return M_best_; }

  // The largest singular value of U A(g) U⁻¹ at both gain vertices, U = Lfᵀ.
  [[nodiscard]] double contraction(const MatrixXd& Lf) const {
    const MatrixXd Ut = Lf.transpose();
    const MatrixXd Ui = Ut.triangularView<Eigen::Upper>().solve(MatrixXd::Identity(n_, n_));
    return std::max(Eigen::JacobiSVD<MatrixXd>(Ut * Ah_lo_ * Ui).singularValues()(0),
                    Eigen::JacobiSVD<MatrixXd>(Ut * Ah_hi_ * Ui).singularValues()(0));
  }

 private:
  const AugmentedLoop& L_;
  const std::vector<ChannelPrep>& prep_;
  const Eigen::Index n_;
  const double angle_limit_;
  AugmentedCertificate& out_;
  MatrixXd Dm_, Dinv_, Ah_lo_, Ah_hi_, Lf_;
  std::mt19937_64 rng_{12345};
  std::normal_distribution<double> nd_{0.0, 1.0};
  double best_ = std::numeric_limits<double>::infinity(), c_best_ = 0.0;
  MatrixXd M_best_;

  MatrixXd perturb(const MatrixXd& Lb, double step) {
    MatrixXd Lc = Lb;
    for (Eigen::Index i = 0; i < n_; ++i)
      for (Eigen::Index j = 0; j <= i; ++j)
        Lc(i, j) += step * nd_(rng_) * (i == j ? std::abs(Lb(i, i)) : std::sqrt(std::abs(Lb(i, i) * Lb(j, j))));
    for (Eigen::Index i = 0; i < n_; ++i) Lc(i, i) = std::max(Lc(i, i), 1e-6 * std::abs(Lb(i, i)));
    return Lc;
  }

  double eval(const MatrixXd& Lc, double& c_out, MatrixXd& M_out) {
    constexpr int kCellsCoarse = 4;
    ++out_.shapes_tried;
    if (!(contraction(Lc) < 1.0)) return std::numeric_limits<double>::infinity();
    const MatrixXd M = Dinv_ * Lc * Lc.transpose() * Dinv_;
    const Shape s = make_shape(M, prep_);
    const MatrixXd Minv = s.M.inverse();
    const double c_hi = angle_limit_ * angle_limit_ / Minv(L_.angle, L_.angle);
    const double c = smallest(L_, s, prep_, c_hi, kCellsCoarse);
    if (!std::isfinite(c)) return std::numeric_limits<double>::infinity();
    c_out = c;
    M_out = s.M;
    return angle_of(L_, Minv, c);
  }

  // A shape replaces the best one when its smallest passing level projects to a smaller angle.
  bool try_shape(const MatrixXd& Lc) {
    double c = 0.0;
    MatrixXd M;
    const double v = eval(Lc, c, M);
    if (!(v < best_)) return false;
    best_ = v;
    c_best_ = c;
    M_best_ = M;
    Lf_ = Lc;
    return true;
  }
};

// The start of the shape search: M = X⁻¹, X the α-scaled response of the loop at g* = t g_max to the generators
// (noise columns, disturbance channels); the candidate that contracts the gain vertices best. Empty: none.
MatrixXd initial_shape(const AugmentedLoop& L, const std::vector<ChannelPrep>& prep, const MatrixXd& A_lo,
                       const MatrixXd& A_hi, AugmentedCertificate& out) {
  const auto nw = static_cast<Eigen::Index>(L.noise.size() + static_cast<Eigen::Index>(L.channels.size()));
  const Eigen::Index n = L.A.rows();
  MatrixXd M0;
  double j_best = std::numeric_limits<double>::infinity();
  for (double t : {0.0, 0.25, 0.5, 0.75, 1.0})
    for (double a : {-2.0, 0.0, 2.0}) {
      MatrixXd M;
      if (!shape_from(L, prep, t, a, VectorXd::Zero(nw), M)) continue;
      const Eigen::LLT<MatrixXd> llt(M);
      if (llt.info() != Eigen::Success) continue;
      const MatrixXd Lf = llt.matrixL();
      const MatrixXd Ut = Lf.transpose();
      const MatrixXd Ui = Ut.triangularView<Eigen::Upper>().solve(MatrixXd::Identity(n, n));
      const double j = std::max(Eigen::JacobiSVD<MatrixXd>(Ut * A_lo * Ui).singularValues()(0),
                                Eigen::JacobiSVD<MatrixXd>(Ut * A_hi * Ui).singularValues()(0));
      ++out.shapes_tried;
      if (j < j_best) {
        j_best = j;
        M0 = M;
      }
    }
  return M0;
}

// No common quadratic Lyapunov function was found: the discrete circle criterion for the rank-one gain family
// A(g) = A(0) − g G_v (S C_m), g ∈ [0, g_max] (the KYP condition for one) says whether none exists:
// Re(1 + g_max H(e^{jw})) > 0 for all w.
void circle_criterion(const AugmentedLoop& L, double gmax, AugmentedCertificate& out) {
  const Eigen::Index n = L.A.rows();
  const Eigen::MatrixXcd A0 = closed(L, 0.0).cast<std::complex<double>>();
  const Eigen::VectorXcd b = L.G_v.cast<std::complex<double>>();
  const Eigen::RowVectorXcd cr = (L.S * L.C_m).cast<std::complex<double>>();
  double worst_re = std::numeric_limits<double>::infinity(), w_at = 0.0;
  for (int i = 0; i <= 2000; ++i) {
    const double w = 3.14159265358979323846 * i / 2000.0;
    const Eigen::MatrixXcd Z = std::polar(1.0, w) * Eigen::MatrixXcd::Identity(n, n) - A0;
    const std::complex<double> H = (cr * Z.partialPivLu().solve(b))(0);
    if (H.real() < worst_re) {
      worst_re = H.real();
      w_at = w;
    }
  }
  out.circle_margin = 1.0 + gmax * worst_re;
  out.circle_gain_limit = worst_re < 0.0 ? -1.0 / worst_re : std::numeric_limits<double>::infinity();
  if (out.circle_margin <= 0.0)
    out.reason = "no invariant ellipsoid exists for rho_k free in [0, rho_max]: the robust gain g in [0, " +
                 num(gmax) + "] violates the discrete circle criterion, min Re(1 + g_max H(e^jw)) = " +
                 num(out.circle_margin) + " at w = " + num(w_at) +
                 " rad/sample (no common quadratic Lyapunov function); the gain swing would have to stay below " +
                 num(out.circle_gain_limit);
}

// The proof on the fine grid: grow c from the coarse level until proved, then bisect down (geometric).
// Returns false when it does not close.
bool prove_level(const AugmentedLoop& Lp, const std::vector<ChannelPrep>& prep, const Shape& s, double c0,
                 int rho_cells, double& c, AugmentedCheck& ck) {
  c = c0;
  double c_fail = 0.0;
  for (int it = 0; it < 40; ++it) {
    ck = check_with(Lp, s.U, s.Uinv, prep, s.res, c, rho_cells);
    if (ck.proved) break;
    c_fail = c;
    c *= 1.05;
  }
  if (!ck.proved) return false;
  double lo = c_fail > 0.0 ? c_fail : c * 0.5;
  for (int it = 0; it < 12; ++it) {
    const double mid = std::sqrt(lo * c);
    const AugmentedCheck k2 = check_with(Lp, s.U, s.Uinv, prep, s.res, mid, rho_cells);
    if (k2.proved) {
      c = mid;
      ck = k2;
    } else {
      lo = mid;
    }
    if (c / lo < 1.002) break;
  }
  return true;
}

// Largest |v| over E: linear in g for every (z, n), so at the gain interval's ends; the boundary layer's
// robust part is also ≤ ρ_max.
double command_peak(const AugmentedLoop& L, const Shape& s, double c, double gmax) {
  const double sc = std::sqrt(c);
  auto lin = [&](double g) {
    const Eigen::RowVectorXd kz = ((L.K + g * L.S) * L.C_m) * s.Uinv, kn = (L.K + g * L.S) * L.D_m;
    double v = sc * kz.norm();
    for (Eigen::Index i = 0; i < kn.size(); ++i) v += std::abs(kn(i)) * L.noise(i);
    return v;
  };
  double vp = std::max(lin(0.0), lin(gmax));
  if (L.gain == AugmentedLoop::Gain::kConstant) vp = lin(L.g_const);
  if (L.gain == AugmentedLoop::Gain::kBoundaryLayer) vp = std::min(vp, lin(0.0) + L.rho_max);
  return vp;
}

// The proved set's extents, its projection on (angle, velocity) and the command peak.
void fill_extents(const AugmentedLoop& L, const Shape& s, double c, double gmax, AugmentedCertificate& out) {
  out.M = s.M;
  out.c = c;
  const MatrixXd Minv = s.M.inverse();
  for (Eigen::Index i = 0; i < Minv.rows(); ++i) out.extent.push_back(std::sqrt(c * Minv(i, i)));
  out.bound_motor_rad = out.extent[static_cast<std::size_t>(L.angle)];
  out.bound_velocity_radps = out.extent[static_cast<std::size_t>(L.velocity)];
  Eigen::Matrix2d P2;
  P2 << Minv(L.angle, L.angle), Minv(L.angle, L.velocity), Minv(L.velocity, L.angle), Minv(L.velocity, L.velocity);
  out.M2 = P2.inverse();
  out.M2 = 0.5 * (out.M2 + out.M2.transpose().eval());
  out.v_peak = command_peak(L, s, c, gmax);
}

}  // namespace

AugmentedCertificate certify_augmented(const AugmentedLoop& L, double angle_limit, const Eigen::MatrixXd* warm) {
  AugmentedCertificate out;
  out.state_names = L.state_names;
  // 1. Stability of the loop at every gain the law can take (g ∈ [0, g_max]).
  const double gmax = g_top(L);
  double g_at = 0.0;
  const double worst = augmented_spectral_radius(L, &g_at);
  out.spectral_radius = worst;
  if (!(worst < 1.0)) {
    out.reason = "the sampled loop is unstable at robust gain g = " + num(g_at) + " (of at most " + num(gmax) +
                 " at rho_max = " + num(L.rho_max) + " V): spectral radius " + num(worst) + " >= 1 at T = " +
                 num(L.T) + " s";
    return out;
  }
  // 2. Shape search: a contracting shape (stage 1), then the smallest angle projection (stage 2). The
  // quadrature of the residual: its closure is O(h ‖A_p‖), so the fast electrical pole of the 3-state plant
  // needs finer steps.
  const double stiff = Eigen::JacobiSVD<MatrixXd>(L.A_p).singularValues()(0) * L.T;
  const int q_coarse = static_cast<int>(std::clamp(std::ceil(stiff / 0.1), 64.0, 8192.0));
  const auto prep_coarse = prepare(L, q_coarse);
  const MatrixXd A_lo = closed(L, L.gain == AugmentedLoop::Gain::kConstant ? L.g_const : 0.0), A_hi = closed(L, gmax);
  const MatrixXd M0 = initial_shape(L, prep_coarse, A_lo, A_hi, out);
  if (M0.size() == 0) {
    out.reason = "no candidate ellipsoid shape (the loop's response to its disturbances is degenerate)";
    return out;
  }
  ShapeSearch search(L, prep_coarse, A_lo, A_hi, M0, angle_limit, out);
  const double jc = search.contract();
  if (!(jc < 1.0)) {
    out.reason = "no common quadratic Lyapunov function found for the loop's gain range [0, " + num(gmax) +
                 "] (best max-norm " + num(jc) + " >= 1): no invariant ellipsoid";
    if (L.gain != AugmentedLoop::Gain::kConstant && gmax > 0.0) circle_criterion(L, gmax, out);
    return out;
  }
  if (!std::isfinite(search.minimise_angle(warm))) {
    out.reason = "no invariant ellipsoid with an angle projection inside the mechanical range was found (" +
                 std::to_string(out.shapes_tried) + " shapes)";
    return out;
  }
  out.c_grid = search.level();
  // 3. The proof: fine ρ cells and quadrature.
  out.rho_cells = 64;
  out.quadrature = std::min(16384, 8 * q_coarse);
  if (q_coarse > 64) out.quadrature = std::min(16384, 2 * q_coarse);
  const AugmentedLoop Lp = proof_loop(L);
  const auto prep = prepare(Lp, out.quadrature);
  const Shape s = make_shape(search.shape(), prep);
  double c = 0.0;
  AugmentedCheck ck;
  if (!prove_level(Lp, prep, s, out.c_grid, out.rho_cells, c, ck)) {
    out.reason = "the invariance check does not close on the fine grid (ratio " + num(ck.ratio) + " > 1)";
    return out;
  }
  out.check = ck;
  fill_extents(L, s, c, gmax, out);
  if (out.bound_motor_rad > angle_limit) {
    out.reason = "the smallest proved invariant ellipsoid projects to " + num(out.bound_motor_rad) +
                 " rad of motor angle, beyond the mechanical range " + num(angle_limit) + " rad";
    return out;
  }
  const auto nw = static_cast<std::size_t>(L.noise.size()) + L.channels.size();
  out.exists = true;
  out.reason = "proved (norm/LDI bound) on " + std::to_string(out.rho_cells) + " rho cells x 2 gain vertices x " +
               std::to_string(1u << (std::max<std::size_t>(1, nw) - 1)) +
               " disturbance/noise vertices, exact worst state per vertex (trust-region dual), within-step residual " +
               num(ck.residual) + " (" + std::to_string(out.quadrature) +
               "-point quadrature with closure): max sqrt(V+/c) <= " + num(ck.ratio) + " <= 1";
  return out;
}

}  // namespace finhil::controller
