#pragma once
// One interface for the four controllers of the paper. Construction (make_controller) may allocate and
// throw; update() is real-time: no allocation, no locks, no exceptions, no logging.
//
//   auto d   = make_design("robust_full_state", plant, {{"epsilon","0.01"}}, 1e-3);   // setup
//   auto ctl = make_controller(d);                                                     // setup
//   ctl->reset(theta_m0);                                                              // setup
//   Command c = ctl->update(measurement, ref.motor(t));                                // real-time, every Tc
#include <memory>
#include <string>

#include "finhil/controller/design.hpp"
#include "finhil/controller/types.hpp"

namespace finhil::controller {

class Controller {
 public:
  virtual ~Controller() = default;
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  /// One control cycle at the design's period with the latest measurement and the reference at m.t.
  /// Real-time: noexcept, no allocation. Invalid measurements are handled by result codes.
  [[nodiscard]] virtual Command update(const Measurement& m, const RefSample& ref) noexcept = 0;  // real-time

  /// Reset internal state (integrator, filters, observer) to rest at motor angle theta_m0.
  virtual void reset(double theta_m0 = 0.0, double omega_m0 = 0.0) noexcept = 0;

  /// True when the law reads Measurement::omega_m (robust_full_state; pid with use_tach=1).
  [[nodiscard]] bool uses_tachometer() const noexcept { return design_.uses_tachometer; }
  [[nodiscard]] const Design& design() const noexcept { return design_; }
  [[nodiscard]] double control_period() const noexcept { return design_.control_period; }
  [[nodiscard]] const std::string& name() const noexcept { return design_.controller; }

 protected:
  explicit Controller(Design d) : design_(std::move(d)) {}
  Design design_;
};

/// Build the controller for a computed design.
[[nodiscard]] std::unique_ptr<Controller> make_controller(const Design& design);

/// make_design + make_controller. Throws DesignError for unknown names or bad parameters.
[[nodiscard]] std::unique_ptr<Controller> make_controller(const std::string& name, const plant::PlantParams& plant,
                                                          const ParamMap& params, double control_period,
                                                          const std::optional<Reference>& reference = std::nullopt);

}  // namespace finhil::controller
