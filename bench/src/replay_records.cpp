// The record files replay reads: plan.json, run.json, design.json (docs/records.md).
#include "replay_records.hpp"

#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace finhil::bench {

namespace {
std::string read_text(const fs::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return p.string() + ": missing or unreadable";
  std::ostringstream s;
  s << in.rdbuf();
  out = s.str();
  return {};
}
std::string read_json(const fs::path& p, nlohmann::json& out) {
  std::string text;
  if (auto e = read_text(p, text); !e.empty()) return e;
  try {
    out = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    return p.string() + ": not JSON: " + e.what();
  }
  return {};
}
}  // namespace

std::string load_run_record(const fs::path& run_dir, RunRecord& rec) {
  std::error_code ec;
  if (!fs::is_directory(run_dir, ec)) return run_dir.string() + ": not a run directory";
  nlohmann::json plan;
  if (auto e = read_json(run_dir / "plan.json", plan); !e.empty()) return e;
  try {
    rec.spec = run_spec_from_json(plan);
  } catch (const std::exception& e) {
    return (run_dir / "plan.json").string() + ": " + e.what();
  }
  if (auto e = read_json(run_dir / "run.json", rec.run); !e.empty()) return e + " (an incomplete run has no run.json)";
  if (!rec.run.is_object()) return (run_dir / "run.json").string() + ": not a JSON object";
  if (auto e = read_text(run_dir / "design.json", rec.design_json); !e.empty()) return e;
  if (!fs::exists(run_dir / "can.log", ec)) return (run_dir / "can.log").string() + ": missing or unreadable";
  return {};
}

std::string replayable(const RunRecord& rec, const fs::path& run_dir) {
  const std::string kind = rec.run.value("controller_kind", std::string("builtin"));
  if (kind == "external")
    return (run_dir / "run.json").string() + ": controller_kind 'external': the controller was not the bench's "
           "node (a profile's process on the bus), so there is nothing to rebuild; replay needs a built-in or plugin "
           "controller";
  if (rec.spec.plan.time_mode != TimeMode::kLockstep)
    return (run_dir / "plan.json").string() + ": time_mode '" + to_string(rec.spec.plan.time_mode) +
           "': in real time the controller's inputs per cycle (which frames arrived before each wake-up) and the "
           "interlocks' clock are wall-clock events the records do not hold; replay needs a lockstep run";
  const std::string outcome = rec.run.value("outcome", std::string());
  if (outcome == "rejected")
    return (run_dir / "run.json").string() + ": outcome 'rejected': the run never started";
  return {};
}

}  // namespace finhil::bench
