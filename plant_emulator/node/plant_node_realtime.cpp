// finhil-plant, real time: absolute-deadline cycles at the control period. The emulated actuator applies an
// amplifier frame when it arrives, like a real drive: tick k's sensor frames go out at d_k, the cycle then
// waits (in epoll, on the cycle thread) for the frame answering them, and the integration of [t_k, t_k+1)
// switches to each command received at the RK4 step of its arrival, measured from the sample. A frame that
// arrives after the wait is applied from the next tick on.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "plant_node_cycle.hpp"

namespace finhil::plant_node {

namespace {

constexpr std::int64_t kWaitMarginNs = 100'000;  // the wait ends this long before the next tick's deadline
constexpr std::size_t kMaxSwitches = 8;          // commands applied within one tick (more: the last wins)

class RealtimeCycle {
 public:
  RealtimeCycle(Loop& l, const PlantNodeOptions& opt)
      : l_(l),
        window_ns_(std::llround(opt.rt_answer_window_s * 1e9)),
        dt_ns_(std::max<std::int64_t>(1, std::llround(l.r.dt * 1e9))),
        grace_ns_(std::llround(opt.stop_grace_s * 1e9)) {}

  rt::CycleAction tick(const rt::CycleInfo& ci) {
    PlantNode::Run& r = l_.r;
    Cycle& cy = l_.cy;
    const std::uint64_t k = ci.tick;
    const std::int64_t t_ns = static_cast<std::int64_t>(k) * l_.T_ns;
    if (!armed_) {
      cy.watchdog.arm(ci.wake_ns);
      cy.rx.monitor().reset(ci.wake_ns);  // E2E timeouts count from the first tick, not from ARM
      armed_ = true;
    }
    drain(ci.wake_ns);  // answers that came after the previous wait: in force from t_k
    // The watchdog is checked once per tick: it trips at the last tick before the silence exceeds watchdog_s
    // (its check one period ahead), so the safe state comes within watchdog_s (+ this wake-up's lateness) of
    // the last valid command, never a tick later (docs/nodes.md "Faults of the nodes").
    if (cy.watchdog.update(ci.wake_ns + l_.T_ns) == rt::WatchdogEvent::kTripped)
      cy.safe_now(cy.watchdog_reason(), static_cast<std::uint32_t>(k), t_ns);  // the fault frames, at once
    if (stop_ns_ < 0 && l_.ctx.stop.load(std::memory_order_relaxed) != 0) stop_ns_ = ci.wake_ns;
    if (stop_ns_ >= 0 && output_off_after_stop(static_cast<std::uint32_t>(k), t_ns, ci.wake_ns))
      return rt::CycleAction::kStop;
    if (r.udp != nullptr) r.udp->cork();  // POT + TACH (+ status, FIN_CMD) in one sendmmsg: one wake-up
    cy.sample_and_send(static_cast<long>(k) * r.n_ctrl, static_cast<std::uint32_t>(k), t_ns);
    cy.send_applied(static_cast<std::uint32_t>(k), t_ns, rt::monotonic_ns());
    cy.send_fin_cmd(static_cast<std::uint32_t>(k));
    l_.periodic_frames(k, t_ns);
    if (r.udp != nullptr && r.udp->flush() != hil_io::SendResult::kOk) ++cy.tx_fail;
    const std::int64_t sample_ns = rt::monotonic_ns();
    n_switches_ = 0;
    // Never past the next tick's deadline: after a stall the node catches up at once (its late ticks' answers
    // apply from the next tick), instead of waiting for answers the controller, on its clock, no longer sends.
    if (!cy.safe) wait_for_answer(k, sample_ns, std::min(sample_ns + window_ns_, ci.deadline_ns + l_.T_ns - kWaitMarginNs));
    l_.push_row(cy.integrate_tick(k, t_ns, true, std::span<const CommandSwitch>(switches_.data(), n_switches_)), false);
    l_.k_done = k + 1;
    return l_.k_done >= r.N ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
  }

  [[nodiscard]] std::uint64_t answered() const noexcept { return answered_; }

 private:
  // After a stop request (STOP, ABORT, the bench lost, a signal) the plant keeps its cycle — sensors, ACT_STATUS,
  // heartbeat, its AMP_CMD watchdog — until its output is off: the controller's Amp_Enable = 0 (the end of its
  // ramp-down), the watchdog's Fault when the controller is gone, or, for a controller that keeps the amplifier
  // enabled, its own protective stop stop_grace_s after the request. Then its last frames say so. True: done.
  bool output_off_after_stop(std::uint32_t tick, std::int64_t t_ns, std::int64_t now_ns) noexcept {
    Cycle& cy = l_.cy;
    if (!cy.safe && cy.amp_enabled && now_ns - stop_ns_ < grace_ns_) return false;
    if (!cy.safe && cy.amp_enabled) cy.safe_now("stop request: amplifier still enabled by the controller", tick, t_ns);
    cy.send_final(tick, t_ns);
    return true;
  }

  // Every frame queued now, applied at once (time now_ns).
  void drain(std::int64_t now_ns) noexcept {
    PlantNode::Run& r = l_.r;
    (void)r.io->poll();
    if (r.io->stopped()) r.io->restart();
    for (;;) {
      const std::size_t n = r.bus->poll(l_.cy.buf.data(), l_.cy.buf.size());
      for (std::size_t i = 0; i < n; ++i) (void)l_.cy.on_wire(l_.cy.buf[i], now_ns);
      if (n < l_.cy.buf.size()) return;
    }
  }

  // Until the frame answering tick k (Amp_Tick = k) or until_ns: each usable command becomes a switch at the
  // RK4 step of its arrival; u_c stays the command in force at t_k for the integration to switch from.
  void wait_for_answer(std::uint64_t k, std::int64_t sample_ns, std::int64_t until_ns) noexcept {
    PlantNode::Run& r = l_.r;
    Cycle& cy = l_.cy;
    const double u_at_tk = cy.u_c;
    const auto tick16 = static_cast<std::uint16_t>(k & 0xFFFFU);
    bool answered = false;
    while (!answered) {
      (void)r.io->poll();
      if (r.io->stopped()) r.io->restart();
      const std::size_t n = r.bus->poll(cy.buf.data(), cy.buf.size());
      const std::int64_t now = rt::monotonic_ns();
      for (std::size_t i = 0; i < n; ++i) {
        const CanFrame& f = cy.buf[i];
        const long step = std::clamp<long>(static_cast<long>((now - sample_ns + dt_ns_ - 1) / dt_ns_), 0, r.n_ctrl);
        // applied (monotonic clock) at the RK4 step of its arrival, the instant the integration switches to it
        if (!cy.on_wire(f, now, sample_ns + step * dt_ns_)) continue;  // not usable: counted, never applied
        const std::size_t slot = std::min(n_switches_, kMaxSwitches - 1);
        switches_[slot] = CommandSwitch{step, cy.u_c};
        n_switches_ = slot + 1;
        answered = answered || cy.rx.amplifier_command().tick == tick16;
      }
      if (answered || now >= until_ns || cy.safe) break;
      r.io->run_one_for(std::chrono::nanoseconds(until_ns - now));
      if (r.io->stopped()) r.io->restart();
    }
    if (answered) ++answered_;
    if (!cy.safe) cy.u_c = u_at_tk;
  }

  Loop& l_;
  const std::int64_t window_ns_, dt_ns_, grace_ns_;
  std::int64_t stop_ns_ = -1;  // when the stop request was first seen (monotonic), -1: none
  bool armed_ = false;
  std::array<CommandSwitch, kMaxSwitches> switches_{};
  std::size_t n_switches_ = 0;
  std::uint64_t answered_ = 0;
};

}  // namespace

void run_realtime(Loop& l, const PlantNodeOptions& opt, std::int64_t start_monotonic_ns) {
  rt::LoopConfig lc;
  lc.period_ns = l.T_ns;
  lc.max_cycles = l.r.N;
  lc.start_ns = start_monotonic_ns;
  lc.overrun = rt::OverrunPolicy::kCatchUp;  // the physics needs every period (late ones run back to back)
  rt::MonotonicClock clock;
  rt::PeriodicLoop loop(lc, clock);
  RealtimeCycle cycle(l, opt);
  (void)loop.run(
      [&](const rt::CycleInfo& ci) {
        const rt::CycleAction a = cycle.tick(ci);
        if ((ci.tick & 127U) == 0) {
          l.publish_counters(loop);
          l.counters.push_summary(loop.summary());
        }
        return a;
      },
      nullptr);
  l.publish_counters(loop);
  l.counters.push_summary(loop.summary());
  std::fprintf(stderr, "%s: real-time ticks answered within the window: %llu of %llu\n", l.r.plan.run_id().c_str(),
               static_cast<unsigned long long>(cycle.answered()), static_cast<unsigned long long>(l.k_done));
}

}  // namespace finhil::plant_node
