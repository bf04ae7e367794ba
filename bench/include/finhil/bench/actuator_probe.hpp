#pragma once
// finhil::bench — the I/O side of actuator profiles: a passive pre-run probe of a bus and the
// `finhil bench run --dry-run` report. Never sends a frame; never enables an amplifier.
#include <ostream>
#include <string>
#include <vector>

#include "finhil/bench/actuator_profile.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/hil_io/interlocks.hpp"

namespace finhil::bench {

/// Listen on `uri` for `seconds` and evaluate the pre-run interlock checks with `cfg` (hil_io::SafetySupervisor).
/// Throws std::invalid_argument / std::runtime_error when the bus cannot be opened.
[[nodiscard]] hil_io::PreRunReport probe_pre_run(const std::string& uri, const hil_io::SafetyConfig& cfg,
                                                 double seconds);

/// Human-readable lines for a pre-run report ("  ok   bus_alive  …").
void print_pre_run(const hil_io::PreRunReport& r, std::ostream& out);

/// `--dry-run`: the profile, every run's decision (run / skip + reason / contradiction) with its resolved
/// safety limits, what the bench would start, and — for an external actuator — the pre-run checks on its bus.
/// Returns 0 (all fine), 1 (pre-run checks failed on the bus), 2 (contradictions or bus error).
int dry_run(const ActuatorProfile& profile, const std::vector<const RunSpec*>& runs, std::ostream& out,
            std::ostream& err);

}  // namespace finhil::bench
