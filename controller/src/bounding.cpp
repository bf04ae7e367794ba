#include "finhil/controller/bounding.hpp"

#include <algorithm>
#include <cmath>

namespace finhil::controller {

const char* to_string(Lumping l) noexcept { return l == Lumping::kPaper ? "paper" : "feedforward"; }

const char* to_string(ControlResult r) noexcept {
  switch (r) {
    case ControlResult::kOk: return "ok";
    case ControlResult::kSaturated: return "saturated";
    case ControlResult::kStaleAngle: return "stale_angle";
    case ControlResult::kNoVelocity: return "no_velocity";
  }
  return "?";
}

BoundingFunction::BoundingFunction(const plant::PlantParams& plant, Lumping lumping, double margin, double extra)
    : model_(plant.load.model),
      box_(plant.box),
      q_(0.5 * plant.load.rho_f * plant.load.A_R),
      a1_(plant.a1()),
      b1_(plant.b1()),
      c1_(plant.c1()),
      gear_(plant.gear()),
      lumping_(lumping),
      margin_(margin),
      extra_(extra) {}

namespace {
inline Interval scale(double lo, double hi, double x) noexcept {  // [lo,hi]·x
  const double a = lo * x, b = hi * x;
  return a <= b ? Interval{a, b} : Interval{b, a};
}
}  // namespace

Interval BoundingFunction::load_torque_range(double th, double thd) const noexcept {
  Interval c{0.0, 0.0};
  auto add = [&c](Interval t) {
    c.lo += t.lo;
    c.hi += t.hi;
  };
  if (model_ == plant::LoadModel::kEq14) {
    add(scale(box_.d_min[0], box_.d_max[0], th));
    add(scale(box_.d_min[1], box_.d_max[1], th * th * th));
  } else {
    add(scale(box_.d_min[0], box_.d_max[0], th));
    add(scale(box_.d_min[1], box_.d_max[1], th * th));
    add(scale(box_.d_min[2], box_.d_max[2], thd));
    add(scale(box_.d_min[3], box_.d_max[3], thd * thd));
    add(Interval{box_.d_min[4], box_.d_max[4]});
  }
  const double u2lo = box_.U_min * box_.U_min, u2hi = box_.U_max * box_.U_max;
  const double lo = std::min(c.lo * u2lo, c.lo * u2hi), hi = std::max(c.hi * u2lo, c.hi * u2hi);
  return Interval{q_ * lo, q_ * hi};
}

double BoundingFunction::known_term(const RefSample& r) const noexcept {
  return lumping_ == Lumping::kPaper ? a1_ * r.x2 - r.x2_dot : 0.0;
}

double BoundingFunction::feedforward(const RefSample& r) const noexcept {
  return lumping_ == Lumping::kFeedforward ? (r.x2_dot - a1_ * r.x2) / b1_ : 0.0;
}

double BoundingFunction::max_abs_e(double x1, double x2, const RefSample& r) const noexcept {
  const Interval T = load_torque_range(gear_ * x1, gear_ * x2);
  const double k = known_term(r);
  return std::max(std::abs(k + c1_ * T.lo), std::abs(k + c1_ * T.hi)) / b1_;
}

double BoundingFunction::operator()(double x1, double x2, const RefSample& r) const noexcept {
  return margin_ * max_abs_e(x1, x2, r) + extra_;
}

BoundingFunction::Lipschitz2 BoundingFunction::lipschitz_components(double th_lim, double thd_lim) const noexcept {
  auto amax = [](double lo, double hi) { return std::max(std::abs(lo), std::abs(hi)); };
  double Lth = 0.0, Lthd = 0.0;  // sup |∂C_Q/∂θ_L|, sup |∂C_Q/∂θ̇_L| over the box and region
  if (model_ == plant::LoadModel::kEq14) {
    Lth = amax(box_.d_min[0], box_.d_max[0]) + 3.0 * amax(box_.d_min[1], box_.d_max[1]) * th_lim * th_lim;
  } else {
    Lth = amax(box_.d_min[0], box_.d_max[0]) + 2.0 * amax(box_.d_min[1], box_.d_max[1]) * th_lim;
    Lthd = amax(box_.d_min[2], box_.d_max[2]) + 2.0 * amax(box_.d_min[3], box_.d_max[3]) * thd_lim;
  }
  // |Δe| ≤ |c1|/b1 · q U_max² · (Lθ |Δθ_L| + Lθ̇ |Δθ̇_L|), Δθ_L = gear x̃1, Δθ̇_L = gear x̃2
  const double k = margin_ * std::abs(c1_) / b1_ * q_ * box_.U_max * box_.U_max * gear_;
  return {k * Lth, k * Lthd};
}

double BoundingFunction::lipschitz(double th_lim, double thd_lim) const noexcept {
  const Lipschitz2 l = lipschitz_components(th_lim, thd_lim);
  return std::hypot(l.a, l.b);  // Cauchy–Schwarz: a|x1| + b|x2| ≤ √(a²+b²) ‖x̃‖
}

}  // namespace finhil::controller
