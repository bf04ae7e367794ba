// finhil replay RUN_DIR --controller | --full — a recorded lockstep run checked against a fresh execution
// (docs/records.md §Replay). Exit 0 identical, 1 a difference, 2 bad input or infrastructure error.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "finhil/bench/replay.hpp"
#include "subcommand.hpp"

namespace {

struct Opts {
  std::string run_dir;
  bool controller = false, full = false;
  std::vector<std::string> params;
  std::string out, bin_dir;
  int domain = 100, can_port = 45800;
  double tolerance = 0.0;
};

const finhil::cli::Registrar reg{
    "replay", "Replay a recorded lockstep run: its frames into a fresh controller, or its plan on the nodes again",
    [](CLI::App& app) {
      auto o = std::make_shared<Opts>();
      app.add_option("RUN_DIR", o->run_dir, "a run directory (plan.json, design.json, can.log, run.json)")->required();
      auto* c = app.add_flag("--controller", o->controller,
                             "process replay: the recorded sensor frames into a fresh controller, every AMP_CMD "
                             "compared bit for bit with the recorded one");
      auto* f = app.add_flag("--full", o->full,
                             "re-run the plan in lockstep on real nodes (DDS, udp CAN) and compare the whole record");
      c->excludes(f);
      app.add_option("--param", o->params, "--controller: design parameter key=value replacing the plan's (repeatable)");
      app.add_option("--out", o->out, "--full: directory of the re-run's record (default: a temporary one, removed)");
      app.add_option("--domain", o->domain, "--full: DDS domain of the re-run")->capture_default_str();
      app.add_option("--can-port", o->can_port, "--full: udp CAN port of the re-run (239.74.163.2:PORT on 127.0.0.1)")
          ->capture_default_str();
      app.add_option("--tolerance", o->tolerance,
                     "--full: timeseries.csv numbers equal when |a - b| <= tol * max(1, |a|) (default 0: same text)")
          ->capture_default_str();
      app.add_option("--bin-dir", o->bin_dir, "--full: where finhil-plant and finhil-controller are (default: next to finhil)");
      return [o]() {
        namespace b = finhil::bench;
        if (o->controller == o->full) {
          std::cerr << "finhil replay: choose --controller or --full\n";
          return 2;
        }
        if (o->controller) {
          b::ControllerReplayOptions co;
          for (const auto& kv : o->params) {
            const auto eq = kv.find('=');
            if (eq == std::string::npos || eq == 0) {
              std::cerr << "finhil replay: --param '" << kv << "': expected key=value\n";
              return 2;
            }
            co.params.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
          }
          const b::ControllerReplayResult r = b::replay_controller(o->run_dir, co);
          b::print(r, o->run_dir, r.exit == b::ReplayExit::kBadInput ? std::cerr : std::cout);
          return static_cast<int>(r.exit);
        }
        if (!o->params.empty()) {
          std::cerr << "finhil replay: --param is for --controller (--full re-runs the recorded plan)\n";
          return 2;
        }
        b::FullReplayOptions fo;
        fo.out = o->out;
        fo.domain = o->domain;
        fo.can_port = o->can_port;
        fo.tolerance = o->tolerance;
        fo.bin_dir = o->bin_dir;
        const b::FullReplayResult r = b::replay_full(o->run_dir, fo);
        b::print(r, o->run_dir, r.exit == b::ReplayExit::kBadInput ? std::cerr : std::cout);
        return static_cast<int>(r.exit);
      };
    }};

}  // namespace
