// finhil::bench — conformance probe of a live controller (see controller_probe.hpp, docs/controller-contract.md).
#include "finhil/bench/controller_probe.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::bench {

namespace {
using hil_io::CanFrame;
std::int64_t now_ns() { return hil_io::monotonic_now_ns(); }

struct Seen {
  std::uint64_t hb = 0, hb_not_operational = 0, amp = 0, amp_enable = 0, amp_bad = 0;
  std::int64_t hb_first = 0, hb_last = 0;
};

void account(const CanFrame& f, Seen& s, std::int64_t t) {
  if (f.extended || f.error || f.remote) return;
  if (f.id == hil_io::can_id::heartbeat(hil_io::NodeId::kController)) {
    hil_io::HeartbeatFrame h;
    if (hil_io::decode(f, h) != hil_io::DecodeStatus::kOk) return;
    if (s.hb == 0) s.hb_first = t;
    ++s.hb;
    s.hb_last = t;
    if (h.state != hil_io::NmtState::kOperational) ++s.hb_not_operational;
  } else if (f.id == hil_io::can_id::kAmplifierCommand) {
    ++s.amp;
    hil_io::AmplifierCommand a;
    if (hil_io::decode(f, a) != hil_io::DecodeStatus::kOk) ++s.amp_bad;
    else if (a.enable) ++s.amp_enable;
  }
}
}  // namespace

bool ControllerProbeReport::ok() const noexcept {
  for (const auto& c : checks)
    if (!c.passed) return false;
  return !checks.empty();
}

namespace {

// The probe's three phases on one bus: listen (K1, K2), play the actuator in lockstep (K3–K6), go silent (K7, K8).
class ControllerProbe {
 public:
  ControllerProbe(const ControllerProfile& p, const ControllerProbeOptions& o, std::unique_ptr<hil_io::Bus> bus)
      : p_(p), o_(o), bus_(std::move(bus)), buf_(256) {}

  ControllerProbeReport run() {
    listen();
    if (o_.lockstep_ticks > 0) {
      lockstep();
      silent();
    }
    bus_->close();
    return std::move(rep_);
  }

 private:
  // The lockstep phase's tally.
  struct Lockstep {
    std::uint64_t answered = 0, late = 0, wrong_tick = 0, e2e_bad = 0, enabled_ticks = 0, first_enable = 0;
    bool enabled_seen = false;
    int sign_checked = 0, sign_ok = 0;
    double max_wait_ms = 0.0;
  };

  const ControllerProfile& p_;
  const ControllerProbeOptions& o_;
  std::unique_ptr<hil_io::Bus> bus_;
  std::vector<CanFrame> buf_;
  ControllerProbeReport rep_;
  hil_io::AliveCounter c_pot_, c_tach_, c_st_, c_fin_, c_sync_;

  void check(const char* id, const char* what, bool ok, const std::string& detail) {
    rep_.checks.push_back({id, what, ok, detail});
  }

  // Polls for `seconds`, handing every frame to `on`.
  template <class F>
  void drain_for(double seconds, F&& on) {
    const std::int64_t t0 = now_ns();
    while (now_ns() - t0 < std::llround(seconds * 1e9)) {
      const std::size_t n = bus_->poll(buf_.data(), buf_.size());
      for (std::size_t i = 0; i < n; ++i) on(buf_[i]);
      if (n == 0) std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }

  void listen() {
    Seen idle;
    drain_for(o_.listen_s, [&](const CanFrame& f) { account(f, idle, now_ns()); });
    std::ostringstream d;
    const double rate = idle.hb > 1 ? static_cast<double>(idle.hb - 1) /
                                          (static_cast<double>(idle.hb_last - idle.hb_first) * 1e-9)
                                    : 0.0;
    d << idle.hb << " HB_CONTROLLER in " << o_.listen_s << " s (" << rate << " Hz), " << idle.hb_not_operational
      << " not Operational";
    check("K1", "heartbeat HB_CONTROLLER 0x702, Operational, 10 Hz +-30 %",
          idle.hb >= 2 && idle.hb_not_operational == 0 && rate > 7.0 && rate < 13.0, d.str());
    check("K2", "no AMP_CMD with Amp_Enable = 1 while no actuator is on the bus", idle.amp_enable == 0,
          std::to_string(idle.amp) + " AMP_CMD, " + std::to_string(idle.amp_enable) + " with Amp_Enable = 1");
  }

  // The actuator's frames of tick k: POT 0, TACH 0, ACT_STATUS every 10 ticks, HB every 100, FIN_CMD, SYNC.
  void send_tick(int k, double fin_cmd_rad, bool enabled) {
    CanFrame f;
    hil_io::PotentiometerFrame pf;
    pf.counter = c_pot_.next();
    pf.tick = static_cast<std::uint16_t>(k);
    pf.angle_rad = 0.0;
    pf.counts = 2048;
    (void)hil_io::encode(pf, f);
    (void)bus_->send(f);
    hil_io::TachometerFrame tf;
    tf.counter = c_tach_.next();
    tf.tick = static_cast<std::uint16_t>(k);
    (void)hil_io::encode(tf, f);
    (void)bus_->send(f);
    if (k % 10 == 0) {
      hil_io::ActuatorStatusFrame sf;
      sf.counter = c_st_.next();
      sf.state = enabled ? hil_io::ActuatorState::kEnabled : hil_io::ActuatorState::kDisabled;
      sf.tick = static_cast<std::uint16_t>(k);
      (void)hil_io::encode(sf, f);
      (void)bus_->send(f);
    }
    if (k % 100 == 0) {
      (void)hil_io::encode(hil_io::HeartbeatFrame{hil_io::NodeId::kActuator, hil_io::NmtState::kOperational}, f);
      (void)bus_->send(f);
    }
    hil_io::FinCommandFrame fc;
    fc.counter = c_fin_.next();
    fc.rate_valid = true;
    fc.tick = static_cast<std::uint16_t>(k);
    fc.angle_rad = fin_cmd_rad;
    fc.rate_radps = 0.0;
    (void)hil_io::encode(fc, f);
    (void)bus_->send(f);
    hil_io::SyncFrame sy;
    sy.counter = c_sync_.next();
    sy.tick = static_cast<std::uint32_t>(k);
    sy.period_s = o_.period_s;
    (void)hil_io::encode(sy, f);
    (void)bus_->send(f);
  }

  // Waits up to the profile's answer deadline for AMP_CMD(k); false when it did not come.
  bool await_answer(int k, double fin_cmd_rad, hil_io::ContractReceiver& rx, Lockstep& ls) {
    const std::int64_t w0 = now_ns();
    const std::int64_t deadline = w0 + std::llround(p_.answer_deadline_s * 1e9);
    bool got = false;  // every frame of the batch that brought AMP_CMD(k) is still checked (E2E counters)
    while (!got && now_ns() < deadline) {
      const std::size_t n = bus_->poll(buf_.data(), buf_.size());
      for (std::size_t i = 0; i < n; ++i) {
        const CanFrame& g = buf_[i];
        if (g.extended || g.id != hil_io::can_id::kAmplifierCommand) continue;
        const hil_io::FrameCheck c = rx.on_frame(g, now_ns());
        if (!hil_io::is_usable(c.status)) {
          ++ls.e2e_bad;
          continue;
        }
        const hil_io::AmplifierCommand& a = rx.amplifier_command();
        if (a.tick != static_cast<std::uint16_t>(k)) {
          ++ls.wrong_tick;
          continue;
        }
        got = true;
        ++ls.answered;
        ls.max_wait_ms = std::max(ls.max_wait_ms, static_cast<double>(now_ns() - w0) * 1e-6);
        if (a.enable) {
          if (!ls.enabled_seen) ls.first_enable = static_cast<std::uint64_t>(k);
          ls.enabled_seen = true;
          ++ls.enabled_ticks;
          // sign convention: the command points from the measured angle (0) towards the commanded one
          if (k == 60 || k == 110) {
            ++ls.sign_checked;
            if (fin_cmd_rad * a.u_c_V > 0.0) ++ls.sign_ok;
          }
        }
      }
      if (!got && n == 0) std::this_thread::yield();
    }
    return got;
  }

  // Play the actuator in lockstep. The simulated fin does not move (POT 0, TACH 0); FIN_CMD holds 0, then +1 deg
  // (ticks 50..99), then -1 deg (ticks 100..149), then 0: the command's sign 10 ticks into each step must be the
  // sign of the step.
  void lockstep() {
    hil_io::ContractReceiver rx(now_ns());
    Lockstep ls;
    const double step_rad = 1.0 * 3.141592653589793 / 180.0;
    for (int k = 0; k < o_.lockstep_ticks; ++k) {
      const double fin = k >= 50 && k < 100 ? step_rad : (k >= 100 && k < 150 ? -step_rad : 0.0);
      send_tick(k, fin, ls.enabled_seen);
      if (!await_answer(k, fin, rx, ls)) {
        ++ls.late;
        break;  // like the bench: a missed deadline ends the run
      }
    }
    std::ostringstream d;
    d << ls.answered << "/" << o_.lockstep_ticks << " SYNC(k) answered by AMP_CMD(k) within "
      << p_.answer_deadline_s * 1e3 << " ms (slowest " << ls.max_wait_ms << " ms), " << ls.wrong_tick
      << " answers with another tick";
    check("K3", "lockstep: AMP_CMD(k) after SYNC(k) within the profile's answer deadline",
          ls.late == 0 && ls.answered == static_cast<std::uint64_t>(o_.lockstep_ticks), d.str());
    check("K4", "AMP_CMD passes the E2E check (CRC, alive counter)", ls.e2e_bad == 0,
          std::to_string(ls.e2e_bad) + " AMP_CMD frames rejected");
    check("K5", "enables the amplifier once the actuator is there (HB Operational, ACT_STATUS Disabled, POT)",
          ls.enabled_seen && ls.first_enable <= 20,
          ls.enabled_seen ? "Amp_Enable = 1 from tick " + std::to_string(ls.first_enable) + ", " +
                                std::to_string(ls.enabled_ticks) + " ticks enabled"
                          : "never enabled");
    check("K6", "sign convention: u_c drives the fin towards FIN_CMD (+1 deg and -1 deg steps)",
          ls.sign_checked == 2 && ls.sign_ok == 2,
          std::to_string(ls.sign_ok) + " of " + std::to_string(ls.sign_checked) +
              " steps answered with the sign of (FIN_CMD - POT)" + (ls.sign_checked < 2 ? " (not enabled?)" : ""));
  }

  // The actuator goes silent: the controller must stop enabling (ramp-down, then Amp_Enable = 0).
  void silent() {
    Seen after;
    std::int64_t last_enable_ns = 0;
    const std::int64_t s0 = now_ns();
    bool disabled_frame = false;
    drain_for(o_.idle_s, [&](const CanFrame& g) {
      account(g, after, now_ns());
      hil_io::AmplifierCommand a;
      if (!g.extended && g.id == hil_io::can_id::kAmplifierCommand &&
          hil_io::decode(g, a) == hil_io::DecodeStatus::kOk) {
        if (a.enable) last_enable_ns = now_ns();
        else disabled_frame = true;
      }
    });
    const double last_enable_ms = last_enable_ns == 0 ? 0.0 : static_cast<double>(last_enable_ns - s0) * 1e-6;
    check("K7", "actuator silent: no Amp_Enable = 1 after the sensor timeout + ramp (<= 0.5 s), Amp_Enable = 0 sent",
          last_enable_ms <= 500.0 && disabled_frame,
          "last Amp_Enable = 1 " + std::to_string(last_enable_ms) + " ms after the actuator stopped; " +
              (disabled_frame ? "Amp_Enable = 0 sent" : "no Amp_Enable = 0 frame"));
    check("K8", "heartbeat continues after the run", after.hb >= 2 && after.hb_not_operational == 0,
          std::to_string(after.hb) + " HB_CONTROLLER in " + std::to_string(o_.idle_s) + " s");
  }
};

}  // namespace

ControllerProbeReport probe_controller(const ControllerProfile& p, const ControllerProbeOptions& o) {
  const std::string uri = !o.bus.empty() ? o.bus : p.bus;
  if (uri.empty())
    throw std::invalid_argument("controller profile '" + p.name + "' has bus: slot: give the bus with --bus URI");
  return ControllerProbe(p, o, hil_io::open_bus(uri)).run();
}

void print_controller_probe(const ControllerProbeReport& r, std::ostream& out) {
  for (const auto& c : r.checks) {
    char line[400];
    std::snprintf(line, sizeof line, "  %-4s %-3s %s: %s\n", c.passed ? "ok" : "FAIL", c.id.c_str(), c.what.c_str(),
                  c.detail.c_str());
    out << line;
  }
  out << (r.ok() ? "  controller conformance checks passed\n" : "  controller conformance checks FAILED\n");
}

}  // namespace finhil::bench
