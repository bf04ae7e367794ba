#pragma once
// finhil-controller: the controller under test as a node (docs/nodes.md). It knows only the CAN contract
// and the plan: the same binary drives the plant emulator or a real actuator.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include <finhil/dds/node_cli.hpp>
#include <finhil/dds/node_host.hpp>
#include <finhil/hil_io/rt/node_counters.hpp>

namespace finhil::controller_node {

/// Node-specific settings (config keys under `controller.`; docs/nodes.md).
struct ControllerNodeOptions {
  bool pot_from_counts = true;        ///< controller.pot_source: counts (card calibration) | angle (frame's)
  double lockstep_timeout_s = 5.0;    ///< controller.lockstep_timeout_s: wall time without SYNC → run error
  /// controller.rt_trigger_timeout_s: real time, tick k's cycle starts on its sensor frames (or SYNC), at the
  /// latest this long after its deadline or when a later tick's frame arrives (then without a fresh sample;
  /// counted). Longer than a period: a late sample (a stalled actuator) is still waited for.
  double rt_trigger_timeout_s = 5e-3;
  bool realtime_defaults = true;      ///< realtime.defaults / --no-realtime-defaults: SCHED_FIFO 80 + mlockall
  std::size_t telemetry_batch = 100;  ///< controller.telemetry_batch
  double publish_period_s = 0.01;     ///< controller.publish_period_s
  // safety interlocks (docs/actuator-contract.md §9; the bench passes the actuator profile's limits)
  std::string safety_kv;                  ///< --safety: hil_io::to_kv() text ("" = hil_io::SafetyConfig defaults)
  bool safety_sensors_from_card = true;   ///< --safety-sensors card|declared: sensor ranges from the card or the KV
};

[[nodiscard]] const std::set<std::string>& controller_config_keys();
[[nodiscard]] ControllerNodeOptions controller_options_from(const dds::NodeConfigFile& f);

class ControllerNode final : public dds::NodeBehaviour {
 public:
  ControllerNode(dds::Participant& participant, const dds::NodeCommonOptions& common,
                 const ControllerNodeOptions& opt);
  ~ControllerNode() override;

  std::string validate(const msg::Plan& plan) override;
  void arm(const msg::Plan& plan) override;
  dds::RunReport run(const dds::RunContext& ctx) override;
  void disarm() noexcept override;
  void fill_status(msg::NodeStatus& s) override;

  struct Run;  // everything built at ARM (internal)

 private:
  dds::Participant& participant_;
  dds::NodeCommonOptions common_;
  ControllerNodeOptions opt_;
  std::unique_ptr<dds::TelemetryWriter> telemetry_writer_;
  std::unique_ptr<dds::DesignWriter> design_writer_;
  std::unique_ptr<Run> run_;
  bool realtime_configured_ = false;
  std::mutex realtime_mu_;        // realtime_refused_: written at the first real-time run, read by fill_status
  std::string realtime_refused_;  // the real-time setup steps refused (NodeStatus.realtime)
  void configure_realtime_once();  // on the cycle thread, before the first real-time run

  hil_io::rt::NodeCounters counters_;  // written by the cycle, read by the status thread
};

}  // namespace finhil::controller_node
