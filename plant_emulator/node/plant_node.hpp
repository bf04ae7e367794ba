#pragma once
// finhil-plant: the plant emulator node (docs/nodes.md). It stands in for the fin actuator's ECU on the CAN
// bus — pot/tach/status/heartbeat frames out, amplifier frames in — and publishes ground truth on DDS.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include <finhil/dds/node_cli.hpp>
#include <finhil/dds/node_host.hpp>
#include <finhil/hil_io/rt/node_counters.hpp>

namespace finhil::plant_node {

/// Node-specific settings (config file keys under `plant.` / `safety.`; docs/nodes.md).
struct PlantNodeOptions {
  double watchdog_s = 0.02;            ///< safety.watchdog_s: used when the plan's watchdog_s is 0
  double over_current_A = 60.0;        ///< safety.over_current_A: |i_a| above → safe state (latched)
  double lockstep_timeout_factor = 50; ///< plant.lockstep_timeout_factor: wall timeout = factor × watchdog
  std::size_t truth_batch = 100;       ///< plant.truth_batch: TruthSamples per TruthBatch
  double publish_period_s = 0.01;      ///< plant.publish_period_s: DDS hand-off drain period
  double start_lead_s = 0.0;           ///< real time: extra delay added to the START time (0)
  /// plant.rt_answer_window_s: real time, how long after tick k's sensor frames the cycle waits for the
  /// amplifier frame answering them (applied at its arrival); never past the next tick's deadline − 100 µs.
  double rt_answer_window_s = 8e-4;
  /// plant.stop_grace_s: real time, after a stop request the plant keeps streaming until the controller disabled
  /// the amplifier or the watchdog tripped; a controller that still enables it this long after is overruled.
  double stop_grace_s = 0.2;
  /// plant.peer_timeout_s: lockstep, no frame of the controller (AMP_CMD or HB_CONTROLLER) for this long (wall
  /// clock) once it has answered a tick → the controller is lost: safe state at once (not the lockstep timeout).
  double peer_timeout_s = 0.06;
  /// realtime.defaults / --no-realtime-defaults: real-time runs request SCHED_FIFO 80 + mlockall (true).
  bool realtime_defaults = true;
};

/// Config-file keys of finhil-plant beyond the common ones.
[[nodiscard]] const std::set<std::string>& plant_config_keys();
/// Reads the plant keys from the (already loaded) config file. Throws dds::ConfigError.
[[nodiscard]] PlantNodeOptions plant_options_from(const dds::NodeConfigFile& f);

class PlantNode final : public dds::NodeBehaviour {
 public:
  PlantNode(dds::Participant& participant, const dds::NodeCommonOptions& common, const PlantNodeOptions& opt);
  ~PlantNode() override;

  std::string validate(const msg::Plan& plan) override;
  void arm(const msg::Plan& plan) override;
  dds::RunReport run(const dds::RunContext& ctx) override;
  void disarm() noexcept override;
  void fill_status(msg::NodeStatus& s) override;

  struct Run;  // everything built at ARM (internal)

 private:
  dds::Participant& participant_;
  dds::NodeCommonOptions common_;
  PlantNodeOptions opt_;
  std::unique_ptr<dds::TruthWriter> truth_writer_;
  std::unique_ptr<Run> run_;
  bool realtime_configured_ = false;
  std::mutex realtime_mu_;        // realtime_refused_: written at the first real-time run, read by fill_status
  std::string realtime_refused_;  // the real-time setup steps refused (NodeStatus.realtime)

  hil_io::rt::NodeCounters counters_;  // written by the cycle, read by the status thread
};

}  // namespace finhil::plant_node
