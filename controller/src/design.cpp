// make_design: the plant coefficients of the motor model, then the design of the chosen controller
// (design_pid.cpp, design_full_state.cpp, design_output.cpp, design_observer.cpp; shared parts in
// design_params.cpp), then the check that every given parameter was used.
#include "finhil/controller/design.hpp"

#include <cmath>

#include "design_internal.hpp"

namespace finhil::controller {

void Design::throw_missing_part(const char* name) const {
  throw DesignError("design of '" + controller + "' (" + to_string(kind) + ") has no " + name +
                    " part (pid: pid; robust_full_state: full_state; robust_output: output; robust_observer: "
                    "full_state and observer)");
}

Design make_design(const std::string& controller, const plant::PlantParams& plant, const ParamMap& params,
                   double control_period, const std::optional<Reference>& reference, CertificateStore* store) {
  using detail::num;
  Design d;
  d.controller = controller;
  d.kind = parse_controller_kind(controller);
  if (!(control_period > 0.0) || !std::isfinite(control_period))
    throw DesignError(controller + ": control period '" + num(control_period) + "' must be > 0");
  d.control_period = control_period;
  d.I_eq = plant.I_eq();
  d.a1 = plant.a1();
  d.b1 = plant.b1();
  d.c1 = plant.c1();
  d.gear = plant.gear();
  d.u_c_max = plant.u_c_max;
  if (!(d.b1 > 0.0) || !(d.a1 < 0.0))
    throw DesignError(controller + ": plant gives a1 = " + num(d.a1) + ", b1 = " + num(d.b1) +
                      " (need a1 < 0 < b1: check K_t, K_e, K_a, R_c, inertias)");
  d.A << 0.0, 1.0, 0.0, d.a1;
  d.B << 0.0, d.b1;
  const ReferenceGenerator ref(reference ? *reference : paper_reference(RefAxis::kMotor), d.gear);
  detail::Params P(controller, params, d.params);

  switch (d.kind) {
    case ControllerKind::kPid: detail::design_pid(P, d, plant, ref); break;
    case ControllerKind::kRobustFullState: detail::design_full_state(P, d, plant, ref, store); break;
    case ControllerKind::kRobustOutput: detail::design_output(P, d, plant, ref, store); break;
    case ControllerKind::kRobustObserver: detail::design_observer(P, d, plant, ref, store); break;
  }
  P.check_unknown();
  return d;
}

}  // namespace finhil::controller
