#pragma once
// finhil::bench — the telemetry of a controller the bench did not start (an external controller,
// docs/controller-contract.md): reconstructed from the run's CAN log, one sample per control tick k —
// u_c from the controller's AMP_CMD answering tick k (Amp_Tick), the measurement from POT/TACH of tick k, the
// reference x^d from the plan's definition (what FIN_CMD carried, unquantised). Controller internals (x̂, μ,
// p, ρ) are not on the bus: NaN. A tick without its own answer keeps the previous command (ZOH, as the
// actuator holds it) with flags bit 0 (stale) set.
#include <cstddef>
#include <filesystem>
#include <vector>

#include <finhil/msg/finhil.h>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

struct BusTelemetryStats {
  std::size_t answered_ticks = 0;  ///< ticks with an AMP_CMD answering exactly that tick
  std::size_t held_ticks = 0;      ///< ticks after the first answer without their own (ZOH, flagged stale)
  std::size_t bad_amp_frames = 0;  ///< AMP_CMD frames that failed decoding / the E2E CRC
};

/// Throws std::runtime_error naming the file when the log cannot be read or the plan's card/reference is bad.
[[nodiscard]] std::vector<msg::TelemetrySample> telemetry_from_can_log(const std::filesystem::path& can_log,
                                                                       const RunSpec& run, BusTelemetryStats* stats);

}  // namespace finhil::bench
