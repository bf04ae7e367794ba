#pragma once
// finhil::bench — `finhil controller probe PROFILE`: a conformance check of a live controller against
// docs/controller-contract.md. Phase 1 listens (heartbeat, no AMP_CMD enable without an actuator); phase 2
// PLAYS THE ACTUATOR in lockstep for a few hundred ticks (HB_ACTUATOR, ACT_STATUS Disabled, POT/TACH/FIN_CMD,
// SYNC(k)) and checks every answer; phase 3 stops and checks the controller leaves the amplifier disabled.
// Phase 2 transmits actuator frames: never run it on a bus with a real actuator (use --passive there).
#include <ostream>
#include <string>
#include <vector>

#include "finhil/bench/controller_profile.hpp"

namespace finhil::bench {

struct ControllerProbeOptions {
  std::string bus;             ///< "" = the profile's bus (an external profile with bus: slot needs one)
  double listen_s = 1.0;       ///< phase 1
  int lockstep_ticks = 400;    ///< phase 2 (0 = skip: --passive)
  double period_s = 1e-3;
  double gear = 0.01;          ///< θ_L / θ_m of the simulated actuator (reference card)
  double idle_s = 1.5;         ///< phase 3: the controller must send Amp_Enable = 0 (or nothing) within this
};

struct ControllerProbeCheck {
  std::string id;      ///< K1…K8
  std::string what;
  bool passed = false;
  std::string detail;
};

struct ControllerProbeReport {
  std::vector<ControllerProbeCheck> checks;
  [[nodiscard]] bool ok() const noexcept;
};

/// Runs the probe. Throws std::invalid_argument / std::runtime_error when the bus cannot be opened.
[[nodiscard]] ControllerProbeReport probe_controller(const ControllerProfile& p, const ControllerProbeOptions& o);
void print_controller_probe(const ControllerProbeReport& r, std::ostream& out);

}  // namespace finhil::bench
