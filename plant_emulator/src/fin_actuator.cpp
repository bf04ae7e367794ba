// finhil::plant — the fin actuator model: RK4 over θ_m, ω_m, i_a (+ amplifier lag, + fin-side state with
// backlash), the load of eqs. (13)–(15), friction and end stops. See docs/plant.md for the equations.
#include <algorithm>
#include <cmath>

#include "finhil/plant/fin_actuator.hpp"

namespace finhil::plant {

namespace {

// Integrated variables. Algebraic ones (i_a when L = 0, u_amp without lag, θ_L/ω_L without backlash) keep a
// zero derivative and are recomputed from the others.
enum Idx : int {
  kThM = 0, kWM, kIA, kUA, kThL, kWL,          // physical state
  kEEl, kECu, kEFr, kELoad, kEStop, kEGear,    // energy quadratures
  kN
};
using Vec = std::array<double, kN>;

// Contact law of a penalty spring-damper with dead zone: penetration pen (signed), rate v. The damping may
// not pull the bodies together: the force keeps the sign of the penetration (clamped at 0).
struct Contact {
  double force = 0.0;    // signed
  double spring = 0.0;   // k·pen (stored part)
};
inline Contact contact(double pen, double v, double k, double c) noexcept {
  Contact r;
  if (pen > 0.0) {
    r.spring = k * pen;
    r.force = std::max(0.0, r.spring + c * v);
  } else if (pen < 0.0) {
    r.spring = k * pen;
    r.force = std::min(0.0, r.spring + c * v);
  }
  return r;
}

inline double dead_zone(double x, double half) noexcept {
  if (x > half) return x - half;
  if (x < -half) return x + half;
  return 0.0;
}

// e^{M h} of a small dense matrix (n ≤ 10) by scaling and squaring of a 24-term Taylor series, in long
// double (setup only). ‖M h‖ is scaled to ≤ 1/2, where 24 terms leave a truncation below 1e-30.
void expm_small(int n, const long double (*Min)[10], long double h, long double (*E)[10]) {
  long double X[10][10]{}, T[10][10]{}, S[10][10]{}, Y[10][10]{};
  long double norm = 0.0L;
  for (int r = 0; r < n; ++r) {
    long double row = 0.0L;
    for (int c = 0; c < n; ++c) row += std::fabs(Min[r][c] * h);
    norm = std::max(norm, row);
  }
  int sq = 0;
  long double scale = h;
  while (norm > 0.5L) {
    norm *= 0.5L;
    scale *= 0.5L;
    ++sq;
  }
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) X[r][c] = Min[r][c] * scale;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) S[r][c] = T[r][c] = (r == c) ? 1.0L : 0.0L;
  for (int k = 1; k <= 24; ++k) {
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        long double acc = 0.0L;
        for (int j = 0; j < n; ++j) acc += T[r][j] * X[j][c];
        Y[r][c] = acc / static_cast<long double>(k);
      }
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        T[r][c] = Y[r][c];
        S[r][c] += Y[r][c];
      }
  }
  for (int q = 0; q < sq; ++q) {
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        long double acc = 0.0L;
        for (int j = 0; j < n; ++j) acc += S[r][j] * S[j][c];
        Y[r][c] = acc;
      }
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) S[r][c] = Y[r][c];
  }
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) E[r][c] = S[r][c];
}

// Linear part z = [θ_m, ω_m, (i_a), (u_amp)] of the smooth model and the ZOH/ETD coefficients for dt:
// one exponential of the augmented matrix [[A, e_ω, 0, b], [0, N, 0], [0, 0, 0]] (N: the nilpotent shift that
// generates s^k/k!) gives Φ, Γ and the forcing columns H_k = ∫ e^{A(h−s)} e_ω s^k/k! ds at once.
void init_exponential(FinActuator::ExpCoefficients& e, const PlantParams& p, double I_eq) {
  constexpr int K = FinActuator::kExpOrder;
  const bool has_L = p.L > 0.0, has_lag = p.extras.amplifier_lag_tau > 0.0;
  const int iI = has_L ? 2 : -1;
  const int iU = has_lag ? (has_L ? 3 : 2) : -1;
  const int m = 2 + (has_L ? 1 : 0) + (has_lag ? 1 : 0);
  e = FinActuator::ExpCoefficients{};
  e.m = m;
  const long double I = I_eq, Kt = p.K_t, Ke = p.K_e, R = p.R_c, bv = p.extras.viscous_friction;
  long double A[4][4]{}, b[4]{};
  A[0][1] = 1.0L;                                        // θ̇_m = ω_m
  A[1][1] = -bv / I;                                     // viscous friction (linear)
  if (has_L) {
    A[1][iI] += Kt / I;                                  // I_eq ω̇ = K_t i_a − b_v ω …
    A[iI][iI] = -R / p.L;                                // L di/dt = u − R i − K_e ω
    A[iI][1] = -Ke / p.L;
    if (has_lag) A[iI][iU] = 1.0L / p.L; else b[iI] = 1.0L / p.L;
  } else {
    A[1][1] += -Kt * Ke / (R * I);                       // i = (u − K_e ω)/R_c: eq. (12)
    if (has_lag) A[1][iU] = Kt / (R * I); else b[1] = Kt / (R * I);
  }
  if (has_lag) {
    const long double it = 1.0L / p.extras.amplifier_lag_tau;
    A[iU][iU] = -it;
    b[iU] = it;
  }
  const int n = m + (K + 1) + 1;
  long double M[10][10]{}, E[10][10]{};
  for (int r = 0; r < m; ++r)
    for (int c = 0; c < m; ++c) M[r][c] = A[r][c];
  M[1][m] = 1.0L;                                        // forcing q_0 enters ω̇
  for (int j = 0; j < K; ++j) M[m + j][m + j + 1] = 1.0L; // q_j' = q_{j+1}
  for (int r = 0; r < m; ++r) M[r][m + K + 1] = b[r];     // constant input u*
  expm_small(n, M, static_cast<long double>(p.dt), E);
  long double fact = 1.0L;
  for (int r = 0; r < m; ++r) {
    for (int c = 0; c < m; ++c) {
      e.A[r][c] = static_cast<double>(A[r][c]);
      e.Phi[r][c] = static_cast<double>(E[r][c]);
    }
    e.b[r] = static_cast<double>(b[r]);
    e.Gamma[r] = static_cast<double>(E[r][m + K + 1]);
  }
  for (int k = 0; k <= K; ++k) {
    if (k > 0) fact *= static_cast<long double>(k);
    for (int r = 0; r < m; ++r) e.G[k][r] = static_cast<double>(fact * E[r][m + k]);  // G_k = k! H_k
  }
}

}  // namespace

FinActuator::FinActuator(PlantParams params) : p_(std::move(params)) {
  gear_ = p_.gear();
  I_eq_ = p_.I_eq();
  I_ms_ = p_.I_m + p_.I_s1 + (p_.I_s2 + p_.I_s3) * p_.K1 * p_.K1;
  I_fin_ = p_.I_s4 + p_.I_L;
  has_L_ = p_.L > 0.0;
  has_lag_ = p_.extras.amplifier_lag_tau > 0.0;
  has_backlash_ = p_.extras.backlash > 0.0;
  has_stops_ = p_.extras.end_stops;
  has_coulomb_ = p_.extras.coulomb_friction > 0.0;
  c_.R_c = p_.R_c;
  c_.inv_R_c = 1.0 / p_.R_c;
  c_.inv_L = has_L_ ? 1.0 / p_.L : 0.0;
  c_.K_e = p_.K_e;
  c_.K_t = p_.K_t;
  c_.b_v = p_.extras.viscous_friction;
  c_.T_c = p_.extras.coulomb_friction;
  c_.inv_ws = 1.0 / p_.extras.coulomb_velocity_scale;
  c_.inv_tau = has_lag_ ? 1.0 / p_.extras.amplifier_lag_tau : 0.0;
  c_.theta_max = p_.theta_L_max;
  c_.k_stop = p_.extras.end_stop_stiffness;
  c_.c_stop = p_.extras.end_stop_damping;
  c_.half_b = 0.5 * p_.extras.backlash;
  c_.k_g = p_.extras.backlash_stiffness;
  c_.c_g = p_.extras.backlash_damping;
  c_.inv_I_eq = 1.0 / I_eq_;
  c_.inv_I_ms = I_ms_ > 0.0 ? 1.0 / I_ms_ : 0.0;
  c_.inv_I_fin = I_fin_ > 0.0 ? 1.0 / I_fin_ : 0.0;
  c_.gear = gear_;
  c_.half_rho_A = 0.5 * p_.load.rho_f * p_.load.A_R;
  c_.has_L = has_L_;
  c_.has_lag = has_lag_;
  c_.has_backlash = has_backlash_;
  c_.has_stops = has_stops_;
  c_.has_coulomb = has_coulomb_;
  use_exp_ = p_.integrator == Integrator::kExponential && !has_coulomb_ && !has_backlash_ && !has_stops_;
  if (use_exp_) init_exponential(e_, p_, I_eq_);
}

PlantState FinActuator::initial_state(double theta_L0) const noexcept {
  PlantState x;
  x.theta_m = theta_L0 / gear_;
  x.theta_L = theta_L0;
  return x;
}

Disturbance FinActuator::nominal_disturbance() const noexcept {
  Disturbance d;
  d.model = p_.load.model;
  d.d = p_.load.d;
  d.U = p_.load.U;
  d.extra_torque = 0.0;
  return d;
}

double FinActuator::amplifier_target(double u_c, bool* saturated) const noexcept {
  const double uc = std::clamp(u_c, -p_.u_c_max, p_.u_c_max);
  const double u_raw = p_.K_a * uc;
  const double u = std::clamp(u_raw, -p_.V_supply, p_.V_supply);
  if (saturated) *saturated = (uc != u_c) || (u != u_raw);
  return u;
}

namespace {

// The right-hand side: the precomputed coefficients plus what is constant over one step (ZOH command,
// disturbance), by value so the compiler need not reload them around the writes to dy.
struct Model {
  detail::PlantCoefficients c;
  LoadModel model;
  std::array<double, 5> d;
  double qU2, extra;
  double u_target;

  Model(const detail::PlantCoefficients& coef, double u_t, const Disturbance& dist) noexcept
      : c(coef), model(dist.model), d(dist.d), qU2(coef.half_rho_A * dist.U * dist.U), extra(dist.extra_torque),
        u_target(u_t) {}

  struct Aux {
    double u, i_a, theta_L, omega_L, T_L, T_stop;
    bool at_stop;
  };

  [[nodiscard]] double load(double th, double w) const noexcept {
    return load_coefficient(model, d, th, w) * qU2 + extra;                         // eq. (13) + step load
  }

  // dy = f(y); also returns auxiliaries. kEnergy: also the power quadratures (only when outputs are wanted).
  template <bool kEnergy, bool kBacklash>
  [[gnu::always_inline]] inline void rhs(const Vec& y, Vec& dy, Aux* a) const noexcept {
    const double w = y[kWM];
    const double u = c.has_lag ? y[kUA] : u_target;
    double i = 0.0;
    if (c.has_L) {
      i = y[kIA];
      dy[kIA] = (u - c.R_c * i - c.K_e * w) * c.inv_L;                                    // eq. (5)–(6)
    } else {
      i = (u - c.K_e * w) * c.inv_R_c;                                                      // L = 0 → eq. (12)
      dy[kIA] = 0.0;
    }
    dy[kUA] = c.has_lag ? (u_target - y[kUA]) * c.inv_tau : 0.0;
    const double T_m = c.K_t * i;                                                     // eq. (7)
    double T_f = c.b_v * w;
    if (c.has_coulomb) T_f += c.T_c * std::tanh(w * c.inv_ws);

    double thL = 0.0, wL = 0.0;
    if constexpr (kBacklash) {
      thL = y[kThL];
      wL = y[kWL];
    } else {
      thL = c.gear * y[kThM];                                                         // θ_L = K1 K2 θ_m
      wL = c.gear * w;
    }
    // End stops at the fin.
    Contact stop{};
    bool at_stop = false;
    double stop_diss = 0.0;
    if (c.has_stops) {
      const double pen = dead_zone(thL, c.theta_max);
      if (pen != 0.0) {
        stop = contact(pen, wL, c.k_stop, c.c_stop);
        at_stop = true;
        stop_diss = (stop.force - stop.spring) * wL;
      }
    }
    const double T_L = load(thL, wL);                                               // eq. (13)–(15)

    dy[kThM] = w;
    double gear_diss = 0.0;
    if constexpr (kBacklash) {
      const double delta = c.gear * y[kThM] - thL;
      const double delta_dot = c.gear * w - wL;
      const double pen = dead_zone(delta, c.half_b);
      const Contact g = contact(pen, delta_dot, c.k_g, c.c_g);
      gear_diss = (g.force - g.spring) * delta_dot;
      dy[kWM] = (T_m - T_f - c.gear * g.force) * c.inv_I_ms;
      dy[kThL] = wL;
      dy[kWL] = (g.force - T_L - stop.force) * c.inv_I_fin;
    } else {
      dy[kWM] = (T_m - T_f - c.gear * (T_L + stop.force)) * c.inv_I_eq;                 // eq. (10)–(12)
      dy[kThL] = 0.0;
      dy[kWL] = 0.0;
    }
    if constexpr (kEnergy) {
      dy[kEEl] = u * i;
      dy[kECu] = c.R_c * i * i;
      dy[kEFr] = T_f * w;
      dy[kELoad] = T_L * wL;
      dy[kEStop] = stop_diss;
      dy[kEGear] = gear_diss;
    }
    if (a) *a = Aux{u, i, thL, wL, T_L, stop.force, at_stop};
  }

  // One classical RK4 step of length h on y (the first n components).
  template <bool kEnergy, bool kBacklash>
  void rk4(Vec& y, double h) const noexcept {
    // Integrated components: θ_m, ω_m, i_a, u_amp (+ θ_L, ω_L with backlash) (+ the energy quadratures).
    constexpr int n = kEnergy ? kN : (kBacklash ? kEEl : kThL);
    Vec k1, k2, k3, k4, yt;  // only the first n entries are used (no zero-fill)
    rhs<kEnergy, kBacklash>(y, k1, nullptr);
    for (int j = 0; j < n; ++j) yt[j] = y[j] + 0.5 * h * k1[j];
    rhs<kEnergy, kBacklash>(yt, k2, nullptr);
    for (int j = 0; j < n; ++j) yt[j] = y[j] + 0.5 * h * k2[j];
    rhs<kEnergy, kBacklash>(yt, k3, nullptr);
    for (int j = 0; j < n; ++j) yt[j] = y[j] + h * k3[j];
    rhs<kEnergy, kBacklash>(yt, k4, nullptr);
    const double h6 = h / 6.0;
    for (int j = 0; j < n; ++j) y[j] += h6 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
  }
};

// The integrator's vector from the state (the energy quadratures start at 0) and back. The algebraic
// components are recomputed on the way back: u_amp without lag, i_a when L = 0, θ_L and ω_L without backlash.
Vec pack(const PlantState& x) noexcept {
  Vec y{};
  y[kThM] = x.theta_m;
  y[kWM] = x.omega_m;
  y[kIA] = x.i_a;
  y[kUA] = x.u_amp;
  y[kThL] = x.theta_L;
  y[kWL] = x.omega_L;
  return y;
}

void unpack(const Vec& y, double u_target, const detail::PlantCoefficients& c, PlantState& x) noexcept {
  x.theta_m = y[kThM];
  x.omega_m = y[kWM];
  x.u_amp = c.has_lag ? y[kUA] : u_target;
  x.i_a = c.has_L ? y[kIA] : (x.u_amp - c.K_e * x.omega_m) / c.R_c;
  if (c.has_backlash) {
    x.theta_L = y[kThL];
    x.omega_L = y[kWL];
  } else {
    x.theta_L = c.gear * x.theta_m;
    x.omega_L = c.gear * x.omega_m;
  }
}

// acc += one for the energy integrals of PlantOutputs.
void add_energy(PlantOutputs& acc, const PlantOutputs& one) noexcept {
  acc.e_electrical += one.e_electrical;
  acc.e_copper += one.e_copper;
  acc.e_friction += one.e_friction;
  acc.e_load += one.e_load;
  acc.e_stop += one.e_stop;
  acc.e_backlash += one.e_backlash;
}

}  // namespace

namespace {

// n(θ_m, ω_m) = −K1K2 (T_L + T_extra)/I_eq as a polynomial: a0 + a1 θ + a2 θ² + a3 θ³ + b1 ω + b2 ω².
struct LoadPoly {
  double a0, a1, a2, a3, b1, b2;
};
LoadPoly load_poly(const detail::PlantCoefficients& c, const Disturbance& dist) noexcept {
  const double g = c.gear, qU2 = c.half_rho_A * dist.U * dist.U, k = -g * c.inv_I_eq;
  LoadPoly q{};
  if (dist.model == LoadModel::kEq14) {
    q = {k * dist.extra_torque, k * qU2 * dist.d[0] * g, 0.0, k * qU2 * dist.d[1] * g * g * g, 0.0, 0.0};
  } else {
    q = {k * (qU2 * dist.d[4] + dist.extra_torque), k * qU2 * dist.d[0] * g, k * qU2 * dist.d[1] * g * g, 0.0,
         k * qU2 * dist.d[2] * g, k * qU2 * dist.d[3] * g * g};
  }
  return q;
}

// n steps of the exponential integrator on z (dimension M), load law LM, Taylor order K of the forcing.
// Per step: Taylor coefficients of z and of n along the trajectory from z (the exact derivative recursion
// z_{k+1} = (A z_k + δ_k0 b u* + e_ω n_k)/(k+1)), then z⁺ = Φ z + Γ u* + Σ n_k G_k.
// kVar: step s uses qs[s] (a disturbance that changes every step), else qs[0] throughout.
template <int M, LoadModel LM, int K, bool kVar>
[[gnu::always_inline]] inline void exp_kernel(const FinActuator::ExpCoefficients& e, double (&z)[4], long n,
                                              double u, const LoadPoly* qs) noexcept {
  double A[M][M], Phi[M][M], G[K + 1][M], bu[M], gu[M];
  for (int r = 0; r < M; ++r) {
    for (int c = 0; c < M; ++c) {
      A[r][c] = e.A[r][c];
      Phi[r][c] = e.Phi[r][c];
    }
    for (int k = 0; k <= K; ++k) G[k][r] = e.G[k][r];
    bu[r] = e.b[r] * u;
    gu[r] = e.Gamma[r] * u;
  }
  double y[M];
  for (int r = 0; r < M; ++r) y[r] = z[r];
  for (long s = 0; s < n; ++s) {
    const LoadPoly& q = qs[kVar ? s : 0];
    double zk[K + 1][M];
    double nk[K + 1];
    double th[K + 1], w[K + 1];
    for (int r = 0; r < M; ++r) zk[0][r] = y[r];
    th[0] = y[0];
    w[0] = y[1];
    const double t0 = th[0], w0 = w[0];
    if constexpr (LM == LoadModel::kEq14) {
      nk[0] = q.a0 + t0 * (q.a1 + q.a3 * t0 * t0);
    } else {
      nk[0] = q.a0 + t0 * (q.a1 + q.a2 * t0) + w0 * (q.b1 + q.b2 * w0);
    }
    for (int k = 0; k < K; ++k) {
      const double inv = 1.0 / static_cast<double>(k + 1);
      for (int r = 0; r < M; ++r) {
        double acc = (k == 0) ? bu[r] : 0.0;
        for (int c = 0; c < M; ++c) acc += A[r][c] * zk[k][c];
        if (r == 1) acc += nk[k];
        zk[k + 1][r] = acc * inv;
      }
      th[k + 1] = zk[k + 1][0];
      w[k + 1] = zk[k + 1][1];
      const int j = k + 1;  // coefficient of s^j of n(θ(s), ω(s))
      if constexpr (LM == LoadModel::kEq14) {
        // θ² and θ³ series (Cauchy products) up to s^j.
        double sq = 0.0;  // [θ²]_j
        for (int i = 0; i <= j; ++i) sq += th[i] * th[j - i];
        double cu = 0.0;  // [θ³]_j = Σ [θ²]_i θ_{j−i}
        for (int i = 0; i <= j; ++i) {
          double sqi = 0.0;
          for (int l = 0; l <= i; ++l) sqi += th[l] * th[i - l];
          cu += sqi * th[j - i];
        }
        (void)sq;
        nk[j] = q.a1 * th[j] + q.a3 * cu;
      } else {
        double sq = 0.0, ww = 0.0;
        for (int i = 0; i <= j; ++i) {
          sq += th[i] * th[j - i];
          ww += w[i] * w[j - i];
        }
        nk[j] = q.a1 * th[j] + q.a2 * sq + q.b1 * w[j] + q.b2 * ww;
      }
    }
    for (int r = 0; r < M; ++r) {
      double acc = gu[r];
      for (int c = 0; c < M; ++c) acc += Phi[r][c] * y[c];
      for (int k = 0; k <= K; ++k) acc += G[k][r] * nk[k];
      zk[0][r] = acc;
    }
    for (int r = 0; r < M; ++r) y[r] = zk[0][r];
  }
  for (int r = 0; r < M; ++r) z[r] = y[r];
}

// eq. (14) load (n depends on θ_m only), Taylor order 3 of the forcing, rearranged for a short dependency
// chain per step. With L = A z + b u* (L_ω its ω entry, AL_ω = (A L)_ω = (A² z + A b u*)_ω), n' = a1 + 3 a3 θ0²,
// θ1 = ω0, θ2 = (L_ω + n0)/2, θ3 = ω2/3 = (AL_ω + A_ωω n0 + n1)/6, the Taylor coefficients of n(θ(s)) are
//   n1 = n' ω0,
//   n2 = n' θ2 + 3 a3 θ0 θ1²                     = n2' + (n'/2) n0,
//   n3 = n' θ3 + 6 a3 θ0 θ1 θ2 + a3 θ1³          = n3' + (n' A_ωω/6 + 3 a3 θ0 ω0) n0,
// all affine in n0, so z⁺ = Φz + Γu* + G1 n1 + G2 n2' + G3 n3' + (G0 + G2 n'/2 + G3 c3) n0 — algebraically the
// order-3 recursion of exp_kernel, but the cubic n0 is needed only by the last FMA (the step is latency-bound).
template <int M, bool kVar>
[[gnu::always_inline]] inline void exp_kernel_eq14(const FinActuator::ExpCoefficients& e, double (&z)[4], long n,
                                                   double u, const LoadPoly* qs) noexcept {
  double Phi[M][M], G0[M], G1[M], G2[M], G3[M], gu[M], Aw[M], A2w[M];
  for (int r = 0; r < M; ++r) {
    for (int c = 0; c < M; ++c) Phi[r][c] = e.Phi[r][c];
    G0[r] = e.G[0][r];
    G1[r] = e.G[1][r];
    G2[r] = e.G[2][r];
    G3[r] = e.G[3][r];
    gu[r] = e.Gamma[r] * u;
    Aw[r] = e.A[1][r];
    double a2 = 0.0;
    for (int c = 0; c < M; ++c) a2 += e.A[1][c] * e.A[c][r];
    A2w[r] = a2;
  }
  double abw = 0.0;
  for (int c = 0; c < M; ++c) abw += e.A[1][c] * e.b[c];
  const double buw = e.b[1] * u, abuw = abw * u, Aww = e.A[1][1];
  constexpr double k6 = 1.0 / 6.0;
  double y[M];
  for (int r = 0; r < M; ++r) y[r] = z[r];
  for (long s = 0; s < n; ++s) {
    const LoadPoly& q = qs[kVar ? s : 0];  // constant: the compiler hoists these out of the loop
    const double a0 = q.a0, a1 = q.a1, a3 = q.a3, a3x3 = 3.0 * q.a3;
    const double th = y[0], w = y[1];
    const double th2 = th * th;
    const double n0 = a0 + th * (a1 + a3 * th2);  // n(θ0)
    const double np = a1 + a3x3 * th2;             // n'(θ0)
    double Lw = buw, ALw = abuw;
    for (int c = 0; c < M; ++c) {
      Lw += Aw[c] * y[c];
      ALw += A2w[c] * y[c];
    }
    const double n1 = np * w;
    const double tw = a3x3 * th * w;  // 3 a3 θ0 ω0
    const double n2p = 0.5 * np * Lw + tw * w;
    const double n3p = (k6 * np) * ALw + ((k6 * np) * n1 + (tw * Lw + a3 * w * w * w));
    const double c2 = 0.5 * np, c3 = k6 * np * Aww + tw;
    double yn[M];
    for (int r = 0; r < M; ++r) {
      // Summed as a balanced tree (the compiler may not reassociate): the step is latency-bound.
      double lin0 = gu[r] + Phi[r][0] * th, lin1 = Phi[r][1] * w;
      for (int c = 2; c < M; ++c) lin1 += Phi[r][c] * y[c];
      const double f12 = G1[r] * n1 + G2[r] * n2p;
      const double c0 = G0[r] + G2[r] * c2 + G3[r] * c3;
      yn[r] = ((lin0 + lin1) + f12) + (G3[r] * n3p + c0 * n0);
    }
    for (int r = 0; r < M; ++r) y[r] = yn[r];
  }
  for (int r = 0; r < M; ++r) z[r] = y[r];
}

template <int M, bool kVar>
void exp_dispatch(const FinActuator::ExpCoefficients& e, double (&z)[4], long n, double u, const LoadPoly* qs,
                  LoadModel lm) noexcept {
  constexpr int K = FinActuator::kExpOrder;
  if (lm == LoadModel::kEq14) {
    exp_kernel_eq14<M, kVar>(e, z, n, u, qs);
  } else {
    exp_kernel<M, LoadModel::kEq15, K, kVar>(e, z, n, u, qs);
  }
}

template <bool kVar>
void exp_run(const FinActuator::ExpCoefficients& e, double (&z)[4], long n, double u, const LoadPoly* qs,
             LoadModel lm) noexcept {
  switch (e.m) {
    case 2: exp_dispatch<2, kVar>(e, z, n, u, qs, lm); break;
    case 3: exp_dispatch<3, kVar>(e, z, n, u, qs, lm); break;
    default: exp_dispatch<4, kVar>(e, z, n, u, qs, lm); break;
  }
}

}  // namespace

void FinActuator::exp_steps(PlantState& x, long n, double u_target, const Disturbance& dist) const noexcept {
  const LoadPoly q = load_poly(c_, dist);
  double z[4];
  exp_load(x, z);
  exp_run<false>(e_, z, n, u_target, &q, dist.model);
  exp_store(x, z, u_target);
}

void FinActuator::exp_load(const PlantState& x, double (&z)[4]) const noexcept {
  z[0] = x.theta_m;
  z[1] = x.omega_m;
  z[2] = z[3] = 0.0;
  const int iI = has_L_ ? 2 : -1, iU = has_lag_ ? (has_L_ ? 3 : 2) : -1;
  if (iI >= 0) z[iI] = x.i_a;
  if (iU >= 0) z[iU] = x.u_amp;
}

void FinActuator::exp_store(PlantState& x, const double (&z)[4], double u_target) const noexcept {
  const int iI = has_L_ ? 2 : -1, iU = has_lag_ ? (has_L_ ? 3 : 2) : -1;
  x.theta_m = z[0];
  x.omega_m = z[1];
  x.u_amp = iU >= 0 ? z[iU] : u_target;
  x.i_a = iI >= 0 ? z[iI] : (x.u_amp - p_.K_e * x.omega_m) / p_.R_c;
  x.theta_L = gear_ * x.theta_m;
  x.omega_L = gear_ * x.omega_m;
}

void FinActuator::step(PlantState& x, double u_c, const Disturbance& dist, PlantOutputs* out) const noexcept {
  if (use_exp_ && out == nullptr) {
    exp_steps(x, 1, amplifier_target(u_c), dist);
    x.t += p_.dt;
  } else {
    step_h(x, u_c, dist, p_.dt, out);
  }
  // Keep t on the grid k·dt (no drift from repeated addition) when it started on it.
  const double k = std::floor(x.t / p_.dt + 0.5);
  if (std::fabs(x.t - k * p_.dt) <= 1e-6 * p_.dt) x.t = k * p_.dt;
}

void FinActuator::advance_steps(PlantState& x, long n, double u_c, const Disturbance& dist,
                                PlantOutputs* out) const noexcept {
  if (n <= 0) return;
  if (out != nullptr) {
    for (long k = 0; k < n; ++k) {
      PlantOutputs one{};
      step(x, u_c, dist, &one);
      if (k != 0) add_energy(one, *out);
      *out = one;
    }
    return;
  }
  const double t0 = x.t;
  const double u_target = amplifier_target(u_c);
  if (use_exp_) {
    exp_steps(x, n, u_target, dist);
  } else {
    const Model m(c_, u_target, dist);
    Vec y = pack(x);
    // The algebraic components are not read by the right-hand side (rhs uses u* without lag, computes i_a
    // when L = 0 and θ_L, ω_L without backlash), so looping here equals n calls of step_h bit for bit.
    if (has_backlash_) {
      for (long k = 0; k < n; ++k) m.rk4<false, true>(y, p_.dt);
    } else {
      for (long k = 0; k < n; ++k) m.rk4<false, false>(y, p_.dt);
    }
    unpack(y, u_target, c_, x);
  }
  advance_time(x, t0, n);
}

void FinActuator::advance_time(PlantState& x, double t0, long n) const noexcept {
  // Time: as n calls of step() would leave it (on the grid when t0 was on it).
  const double k0 = std::floor(t0 / p_.dt + 0.5);
  if (std::fabs(t0 - k0 * p_.dt) <= 1e-6 * p_.dt) {
    x.t = (k0 + static_cast<double>(n)) * p_.dt;
  } else {
    for (long k = 0; k < n; ++k) x.t += p_.dt;
    const double k1 = std::floor(x.t / p_.dt + 0.5);
    if (std::fabs(x.t - k1 * p_.dt) <= 1e-6 * p_.dt) x.t = k1 * p_.dt;
  }
}

void FinActuator::advance_steps_varying(PlantState& x, long n, double u_c, const Disturbance* dist) const noexcept {
  if (n <= 0) return;
  if (!use_exp_) {
    for (long k = 0; k < n; ++k) step(x, u_c, dist[k], nullptr);  // RK4: the model's constants change every step
    return;
  }
  const double t0 = x.t;
  const double u_target = amplifier_target(u_c);
  // Runs of one load model, in blocks of per-step load polynomials on the stack (no allocation); the state stays
  // in the kernel's registers between the steps of a block.
  constexpr long kBlock = 64;
  LoadPoly qs[kBlock];
  double z[4];
  exp_load(x, z);
  for (long k = 0; k < n;) {
    const LoadModel lm = dist[k].model;
    long m = 0;
    for (; m < kBlock && k + m < n && dist[k + m].model == lm; ++m) qs[m] = load_poly(c_, dist[k + m]);
    exp_run<true>(e_, z, m, u_target, qs, lm);
    k += m;
  }
  exp_store(x, z, u_target);
  advance_time(x, t0, n);
}

void FinActuator::step_h(PlantState& x, double u_c, const Disturbance& dist, double h,
                         PlantOutputs* out) const noexcept {
  bool sat = false;
  const double u_target = amplifier_target(u_c, &sat);  // ZOH: held over the whole step
  const Model m(c_, u_target, dist);
  Vec y = pack(x);
  if (has_backlash_) {
    if (out) {
      m.rk4<true, true>(y, h);
    } else {
      m.rk4<false, true>(y, h);
    }
  } else {
    if (out) {
      m.rk4<true, false>(y, h);
    } else {
      m.rk4<false, false>(y, h);
    }
  }

  unpack(y, u_target, c_, x);
  x.t += h;

  if (out) {
    Vec dy{};
    Vec ye = y;
    ye[kIA] = x.i_a;
    ye[kUA] = x.u_amp;
    Model::Aux aux{};
    if (has_backlash_) {
      m.rhs<false, true>(ye, dy, &aux);
    } else {
      m.rhs<false, false>(ye, dy, &aux);
    }
    out->T_L = aux.T_L;
    out->u = aux.u;
    out->u_c_applied = std::clamp(u_c, -p_.u_c_max, p_.u_c_max);
    out->saturated = sat;
    out->at_end_stop = aux.at_stop;
    out->e_electrical = y[kEEl];
    out->e_copper = y[kECu];
    out->e_friction = y[kEFr];
    out->e_load = y[kELoad];
    out->e_stop = y[kEStop];
    out->e_backlash = y[kEGear];
  }
}

void FinActuator::advance(PlantState& x, double duration, double u_c, const Disturbance& dist,
                          PlantOutputs* out) const noexcept {
  if (!(duration > 0.0)) return;
  const double ratio = duration / p_.dt;
  const double n_round = std::round(ratio);
  long long n_full = 0;
  double rest = 0.0;
  if (std::fabs(ratio - n_round) <= 1e-9 * std::max(1.0, ratio)) {
    n_full = static_cast<long long>(n_round);
  } else {
    n_full = static_cast<long long>(std::floor(ratio));
    rest = duration - static_cast<double>(n_full) * p_.dt;
  }
  const double t_end = x.t + duration;
  if (out == nullptr) {
    advance_steps(x, static_cast<long>(n_full), u_c, dist, nullptr);
    if (rest > 0.0) step_h(x, u_c, dist, rest, nullptr);
    x.t = t_end;
    return;
  }
  PlantOutputs acc{};
  PlantOutputs one{};
  for (long long k = 0; k < n_full; ++k) {
    step_h(x, u_c, dist, p_.dt, out ? &one : nullptr);
    if (out) add_energy(acc, one);
  }
  if (rest > 0.0) {
    step_h(x, u_c, dist, rest, out ? &one : nullptr);
    if (out) add_energy(acc, one);
  }
  x.t = t_end;
  if (out) {
    acc.T_L = one.T_L;
    acc.u = one.u;
    acc.u_c_applied = one.u_c_applied;
    acc.saturated = one.saturated;
    acc.at_end_stop = one.at_end_stop;
    *out = acc;
  }
}

double FinActuator::stored_energy(const PlantState& x) const noexcept {
  double e = 0.5 * p_.L * x.i_a * x.i_a;
  if (has_backlash_) {
    e += 0.5 * I_ms_ * x.omega_m * x.omega_m + 0.5 * I_fin_ * x.omega_L * x.omega_L;
    const double pen = dead_zone(gear_ * x.theta_m - x.theta_L, 0.5 * p_.extras.backlash);
    e += 0.5 * p_.extras.backlash_stiffness * pen * pen;
  } else {
    e += 0.5 * I_eq_ * x.omega_m * x.omega_m;
  }
  if (has_stops_) {
    const double pen = dead_zone(x.theta_L, p_.theta_L_max);
    e += 0.5 * p_.extras.end_stop_stiffness * pen * pen;
  }
  return e;
}

PlantOutputs FinActuator::evaluate(const PlantState& x, double u_c, const Disturbance& dist) const noexcept {
  bool sat = false;
  const double u_target = amplifier_target(u_c, &sat);
  const Model m(c_, u_target, dist);
  Vec y = pack(x);
  Vec dy{};
  Model::Aux aux{};
  if (has_backlash_) {
    m.rhs<false, true>(y, dy, &aux);
  } else {
    m.rhs<false, false>(y, dy, &aux);
  }
  PlantOutputs o;
  o.T_L = aux.T_L;
  o.u = aux.u;
  o.u_c_applied = std::clamp(u_c, -p_.u_c_max, p_.u_c_max);
  o.saturated = sat;
  o.at_end_stop = aux.at_stop;
  return o;
}

}  // namespace finhil::plant
