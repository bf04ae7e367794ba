#pragma once
// finhil::bench — run.mcap: one run's records as an MCAP file (finhil::mcap) for Foxglove, PlotJuggler and
// other MCAP tools (docs/records.md §run.mcap). Written after the run, from what the bench recorded: the DDS
// samples as CDR with their IDL schema (omgidl), every frame of can.log (raw + DBC-decoded, JSON) and every
// row of timeseries.csv (JSON). Never on a real-time thread.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

#include "finhil/bench/records_writer.hpp"
#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

/// What write_run_mcap() wrote.
struct McapSummary {
  std::uint64_t bytes = 0;
  std::uint64_t messages = 0;
  std::map<std::string, std::uint64_t> per_topic;  ///< topic → messages
};

/// The IDL text of finhil.idl (embedded at build time): the omgidl schema data of every DDS channel.
[[nodiscard]] const char* finhil_idl_text() noexcept;

/// Writes `dir`/run.mcap atomically (temp + rename) from `data` and the run directory's timeseries.csv and can.log
/// (each used when present). Throws std::runtime_error naming the file on a malformed line or an I/O error.
McapSummary write_run_mcap(const std::filesystem::path& dir, const RunSpec& spec, const RunData& data);

}  // namespace finhil::bench
