#pragma once
// finhil::bench — the orchestrator behind `finhil bench run` (docs/bench.md): load + validate suites, expand,
// shard, run every run on N slots (each its own DDS domain, CAN bus and node processes), write the records,
// score them with finhil::reports and write the suite reports.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "finhil/bench/scenario.hpp"
#include "finhil/bench/shard.hpp"

namespace finhil::bench {

enum class ProgressMode { kAuto, kTty, kPlain, kQuiet, kJsonLines };

struct BenchOptions {
  std::vector<std::string> suites;
  std::filesystem::path out = "out";
  int jobs = 1;
  std::optional<Shard> shard;     ///< nullopt: shard_from_env(kImplicit), else everything
  bool shard_auto = false;        ///< --shard auto: shard_from_env(kAuto), which must find a scheduler
  bool attach = false;
  bool external_actuator = false;  ///< --actuator external (implies attach; no truth)
  /// (docs/actuator-contract.md §10): --actuator NAME|FILE, an actuator profile. "" = the built-in
  /// emulator without negotiation. A profile's runs are negotiated (run / skip with reason / contradiction →
  /// exit 2); an external profile starts no plant, drives the profile's bus (one slot) and has no truth.
  std::string actuator_profile;
  /// (docs/controller-contract.md): --controller-profile NAME|FILE replaces every run's controller
  /// (builtin / plugin / external). An external one: the bench starts no controller node; one slot.
  std::string controller_profile;
  bool dry_run = false;  ///< validate + negotiate + probe an external bus; start and enable nothing
  ProgressMode progress = ProgressMode::kAuto;
  int domain = -1;                ///< base DDS domain (slot i uses domain + i); < 0: env / 42
  std::string partition;          ///< "" : env / "finhil" (+ "-<pid>" for local nodes)
  std::string dds_profile;
  std::string security_dir;           ///< --security DIR: DDS-Security (config/dds/secure.xml), passed to the nodes
  std::string security_role = "bench";  ///< --security-role: the bench's identity in security_dir
  double timeout_s = 0.0;         ///< per-run timeout (0: automatic)
  int can_port = 43113;           ///< slot i's bus: udp://239.74.163.2:<can_port + i>?iface=127.0.0.1
  bool fresh_nodes = false;       ///< restart the nodes for every run (--once) instead of keeping them
  bool resume = false;            ///< keep complete records of identical runs instead of re-running them
  bool no_mcap = false;           ///< --no-mcap: no run.mcap in the records
  std::string bin_dir;            ///< where finhil-plant / finhil-controller live (default: next to finhil)
  std::string plant_exe, controller_exe;  ///< explicit executables (override bin_dir)
  std::vector<std::string> plant_args, controller_args;
  std::string formats = "junit,json,html,md";
  double startup_timeout_s = 20.0;
  LoadOptions load;             ///< --allow-outside, --max-runs, --allow-network (scenario.hpp)
  bool private_records = false;  ///< --private: umask 077, records 0700/0600
};

/// Option limits the bench checks before it reads anything (docs/bench.md).
inline constexpr double kMaxRunTimeout_s = 7.0 * 86400.0;   ///< --timeout (0: automatic)
inline constexpr double kMaxStartupTimeout_s = 3600.0;      ///< --startup-timeout

/// Runs the bench. Exit code: 0 every run met its expect, 1 some run did not, 2 bad input (nothing run) or an
/// infrastructure error. Progress/diagnostics go to `err` (progress line on a TTY), JSON lines to `out`.
int run_bench(const BenchOptions& options, std::ostream& out, std::ostream& err);

/// The directory of the running executable (/proc/self/exe), for the default bin_dir.
[[nodiscard]] std::string executable_dir();

}  // namespace finhil::bench
