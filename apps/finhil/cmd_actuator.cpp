// finhil actuator — actuator profiles and the pre-run safety checks (docs/actuator-contract.md):
//   finhil actuator check PROFILE [SUITE...]        validate the profile; negotiate every run: run / skip / error
//   finhil actuator probe PROFILE [--bus URI] [--seconds S] [--json]
//                                                   listen passively and run the pre-run interlock checks
//                                                   (bus alive, heartbeat, status, sensors, ranges, amplifier
//                                                   disabled, E2E clean). Never sends a frame.
// Exit codes: 0 ok, 1 a pre-run check failed (probe), 2 bad profile / suite / contradiction / bus error.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/bench/actuator_probe.hpp"
#include "finhil/bench/actuator_profile.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/interlocks.hpp"
#include "subcommand.hpp"

namespace {

namespace bench = finhil::bench;
namespace hio = finhil::hil_io;

struct CheckOpts {
  std::string profile;
  std::vector<std::string> suites;
};
struct ProbeOpts {
  std::string profile;
  std::string bus;
  double seconds = -1.0;
  bool json = false;
};

int run_check(const CheckOpts& o) {
  bench::ActuatorProfile p;
  try {
    p = bench::resolve_actuator_profile(o.profile);
  } catch (const std::exception& e) {
    std::cerr << "finhil actuator check: " << e.what() << "\n";
    return 2;
  }
  std::cout << bench::describe(p);
  int errors = 0, runs = 0, skips = 0;
  for (const auto& path : o.suites) {
    bench::Suite s;
    try {
      s = bench::load_suite(path);
    } catch (const std::exception& e) {
      std::cerr << "finhil actuator check: " << e.what() << "\n";
      return 2;
    }
    for (const auto& r : s.runs) {
      const bench::Negotiation n = bench::negotiate(p, r);
      std::cout << bench::to_string(n.decision) << "  " << r.plan.run_id;
      if (!n.reason.empty()) std::cout << ": " << n.reason;
      if (n.decision == bench::Decision::kRun) {
        // The criteria bench run will judge it by: the suite's block for this target kind, if it states one.
        const std::string target = bench::to_string(p.kind);
        std::cout << " [" << bench::to_string(n.time_mode) << (r.time_mode_pinned ? "" : ", follows the target")
                  << ", criteria"
                  << (r.criteria_by_target.count(target) != 0 ? " criteria_by_target." + target : std::string{})
                  << "]";
      }
      std::cout << "\n";
      if (n.decision == bench::Decision::kError) ++errors;
      if (n.decision == bench::Decision::kRun) ++runs;
      if (n.decision == bench::Decision::kSkip) ++skips;
    }
  }
  if (!o.suites.empty())
    std::cout << runs << " run, " << skips << " skipped, " << errors << " contradictions\n";
  if (errors > 0) {
    std::cerr << "finhil actuator check: " << errors << " run(s) contradict the profile\n";
    return 2;
  }
  return 0;
}

int run_probe(const ProbeOpts& o) {
  bench::ActuatorProfile p;
  try {
    p = bench::resolve_actuator_profile(o.profile);
  } catch (const std::exception& e) {
    std::cerr << "finhil actuator probe: " << e.what() << "\n";
    return 2;
  }
  const std::string uri = !o.bus.empty() ? o.bus : p.bus;
  if (uri.empty()) {
    std::cerr << "finhil actuator probe: profile '" << p.name << "' names no bus; give --bus URI\n";
    return 2;
  }
  const double seconds = o.seconds > 0 ? o.seconds : p.prerun_window_s;
  bench::CalibrationSeen seen;
  hio::PreRunReport r;
  try {
    r = bench::probe_pre_run(uri, p.safety, seconds, &seen);
  } catch (const std::exception& e) {
    std::cerr << "finhil actuator probe: " << e.what() << "\n";
    return 2;
  }
  if (o.json) {
    nlohmann::json j;
    j["profile"] = p.name;
    j["bus"] = uri;
    j["window_s"] = seconds;
    j["ok"] = r.ok;
    j["frames"] = r.frames;
    j["pot_frames"] = r.pot_frames;
    j["tach_frames"] = r.tach_frames;
    j["heartbeats"] = r.heartbeats;
    j["actuator_state"] = static_cast<int>(r.state);
    for (std::size_t i = 0; i < hio::kPreRunCheckCount; ++i) {
      const auto& c = r.checks[i];
      j["checks"].push_back({{"check", hio::to_string(static_cast<hio::PreRunCheck>(i))},
                             {"passed", c.passed},
                             {"reason", hio::to_string(c.failure)},
                             {"value", c.value},
                             {"limit", c.limit}});
    }
    if (!r.ok) j["stop_reason"] = {{"reason", hio::to_string(r.first_failure.reason)},
                                   {"text", hio::format_stop(r.first_failure)}};
    const hio::SafetyConfig& cal = p.safety;
    j["calibration"] = {{"source", cal.pot_source_counts ? "counts" : "angle"},
                        {"pot_adc_bits", cal.pot_adc_bits},
                        {"pot_range_deg", {cal.pot_range_min_rad * 57.29577951308232, cal.pot_range_max_rad * 57.29577951308232}},
                        {"pot_offset_deg", cal.pot_offset_rad * 57.29577951308232},
                        {"pot_gain", cal.pot_gain},
                        {"tach_adc_bits", cal.tach_adc_bits},
                        {"tach_range_radps", cal.tach_range_radps},
                        {"tach_offset_radps", cal.tach_offset_radps},
                        {"tach_gain", cal.tach_gain},
                        {"seen_pot_counts", {seen.pot_counts_min, seen.pot_counts_max}},
                        {"seen_pot_angle_deg", seen.pot_angle_rad * 57.29577951308232},
                        {"seen_pot_from_counts_deg", seen.pot_from_counts_rad * 57.29577951308232},
                        {"pot_mismatch", seen.pot_mismatch(cal)}};
    std::cout << j.dump(1) << "\n";
  } else {
    std::cout << "probe " << uri << " for " << seconds << " s (actuator '" << p.name << "'): " << r.frames
              << " frames, " << r.pot_frames << " POT, " << r.tach_frames << " TACH, " << r.heartbeats
              << " heartbeats\n";
    for (std::size_t i = 0; i < hio::kPreRunCheckCount; ++i) {
      const auto& c = r.checks[i];
      std::printf("  %-4s %-20s value %.6g%s%s\n", c.passed ? "ok" : "FAIL",
                  hio::to_string(static_cast<hio::PreRunCheck>(i)), c.value, c.passed ? "" : "  ",
                  c.passed ? "" : hio::describe(c.failure));
    }
    std::cout << (r.ok ? "pre-run checks passed (the amplifier was not enabled)\n"
                       : "pre-run checks FAILED: " + hio::format_stop(r.first_failure) + "\n");
    if (!p.from_card) std::cout << bench::describe_calibration_seen(p.safety, p.tachometer, seen);
  }
  return r.ok ? 0 : 1;
}

const finhil::cli::Registrar reg{
    "actuator", "Actuator profiles: validate/negotiate against suites, probe the pre-run checks on a bus",
    [](CLI::App& app) -> finhil::cli::RunFn {
      auto check = std::make_shared<CheckOpts>();
      auto probe = std::make_shared<ProbeOpts>();
      auto* c = app.add_subcommand("check", "Validate PROFILE and negotiate every run of SUITE... (run/skip/error)");
      c->add_option("profile", check->profile, "profile file or name (config/actuators/NAME.yaml)")->required();
      c->add_option("suites", check->suites, "suite files");
      auto* p = app.add_subcommand("probe", "Listen on the profile's bus and run the pre-run interlock checks");
      p->add_option("profile", probe->profile, "profile file or name")->required();
      p->add_option("--bus", probe->bus, "bus URI (default: the profile's bus)");
      p->add_option("--seconds", probe->seconds, "observation window (default: the profile's prerun_window_s)");
      p->add_flag("--json", probe->json, "print the result as JSON");
      app.require_subcommand(1);
      return [&app, check, probe, c, p]() -> int {
        (void)app;
        if (c->parsed()) return run_check(*check);
        if (p->parsed()) return run_probe(*probe);
        return 2;
      };
    }};

}  // namespace
