#pragma once
// finhil::bench — what a run's CAN log tells about the actuator's timing and state, from the bench's passive
// listener's stamps (can.log: real time CLOCK_REALTIME receive stamps, lockstep simulated time):
//  * the loop latency: AMP_CMD of tick k on the bus → the application the actuator reports in ACT_APPLIED
//    (the first frame echoing k's Amp_Tick and Amp_Counter, minus its Ap_Age);
//  * the fault resets: Amp_FaultReset commands sent to an actuator in Fault, which fault, and how long until
//    it reported Disabled.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <finhil/hil_io/can_frame.hpp>

namespace finhil::bench {

/// Loop latency of one run (docs/actuator-contract.md §Loop latency). NaN statistics: nothing echoed.
struct LoopLatency {
  std::uint64_t commands = 0;     ///< AMP_CMD frames that pass the codec's E2E CRC/counter check
  std::uint64_t echo_frames = 0;  ///< usable ACT_APPLIED frames (0: the actuator does not echo)
  std::uint64_t echoed = 0;       ///< commands matched by an ACT_APPLIED (a command replaced before the
                                  ///< actuator's next frame is never echoed: not an error)
  double p50_ms = std::numeric_limits<double>::quiet_NaN();
  double p99_ms = std::numeric_limits<double>::quiet_NaN();
  double max_ms = std::numeric_limits<double>::quiet_NaN();
  [[nodiscard]] bool measured() const noexcept { return echoed > 0; }
};

/// One reset of a latched actuator Fault with Amp_FaultReset (the controller's pre-run, safety.fault_reset).
struct FaultReset {
  std::int64_t t_ns = 0;          ///< the first AMP_CMD with Amp_FaultReset = 1 (log time)
  std::string fault;              ///< the Fault the actuator reported before it: flags of its last ACT_STATUS
  std::uint64_t reset_frames = 0; ///< AMP_CMD frames with Amp_FaultReset = 1 of this episode
  double disabled_after_ms = std::numeric_limits<double>::quiet_NaN();  ///< → first ACT_STATUS Disabled (NaN: never)
  double enable_after_s = std::numeric_limits<double>::quiet_NaN();     ///< → first AMP_CMD with Amp_Enable = 1
};

struct BusTiming {
  LoopLatency latency;
  std::vector<FaultReset> fault_resets;
};

/// Analyses the frames in log order (timestamp_ns = the listener's stamp).
[[nodiscard]] BusTiming bus_timing(const std::vector<hil_io::CanFrame>& frames);
/// The same over a candump log; throws std::runtime_error naming the file when it cannot be read.
[[nodiscard]] BusTiming bus_timing_from_can_log(const std::filesystem::path& can_log);

/// status.json's "loop_latency" and "fault_resets" (docs/records.md). "at" is the log stamp in UTC (lockstep:
/// the simulated-time log's start second + t).
[[nodiscard]] nlohmann::json loop_latency_json(const LoopLatency& l);
[[nodiscard]] nlohmann::json fault_resets_json(const std::vector<FaultReset>& v);

}  // namespace finhil::bench
