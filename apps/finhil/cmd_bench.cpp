// `finhil bench run SUITE…` — run scenario suites on real node processes over DDS and CAN, write the run
// records and the suite reports (docs/bench.md). Exit 0 every run met its expect, 1 some did not, 2 bad
// input (nothing run) or infrastructure error.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "finhil/bench/orchestrator.hpp"
#include "cmd_falsify.hpp"
#include "subcommand.hpp"

namespace {
namespace fb = finhil::bench;

struct CliOptions {
  fb::BenchOptions b;
  std::string out = "out";
  std::string shard;
  bool quiet = false, json_lines = false;
  std::string progress = "auto";
  std::string actuator = "emulator";
};
}  // namespace

const finhil::cli::Registrar reg_bench{
    "bench", "Run scenario suites on the plant emulator and controller nodes (DDS + CAN), write records and reports",
    [](CLI::App& app) -> finhil::cli::RunFn {
      app.require_subcommand(1);
      auto o = std::make_shared<CliOptions>();
      CLI::App* run = app.add_subcommand("run", "Run suites: records under OUT/<suite>/<scenario>/<run_id>/, reports in OUT");
      run->add_option("suites", o->b.suites, "Suite files (YAML)")->required();
      run->add_option("--out,-o", o->out, "Output directory (records + junit.xml, report.json, report.html, summary.md)")
          ->capture_default_str()
          ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
      run->add_option("-j,--jobs", o->b.jobs, "Parallel slots (each its own DDS domain, CAN bus and nodes)")
          ->capture_default_str();
      run->add_option("--shard", o->shard,
                      "Run shard I/N (1-based) of the expanded run list, or 'auto': from the scheduler's variables "
                      "(GitLab, GitHub matrix, Kubernetes Indexed Job, Slurm array, Bazel; docs/scale-out.md). "
                      "Without it: CI_NODE_INDEX/CI_NODE_TOTAL or a Slurm array when set");
      run->add_flag("--attach", o->b.attach, "Do not start nodes: use finhil-plant/finhil-controller already running "
                                             "(same domain/partition, e.g. on other hosts)");
      run->add_option("--actuator", o->actuator,
                      "Actuator profile: a name (config/actuators/NAME.yaml: emulator, standin, external-socketcan) or "
                      "a file (docs/actuator-contract.md); default: the emulator. 'external' = attached nodes, no truth");
      run->add_option("--controller-profile", o->b.controller_profile,
                      "Controller profile for every run: a name (config/controllers/NAME.yaml) or a file; kind builtin, "
                      "plugin or external (the bench starts no controller: docs/controller-contract.md)");
      run->add_flag("--dry-run", o->b.dry_run,
                    "Validate suites and the actuator profile, negotiate every run, probe an external actuator's bus "
                    "(pre-run checks); print what would run. Starts nothing, enables no amplifier");
      run->add_flag("-q,--quiet", o->quiet, "Only the final summary");
      run->add_flag("--json-lines", o->json_lines, "One JSON object per event on stdout (CI)");
      run->add_option("--progress", o->progress, "auto | tty | plain | quiet | json-lines")
          ->check(CLI::IsMember({"auto", "tty", "plain", "quiet", "json-lines"}));
      run->add_option("--domain", o->b.domain, "Base DDS domain (slot i uses domain+i; default env FINHIL_DDS_DOMAIN or 42)");
      run->add_option("--partition", o->b.partition,
                      "DDS partition (default env FINHIL_DDS_PARTITION or 'finhil'; local nodes get '<partition>-<pid>')");
      run->add_option("--dds-profile", o->b.dds_profile, "DDS XML profile file for the bench and the nodes it starts");
      run->add_option("--security", o->b.security_dir,
                      "DDS-Security directory (finhil security init DIR): config/dds/secure.xml for the bench and "
                      "the nodes it starts");
      run->add_option("--security-role", o->b.security_role,
                      "The bench's identity in the --security directory (bench; observer cannot publish plans)")
          ->capture_default_str();
      run->add_option("--timeout", o->b.timeout_s, "Per-run timeout after START [s] (default 20 + 3 x duration)");
      run->add_option("--startup-timeout", o->b.startup_timeout_s, "Nodes must be up within this [s]")->capture_default_str();
      run->add_option("--can-port", o->b.can_port, "UDP port of slot 0's CAN bus (slot i: +i)")->capture_default_str();
      run->add_flag("--fresh-nodes", o->b.fresh_nodes, "Start new node processes (--once) for every run");
      run->add_flag("--no-mcap", o->b.no_mcap, "Do not write run.mcap (docs/records.md)");
      run->add_flag("--resume", o->b.resume, "Keep complete records of identical runs instead of re-running them");
      run->add_option("--bin-dir", o->b.bin_dir, "Directory of finhil-plant and finhil-controller (default: next to finhil)");
      run->add_option("--plant-exe", o->b.plant_exe, "The plant node executable");
      run->add_option("--controller-exe", o->b.controller_exe, "The controller node executable");
      run->add_option("--plant-arg", o->b.plant_args, "Extra argument for the plant node (repeatable)")->allow_extra_args(false);
      run->add_option("--controller-arg", o->b.controller_args, "Extra argument for the controller node (repeatable)")
          ->allow_extra_args(false);
      // Defined after --plant-arg/--controller-arg: CLI11 runs the callbacks in definition order, so this appends.
      run->add_flag_callback("--no-realtime-defaults", [o] {
        o->b.plant_args.emplace_back("--no-realtime-defaults");
        o->b.controller_args.emplace_back("--no-realtime-defaults");
      }, "Real-time runs: the nodes do not request SCHED_FIFO 80 + mlockall (docs/realtime.md)");
      run->add_option("--allow-outside", o->b.load.allow_outside,
                      "A directory tree the suites' file references may resolve into besides the suite's own, "
                      "finhil's tree and config/ (repeatable)");
      run->add_option("--max-runs", o->b.load.max_runs, "Cap on the total runs of all suites")->capture_default_str();
      run->add_flag("--allow-network", o->b.load.allow_network,
                    "Accept a suite can_uri off loopback (a udp bus on a network interface)");
      run->add_flag("--private", o->b.private_records, "Records and reports readable by the owner only (0700/0600)");
      run->add_option("--format", o->b.formats, "Report formats: junit,json,html,md (any subset)")->capture_default_str();
      CLI::App* falsify = nullptr;  // `finhil bench falsify` (cmd_falsify.cpp)
      const finhil::cli::RunFn falsify_fn = finhil::cli::add_bench_falsify(app, falsify);
      return [o, run, falsify, falsify_fn]() -> int {
        if (falsify->parsed()) return falsify_fn();
        o->b.out = o->out;
        // an explicit --actuator other than the legacy 'external' is an actuator profile
        if (run->count("--actuator") > 0 && o->actuator != "external") o->b.actuator_profile = o->actuator;
        if (o->shard == "auto") o->b.shard_auto = true;
        else if (!o->shard.empty()) o->b.shard = fb::parse_shard(o->shard);
        o->b.external_actuator = o->actuator == "external";
        if (o->json_lines || o->progress == "json-lines") o->b.progress = fb::ProgressMode::kJsonLines;
        else if (o->quiet || o->progress == "quiet") o->b.progress = fb::ProgressMode::kQuiet;
        else if (o->progress == "tty") o->b.progress = fb::ProgressMode::kTty;
        else if (o->progress == "plain") o->b.progress = fb::ProgressMode::kPlain;
        return fb::run_bench(o->b, std::cout, std::cerr);
      };
    }};
