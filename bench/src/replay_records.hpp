#pragma once
// finhil::bench — the record files replay reads (internal to replay*.cpp).
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

struct RunRecord {
  RunSpec spec;             ///< plan.json
  nlohmann::json run;       ///< run.json
  std::string design_json;  ///< design.json, verbatim
};

/// Reads plan.json, run.json and design.json of `run_dir`. "" on success, else the message naming the file.
[[nodiscard]] std::string load_run_record(const std::filesystem::path& run_dir, RunRecord& rec);
/// "" when the run can be replayed exactly (lockstep, the bench's own controller node), else why not.
[[nodiscard]] std::string replayable(const RunRecord& rec, const std::filesystem::path& run_dir);

}  // namespace finhil::bench
