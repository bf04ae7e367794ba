// finhil::plant — the fin actuator model: RK4 over θ_m, ω_m, i_a (+ amplifier lag, + fin-side state with
// backlash), the load of eqs. (13)–(15), friction and end stops. See docs/plant.md for the equations.
#include <algorithm>
#include <cmath>

#include "finhil/plant/fin_actuator.hpp"

namespace finhil::plant {

double load_torque(LoadModel model, const std::array<double, 5>& d, double theta_L, double theta_L_dot,
                   double rho_f, double A_R, double U) noexcept {
  double c_q = 0.0;
  if (model == LoadModel::kEq14) {
    c_q = d[0] * theta_L + d[1] * theta_L * theta_L * theta_L;                      // eq. (14)
  } else {
    c_q = d[0] * theta_L + d[1] * theta_L * theta_L + d[2] * theta_L_dot +            // eq. (15)
          d[3] * theta_L_dot * theta_L_dot + d[4];
  }
  return c_q * (0.5 * rho_f * A_R * U * U);                                           // eq. (13)
}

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
    double c_q = 0.0;
    if (model == LoadModel::kEq14) {
      c_q = th * (d[0] + d[1] * th * th);                                           // eq. (14)
    } else {
      c_q = d[0] * th + d[1] * th * th + d[2] * w + d[3] * w * w + d[4];            // eq. (15)
    }
    return c_q * qU2 + extra;                                                       // eq. (13) + step load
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

}  // namespace

void FinActuator::step(PlantState& x, double u_c, const Disturbance& dist, PlantOutputs* out) const noexcept {
  step_h(x, u_c, dist, p_.dt, out);
  // Keep t on the grid k·dt (no drift from repeated addition) when it started on it.
  const double k = std::floor(x.t / p_.dt + 0.5);
  if (std::fabs(x.t - k * p_.dt) <= 1e-6 * p_.dt) x.t = k * p_.dt;
}

void FinActuator::step_h(PlantState& x, double u_c, const Disturbance& dist, double h,
                         PlantOutputs* out) const noexcept {
  bool sat = false;
  const double u_target = amplifier_target(u_c, &sat);  // ZOH: held over the whole step
  const Model m(c_, u_target, dist);
  Vec y{};
  y[kThM] = x.theta_m;
  y[kWM] = x.omega_m;
  y[kIA] = x.i_a;
  y[kUA] = x.u_amp;
  y[kThL] = x.theta_L;
  y[kWL] = x.omega_L;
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

  x.theta_m = y[kThM];
  x.omega_m = y[kWM];
  x.u_amp = has_lag_ ? y[kUA] : u_target;
  x.i_a = has_L_ ? y[kIA] : (x.u_amp - p_.K_e * x.omega_m) / p_.R_c;
  if (has_backlash_) {
    x.theta_L = y[kThL];
    x.omega_L = y[kWL];
  } else {
    x.theta_L = gear_ * x.theta_m;
    x.omega_L = gear_ * x.omega_m;
  }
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
  PlantOutputs acc{};
  PlantOutputs one{};
  for (long long k = 0; k < n_full; ++k) {
    step_h(x, u_c, dist, p_.dt, out ? &one : nullptr);
    if (out) {
      acc.e_electrical += one.e_electrical;
      acc.e_copper += one.e_copper;
      acc.e_friction += one.e_friction;
      acc.e_load += one.e_load;
      acc.e_stop += one.e_stop;
      acc.e_backlash += one.e_backlash;
    }
  }
  if (rest > 0.0) {
    step_h(x, u_c, dist, rest, out ? &one : nullptr);
    if (out) {
      acc.e_electrical += one.e_electrical;
      acc.e_copper += one.e_copper;
      acc.e_friction += one.e_friction;
      acc.e_load += one.e_load;
      acc.e_stop += one.e_stop;
      acc.e_backlash += one.e_backlash;
    }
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
  Vec y{};
  y[kThM] = x.theta_m;
  y[kWM] = x.omega_m;
  y[kIA] = x.i_a;
  y[kUA] = x.u_amp;
  y[kThL] = x.theta_L;
  y[kWL] = x.omega_L;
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
