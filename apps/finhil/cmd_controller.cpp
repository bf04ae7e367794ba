// finhil controller — controller profiles and the conformance probe (docs/controller-contract.md):
//   finhil controller check PROFILE [SUITE...]     validate the profile; map it onto every run (or say why not)
//   finhil controller probe PROFILE [--bus URI] [--passive] [--ticks N] [--listen-s S]
//                                                  conformance of a LIVE controller: listen (heartbeat, no
//                                                  enable without an actuator), then play the actuator in
//                                                  lockstep (SYNC rule, deadline, E2E, enable, sign), then
//                                                  go silent (disable). --passive: listen only, send nothing.
// Exit codes: 0 ok, 1 a check failed, 2 bad profile / suite / contradiction / bus error.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "finhil/bench/controller_probe.hpp"
#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/scenario.hpp"
#include "subcommand.hpp"

namespace {
namespace bench = finhil::bench;

struct Opts {
  std::string profile;
  std::vector<std::string> suites;
  bench::ControllerProbeOptions probe;
  bool passive = false;
};

int run_check(const Opts& o) {
  bench::ControllerProfile p;
  try {
    p = bench::resolve_controller_profile(o.profile);
  } catch (const std::exception& e) {
    std::cerr << "finhil controller check: " << e.what() << "\n";
    return 2;
  }
  std::cout << "controller profile '" << p.name << "' (" << bench::to_string(p.kind) << ")"
            << (p.path.empty() ? "" : " from " + p.path) << "\n";
  if (p.kind == bench::ControllerKind::kExternal)
    std::cout << "  bus: " << (p.bus.empty() ? "the bench's per-slot bus" : p.bus) << "; lockstep answer deadline "
              << p.answer_deadline_s << " s; pre-run window " << p.prerun_window_s << " s; certificate: "
              << (p.certificate ? "declared" : "none") << "\n";
  int errors = 0;
  for (const auto& path : o.suites) {
    bench::Suite s;
    try {
      s = bench::load_suite(path);
    } catch (const std::exception& e) {
      std::cerr << "finhil controller check: " << e.what() << "\n";
      return 2;
    }
    for (auto& r : s.runs) {
      const std::string why = bench::apply_controller_profile(p, r);
      std::cout << (why.empty() ? "run    " : "error  ") << r.plan.run_id << (why.empty() ? "" : ": " + why) << "\n";
      if (!why.empty()) ++errors;
    }
  }
  return errors ? 2 : 0;
}

int run_probe(Opts o) {
  bench::ControllerProfile p;
  try {
    p = bench::resolve_controller_profile(o.profile);
  } catch (const std::exception& e) {
    std::cerr << "finhil controller probe: " << e.what() << "\n";
    return 2;
  }
  if (p.kind != bench::ControllerKind::kExternal) {
    std::cerr << "finhil controller probe: profile '" << p.name << "' is " << bench::to_string(p.kind)
              << ": only an external controller is live on a bus\n";
    return 2;
  }
  if (o.passive) o.probe.lockstep_ticks = 0;
  std::cout << "finhil controller probe: '" << p.name << "' on " << (o.probe.bus.empty() ? p.bus : o.probe.bus)
            << (o.passive ? " (passive: nothing is sent)\n"
                          : " (plays the ACTUATOR in lockstep: never with a real actuator on this bus)\n");
  try {
    const bench::ControllerProbeReport r = bench::probe_controller(p, o.probe);
    bench::print_controller_probe(r, std::cout);
    return r.ok() ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "finhil controller probe: " << e.what() << "\n";
    return 2;
  }
}
}  // namespace

const finhil::cli::Registrar reg_controller{
    "controller", "Controller profiles and the conformance probe of a live controller (docs/controller-contract.md)",
    [](CLI::App& app) -> finhil::cli::RunFn {
      app.require_subcommand(1);
      auto o = std::make_shared<Opts>();
      auto* c = app.add_subcommand("check", "Validate PROFILE and map it onto every run of SUITE...");
      c->add_option("profile", o->profile, "profile file or name (config/controllers/NAME.yaml)")->required();
      c->add_option("suites", o->suites, "suite files");
      auto* p = app.add_subcommand("probe", "Conformance checks K1-K8 against a live external controller");
      p->add_option("profile", o->profile, "profile file or name")->required();
      p->add_option("--bus", o->probe.bus, "bus URI (default: the profile's bus; required for bus: slot)");
      p->add_flag("--passive", o->passive, "listen only (K1, K2): send nothing");
      p->add_option("--ticks", o->probe.lockstep_ticks, "lockstep ticks to play the actuator")->capture_default_str();
      p->add_option("--listen-s", o->probe.listen_s, "listening window before")->capture_default_str();
      return [o, c, p]() -> int {
        if (c->parsed()) return run_check(*o);
        return run_probe(*o);
      };
    }};
