// finhil-plant, lockstep: the plant is the time master — tick k's sensor frames, SYNC(k), the controller's
// answer, the integration of [t_k, t_k+1) (docs/nodes.md, docs/run-protocol.md).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "plant_node_cycle.hpp"

namespace finhil::plant_node {

namespace {

class LockstepCycle {
 public:
  LockstepCycle(Loop& l, const PlantNodeOptions& opt)
      : l_(l),
        spin_ns_(rt::lockstep_spin_budget_ns()),
        wall_timeout_ns_(std::llround(std::max(l.r.watchdog_s, 1e-3) * opt.lockstep_timeout_factor * 1e9)),
        answer_deadline_ns_(std::llround(l.r.answer_deadline_s * 1e9)),
        peer_timeout_ns_(l.r.external_controller ? 0 : std::llround(opt.peer_timeout_s * 1e9)) {}

  // One tick: tick k's sensor frames, the delivery barrier, SYNC(k), the controller's answer, the integration.
  rt::CycleAction tick(const rt::CycleInfo& ci) {
    PlantNode::Run& r = l_.r;
    Cycle& cy = l_.cy;
    const std::uint64_t k = ci.tick;
    const std::int64_t t_ns = static_cast<std::int64_t>(k) * l_.T_ns;
    if (l_.ctx.stop.load(std::memory_order_relaxed) != 0) return rt::CycleAction::kStop;
    cy.release_due(t_ns);
    const long s0 = static_cast<long>(k) * r.n_ctrl;
    // udp: tick k's frames leave in one sendmmsg (one datagram each): the controller wakes once, not
    // once per frame (each wake-up used to preempt this node inside sendto).
    if (r.udp != nullptr) r.udp->cork();
    cy.sample_and_send(s0, static_cast<std::uint32_t>(k), t_ns);
    cy.send_applied(static_cast<std::uint32_t>(k), t_ns, t_ns);
    l_.periodic_frames(k, t_ns);
    cy.send_fin_cmd(static_cast<std::uint32_t>(k));  // the autopilot's command of tick k (before SYNC(k))
    if (r.udp != nullptr && r.udp->flush() != hil_io::SendResult::kOk) ++cy.tx_fail;
    delivery_barrier();
    cy.send_sync(static_cast<std::uint32_t>(k));  // closes tick k: its sensor frames precede it
    const std::int64_t w0 = rt::monotonic_ns();
    send_ns_ += w0 - ci.wake_ns;
    const Wait w = wait_for_answer(k, t_ns, w0 + (r.external_controller ? answer_deadline_ns_ : wall_timeout_ns_), w0);
    if (w != Wait::kAnswered) {
      ended_ = w;
      timeout_tick_ = k;
      cy.u_c = 0.0;
      cy.safe_now(w == Wait::kPeerLost       ? "controller lost"
                  : r.external_controller ? "controller timeout"
                                          : "lockstep timeout",
                  static_cast<std::uint32_t>(k), t_ns);
      return rt::CycleAction::kStop;
    }
    if (cy.watchdog.update(t_ns) == rt::WatchdogEvent::kTripped)
      cy.safe_now(cy.watchdog_reason(), static_cast<std::uint32_t>(k), t_ns);
    const std::int64_t i0 = rt::monotonic_ns();
    wait_ns_ += i0 - w0;
    l_.push_row(cy.integrate_tick(k, t_ns, true), true);
    integrate_ns_ += rt::monotonic_ns() - i0;
    l_.k_done = k + 1;
    return rt::CycleAction::kContinue;
  }

  // The loop's breakdown line on stderr and, for a timeout, the run's outcome.
  void report(const std::string& node_name, const std::string& run_id, dds::RunReport& rep) const {
    const double kd = static_cast<double>(std::max<std::uint64_t>(l_.k_done, 1));
    std::fprintf(stderr,
                 "%s: run %s lockstep cycle breakdown: {\"ticks\": %llu, \"sample_encode_send_us\": %.3f, "
                 "\"wait_amplifier_us\": %.3f, \"integrate_rk4_us\": %.3f, \"rk4_steps_per_tick\": %ld, "
                 "\"delivery_barrier_timeouts\": %llu}\n",
                 node_name.c_str(), run_id.c_str(), static_cast<unsigned long long>(l_.k_done),
                 static_cast<double>(send_ns_) * 1e-3 / kd, static_cast<double>(wait_ns_) * 1e-3 / kd,
                 static_cast<double>(integrate_ns_) * 1e-3 / kd, l_.r.n_ctrl,
                 static_cast<unsigned long long>(barrier_timeouts_));
    if (ended_ == Wait::kAnswered) return;
    rep.outcome = msg::OUTCOME_ERROR;
    const std::string k = std::to_string(timeout_tick_);
    if (ended_ == Wait::kPeerLost)
      rep.reason = "controller lost at tick " + k + ": no frame of the controller (AMP_CMD, HB_CONTROLLER) for " +
                   std::to_string(peer_timeout_ns_ / 1'000'000) + " ms wall clock after SYNC(" + k + ")";
    else if (l_.r.external_controller)
      rep.reason = "controller timeout at tick " + k + ": no AMP_CMD(" + k + ") within " +
                   std::to_string(answer_deadline_ns_ / 1'000'000) + " ms of SYNC(" + k +
                   ") (the controller profile's lockstep answer deadline)";
    else
      rep.reason = "lockstep timeout at tick " + k + " (no amplifier frame within " +
                   std::to_string(wall_timeout_ns_ / 1'000'000) + " ms wall clock)";
  }

 private:
  // Delivery barrier (udp): loopback multicast does not promise order across sends (a sender that migrates
  // between CPUs queues its datagrams on different per-CPU backlogs; under load one backlog can be processed
  // after the other), so SYNC(k) could overtake POT(k)/TACH(k) and the controller would compute tick k from tick
  // k-1's measurement: a different, load-dependent trajectory. The kernel delivers one multicast datagram to
  // every member socket of this host in one pass, so once this node's own socket holds the copies of everything
  // it sent, so does the controller's: SYNC(k) is sent only then (normally at once: loopback delivers within
  // sendto).
  void delivery_barrier() {
    PlantNode::Run& r = l_.r;
    if (!r.own_barrier) return;
    const std::int64_t bdl = rt::monotonic_ns() + 100'000'000;
    for (;;) {
      const hil_io::BusCounters bc = r.bus->counters();
      if (bc.own_ignored >= bc.tx) break;
      if (rt::monotonic_ns() >= bdl) {
        ++barrier_timeouts_;
        break;
      }
      (void)r.io->poll();
      if (r.io->stopped()) r.io->restart();
    }
  }

  enum class Wait : std::uint8_t { kAnswered, kTimeout, kPeerLost };

  // Wait (wall clock, until `deadline`) for the controller's answer to tick k. kPeerLost: a controller that has
  // answered before sent nothing (no AMP_CMD, no HB_CONTROLLER — it heartbeats while it waits for SYNC) for
  // peer_timeout after both its last frame and SYNC(k): dead, not slow (the lockstep timeout is for slow).
  Wait wait_for_answer(std::uint64_t k, std::int64_t t_ns, std::int64_t deadline, std::int64_t w0) {
    PlantNode::Run& r = l_.r;
    Cycle& cy = l_.cy;
    for (;;) {
      // One frame at a time, and nothing after the answer to tick k: a frame that follows it (the controller's
      // final Amp_Enable = 0 frame, which echoes tick N-1 too) must not be applied in tick k just because it
      // happened to arrive in the same batch (wall-clock race → u_amp/u_c_applied of the last truth row
      // differed between runs). It stays queued for the next tick's wait.
      bool answered = false;
      const std::size_t n = r.bus->poll(cy.buf.data(), 1);
      for (std::size_t i = 0; i < n; ++i) {
        const CanFrame& f = cy.buf[i];
        hil_io::AmplifierCommand a;
        bool for_k = f.id == hil_io::can_id::kAmplifierCommand && hil_io::decode(f, a) == hil_io::DecodeStatus::kOk &&
                     a.tick == static_cast<std::uint16_t>(k & 0xFFFFU);
        // An external controller's answer that fails the E2E check still answers tick k (its raw Amp_Tick): it
        // is not applied, the watchdog is not fed — bad CRCs end in the watchdog's safe state with the E2E
        // count as the reason, not in a timeout.
        if (!for_k && r.external_controller && f.id == hil_io::can_id::kAmplifierCommand && f.dlc == 6 &&
            !f.extended && (f.data[2] | (f.data[3] << 8)) == static_cast<int>(k & 0xFFFFU))
          for_k = true;
        if (Cycle::from_controller(f)) {
          last_peer_ns_ = rt::monotonic_ns();
          peer_answered_ = peer_answered_ || f.id == hil_io::can_id::kAmplifierCommand;
        }
        cy.on_wire(f, t_ns);
        answered = answered || for_k;
      }
      if (answered) return Wait::kAnswered;
      const std::int64_t now = rt::monotonic_ns();
      if (now >= deadline) return Wait::kTimeout;
      if (peer_timeout_ns_ > 0 && peer_answered_ && now - std::max(last_peer_ns_, w0) >= peer_timeout_ns_)
        return Wait::kPeerLost;
      if (now - w0 < spin_ns_) {  // spin briefly (the answer takes microseconds), then block
        (void)r.io->poll();
        if (r.io->stopped()) r.io->restart();
        rt::spin_pause();
        continue;
      }
      r.io->run_one_for(std::chrono::nanoseconds(std::min<std::int64_t>(deadline - now, 1'000'000)));
      if (r.io->stopped()) r.io->restart();
    }
  }

  Loop& l_;
  const std::int64_t spin_ns_, wall_timeout_ns_, answer_deadline_ns_, peer_timeout_ns_;
  std::int64_t send_ns_ = 0, wait_ns_ = 0, integrate_ns_ = 0;
  std::uint64_t barrier_timeouts_ = 0;
  std::int64_t last_peer_ns_ = 0;  // monotonic time of the controller's last frame
  bool peer_answered_ = false;     // the controller has sent an AMP_CMD in this run
  Wait ended_ = Wait::kAnswered;   // why the run ended early (kAnswered: it did not)
  std::uint64_t timeout_tick_ = 0;
};

}  // namespace

void run_lockstep(Loop& l, const PlantNodeOptions& opt, const std::string& node_name, dds::RunReport& rep) {
  rt::FreeRunningTickSource src;
  rt::LoopConfig lc;
  lc.period_ns = l.T_ns;
  lc.max_cycles = l.r.N;
  rt::PeriodicLoop loop(lc, src);
  LockstepCycle cycle(l, opt);
  l.cy.watchdog.arm(0);
  (void)loop.run(
      [&](const rt::CycleInfo& ci) {
        const rt::CycleAction a = cycle.tick(ci);
        if (a == rt::CycleAction::kContinue && (ci.tick & 63U) == 0) l.publish_counters(loop);
        return a;
      },
      nullptr);
  l.publish_counters(loop);
  l.counters.push_summary(loop.summary());
  cycle.report(node_name, l.r.plan.run_id(), rep);
}


}  // namespace finhil::plant_node
