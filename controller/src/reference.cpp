#include "finhil/controller/reference.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

namespace finhil::controller {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

[[noreturn]] void bad(const char* field, double v, const char* why) {
  throw DesignError(std::string("reference: field '") + field + "': value '" + num(v) + "': " + why);
}

// Quintic smoothstep s(τ) on [0,1] and its derivatives with respect to t for a transition of duration D.
struct S3 {
  double s, ds, dds;
};
inline S3 smooth(double tau_t, double D) noexcept {
  if (tau_t <= 0.0) return {0.0, 0.0, 0.0};
  if (tau_t >= D) return {1.0, 0.0, 0.0};
  const double x = tau_t / D, x2 = x * x, x3 = x2 * x;
  return {x3 * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - 2.0 * x + x2) / D,
          60.0 * x * (1.0 - 3.0 * x + 2.0 * x2) / (D * D)};
}
}  // namespace

const char* to_string(RefKind k) noexcept {
  switch (k) {
    case RefKind::kConstant: return "constant";
    case RefKind::kSine: return "sine";
    case RefKind::kStep: return "step";
    case RefKind::kChirp: return "chirp";
    case RefKind::kSquare: return "square";
    case RefKind::kTrapezoid: return "trapezoid";
    case RefKind::kTable: return "table";
  }
  return "?";
}
const char* to_string(RefAxis a) noexcept { return a == RefAxis::kFin ? "fin" : "motor"; }

RefKind parse_ref_kind(const std::string& s) {
  for (RefKind k : {RefKind::kConstant, RefKind::kSine, RefKind::kStep, RefKind::kChirp, RefKind::kSquare,
                    RefKind::kTrapezoid, RefKind::kTable})
    if (s == to_string(k)) return k;
  throw DesignError("reference: kind '" + s + "' unknown (constant|sine|step|chirp|square|trapezoid|table)");
}
RefAxis parse_ref_axis(const std::string& s) {
  if (s == "fin") return RefAxis::kFin;
  if (s == "motor") return RefAxis::kMotor;
  throw DesignError("reference: axis '" + s + "' unknown (fin|motor)");
}

double peak_abs_on_axis(const Reference& ref) noexcept {
  if (ref.kind == RefKind::kTable) {  // monotone Hermite: no overshoot between the points
    double m = 0.0;
    for (double v : ref.table_value_rad) m = std::max(m, std::abs(v + ref.offset_rad));
    return m;
  }
  return std::abs(ref.offset_rad) + (ref.kind == RefKind::kConstant ? 0.0 : std::abs(ref.amplitude_rad));
}

double peak_abs_fin(const Reference& ref, double gear) noexcept {
  const double p = peak_abs_on_axis(ref);
  return ref.axis == RefAxis::kMotor ? p * gear : p;
}

Reference paper_reference(RefAxis axis) {
  Reference r;
  r.kind = RefKind::kSine;
  r.axis = axis;
  r.amplitude_rad = 5.0 * std::numbers::pi / 180.0;
  r.frequency_hz = 3.0;
  return r;
}

ReferenceGenerator::ReferenceGenerator(Reference ref, double gear) : ref_(std::move(ref)), gear_(gear) {
  if (!(gear > 0.0) || !std::isfinite(gear)) bad("gear", gear, "must be > 0");
  scale_ = ref_.axis == RefAxis::kFin ? 1.0 / gear : 1.0;
  for (auto [f, v] : {std::pair{"amplitude_rad", ref_.amplitude_rad}, {"offset_rad", ref_.offset_rad},
                      {"frequency_hz", ref_.frequency_hz}, {"frequency_end_hz", ref_.frequency_end_hz},
                      {"phase_rad", ref_.phase_rad}, {"t_start_s", ref_.t_start_s}, {"ramp_s", ref_.ramp_s},
                      {"hold_s", ref_.hold_s}, {"sweep_s", ref_.sweep_s}})
    if (!std::isfinite(v)) bad(f, v, "must be finite");
  if (ref_.ramp_s < 0.0) bad("ramp_s", ref_.ramp_s, "must be >= 0");
  if (ref_.hold_s < 0.0) bad("hold_s", ref_.hold_s, "must be >= 0");
  switch (ref_.kind) {
    case RefKind::kSine:
    case RefKind::kSquare:
      if (!(ref_.frequency_hz > 0.0)) bad("frequency_hz", ref_.frequency_hz, "must be > 0 for sine/square");
      break;
    case RefKind::kChirp:
      if (!(ref_.frequency_hz > 0.0)) bad("frequency_hz", ref_.frequency_hz, "chirp start frequency must be > 0");
      if (!(ref_.frequency_end_hz > 0.0)) bad("frequency_end_hz", ref_.frequency_end_hz, "must be > 0");
      if (!(ref_.sweep_s > 0.0)) bad("sweep_s", ref_.sweep_s, "chirp sweep duration must be > 0");
      break;
    case RefKind::kTrapezoid:
      if (!(ref_.ramp_s > 0.0)) bad("ramp_s", ref_.ramp_s, "trapezoid ramp time must be > 0");
      break;
    case RefKind::kTable: {
      const auto& t = ref_.table_t_s;
      const auto& y = ref_.table_value_rad;
      if (t.size() != y.size()) bad("table_value_rad", static_cast<double>(y.size()), "size differs from table_t_s");
      if (t.size() < 2) bad("table_t_s", static_cast<double>(t.size()), "needs at least 2 samples");
      for (std::size_t i = 0; i < t.size(); ++i) {
        if (!std::isfinite(t[i]) || !std::isfinite(y[i])) bad("table", static_cast<double>(i), "non-finite sample");
        if (i > 0 && !(t[i] > t[i - 1])) bad("table_t_s", t[i], "times must be strictly increasing");
      }
      // Fritsch–Carlson monotone tangents.
      const std::size_t n = t.size();
      std::vector<double> delta(n - 1);
      for (std::size_t i = 0; i + 1 < n; ++i) delta[i] = (y[i + 1] - y[i]) / (t[i + 1] - t[i]);
      slopes_.assign(n, 0.0);
      slopes_[0] = delta[0];
      slopes_[n - 1] = delta[n - 2];
      for (std::size_t i = 1; i + 1 < n; ++i)
        slopes_[i] = (delta[i - 1] * delta[i] <= 0.0) ? 0.0 : 0.5 * (delta[i - 1] + delta[i]);
      for (std::size_t i = 0; i + 1 < n; ++i) {
        if (delta[i] == 0.0) {
          slopes_[i] = slopes_[i + 1] = 0.0;
          continue;
        }
        const double a = slopes_[i] / delta[i], b = slopes_[i + 1] / delta[i];
        const double h = a * a + b * b;
        if (h > 9.0) {
          const double tau = 3.0 / std::sqrt(h);
          slopes_[i] = tau * a * delta[i];
          slopes_[i + 1] = tau * b * delta[i];
        }
      }
      break;
    }
    default: break;
  }
  edge_ = ref_.ramp_s > 0.0 ? ref_.ramp_s : kDefaultEdge;
  if (ref_.kind == RefKind::kSquare) {
    const double half = 0.5 / ref_.frequency_hz;
    if (ref_.ramp_s <= 0.0) edge_ = std::min(kDefaultEdge, half / 2.0);
    if (edge_ > half) bad("ramp_s", ref_.ramp_s, "square edge time must be <= half the period");
  }
}

RefSample ReferenceGenerator::on_axis(double t) const noexcept {
  const double A = ref_.amplitude_rad, off = ref_.offset_rad;
  RefSample r{off, 0.0, 0.0};
  switch (ref_.kind) {
    case RefKind::kConstant: break;
    case RefKind::kSine: {
      const double w = kTwoPi * ref_.frequency_hz, ph = w * t + ref_.phase_rad;
      r = {off + A * std::sin(ph), A * w * std::cos(ph), -A * w * w * std::sin(ph)};
      break;
    }
    case RefKind::kStep: {
      const S3 s = smooth(t - ref_.t_start_s, edge_);
      r = {off + A * s.s, A * s.ds, A * s.dds};
      break;
    }
    case RefKind::kChirp: {
      const double f0 = ref_.frequency_hz, f1 = ref_.frequency_end_hz, Ts = ref_.sweep_s;
      const double tau = t - ref_.t_start_s;
      double ph = ref_.phase_rad, w = 0.0, wd = 0.0;  // phase, its rate and acceleration
      if (tau <= 0.0) {
        ph = ref_.phase_rad;
      } else if (tau <= Ts) {
        const double k = (f1 - f0) / Ts;
        ph = ref_.phase_rad + kTwoPi * (f0 * tau + 0.5 * k * tau * tau);
        w = kTwoPi * (f0 + k * tau);
        wd = kTwoPi * k;
      } else {
        ph = ref_.phase_rad + kTwoPi * (0.5 * (f0 + f1) * Ts + f1 * (tau - Ts));
        w = kTwoPi * f1;
      }
      const double s = std::sin(ph), c = std::cos(ph);
      r = {off + A * s, A * w * c, A * (wd * c - w * w * s)};
      break;
    }
    case RefKind::kSquare: {
      const double period = 1.0 / ref_.frequency_hz, half = 0.5 * period;
      double tau = std::fmod(t + ref_.phase_rad / (kTwoPi * ref_.frequency_hz), period);
      if (tau < 0.0) tau += period;
      if (tau < half) {
        const S3 s = smooth(tau, edge_);
        r = {off - A + 2.0 * A * s.s, 2.0 * A * s.ds, 2.0 * A * s.dds};
      } else {
        const S3 s = smooth(tau - half, edge_);
        r = {off + A - 2.0 * A * s.s, -2.0 * A * s.ds, -2.0 * A * s.dds};
      }
      break;
    }
    case RefKind::kTrapezoid: {
      const double t0 = ref_.t_start_s, D = ref_.ramp_s, t2 = t0 + D + ref_.hold_s;
      const S3 up = smooth(t - t0, D), dn = smooth(t - t2, D);
      r = {off + A * (up.s - dn.s), A * (up.ds - dn.ds), A * (up.dds - dn.dds)};
      break;
    }
    case RefKind::kTable: {
      const auto& ts = ref_.table_t_s;
      const auto& ys = ref_.table_value_rad;
      if (t <= ts.front()) {
        r = {ys.front() + off, 0.0, 0.0};
        break;
      }
      if (t >= ts.back()) {
        r = {ys.back() + off, 0.0, 0.0};
        break;
      }
      const auto it = std::upper_bound(ts.begin(), ts.end(), t);
      const std::size_t i = static_cast<std::size_t>(it - ts.begin()) - 1;
      const double h = ts[i + 1] - ts[i], x = (t - ts[i]) / h, x2 = x * x, x3 = x2 * x;
      const double y0 = ys[i], y1 = ys[i + 1], m0 = slopes_[i] * h, m1 = slopes_[i + 1] * h;
      const double v = (2 * x3 - 3 * x2 + 1) * y0 + (x3 - 2 * x2 + x) * m0 + (-2 * x3 + 3 * x2) * y1 + (x3 - x2) * m1;
      const double dv = (6 * x2 - 6 * x) * y0 + (3 * x2 - 4 * x + 1) * m0 + (-6 * x2 + 6 * x) * y1 + (3 * x2 - 2 * x) * m1;
      const double ddv = (12 * x - 6) * y0 + (6 * x - 4) * m0 + (-12 * x + 6) * y1 + (6 * x - 2) * m1;
      r = {v + off, dv / h, ddv / (h * h)};
      break;
    }
  }
  return r;
}

RefSample ReferenceGenerator::motor(double t) const noexcept {
  const RefSample a = on_axis(t);
  return {a.x1 * scale_, a.x2 * scale_, a.x2_dot * scale_};
}

double ReferenceGenerator::natural_horizon() const noexcept {
  switch (ref_.kind) {
    case RefKind::kSine:
    case RefKind::kSquare: return std::max(1.0, 1.0 / ref_.frequency_hz);
    case RefKind::kChirp: return std::max(0.0, ref_.t_start_s) + ref_.sweep_s + 0.5;
    case RefKind::kStep: return std::max(0.0, ref_.t_start_s) + edge_ + 0.5;
    case RefKind::kTrapezoid: return std::max(0.0, ref_.t_start_s) + 2 * ref_.ramp_s + ref_.hold_s + 0.5;
    case RefKind::kTable: return ref_.table_t_s.back() + 0.5;
    case RefKind::kConstant: return 1.0;
  }
  return 1.0;
}

}  // namespace finhil::controller
