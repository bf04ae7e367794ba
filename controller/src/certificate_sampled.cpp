// Sampled-data invariant ellipse of the robust full-state loop (docs/certificate.md has the derivation).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>
#include <sstream>

#include "finhil/controller/certificate.hpp"

namespace finhil::controller {

Eigen::Matrix2d zoh_phi(double a1, double tau) noexcept {
  const double e = std::exp(a1 * tau);
  Eigen::Matrix2d P;
  P << 1.0, std::expm1(a1 * tau) / a1, 0.0, e;
  return P;
}

Eigen::Vector2d zoh_gamma(double a1, double b1, double tau) noexcept {
  const double em1 = std::expm1(a1 * tau);
  return {b1 * (em1 - a1 * tau) / (a1 * a1), b1 * em1 / a1};
}

double sampled_law(const SampledLoop& L, const Eigen::Vector2d& x_meas, double rho) noexcept {
  const double s = L.S.dot(x_meas);
  return -L.K.dot(x_meas) - rho * std::clamp(rho * s / L.epsilon, -1.0, 1.0);
}

Eigen::Vector2d sampled_step(const SampledLoop& L, const Eigen::Vector2d& x, const Eigen::Vector2d& n, double rho,
                             double tau, int s_w) noexcept {
  const Eigen::Vector2d GT = zoh_gamma(L.a1, L.b1, L.T);
  const double v = sampled_law(L, x + n, rho);
  const double r = rho + L.delta;
  return zoh_phi(L.a1, L.T) * x + GT * v + (static_cast<double>(s_w) * r) * (GT - 2.0 * zoh_gamma(L.a1, L.b1, tau));
}

double sampled_noise_effect(const SampledLoop& L, double rho) noexcept {
  // |K n| + ρ |sat(ρ s(x+n)/ε) − sat(ρ s(x)/ε)| ≤ |K n| + min(ρ² |S n|/ε, 2ρ).
  const double Kn = std::abs(L.K(0)) * L.noise(0) + std::abs(L.K(1)) * L.noise(1);
  const double Sn = std::abs(L.S(0)) * L.noise(0) + std::abs(L.S(1)) * L.noise(1);
  return Kn + std::min(rho * rho * Sn / L.epsilon, 2.0 * rho);
}

namespace {

double spectral_norm(const Eigen::Matrix2d& A) { return Eigen::JacobiSVD<Eigen::Matrix2d>(A).singularValues()(0); }

double spectral_radius(const Eigen::Matrix2d& A) { return Eigen::EigenSolver<Eigen::Matrix2d>(A).eigenvalues().cwiseAbs().maxCoeff(); }

double noise_effect(const SampledLoop& L, double rho) { return sampled_noise_effect(L, rho); }

/// The map without the law: Φ and the command's input vector (2-state ZOH, or the 3-state plant's projection).
Eigen::Matrix2d loop_phi(const SampledLoop& L) { return L.lag.on ? L.lag.Phi : zoh_phi(L.a1, L.T); }
Eigen::Vector2d loop_gamma(const SampledLoop& L) { return L.lag.on ? L.lag.Gamma : zoh_gamma(L.a1, L.b1, L.T); }

Eigen::Matrix2d piece(const SampledLoop& L, double gain) { return loop_phi(L) - loop_gamma(L) * (L.K + gain * L.S); }

/// Shape of M from two parameters: rotation θ and log aspect ℓ in coordinates [x1, x2/ω].
Eigen::Matrix2d shape(double theta, double ell, double omega) {
  Eigen::Matrix2d R;
  R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  const Eigen::Matrix2d D = Eigen::Vector2d(1.0, std::exp(ell)).asDiagonal();
  const Eigen::Matrix2d Ds = Eigen::Vector2d(1.0, 1.0 / omega).asDiagonal();
  return Ds * R.transpose() * D * R * Ds;
}

double angle_bound(const Eigen::Matrix2d& M, double c) { return std::sqrt(c * M.inverse()(0, 0)); }

/// Smallest c passing the grid check (no closure) by geometric bisection; +inf if c_hi fails.
double smallest_level(const SampledLoop& L, const Eigen::Matrix2d& M, double c_hi, const CertificateGrid& g) {
  if (!(detail::check_invariance_until(L, M, c_hi, g, detail::StopAt::kGridFails).ratio <= 1.0)) return std::numeric_limits<double>::infinity();
  double lo = c_hi * 1e-12, hi = c_hi;
  for (int it = 0; it < 34; ++it) {
    const double mid = std::sqrt(lo * hi);
    if (detail::check_invariance_until(L, M, mid, g, detail::StopAt::kGridFails).ratio <= 1.0) hi = mid; else lo = mid;
    if (hi / lo < 1.002) break;
  }
  return hi;
}

}  // namespace

InvarianceCheck check_invariance(const SampledLoop& L, const Eigen::Matrix2d& M, double c, const CertificateGrid& grid) {
  return detail::check_invariance_until(L, M, c, grid, detail::StopAt::kNever);
}

namespace detail {

InvarianceCheck check_invariance_until(const SampledLoop& L, const Eigen::Matrix2d& M, double c,
                                       const CertificateGrid& grid, StopAt stop) {
  InvarianceCheck out;
  const Eigen::Matrix2d Lc = Eigen::LLT<Eigen::Matrix2d>(M.inverse()).matrixL();  // M⁻¹ = Lc Lcᵀ
  const Eigen::Matrix2d Li = Lc.inverse();
  const double sc = std::sqrt(c);
  const Eigen::Matrix2d Phi = loop_phi(L);
  const Eigen::Vector2d GT = zoh_gamma(L.a1, L.b1, L.T);  // the disturbance's kernel (2-state, one switch)
  const Eigen::Vector2d GV = loop_gamma(L);               // the command's input vector
  const int nt = std::max(grid.tau, 2), nr = std::max(grid.rho, 2), nb = std::max(grid.boundary, 8);
  // Disturbance extreme curve (per unit r) and Γ in normalised coordinates ξ = Lc⁻¹ x / √c.
  std::vector<Eigen::Vector2d> dcur(static_cast<std::size_t>(nt));
  double dmax = 0.0;
  for (int j = 0; j < nt; ++j) {
    const double tau = L.T * j / (nt - 1);
    dcur[static_cast<std::size_t>(j)] = Li * (GT - 2.0 * zoh_gamma(L.a1, L.b1, tau)) / sc;
    dmax = std::max(dmax, dcur[static_cast<std::size_t>(j)].norm());
  }
  const Eigen::Vector2d gn = Li * GV / sc;
  // The lag (3-state plant): the current error at the sample is a held generator ±memory; the kernels'
  // difference a componentwise box whose norm is added to every value (triangle inequality).
  const Eigen::Vector2d mg = Li * L.lag.memory / sc;
  const int n_mem = L.lag.on && mg.norm() > 0.0 ? 2 : 1;
  const double gmax = L.rho_max * L.rho_max / L.epsilon;
  const Eigen::Matrix2d Aout = piece(L, 0.0), Ain = piece(L, gmax);
  const int nc = std::max(nb / 2, 8);  // points per boundary-layer chord
  auto box_max = [&](double x_lo, double x_hi, double y_lo, double y_hi) {
    double m = 0.0;
    for (double a : {x_lo, x_hi})
      for (double b : {y_lo, y_hi}) m = std::max(m, (Li * Eigen::Vector2d(a, b)).norm());
    return m;
  };
  const double resid = L.lag.on ? box_max(-L.lag.residual(0), L.lag.residual(0), -L.lag.residual(1),
                                          L.lag.residual(1)) / sc
                                : 0.0;
  // Closure of the gaps (docs/certificate.md §Rigour).
  // x along the arcs and chords: the map is piecewise affine and continuous, Lipschitz (in ξ) with the larger
  // piece norm; arc steps are ≤ 2π/nb, chord steps ≤ 2/(nc − 1): Lipschitz constant × half the step.
  const double lam_phi = std::max(spectral_norm(Li * Aout * Lc), spectral_norm(Li * Ain * Lc));
  const double h_phi = std::max(2.0 * std::numbers::pi / nb, 2.0 / (nc - 1));
  const double closure_x = 0.5 * lam_phi * h_phi;
  // τ (second order): f(τ) = |y ± r d(τ)|² is smooth, so on a cell of width h its maximum exceeds the larger
  // end value by at most max|f''| h²/8, with |f''| ≤ 2 r² max|d'|² + 2 |y ± r d| r max|d''|.
  // d'(τ) = −2 Lc⁻¹ e^{Aτ}B / √c, e^{Aτ}B = b1 [(e^{a1τ} − 1)/a1, e^{a1τ}] in the box [0, G2(T)] × [b1 e^{a1T}, b1];
  // d''(τ) = −2 Lc⁻¹ A e^{Aτ}B / √c, A e^{Aτ}B = b1 e^{a1τ} [1, a1] in [b1 e^{a1T}, b1] × [a1 b1, a1 b1 e^{a1T}]
  // (|Lc⁻¹ v| is convex in v: its maximum over a box is at a corner).
  const double eaT = std::exp(L.a1 * L.T);
  const double D1 = 2.0 * box_max(0.0, GT(1), L.b1 * eaT, L.b1) / sc;
  const double D2 = 2.0 * box_max(L.b1 * eaT, L.b1, std::min(L.a1 * L.b1, L.a1 * L.b1 * eaT),
                                  std::max(L.a1 * L.b1, L.a1 * L.b1 * eaT)) / sc;
  const double h_tau = L.T / (nt - 1);
  // ρ: f(ρ) = max over E of the image norm is Lipschitz in ρ with |∂ψ/∂ρ| ≤ 2, |∂ν/∂ρ| ≤ max(2 ρ_max |S n|/ε, 2),
  // ∂r/∂ρ = 1 times |G(T) − 2G(τ)| (in the box ±G(T)); between two evaluated ρ it is at most the tent
  // (F_a + F_b)/2 + λ_ρ (ρ_b − ρ_a)/2. Cells whose tent exceeds 1 are split (adaptive refinement).
  const double Snz = std::abs(L.S(0)) * L.noise(0) + std::abs(L.S(1)) * L.noise(1);
  const double lip_nu = std::max(2.0 * L.rho_max * Snz / L.epsilon, 2.0);
  const double dbound = std::max(dmax, box_max(-GT(0), GT(0), -GT(1), GT(1)) / sc);
  const double lam_rho = 2.0 * gn.norm() + lip_nu * gn.norm() + dbound;
  const bool proof = stop != StopAt::kGridFails;
  double worst = -1.0;     // grid maximum of |image|² (the witness)
  double tau_part = 0.0;   // largest second-order τ term, in ratio units
  bool stopped = false;
  // Points of E to check for one ρ: the boundary arcs and, where the boundary layer's edges S x = ±ε/ρ cut E,
  // the chords along them. On each piece (inner slab, two outer half-planes) the map is affine, so the image
  // of E ∩ piece is the convex hull of the image of that piece's boundary: checking these points covers E.
  const Eigen::RowVector2d Sn = L.S * Lc * sc;  // s = Sn ξ for x = √c Lc ξ
  const double sn_norm = Sn.norm();
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(static_cast<std::size_t>(nb + 2 * nc));
  // F(ρ): an upper bound of max over E of the image norm at this ρ (grid max, τ term, x closure); for the grid
  // check (kGridFails) the plain grid maximum. Updates the witness.
  auto eval = [&](double rho) {
    const double r = rho + L.delta, nu = noise_effect(L, rho);
    pts.clear();
    for (int b = 0; b < nb; ++b) {
      const double ph = 2.0 * std::numbers::pi * b / nb;
      pts.push_back(Eigen::Vector2d(std::cos(ph), std::sin(ph)));
    }
    if (rho > 0.0 && sn_norm > 0.0) {
      const double edge = L.epsilon / rho;  // |s| = ε/ρ
      if (edge < sn_norm) {
        const Eigen::Vector2d nrm = Sn.transpose() / sn_norm, tan(-nrm(1), nrm(0));
        const double off = edge / sn_norm, half = std::sqrt(1.0 - off * off);
        for (int sgn = -1; sgn <= 1; sgn += 2)
          for (int k = 0; k < nc; ++k)
            pts.push_back(sgn * off * nrm + (-half + 2.0 * half * k / (nc - 1)) * tan);
      }
    }
    const double rd = r * dmax;
    const double t2 = proof ? 2.0 * r * r * D1 * D1 * h_tau * h_tau / 8.0 : 0.0;
    const double t1 = proof ? 2.0 * r * D2 * h_tau * h_tau / 8.0 : 0.0;  // × |y ± r d|
    double here = -1.0, here_grid = -1.0;  // this ρ: max of (cell bound)², max of grid q
    for (const Eigen::Vector2d& xi : pts) {
      const Eigen::Vector2d x = sc * (Lc * xi);
      const Eigen::Vector2d y = Li * (Phi * x + GV * sampled_law(L, x, rho)) / sc;
      for (int corner = 0; corner < 2 * n_mem; ++corner) {
        const int s1 = corner % 2 == 0 ? -1 : 1, s2 = corner / 2 == 0 ? 1 : -1;
        const Eigen::Vector2d ya = y + (s1 * nu) * gn + (n_mem == 2 ? static_cast<double>(s2) : 0.0) * mg;
        // Nothing at this point can beat what is known when |ya| + r max|d| (plus its τ term) does not
        // (exact pruning: the maxima and the witness are unchanged).
        const double ub = ya.norm() + rd;
        const double ub_q = ub * ub, ub_b = ub_q + t2 + t1 * ub;
        if (ub_q <= worst && ub_b <= here) continue;
        double qpt = -1.0;
        for (int j = 0; j < nt; ++j) {
          const Eigen::Vector2d dj = r * dcur[static_cast<std::size_t>(j)];
          const double qp = (ya + dj).squaredNorm(), qm = (ya - dj).squaredNorm();
          const double q = std::max(qp, qm);
          qpt = std::max(qpt, q);
          if (q > worst) {
            worst = q;
            out.x = x;
            out.rho = rho;
            out.tau = L.T * j / (nt - 1);
            out.sign_noise = s1;
            out.sign_w = qp >= qm ? 1 : -1;
          }
        }
        here_grid = std::max(here_grid, qpt);
        here = std::max(here, qpt + t2 + t1 * ub);
        const double now = resid + (proof ? std::sqrt(std::max(here, 0.0)) + closure_x : std::sqrt(std::max(worst, 0.0)));
        if (stop != StopAt::kNever && now > 1.0) {
          stopped = true;
          break;
        }
      }
      if (stopped) break;
    }
    if (!proof) return std::sqrt(std::max(here_grid, 0.0)) + resid;
    const double F = std::sqrt(std::max(here, 0.0));
    tau_part = std::max(tau_part, F - std::sqrt(std::max(here_grid, 0.0)));
    return F + closure_x + resid;
  };
  std::vector<double> F(static_cast<std::size_t>(nr));
  for (int i = 0; i < nr && !stopped; ++i) F[static_cast<std::size_t>(i)] = eval(L.rho_max * i / (nr - 1));
  double bound = 0.0;  // the largest tent over the (refined) ρ cells: the proof's left-hand side
  if (proof && !stopped) {
    struct Cell { double a, fa, b, fb; int depth; };
    std::vector<Cell> todo;
    for (int i = 0; i + 1 < nr; ++i)
      todo.push_back({L.rho_max * i / (nr - 1), F[static_cast<std::size_t>(i)], L.rho_max * (i + 1) / (nr - 1),
                      F[static_cast<std::size_t>(i + 1)], 0});
    while (!todo.empty() && !stopped) {
      const Cell k = todo.back();
      todo.pop_back();
      const double tent = 0.5 * (k.fa + k.fb) + 0.5 * lam_rho * (k.b - k.a);
      if (tent <= 1.0 || k.depth >= 6) {
        bound = std::max(bound, tent);
        if (tent > 1.0 && stop != StopAt::kNever) stopped = true;
        continue;
      }
      const double m = 0.5 * (k.a + k.b), fm = eval(m);
      todo.push_back({k.a, k.fa, m, fm, k.depth + 1});
      todo.push_back({m, fm, k.b, k.fb, k.depth + 1});
    }
  }
  out.ratio = std::sqrt(std::max(worst, 0.0)) + resid;  // the grid maximum of the bound (residual included)
  out.closure_terms = Eigen::Vector3d(closure_x, tau_part, std::max(bound - out.ratio - closure_x - tau_part, 0.0));
  out.closure = std::max(bound - out.ratio, 0.0);
  out.complete = !stopped;
  out.proved = proof && !stopped && bound <= 1.0;
  return out;
}

}  // namespace detail

namespace detail {

double max_affine_of_law(const SampledLoop& L, const Eigen::Matrix2d& M, double c, const Eigen::RowVector2d& h,
                         double gamma) noexcept {
  // h x + γ v(x + n) = (h − γK) x − γ (K n + ρ sat(…)) with |ρ sat| ≤ ρ ≤ ρ_max, the noise's part ν(ρ_max).
  const Eigen::RowVector2d r = h - gamma * L.K;
  return std::sqrt(std::max(c * (r * M.inverse() * r.transpose())(0), 0.0)) +
         std::abs(gamma) * (L.rho_max + std::abs(L.K(0)) * L.noise(0) + std::abs(L.K(1)) * L.noise(1));
}

EllipseCertificate certify_full_state_uncached(const SampledLoop& L, double angle_limit_motor_rad) {
  EllipseCertificate out;
  auto num = [](double v) {
    std::ostringstream os;
    os.precision(6);
    os << v;
    return os.str();
  };
  // 1. The sampled loop must be stable at every ρ: spectral radius of the linear-region map over [0, ρ_max].
  double worst_rad = 0.0, rho_at = 0.0;
  for (int i = 0; i <= 400; ++i) {
    const double rho = L.rho_max * i / 400.0;
    const double sr = spectral_radius(piece(L, rho * rho / L.epsilon));
    if (sr > worst_rad) {
      worst_rad = sr;
      rho_at = rho;
    }
  }
  out.spectral_radius = worst_rad;
  if (!(worst_rad < 1.0)) {
    out.reason = "the sampled loop is unstable at rho = " + num(rho_at) + " V: spectral radius " + num(worst_rad) +
                 " >= 1 (boundary-layer gain rho^2/epsilon = " + num(rho_at * rho_at / L.epsilon) + " at T = " +
                 num(L.T) + " s)";
    return out;
  }
  // 2. Shape search on coarse grids (no closure): minimise the angle projection of the smallest invariant level.
  const double omega = std::sqrt(std::max(std::abs(L.K(0)) * L.b1, 1.0));
  const CertificateGrid coarse{64, 5, 9};
  auto level_for = [&](double th, double ell, double& bound) {
    const Eigen::Matrix2d M = shape(th, ell, omega);
    const double c_hi = angle_limit_motor_rad * angle_limit_motor_rad / M.inverse()(0, 0);
    const double c = smallest_level(L, M, c_hi, coarse);
    ++out.shapes_tried;
    bound = std::isfinite(c) ? angle_bound(M, c) : std::numeric_limits<double>::infinity();
    return c;
  };
  double best = std::numeric_limits<double>::infinity(), bth = 0.0, bell = 0.0;
  for (int a = 0; a < 13; ++a)
    for (int b = 0; b < 9; ++b) {
      const double th = -1.5 + 0.25 * a, ell = -4.0 + 1.0 * b;
      double bound = 0.0;
      level_for(th, ell, bound);
      if (bound < best) {
        best = bound;
        bth = th;
        bell = ell;
      }
    }
  if (!std::isfinite(best)) {
    out.reason = "no invariant ellipse with a fin-angle projection inside the mechanical range was found (" +
                 std::to_string(out.shapes_tried) + " shapes)";
    return out;
  }
  double step_th = 0.125, step_ell = 0.5;
  for (int it = 0; it < 40 && (step_th > 1e-3 || step_ell > 4e-3); ++it) {
    bool improved = false;
    for (auto [dth, dell] : {std::pair{1.0, 0.0}, {-1.0, 0.0}, {0.0, 1.0}, {0.0, -1.0}}) {
      double bound = 0.0;
      level_for(bth + dth * step_th, bell + dell * step_ell, bound);
      if (bound < best) {
        best = bound;
        bth += dth * step_th;
        bell += dell * step_ell;
        improved = true;
      }
    }
    if (!improved) {
      step_th *= 0.5;
      step_ell *= 0.5;
    }
  }
  // 3. Proof on the fine grid with the closure terms; grow c until it holds.
  const Eigen::Matrix2d M = shape(bth, bell, omega);
  double c = best * best / M.inverse()(0, 0);
  out.grid = CertificateGrid{2048, 65, 33};
  // The coarse level fails on the fine grid with its closure; grow by 10 % until proved, then bisect to 0.3 %.
  double c_fail = 0.0;
  for (int it = 0; it < 24; ++it) {
    out.check = detail::check_invariance_until(L, M, c, out.grid, detail::StopAt::kProofFails);
    if (out.check.proved) break;
    c_fail = c;
    c *= 1.1;
  }
  if (out.check.proved && c_fail > 0.0) {
    for (int it = 0; it < 5; ++it) {
      const double mid = std::sqrt(c_fail * c);
      const InvarianceCheck ck = detail::check_invariance_until(L, M, mid, out.grid, detail::StopAt::kProofFails);
      if (ck.proved) {
        c = mid;
        out.check = ck;
      } else {
        c_fail = mid;
      }
    }
  }
  out.c_grid = best * best / M.inverse()(0, 0);
  if (!out.check.proved) {
    out.reason = "the invariance check does not close on the fine grid (ratio " + num(out.check.ratio) +
                 " + closure " + num(out.check.closure) + " > 1)";
    return out;
  }
  out.M = M;
  out.c = c;
  out.bound_motor_rad = angle_bound(M, c);
  out.bound_velocity_radps = std::sqrt(c * M.inverse()(1, 1));
  if (out.bound_motor_rad > angle_limit_motor_rad) {
    out.reason = "the smallest proved invariant ellipse projects to " + num(out.bound_motor_rad) +
                 " rad of motor angle, beyond the mechanical range " + num(angle_limit_motor_rad) + " rad";
    return out;
  }
  // 4. Intersample peak: x̃1(t_k + τ) from every point of E (polar grid), every ρ, worst noise and disturbance
  // (2-state plant; with the lag it is not computed: intersample_motor_rad = 0).
  if (!L.lag.on) {
    const Eigen::Matrix2d Lc = Eigen::LLT<Eigen::Matrix2d>(M.inverse()).matrixL();
    const double sc = std::sqrt(c);
    double peak = 0.0;
    const int ntau = 33, nang = 256, nrad = 8, nrho = 17;
    for (int j = 0; j < ntau; ++j) {
      const double tau = L.T * j / (ntau - 1);
      const Eigen::Matrix2d Pt = zoh_phi(L.a1, tau);
      const Eigen::Vector2d Gt = zoh_gamma(L.a1, L.b1, tau);
      for (int i = 0; i < nrho; ++i) {
        const double rho = L.rho_max * i / (nrho - 1);
        const double extra = Gt(0) * (noise_effect(L, rho) + rho + L.delta);  // G1(τ) ≥ 0
        for (int k = 1; k <= nrad; ++k)
          for (int b = 0; b < nang; ++b) {
            const double ph = 2.0 * std::numbers::pi * b / nang;
            const Eigen::Vector2d x = (sc * k / nrad) * (Lc * Eigen::Vector2d(std::cos(ph), std::sin(ph)));
            const double x1 = (Pt * x)(0) + Gt(0) * sampled_law(L, x, rho);
            peak = std::max(peak, std::abs(x1) + extra);
          }
      }
    }
    // Closure: in x (polar grid steps per component) and τ (|d x̃1/dτ| = |x̃2| ≤ v_max over the step).
    const double gmax = L.rho_max * L.rho_max / L.epsilon;
    const Eigen::Vector2d GTT = zoh_gamma(L.a1, L.b1, L.T);
    const Eigen::RowVector2d lip =
        Eigen::RowVector2d(1.0, L.T) + GTT(0) * (L.K.cwiseAbs() + gmax * L.S.cwiseAbs());
    const double step = sc * (1.0 / nrad + std::numbers::pi / nang);
    const double hx = lip(0) * step * Lc.row(0).norm() + lip(1) * step * Lc.row(1).norm();
    const double vmax = out.bound_velocity_radps + L.T * (std::abs(L.a1) * out.bound_velocity_radps +
                                                          L.b1 * (std::abs(L.K(0)) * out.bound_motor_rad +
                                                                  std::abs(L.K(1)) * out.bound_velocity_radps +
                                                                  2.0 * (L.rho_max + L.delta) + noise_effect(L, L.rho_max)));
    out.intersample_motor_rad = std::max(peak + 0.5 * hx + 0.5 * vmax * L.T / (ntau - 1), out.bound_motor_rad);
  }
  out.exists = true;
  out.reason = "proved on " + std::to_string(out.grid.boundary) + " boundary points x " + std::to_string(out.grid.rho) +
               " rho values x " + std::to_string(out.grid.tau) + " switch times x 4 sign corners: max sqrt(V+/c) = " +
               num(out.check.ratio) + " + closure " + num(out.check.closure) + " <= 1";
  return out;
}

}  // namespace detail

std::uint64_t certificate_key(const SampledLoop& L, double angle_limit_motor_rad) noexcept {
  // FNV-1a over the exact bits of every input, and the construction's version (a new version never reuses an
  // old result).
  std::uint64_t h = 14695981039346656037ull;
  auto mix = [&h](double v) {
    std::uint64_t b = 0;
    std::memcpy(&b, &v, sizeof b);
    for (int i = 0; i < 8; ++i) {
      h ^= (b >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
  };
  mix(static_cast<double>(kCertificateVersion));
  for (double v : {L.a1, L.b1, L.T, L.K(0), L.K(1), L.S(0), L.S(1), L.epsilon, L.rho_max, L.delta, L.noise(0),
                   L.noise(1), angle_limit_motor_rad})
    mix(v);
  // The lag's terms only when it is on (the 2-state keys are those of the construction without it).
  if (L.lag.on)
    for (const Eigen::Matrix2d& m : {L.lag.Phi, Eigen::Matrix2d(L.lag.Gamma.asDiagonal()), Eigen::Matrix2d(L.lag.memory.asDiagonal()),
                                     Eigen::Matrix2d(L.lag.residual.asDiagonal())})
      for (int i = 0; i < 4; ++i) mix(m(i));
  return h;
}

EllipseCertificate certify_full_state(const SampledLoop& L, double angle_limit_motor_rad) {
  // Design-time memo by design hash (setup path, not real time): the same loop is proved once per process
  // (a suite designs the same controller for every run; the fixed-point iteration revisits loops).
  static std::mutex mu;
  static std::map<std::uint64_t, EllipseCertificate> memo;
  const std::uint64_t key = certificate_key(L, angle_limit_motor_rad);
  {
    const std::lock_guard<std::mutex> lock(mu);
    if (const auto it = memo.find(key); it != memo.end()) {
      EllipseCertificate hit = it->second;
      hit.cache_hit = true;
      return hit;
    }
  }
  EllipseCertificate out = detail::certify_full_state_uncached(L, angle_limit_motor_rad);
  out.key = key;
  const std::lock_guard<std::mutex> lock(mu);
  if (memo.size() >= 256) memo.erase(memo.begin());
  memo.emplace(key, out);
  return out;
}

}  // namespace finhil::controller
