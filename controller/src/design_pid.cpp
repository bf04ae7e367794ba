// PID baseline: a third-order pole placement from the shared target pair and an integrator pole; no certificate.
#include <algorithm>
#include <cmath>
#include <complex>

#include "design_internal.hpp"

namespace finhil::controller::detail {

void design_pid(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref) {
  const Poles2 pair = target_poles(P);
  const double ratio = P.number("integrator_ratio", 1.0);
  if (!(ratio > 0.0)) P.fail("integrator_ratio", num(ratio), "must be > 0");
  const double slow = std::min(std::abs(pair[0]), std::abs(pair[1]));
  const std::complex<double> p3(-ratio * slow, 0.0);
  // (s − p1)(s − p2)(s − p3) = s³ + c2 s² + c1 s + c0  vs  s³ + (b1 kd − a1) s² + b1 kp s + b1 ki
  const std::complex<double> c2 = -(pair[0] + pair[1] + p3);
  const std::complex<double> c1 = pair[0] * pair[1] + pair[0] * p3 + pair[1] * p3;
  const std::complex<double> c0 = -(pair[0] * pair[1] * p3);
  PidPart& g = d.pid_part.emplace();
  g.kp = P.number("kp", c1.real() / d.b1);
  g.ki = P.number("ki", c0.real() / d.b1);
  g.kd = P.number("kd", (c2.real() + d.a1) / d.b1);
  const double wn = std::sqrt(std::abs((pair[0] * pair[1]).real()));
  g.deriv_tau = P.number("deriv_tau", std::max(d.control_period, 1.0 / (5.0 * wn)));
  g.use_tach = P.number("use_tach", 0.0) != 0.0;
  if (!(g.deriv_tau > 0.0)) P.fail("deriv_tau", num(g.deriv_tau), "must be > 0");
  if (!(g.kp >= 0.0 && g.ki >= 0.0 && g.kd >= 0.0))
    P.fail("kp/ki/kd", num(g.kp) + "/" + num(g.ki) + "/" + num(g.kd),
           "gains must be >= 0 (poles too slow for the motor's own damping?)");
  // Closed loop (ideal derivative) must be stable: Routh for s³ + α2 s² + α1 s + α0.
  const double a2 = d.b1 * g.kd - d.a1, al1 = d.b1 * g.kp, a0 = d.b1 * g.ki;
  if (!(a2 > 0 && al1 > 0 && a0 >= 0 && a2 * al1 > a0))
    P.fail("kp/ki/kd", num(g.kp) + "/" + num(g.ki) + "/" + num(g.kd), "closed loop is not Hurwitz (Routh)");
  g.poles = {pair[0], pair[1], p3};
  d.poles = pair;
  d.K << g.kp, g.kd;
  d.uses_tachometer = g.use_tach;
  make_bounding(P, d, plant);  // only reported (the PID does not use ρ)
  reference_ranges(d, ref);
  d.certificate = CertificateKind::kNone;
  d.certificate_note = "PID baseline: no certificate";
  d.spr_detail = "not applicable";
}

}  // namespace finhil::controller::detail
