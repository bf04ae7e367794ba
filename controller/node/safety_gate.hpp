#pragma once
// finhil-controller: the safety interlocks in the node (docs/actuator-contract.md §9). A thin,
// node-specific wrapper around hil_io::SafetySupervisor (which holds all the logic and its tests):
//  * resolves the actuator profile's limits (`--safety KV`, `--safety-sensors card|declared`) for the run;
//  * keeps the supervisor's clock: CLOCK_MONOTONIC in real time, virtual time k·T in lockstep;
//  * gates the amplifier: disabled until the pre-run checks pass (lockstep: on tick 0's frames; real time: on
//    the frames received between START and tick 0, then for up to prerun_window_s more while frames are
//    still missing — the emulator starts streaming at the same start time), then the
//    controller's u_c; after any stop the ramp-down, then Amp_Enable = 0;
//  * turns the latched stop into the RunResult reason ("interlock: <name>: …") and sends Amp_Enable = 0 at the
//    end of every run so an external actuator is left Disabled (not in watchdog Fault).
// Real-time methods are marked; they call only the supervisor's real-time methods and one clock read.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <finhil/hil_io/bus.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/hil_io/e2e.hpp>
#include <finhil/hil_io/interlocks.hpp>
#include <finhil/hil_io/rt/clock.hpp>
#include <finhil/plant/plant_params.hpp>

namespace finhil::controller_node {

class SafetyGate {
 public:

  /// The profile's limits for this run. Throws std::invalid_argument naming the problem.
  static hil_io::SafetyConfig resolve(const std::string& kv, bool sensors_from_card, const plant::PlantParams& card,
                                      bool lockstep, double T, bool uses_tach) {
    hil_io::SafetyConfig base;
    if (const std::string err = hil_io::parse_kv(kv, base); !err.empty()) throw std::invalid_argument(err);
    hil_io::RunSafetyInputs in;
    in.gear_ratio = card.gear();
    in.lockstep = lockstep;
    in.control_period_s = T;
    in.controller_uses_tachometer = uses_tach;
    in.sensors_from_card = sensors_from_card;
    const double k = card.pot.shaft == plant::PotentiometerParams::Shaft::kMotor ? card.gear() : 1.0;
    in.card_pot_min_rad = card.pot.range_min * k;
    in.card_pot_max_rad = card.pot.range_max * k;
    in.card_pot_rate_hz = card.pot.rate_hz;
    in.card_tach_present = card.tach.present;
    in.card_tach_range_radps = card.tach.v_range / card.tach.volts_per_krpm * 1000.0 * 0.10471975511965977;
    in.card_pot_bits = static_cast<std::uint32_t>(std::clamp(card.pot.adc_bits, 2, 16));
    in.card_tach_bits = static_cast<std::uint32_t>(std::clamp(card.tach.adc_bits, 2, 16));
    const hil_io::SafetyConfig s = hil_io::resolve_for_run(base, in);
    if (const std::string err = hil_io::validate(s); !err.empty()) throw std::invalid_argument(err);
    return s;
  }

  SafetyGate(const hil_io::SafetyConfig& cfg, bool lockstep, std::int64_t T_ns)
      : lockstep_(lockstep),
        T_ns_(T_ns),
        grace_ticks_(std::max<std::int64_t>(
            20, static_cast<std::int64_t>(cfg.prerun_window_s * 1e9) / std::max<std::int64_t>(T_ns, 1))),
        sup_(cfg, lockstep ? 0 : hil_io::rt::monotonic_ns()) {}

  /// Every frame the node's ContractReceiver classified (now_ns: the node's time; unused in lockstep).
  void on_frame(const hil_io::FrameCheck& c, const hil_io::ContractReceiver& rx, std::int64_t now_ns) noexcept {  // real-time
    sup_.on_frame(c, rx, lockstep_ ? virtual_ns_ : now_ns);
  }

  /// Start of tick k, before the controller's update: clock, timeouts, the pre-run gate. Returns true when
  /// the amplifier gets enabled at this tick after disabled ticks (the caller restarts its controller from
  /// rest, so nothing wound up while the gate held the amplifier off).
  bool begin(std::uint64_t k) noexcept {  // real-time
    now_ = lockstep_ ? static_cast<std::int64_t>(k) * T_ns_ : hil_io::rt::monotonic_ns();
    k_ = k;
    if (first_tick_ < 0) {
      first_tick_ = static_cast<std::int64_t>(k);
      t0_ns_ = now_ - static_cast<std::int64_t>(k) * T_ns_;  // the run's t = 0 on the supervisor's clock
    }
    (void)sup_.poll(now_);
    if (sup_.phase() != hil_io::SafetySupervisor::Phase::kPreRun) return false;
    const hil_io::PreRunReport pr = sup_.pre_run(now_);
    if (pr.ok) {
      sup_.arm(now_);
      armed_at_tick_ = static_cast<std::int64_t>(k);
      return armed_at_tick_ > first_tick_;
    }
    if (lockstep_ || static_cast<std::int64_t>(k) - first_tick_ >= grace_ticks_) sup_.refuse(pr, now_);
    return false;
  }

  /// The amplifier command of the tick begun last, for the controller's request u_c.
  hil_io::AmpOutput command(double u_c) noexcept {  // real-time
    const hil_io::AmpOutput o = sup_.command(now_, u_c);
    if (o.stopping && !o.enable && disabled_tick_ < 0) disabled_tick_ = static_cast<std::int64_t>(k_);
    virtual_ns_ = static_cast<std::int64_t>(k_ + 1) * T_ns_;
    return o;
  }

  hil_io::AmpOutput cycle(std::uint64_t k, double u_c) noexcept {  // real-time
    (void)begin(k);
    return command(u_c);
  }

  /// ctx.stop was raised (1 STOP, 2 ABORT, 3 signal — dds::StopRequest). Returns true while the ramp-down
  /// still needs cycles (keep running the loop), false once the amplifier is disabled.
  bool stopping_for(int stop, std::int64_t now_ns) noexcept {  // real-time
    if (stop == 0) return false;
    if (!sup_.tripped())
      sup_.request_stop(stop == 3 ? hil_io::StopReason::kOperatorAbort : hil_io::StopReason::kBenchAbort,
                        lockstep_ ? virtual_ns_ : now_ns, static_cast<double>(stop));
    return disabled_tick_ < 0;
  }

  /// Amp_Enable = 0 at the end of the run (a few frames, so one lost frame does not matter).
  void send_disable(hil_io::Bus& bus, hil_io::AliveCounter& counter, std::uint16_t tick) noexcept {
    for (int i = 0; i < 3; ++i) {
      hil_io::AmplifierCommand a;
      a.counter = counter.next();
      a.enable = false;
      a.tick = tick;
      a.u_c_V = 0.0;
      hil_io::CanFrame f;
      (void)hil_io::encode(a, f);
      (void)bus.send(f);
    }
  }

  [[nodiscard]] bool tripped() const noexcept { return sup_.tripped(); }
  [[nodiscard]] const hil_io::SafetySupervisor& supervisor() const noexcept { return sup_; }

  /// "" when no stop was latched; else "interlock: <reason>: … ; amplifier disabled N ms after the stop".
  [[nodiscard]] std::string reason() const {
    if (!sup_.tripped()) return {};
    hil_io::StopEvent e = sup_.event();
    e.t_ns -= t0_ns_;  // t relative to the run's start (tick 0)
    std::string s = "interlock: " + hil_io::format_stop(e);
    char b[160];
    if (disabled_tick_ >= 0 && sup_.disabled_at_ns() > 0) {
      std::snprintf(b, sizeof b, "; amplifier disabled %.1f ms after the stop (tick %lld; bound: ramp %.0f ms + 1 period)",
                    static_cast<double>(sup_.disabled_at_ns() - sup_.event().t_ns) * 1e-6,
                    static_cast<long long>(disabled_tick_), sup_.ramp().ramp_time_s() * 1e3);
      s += b;
    } else if (!hil_io::is_pre_run(sup_.event().reason)) {
      s += "; the run ended during the ramp-down (Amp_Enable = 0 sent at the end)";
    } else {
      s += "; the amplifier was never enabled";
    }
    return s;
  }

 private:
  bool lockstep_;
  std::int64_t T_ns_;
  std::int64_t grace_ticks_;
  hil_io::SafetySupervisor sup_;
  std::int64_t virtual_ns_ = 0;
  std::int64_t first_tick_ = -1;
  std::int64_t t0_ns_ = 0;
  std::int64_t now_ = 0;
  std::uint64_t k_ = 0;
  std::int64_t armed_at_tick_ = -1;
  std::int64_t disabled_tick_ = -1;
};

}  // namespace finhil::controller_node
