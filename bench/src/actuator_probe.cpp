// finhil::bench — passive pre-run probe and the --dry-run report (see actuator_probe.hpp).
#include "finhil/bench/actuator_probe.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::bench {

namespace {
constexpr double kRadToDeg = 57.29577951308232;

void note_calibration(const hil_io::FrameCheck& c, const hil_io::ContractReceiver& rx, const hil_io::SafetyConfig& cfg,
                      CalibrationSeen& seen) noexcept {
  if (c.message == nullptr || !hil_io::is_usable(c.status)) return;
  if (c.message->message == hil_io::MessageId::kPotentiometer) {
    const hil_io::PotentiometerFrame& p = rx.potentiometer();
    ++seen.pot_frames;
    seen.pot_counts_min = std::min(seen.pot_counts_min, p.counts);
    seen.pot_counts_max = std::max(seen.pot_counts_max, p.counts);
    seen.pot_angle_rad = p.angle_rad;
    seen.pot_from_counts_rad = hil_io::pot_counts_to_angle(cfg, p.counts);
  } else if (c.message->message == hil_io::MessageId::kTachometer) {
    const hil_io::TachometerFrame& t = rx.tachometer();
    ++seen.tach_frames;
    seen.tach_speed_radps = t.speed_radps;
    seen.tach_from_counts_radps = hil_io::tach_counts_to_speed(cfg, t.counts);
  }
}
}  // namespace

bool CalibrationSeen::pot_mismatch(const hil_io::SafetyConfig& cfg) const noexcept {
  return pot_frames > 0 &&
         std::fabs(pot_angle_rad - pot_from_counts_rad) > 2.0 * hil_io::pot_lsb_rad(cfg) + 0.05 / kRadToDeg;
}

std::string describe_calibration_seen(const hil_io::SafetyConfig& cfg, bool tachometer, const CalibrationSeen& s) {
  std::string out = "  calibration declared: " + describe_calibration(cfg, tachometer) + "\n";
  char b[320];
  if (s.pot_frames == 0) return out + "  calibration seen: no usable POT frame\n";
  std::snprintf(b, sizeof b,
                "  calibration seen: Pot_Counts %u..%u, Pot_Angle %.3f deg, the profile's calibration of the counts "
                "%.3f deg%s\n",
                static_cast<unsigned>(s.pot_counts_min), static_cast<unsigned>(s.pot_counts_max),
                s.pot_angle_rad * kRadToDeg, s.pot_from_counts_rad * kRadToDeg,
                s.pot_mismatch(cfg) ? " (MISMATCH: check potentiometer.adc_bits/offset_deg/gain; the controller reads "
                                      "Pot_Angle unless sensor_source is counts)"
                                    : " (consistent)");
  out += b;
  if (tachometer && s.tach_frames > 0) {
    std::snprintf(b, sizeof b, "  calibration seen: Tach_Speed %.3f rad/s, the profile's calibration of the counts %.3f rad/s\n",
                  s.tach_speed_radps, s.tach_from_counts_radps);
    out += b;
  }
  return out;
}

hil_io::PreRunReport probe_pre_run(const std::string& uri, const hil_io::SafetyConfig& cfg, double seconds,
                                   CalibrationSeen* seen) {
  std::unique_ptr<hil_io::Bus> bus = hil_io::open_bus(uri);
  const std::int64_t t0 = hil_io::monotonic_now_ns();
  hil_io::ContractReceiver rx(t0);
  hil_io::SafetySupervisor sup(cfg, t0);
  std::vector<hil_io::CanFrame> buf(256);
  const std::int64_t deadline = t0 + static_cast<std::int64_t>(std::llround(seconds * 1e9));
  std::int64_t now = t0;
  while ((now = hil_io::monotonic_now_ns()) < deadline) {
    const std::size_t k = bus->poll(buf.data(), buf.size());
    for (std::size_t i = 0; i < k; ++i) {
      const hil_io::FrameCheck c = rx.on_frame(buf[i], now);
      sup.on_frame(c, rx, now);
      if (seen != nullptr) note_calibration(c, rx, cfg, *seen);
    }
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
                    to_string(n.time_mode), r->plan.duration_s, r->plan.controller.name.c_str(),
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
    CalibrationSeen seen;
    const hil_io::PreRunReport pr = probe_pre_run(p.bus, p.safety, p.prerun_window_s, &seen);
    print_pre_run(pr, out);
    out << describe_calibration_seen(p.safety, p.tachometer, seen);
    return pr.ok ? 0 : 1;
  } catch (const std::exception& e) {
    err << "finhil bench: --dry-run: bus " << p.bus << ": " << e.what() << "\n";
    return 2;
  }
}

}  // namespace finhil::bench
