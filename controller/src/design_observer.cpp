// Robust observer-based controller, eqs. (53)–(66): the full-state design of eqs. (16)–(29) driven by a full-
// or reduced-order observer of the linearised plant (with the nominal load), discretised with ZOH.
#include <cmath>
#include <complex>
#include <numbers>

#include "design_certificate.hpp"
#include "design_internal.hpp"
#include "finhil/controller/linalg.hpp"

namespace finhil::controller::detail {

void design_observer(Params& P, Design& d, const plant::PlantParams& plant, const ReferenceGenerator& ref,
                     CertificateStore* store) {
  state_feedback_part(P, d, plant, ref);
  d.uses_tachometer = false;
  d.certificate = CertificateKind::kNone;
  ObserverPart& o = d.observer_part.emplace();
  o.load_nominal = plant.load;
  const std::string var = P.choice("variant", "full", {"full", "reduced"});
  o.variant = var == "full" ? ObserverVariant::kFullOrder : ObserverVariant::kReducedOrder;
  o.placement = P.choice("observer_placement", "poles", {"poles", "butterworth"});
  // Linearisation of g(x) = [0, c1 T_L(x)] at rest with the nominal load: ∂g2/∂x1, ∂g2/∂x2.
  const double qU2 = 0.5 * plant.load.rho_f * plant.load.A_R * plant.load.U * plant.load.U;
  const double dg1 = d.c1 * qU2 * plant.load.d[0] * d.gear;
  const double dg2 = plant.load.model == plant::LoadModel::kEq15 ? d.c1 * qU2 * plant.load.d[2] * d.gear : 0.0;
  Eigen::Matrix2d Alin = d.A;
  Alin(1, 0) += dg1;
  Alin(1, 1) += dg2;
  const double ratio = P.number("observer_ratio", 3.0);
  const double slow = std::max(std::abs(d.poles[0]), std::abs(d.poles[1]));
  Poles2 op{};
  if (P.has("observer_poles")) {
    op = parse_poles(P, "observer_poles");
    require_lhp(P, "observer_poles", P.raw("observer_poles"), op, "observer");
    P.record("observer_poles", P.raw("observer_poles"));
  } else if (o.placement == "butterworth") {
    const double r = P.number("observer_radius", ratio * slow);
    if (!(r > 0.0)) P.fail("observer_radius", num(r), "must be > 0");
    op = {std::polar(r, 0.75 * std::numbers::pi), std::polar(r, -0.75 * std::numbers::pi)};
    P.record("observer_poles", poles_str(op));
  } else {
    if (!(ratio > 0.0)) P.fail("observer_ratio", num(ratio), "must be > 0");
    op = {std::complex<double>(-ratio * slow, 0.0), std::complex<double>(-ratio * slow, 0.0)};
    P.record("observer_poles", poles_str(op));
  }
  const double T = d.control_period;
  const Discrete dzl = discretize_zoh(Alin, Eigen::MatrixXd(Eigen::Vector2d(0.0, 1.0)), T);
  const Eigen::Matrix2d Phil = dzl.Phi;
  if (o.variant == ObserverVariant::kFullOrder) {
    const Poles2 zp{std::exp(op[0] * T), std::exp(op[1] * T)};
    const Eigen::Vector2d M = place_observer(Phil, zp);  // eig(Φ − M C) = z_i, M = Φ L
    o.G_discrete = Phil.inverse() * M;
    o.poles = {op[0], op[1]};
    const auto chk = eig2(Alin - o.G * Eigen::RowVector2d(1.0, 0.0));
    for (const auto& z : chk)
      if (!(z.real() < 0.0)) throw DesignError(d.controller + ": observer placement failed (A - GC not Hurwitz)");
  } else {
    if (op[0].imag() != 0.0)
      P.fail("observer_poles", poles_str(op), "reduced-order observer has one real pole");
    const double wo = -op[0].real();
    o.G << 0.0, Alin(1, 1) + wo;  // continuous: ż = (a22 − l) x̂2 + b1 u + g2, z = x̂2 − l y → pole −wo
    o.G_discrete << 0.0, (Phil(1, 1) - std::exp(-wo * T)) / Phil(0, 1);
    o.poles = {op[0]};
  }
  // The sampled-data certificate of the loop that runs: tracking error + estimation error with the discrete
  // estimator as implemented (design_certificate.cpp, certificate_loops.cpp).
  const bool eps_given = P.has("epsilon");
  augmented_certificate(P, d, plant, ref, eps_given ? "epsilon" : "kappa", eps_given ? P.raw("epsilon") : d.params.at("kappa"),
                        store);
}

}  // namespace finhil::controller::detail
