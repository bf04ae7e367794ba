// The four controllers. Everything is precomputed in the constructors; update() only does arithmetic on
// fixed-size members (no allocation, no exceptions).
#include <algorithm>
#include <cmath>

#include "finhil/controller/controller.hpp"
#include "finhil/controller/linalg.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::controller {

namespace {

/// First-order filtered derivative ("dirty derivative") of a sampled signal, exact for a held difference:
/// v_k = α v_{k−1} + (1 − α)(s_k − s_{k−1})/T, α = e^{−T/τ}.
struct DirtyDerivative {
  double alpha = 0.0, T = 1e-3, prev = 0.0, v = 0.0;
  bool init = false;
  void configure(double tau, double period) noexcept {
    T = period;
    alpha = std::exp(-period / tau);
  }
  void reset(double s0, double v0) noexcept {
    prev = s0;
    v = v0;
    init = true;
  }
  double step(double s) noexcept {
    if (!init) reset(s, 0.0);
    v = alpha * v + (1.0 - alpha) * (s - prev) / T;
    prev = s;
    return v;
  }
};

inline double clip(double u, double umax, ControlResult& res) noexcept {
  if (u > umax) {
    res = ControlResult::kSaturated;
    return umax;
  }
  if (u < -umax) {
    res = ControlResult::kSaturated;
    return -umax;
  }
  return u;
}

/// p of eq. (27)/(66) and μ of eq. (28)/(64) for error (e1, e2).
struct RobustTerm {
  double mu, p;
};
inline RobustTerm robust_term(const Design& d, double eps, double e1, double e2, double rho) noexcept {
  const double PB1 = d.P(0, 1) * d.b1, PB2 = d.P(1, 1) * d.b1;  // P B with B = [0 b1]ᵀ
  const double mu = (e1 * PB1 + e2 * PB2) * rho;
  const double p = std::abs(mu) > eps ? -(mu / std::abs(mu)) * rho : -mu * rho / eps;
  return {mu, p};
}

// ---------------------------------------------------------------------------------------------------------
class PidController final : public Controller {
 public:
  explicit PidController(Design d) : Controller(std::move(d)), pid_(design_.pid()) {
    deriv_.configure(pid_.deriv_tau, design_.control_period);
    reset(0.0, 0.0);
  }
  void reset(double theta_m0, double omega_m0) noexcept override {
    integ_ = 0.0;
    theta_ = theta_m0;
    omega_ = omega_m0;
    first_ = true;
    last_u_ = 0.0;
  }
  Command update(const Measurement& m, const RefSample& r) noexcept override {
    Command c;
    const double T = design_.control_period;
    if (m.theta_m_valid) theta_ = m.theta_m; else c.result = ControlResult::kStaleAngle;
    const double e = r.x1 - theta_;
    if (first_) {
      deriv_.reset(e, 0.0);
      first_ = false;
    }
    double edot = 0.0;
    if (pid_.use_tach) {
      if (m.omega_m_valid) {
        omega_ = m.omega_m;
      } else if (c.result == ControlResult::kOk) {
        c.result = ControlResult::kNoVelocity;
      }
      edot = m.omega_m_valid ? r.x2 - omega_ : deriv_.v;
      if (m.theta_m_valid) deriv_.step(e);
    } else {
      edot = m.theta_m_valid ? deriv_.step(e) : deriv_.v;
    }
    const double u_p = pid_.kp * e + pid_.kd * edot;
    // Anti-windup by conditional integration: integrate unless that drives a saturated output further out.
    const double integ_try = integ_ + e * T;
    const double u_try = u_p + pid_.ki * integ_try;
    if (!(std::abs(u_try) > design_.u_c_max && e * u_try > 0.0)) integ_ = integ_try;
    const double u = u_p + pid_.ki * integ_;
    c.u_unsat = u;
    c.u_c = clip(u, design_.u_c_max, c.result);
    c.xhat1 = theta_;
    c.xhat2 = r.x2 - edot;
    c.mu = e;
    c.p = pid_.ki * integ_;
    last_u_ = c.u_c;
    return c;
  }

 private:
  PidPart pid_;  // a copy: update() reads gains without the part's checked accessor
  DirtyDerivative deriv_;
  double integ_ = 0.0, theta_ = 0.0, omega_ = 0.0, last_u_ = 0.0;
  bool first_ = true;
};

// ---------------------------------------------------------------------------------------------------------
class RobustFullStateController final : public Controller {
 public:
  explicit RobustFullStateController(Design d)
      : Controller(std::move(d)), eps_(design_.full_state().epsilon) {
    // Velocity fallback while the tachometer is missing: the angle's filtered derivative, τ = 2T.
    fallback_.configure(2.0 * design_.control_period, design_.control_period);
  }
  void reset(double theta_m0, double omega_m0) noexcept override {
    x1_ = theta_m0;
    x2_ = omega_m0;
    fallback_.reset(theta_m0, omega_m0);
  }
  Command update(const Measurement& m, const RefSample& r) noexcept override {
    Command c;
    if (m.theta_m_valid) {
      x1_ = m.theta_m;
      fallback_.step(x1_);
    } else {
      c.result = ControlResult::kStaleAngle;
      x1_ += x2_ * design_.control_period;
    }
    if (m.omega_m_valid) {
      x2_ = m.omega_m;
    } else {
      x2_ = fallback_.v;
      if (c.result == ControlResult::kOk) c.result = ControlResult::kNoVelocity;
    }
    const double e1 = x1_ - r.x1, e2 = x2_ - r.x2;
    const double rho = design_.rho_fn(x1_, x2_, r);
    const RobustTerm rt = robust_term(design_, eps_, e1, e2, rho);
    const double u = -(design_.K(0) * e1 + design_.K(1) * e2) + design_.rho_fn.feedforward(r) + rt.p;
    c.u_unsat = u;
    c.u_c = clip(u, design_.u_c_max, c.result);
    c.xhat1 = x1_;
    c.xhat2 = x2_;
    c.mu = rt.mu;
    c.p = rt.p;
    c.rho = rho;
    return c;
  }

 private:
  double eps_ = 0.0;
  DirtyDerivative fallback_;
  double x1_ = 0.0, x2_ = 0.0;
};

// ---------------------------------------------------------------------------------------------------------
class RobustOutputController final : public Controller {
 public:
  explicit RobustOutputController(Design d) : Controller(std::move(d)), out_(design_.output()) {
    deriv_.configure(out_.deriv_tau, design_.control_period);
    pointwise_ = out_.gamma_rule == GammaRule::kPointwise33;
    gamma_fixed_ = out_.gamma;
    half_over_ = 0.5;
    c2_ = out_.C2;
    c1q1_ = out_.C1 * design_.Q(0, 0);
  }
  void reset(double theta_m0, double omega_m0) noexcept override {
    theta_ = theta_m0;
    omega0_ = omega_m0;
    first_ = true;
    deriv_.reset(theta_m0, omega_m0);
  }
  Command update(const Measurement& m, const RefSample& r) noexcept override {
    Command c;
    if (m.theta_m_valid) theta_ = m.theta_m; else c.result = ControlResult::kStaleAngle;
    const double e1 = theta_ - r.x1;
    double e2 = 0.0;
    if (out_.deriv_of_error) {
      // x̃2 = filtered derivative of the angle error θ − θ^d: no lag-induced bias when tracking (no tachometer)
      if (first_) deriv_.reset(e1, omega0_ - r.x2);
      e2 = m.theta_m_valid && !first_ ? deriv_.step(e1) : deriv_.v;
    } else {
      // earlier realisation: filtered derivative of θ, minus θ̇^d
      const double v = m.theta_m_valid ? deriv_.step(theta_) : deriv_.v;
      e2 = v - r.x2;
    }
    first_ = false;
    const double y = design_.C(0) * e1 + design_.C(1) * e2;  // ỹ = C x̃, C = BᵀP (eq. 31, 38)
    const double rho = design_.rho_fn(theta_, r.x2 + e2, r);
    // pointwise (33): γ ≥ ρ²/(2(C2 + C1 x̃ᵀQᵀQx̃)) at this state; q1 x̃1² ≤ x̃ᵀQᵀQx̃ (QᵀQ diagonal)
    const double gamma =
        pointwise_ ? out_.gamma_lin + half_over_ * rho * rho / (c2_ + c1q1_ * e1 * e1) : gamma_fixed_;
    const double p2 = -gamma * y;
    const double u = -out_.W(0) * e1 + p2 + design_.rho_fn.feedforward(r);
    c.u_unsat = u;
    c.u_c = clip(u, design_.u_c_max, c.result);
    c.xhat1 = theta_;
    c.xhat2 = r.x2 + e2;
    c.mu = y;
    c.p = p2;
    c.rho = rho;
    return c;
  }

 private:
  OutputPart out_;  // a copy: update() reads it without the part's checked accessor
  DirtyDerivative deriv_;
  double theta_ = 0.0, omega0_ = 0.0, gamma_fixed_ = 0.0, half_over_ = 0.5, c2_ = 1.0, c1q1_ = 0.0;
  bool first_ = true, pointwise_ = false;
};

// ---------------------------------------------------------------------------------------------------------
/// Nominal load term g2(x) = c1 T_L(K1K2 x1, K1K2 x2; nominal d, U) of the observer model.
struct NominalLoad {
  plant::LoadModel model = plant::LoadModel::kEq14;
  std::array<double, 5> d{};
  double rho_f = 0.0, A_R = 0.0, U = 0.0, c1 = 0.0, gear = 1.0;
  double operator()(double x1, double x2) const noexcept {
    return c1 * plant::load_torque(model, d, gear * x1, gear * x2, rho_f, A_R, U);
  }
};

class RobustObserverController final : public Controller {
 public:
  RobustObserverController(Design d, const NominalLoad& load)
      : Controller(std::move(d)), load_(load), eps_(design_.full_state().epsilon),
        full_order_(design_.observer().variant == ObserverVariant::kFullOrder) {
    // Plant model ẋ = A x + B u + e2 g2, u and g2 held over T → exact ZOH: x⁺ = Φ x + Γu u + Γg g2.
    Eigen::Matrix<double, 2, 2> E;
    E.col(0) = design_.B;
    E.col(1) = Eigen::Vector2d(0.0, 1.0);
    const Discrete dz = discretize_zoh(design_.A, E, design_.control_period);
    Phi_ = dz.Phi;
    Gam_ = dz.Gamma;
    L_ = design_.observer().G_discrete;
  }
  void reset(double theta_m0, double omega_m0) noexcept override {
    xpred_ = Eigen::Vector2d(theta_m0, omega_m0);
    y_prev_ = theta_m0;
    w_prev_ = Eigen::Vector2d::Zero();
    x2_prev_ = omega_m0;
    first_ = true;
  }
  Command update(const Measurement& m, const RefSample& r) noexcept override {
    Command c;
    double x1 = 0.0, x2 = 0.0;
    if (full_order_) {
      // current estimator: correct the prediction with y_k
      Eigen::Vector2d xh = xpred_;
      if (m.theta_m_valid) {
        xh += L_ * (m.theta_m - xpred_(0));
      } else {
        c.result = ControlResult::kStaleAngle;
      }
      x1 = xh(0);
      x2 = xh(1);
    } else {
      // reduced order: x1 = y; x̂2_k = φ22 x̂2_{k−1} + Γ2 w + l_d (y_k − y_{k−1} − φ12 x̂2_{k−1} − Γ1 w)
      const double y = m.theta_m_valid ? m.theta_m : y_prev_ + Phi_(0, 1) * x2_prev_ + Gam_.row(0).dot(w_prev_);
      if (!m.theta_m_valid) c.result = ControlResult::kStaleAngle;
      if (first_) {
        x2 = x2_prev_;
      } else {
        const double pred2 = Phi_(1, 1) * x2_prev_ + Gam_.row(1).dot(w_prev_);
        const double innov = y - y_prev_ - Phi_(0, 1) * x2_prev_ - Gam_.row(0).dot(w_prev_);
        x2 = pred2 + L_(1) * innov;
      }
      x1 = y;
      y_prev_ = y;
    }
    first_ = false;
    const double e1 = x1 - r.x1, e2 = x2 - r.x2;
    const double rho = design_.rho_fn(x1, x2, r);
    const RobustTerm rt = robust_term(design_, eps_, e1, e2, rho);
    const double u = -(design_.K(0) * e1 + design_.K(1) * e2) + design_.rho_fn.feedforward(r) + rt.p;
    c.u_unsat = u;
    c.u_c = clip(u, design_.u_c_max, c.result);
    const double g2 = load_(x1, x2);
    w_prev_ = Eigen::Vector2d(c.u_c, g2);
    x2_prev_ = x2;
    xpred_ = Phi_ * Eigen::Vector2d(x1, x2) + Gam_ * w_prev_;  // prediction for the next period
    c.xhat1 = x1;
    c.xhat2 = x2;
    c.mu = rt.mu;
    c.p = rt.p;
    c.rho = rho;
    return c;
  }

 private:
  NominalLoad load_;
  double eps_ = 0.0;
  bool full_order_ = true;
  Eigen::Matrix2d Phi_ = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d Gam_ = Eigen::Matrix2d::Zero();
  Eigen::Vector2d L_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d xpred_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d w_prev_ = Eigen::Vector2d::Zero();
  double y_prev_ = 0.0, x2_prev_ = 0.0;
  bool first_ = true;
};

}  // namespace

std::unique_ptr<Controller> make_controller(const Design& design) {
  switch (design.kind) {
    case ControllerKind::kPid: return std::unique_ptr<Controller>(new PidController(design));
    case ControllerKind::kRobustFullState: return std::unique_ptr<Controller>(new RobustFullStateController(design));
    case ControllerKind::kRobustOutput: return std::unique_ptr<Controller>(new RobustOutputController(design));
    case ControllerKind::kRobustObserver: {
      const plant::LoadParams& ln = design.observer().load_nominal;
      NominalLoad nl;
      nl.model = ln.model;
      nl.d = ln.d;
      nl.rho_f = ln.rho_f;
      nl.A_R = ln.A_R;
      nl.U = ln.U;
      nl.c1 = design.c1;
      nl.gear = design.gear;
      return std::unique_ptr<Controller>(new RobustObserverController(design, nl));
    }
  }
  throw DesignError("make_controller: unknown controller kind");
}

std::unique_ptr<Controller> make_controller(const std::string& name, const plant::PlantParams& plant,
                                            const ParamMap& params, double control_period,
                                            const std::optional<Reference>& reference) {
  return make_controller(make_design(name, plant, params, control_period, reference));
}

}  // namespace finhil::controller
