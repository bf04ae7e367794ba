#pragma once
// finhil-controller's per-run computation without DDS or a bus: the controller built from a plan, the decoding
// of the received CAN frames into the latest measurement, and one control cycle (controller update, safety
// gate, AMP_CMD frame, telemetry row). The node (controller_node.cpp) feeds it frames from the bus and sends
// its frames; `finhil replay --controller` (bench/replay.hpp) feeds it the frames of a recorded can.log and
// compares its frames with the recorded ones. Same code, so a replayed cycle is the node's cycle.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <finhil/controller/controller.hpp>
#include <finhil/controller/design.hpp>
#include <finhil/controller/reference.hpp>
#include <finhil/hil_io/bus.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/hil_io/e2e.hpp>
#include <finhil/hil_io/interlocks.hpp>
#include <finhil/msg/finhil.h>
#include <finhil/plant/plant_params.hpp>

namespace finhil::controller_node {

class SafetyGate;

/// Everything the node builds from a plan before a run (validate / ARM), bus excepted.
struct ControllerSetup {
  msg::Plan plan;
  plant::PlantParams card;  // the design model: the card's nominal values (overrides are the plant's secret)
  controller::Design design;
  std::unique_ptr<controller::Controller> controller;
  std::unique_ptr<controller::ReferenceGenerator> reference;
  std::string design_json;
  bool rho_recorded = false;  // telemetry rho: a built-in with a bounding function, or a plugin reporting one
  bool ref_from_fin_cmd = false;  // param reference_source=fin_cmd: the reference is FIN_CMD, like an ECU
  bool lockstep = true;
  double T = 1e-3;
  std::uint64_t N = 0;
  std::string can_uri;
};

/// Builds the controller, its design (JSON as published on finhil/design) and the reference of plan `p`.
/// `default_can_uri`: the node's bus when the plan names none. Throws std::invalid_argument "plan.FIELD: why".
[[nodiscard]] ControllerSetup build_setup(const msg::Plan& p, const std::string& default_can_uri);

/// The acceptance filters of the node's bus: only the frames this controller may use reach it (no tachometer
/// for output / observer controllers, FIN_CMD only with reference_source=fin_cmd).
[[nodiscard]] std::vector<hil_io::IdFilter> input_filters(const ControllerSetup& s);

/// One telemetry sample of the node (trivially copyable: the node's SPSC ring).
struct TelemetryRow {
  double t_s, u_c, y_theta_m, y_omega_m, xd1, xd2, xd2_dot, xhat1, xhat2, mu, p, rho;
  std::uint32_t compute_ns, flags;
};

/// The controller's view of the bus in one run: the contract receiver + the latest measurement.
struct CycleInputs {
  ControllerSetup& setup;
  bool pot_from_counts;  // controller.pot_source: counts (card calibration) | angle (frame's)
  hil_io::ContractReceiver rx;
  bool use_tach;
  // fresh since the last control cycle
  bool pot_fresh = false, tach_fresh = false, e2e_error = false;
  std::uint16_t pot_tick = 0;
  controller::Measurement meas{};
  bool sync_seen = false;
  std::uint32_t sync_tick = 0;
  controller::RefSample fin_ref{};  // the latest FIN_CMD on the motor side (x2_dot: difference of rates)
  std::uint16_t fin_tick = 0;
  bool fin_have = false;
  std::uint64_t rx_n = 0, tach_seen = 0;
  SafetyGate* gate = nullptr;  // sees every classified frame
  /// Declared sensors (an external actuator's profile): its calibration and pot source replace the card's.
  const hil_io::SafetyConfig* declared = nullptr;

  CycleInputs(ControllerSetup& s, bool pot_counts);
  /// One received frame (accepted by input_filters). now_ns: the node's clock (unused by the gate in lockstep).
  void on_frame(const hil_io::CanFrame& f, std::int64_t now_ns) noexcept;  // real-time
};

/// What one control cycle produced: the AMP_CMD frame to send and the telemetry row (compute_ns = 0: the
/// caller times the cycle including its send).
struct CycleOutput {
  hil_io::CanFrame frame;
  TelemetryRow row;
};

/// One control cycle for tick k on the inputs received so far (the same code in both time modes).
/// `answer_tick`: the tick echoed in AMP_CMD. Clears the inputs' freshness flags.
[[nodiscard]] CycleOutput control_cycle(CycleInputs& in, SafetyGate& gate, hil_io::AliveCounter& amp_counter,
                                        std::uint64_t k, std::uint16_t answer_tick) noexcept;  // real-time

}  // namespace finhil::controller_node
