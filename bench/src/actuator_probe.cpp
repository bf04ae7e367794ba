// finhil::bench — passive pre-run probe and the --dry-run report (see actuator_probe.hpp).
#include "finhil/bench/actuator_probe.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::bench {

hil_io::PreRunReport probe_pre_run(const std::string& uri, const hil_io::SafetyConfig& cfg, double seconds) {
  std::unique_ptr<hil_io::Bus> bus = hil_io::open_bus(uri);
  const std::int64_t t0 = hil_io::monotonic_now_ns();
  hil_io::ContractReceiver rx(t0);
  hil_io::SafetySupervisor sup(cfg, t0);
  std::vector<hil_io::CanFrame> buf(256);
  const std::int64_t deadline = t0 + static_cast<std::int64_t>(std::llround(seconds * 1e9));
  std::int64_t now = t0;
  while ((now = hil_io::monotonic_now_ns()) < deadline) {
    const std::size_t k = bus->poll(buf.data(), buf.size());
    for (std::size_t i = 0; i < k; ++i) sup.on_frame(rx.on_frame(buf[i], now), rx, now);
    if (k == 0) std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  bus->close();
  return sup.pre_run(now);
}

void print_pre_run(const hil_io::PreRunReport& r, std::ostream& out) {
  out << "  " << r.frames << " frames, " << r.pot_frames << " POT, " << r.tach_frames << " TACH, " << r.heartbeats
      << " heartbeats\n";
  for (std::size_t i = 0; i < hil_io::kPreRunCheckCount; ++i) {
    const auto& c = r.checks[i];
    char line[200];
    std::snprintf(line, sizeof line, "  %-4s %-20s value %.6g%s%s\n", c.passed ? "ok" : "FAIL",
                  hil_io::to_string(static_cast<hil_io::PreRunCheck>(i)), c.value, c.passed ? "" : "  ",
                  c.passed ? "" : hil_io::describe(c.failure));
    out << line;
  }
  out << (r.ok ? "  pre-run checks passed (nothing was sent; the amplifier stays disabled)\n"
               : "  pre-run checks FAILED: " + hil_io::format_stop(r.first_failure) + "\n");
}

int dry_run(const ActuatorProfile& p, const std::vector<const RunSpec*>& runs, std::ostream& out, std::ostream& err) {
  out << "finhil bench --dry-run: nothing is started and no amplifier is enabled\n" << describe(p);
  const bool external = p.kind == ActuatorKind::kExternal;
  out << "would start: " << (external ? "finhil-controller only (no plant: the actuator on " + p.bus + ")"
                                      : "finhil-plant + finhil-controller per slot")
      << "\n";
  int errors = 0, n_run = 0, n_skip = 0;
  for (const RunSpec* r : runs) {
    const Negotiation n = negotiate(p, *r);
    out << to_string(n.decision) << "  " << r->plan.run_id;
    if (!n.reason.empty()) out << ": " << n.reason;
    if (n.decision == Decision::kRun) {
      char b[240];
      std::snprintf(b, sizeof b,
                    " [%s %.3g s, %s, soft limits %.1f..%.1f deg, rate %.0f deg/s, ramp %.0f ms, %s]",
                    to_string(r->plan.time_mode), r->plan.duration_s, r->plan.controller.name.c_str(),
                    n.safety.angle_min_rad * 57.29577951308232, n.safety.angle_max_rad * 57.29577951308232,
                    n.safety.rate_max_radps * 57.29577951308232, n.safety.ramp_time_s * 1e3,
                    n.truth ? "ground truth" : "measured, not true state");
      out << b;
      ++n_run;
    }
    if (n.decision == Decision::kSkip) ++n_skip;
    if (n.decision == Decision::kError) ++errors;
    out << "\n";
  }
  out << n_run << " would run, " << n_skip << " skipped, " << errors << " contradictions\n";
  if (errors > 0) {
    err << "finhil bench: --dry-run: " << errors << " run(s) contradict actuator '" << p.name << "'\n";
    return 2;
  }
  if (!external) {
    out << "pre-run checks: run by the controller node at the start of every run (the emulator streams from "
           "START on)\n";
    return 0;
  }
  out << "pre-run checks on " << p.bus << " for " << p.prerun_window_s << " s:\n";
  try {
    const hil_io::PreRunReport pr = probe_pre_run(p.bus, p.safety, p.prerun_window_s);
    print_pre_run(pr, out);
    return pr.ok ? 0 : 1;
  } catch (const std::exception& e) {
    err << "finhil bench: --dry-run: bus " << p.bus << ": " << e.what() << "\n";
    return 2;
  }
}

}  // namespace finhil::bench
