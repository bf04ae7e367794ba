#pragma once
// finhil-plant internals shared by the node (plant_node.cpp) and its two cycles (plant_node_lockstep.cpp,
// plant_node_realtime.cpp): the run built at ARM, the cycle state of one run, and what both time modes share.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include <finhil/controller/reference.hpp>
#include <finhil/hil_io/bus.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/hil_io/e2e.hpp>
#include <finhil/hil_io/fault_injection.hpp>
#include <finhil/hil_io/rt/runtime.hpp>
#include <finhil/hil_io/udp_bus.hpp>
#include <finhil/plant/disturbance_schedule.hpp>
#include <finhil/plant/fin_actuator.hpp>

#include "plant_node.hpp"

namespace finhil::plant_node {

namespace rt = hil_io::rt;
using hil_io::CanFrame;

inline constexpr std::size_t kMaxDelayed = 4096;
/// One ground-truth row (trivially copyable: goes through the SPSC ring).
struct TruthRow {
  double t_s, theta_m, omega_m, i_a, theta_L, omega_L, T_L, u_amp, u_c_applied, U, e_bound;
  bool saturated, at_end_stop, safe_state;
};

struct SensorFaultDef {
  msg::SensorFaultKind kind;
  double t0, t1, value;
};

struct PlantNode::Run {
  msg::Plan plan;
  plant::PlantParams pp;
  std::unique_ptr<plant::FinActuator> plant;
  std::unique_ptr<plant::DisturbanceSchedule> schedule;
  std::vector<SensorFaultDef> sensor_faults;
  std::vector<hil_io::CanFault> can_faults_tx, can_faults_rx;
  bool lockstep = true;
  double T = 1e-3, dt = 2e-5, watchdog_s = 0.02;
  long n_ctrl = 50, n_pot = 50, n_tach = 50;
  std::uint64_t N = 0;
  std::string can_uri;
  bool own_barrier = false;  // lockstep on udp: see the own copies of a tick's frames before its SYNC
  double e_scale = 0.0;  // c1 / b1 of the card's nominal model (truth e_bound, feed-forward lumping)
  // FIN_CMD (the autopilot's fin command, sent every tick from the plan's reference; docs/can-contract.md)
  std::unique_ptr<controller::ReferenceGenerator> reference;
  // An external controller under test (plan.controller.name "external", docs/controller-contract.md): lockstep
  // answer deadline (wall clock after SYNC(k)), the plant's own end-stop interlock, a bad-E2E answer counts.
  bool external_controller = false;
  double answer_deadline_s = 0.0;

  // built at ARM only
  std::unique_ptr<boost::asio::io_context> io;
  std::unique_ptr<hil_io::Bus> bus;
  hil_io::UdpBus* udp = nullptr;  // lockstep on udp without emulation: batched sends (cork/flush)
  std::unique_ptr<hil_io::FaultEngine> tx_engine, rx_engine;  // lockstep (virtual time)
  std::uint32_t batch_index = 0;  // before pub: the publisher's final drain (in its destructor) still counts
  std::unique_ptr<rt::SpscRing<TruthRow>> ring;
  std::unique_ptr<rt::Publisher> pub;
};


inline plant::SensorFaults faults_at(const std::vector<SensorFaultDef>& defs, double t) noexcept {
  plant::SensorFaults f;
  for (const auto& d : defs) {
    if (t < d.t0 || (d.t1 >= 0.0 && t >= d.t1)) continue;
    switch (d.kind) {
      case msg::SF_TACH_LOSS: f.tach_loss = true; break;
      case msg::SF_TACH_STUCK: f.tach_stuck = true; f.tach_stuck_value = d.value; break;
      case msg::SF_TACH_NOISE_BURST: f.tach_noise_burst_sigma = d.value; break;
      case msg::SF_POT_STUCK: f.pot_stuck = true; f.pot_stuck_value = d.value; break;
      case msg::SF_POT_NOISE_BURST: f.pot_noise_burst_sigma = d.value; break;
    }
  }
  return f;
}

/// Real time: an amplifier command that arrived during tick k's integration interval, in force from RK4 step
/// `step` (0 … n_ctrl) of the tick on.
struct CommandSwitch {
  long step = 0;
  double u_c = 0.0;
};

/// The cycle state of one run (plain data; nothing here allocates after construction).
struct Cycle {
  PlantNode::Run& r;
  const plant::FinActuator& plant;
  plant::Sensors sensors;
  plant::PlantState x;
  hil_io::ContractReceiver rx;
  rt::Watchdog watchdog;
  hil_io::AliveCounter c_sync, c_pot, c_tach, c_status, c_fin, c_applied;
  /// The amplifier command the output follows (echoed in ACT_APPLIED) and since when (lockstep: the virtual
  /// time of its acceptance; real time: the monotonic clock at its RK4 switch instant).
  struct AppliedEcho {
    bool valid = false, enable = false;
    std::uint16_t tick = 0;
    std::uint8_t counter = 0;
    std::int64_t t_ns = 0;
  } applied;
  double u_c = 0.0;            // command in force (ZOH)
  bool amp_enabled = false;
  bool safe = false;           // latched safe state (watchdog / over-current)
  bool final_sent = false;     // the last frames of a stopped run (send_final) went out
  bool over_current = false;
  bool e2e_seen = false;
  bool sensor_fault = false;
  double over_current_A;
  std::uint64_t tx = 0, rx_n = 0, tx_fail = 0;
  std::string fault_reason;
  double fault_t = -1.0;
  plant::PlantOutputs out{};
  // lockstep delayed frames (virtual time)
  struct Delayed {
    CanFrame f;
    std::int64_t due_ns;
    bool to_rx;
  };
  std::vector<Delayed> delayed;
  std::array<CanFrame, 64> buf{};

  Cycle(PlantNode::Run& run, double oc)
      : r(run), plant(*run.plant), sensors(run.pp.pot, run.pp.tach, run.pp.gear(), run.plan.seed()),
        x(run.plant->initial_state(0.0)), rx(0), watchdog(rt::WatchdogConfig{
            static_cast<std::int64_t>(std::llround(run.watchdog_s * 1e9)), true}),
        over_current_A(oc) {
    delayed.reserve(kMaxDelayed);
  }

  void send_now(const CanFrame& f) noexcept {
    if (r.bus->send(f) == hil_io::SendResult::kOk) ++tx;
    else ++tx_fail;
  }
  /// Transmit (lockstep: through the virtual-time fault engine).
  void send(const CanFrame& f, std::int64_t t_ns) noexcept {
    if (!r.tx_engine) {
      send_now(f);
      return;
    }
    hil_io::FaultEngine::Decision d;
    r.tx_engine->apply(f, static_cast<double>(t_ns) * 1e-9, d);
    for (std::size_t i = 0; i < d.count; ++i) {
      if (d.out[i].delay_ns <= 0) send_now(d.out[i].frame);
      else if (delayed.size() < kMaxDelayed) delayed.push_back(Delayed{d.out[i].frame, t_ns + d.out[i].delay_ns, false});
    }
  }
  /// Lockstep: release delayed frames that are due at virtual time t_ns (in due order).
  void release_due(std::int64_t t_ns) noexcept {
    for (;;) {
      std::size_t best = delayed.size();
      for (std::size_t i = 0; i < delayed.size(); ++i)
        if (delayed[i].due_ns <= t_ns && (best == delayed.size() || delayed[i].due_ns < delayed[best].due_ns)) best = i;
      if (best == delayed.size()) return;
      const Delayed d = delayed[best];
      delayed.erase(delayed.begin() + static_cast<std::ptrdiff_t>(best));
      if (d.to_rx) accept(d.f, t_ns);
      else send_now(d.f);
    }
  }

  /// An amplifier-side frame reached the plant's application (after rx faults). Returns true if usable.
  /// apply_t_ns: when the command takes effect (< 0: now_ns).
  bool accept(const CanFrame& f, std::int64_t now_ns, std::int64_t apply_t_ns = -1) noexcept {
    const hil_io::FrameCheck c = rx.on_frame(f, now_ns);
    if (c.message == nullptr || c.message->message != hil_io::MessageId::kAmplifierCommand) return false;
    if (!hil_io::is_usable(c.status)) {
      e2e_seen = true;
      return false;
    }
    const hil_io::AmplifierCommand& a = rx.amplifier_command();
    amp_enabled = a.enable;
    if (!safe) u_c = a.enable ? a.u_c_V : 0.0;
    if (!safe) applied = AppliedEcho{true, a.enable, a.tick, a.counter, apply_t_ns < 0 ? now_ns : apply_t_ns};
    watchdog.feed(now_ns);
    return true;
  }
  /// A frame arrived from the wire: lockstep applies the rx fault engine first.
  bool on_wire(const CanFrame& f, std::int64_t now_ns, std::int64_t apply_t_ns = -1) noexcept {
    ++rx_n;
    if (!r.rx_engine) return accept(f, now_ns, apply_t_ns);
    hil_io::FaultEngine::Decision d;
    r.rx_engine->apply(f, static_cast<double>(now_ns) * 1e-9, d);
    bool ok = false;
    for (std::size_t i = 0; i < d.count; ++i) {
      if (d.out[i].delay_ns <= 0) ok = accept(d.out[i].frame, now_ns) || ok;
      else if (delayed.size() < kMaxDelayed) delayed.push_back(Delayed{d.out[i].frame, now_ns + d.out[i].delay_ns, true});
    }
    return ok;
  }

  void enter_safe(const char* why, double t) noexcept {
    if (safe) return;
    safe = true;
    u_c = 0.0;
    if (fault_t < 0.0) {
      fault_t = t;
      char b[512];  // why (≤ 160 shown) + the largest %.6f of a double
      std::snprintf(b, sizeof b, "%.160s at t=%.6f s", why, t);
      fault_reason = b;  // (one small allocation, once, when the fault happens)
    }
  }

  /// ACT_APPLIED of tick k (sent after tick k's sensor frames): the command the output follows and its age at
  /// now_ns (the clock of AppliedEcho::t_ns: lockstep t_k, real time the monotonic clock at sending). In Fault
  /// the output follows no command: Ap_Valid = 0.
  void send_applied(std::uint32_t k, std::int64_t t_ns, std::int64_t now_ns) noexcept {
    hil_io::AppliedCommandFrame a;
    a.counter = c_applied.next();
    a.tick = static_cast<std::uint16_t>(k & 0xFFFFU);
    if (applied.valid && !safe) {
      a.valid = true;
      a.enable = applied.enable;
      a.cmd_tick = applied.tick;
      a.cmd_counter = applied.counter;
      a.age_s = static_cast<double>(std::max<std::int64_t>(now_ns - applied.t_ns, 0)) * 1e-9;
    }
    CanFrame f;
    (void)hil_io::encode(a, f);  // an age beyond 40.95 ms saturates (kClamped); sent anyway
    send(f, t_ns);
  }

  void send_status(std::uint32_t tick, std::int64_t t_ns) noexcept {
    hil_io::ActuatorStatusFrame s;
    s.counter = c_status.next();
    s.state = safe ? hil_io::ActuatorState::kFault
                   : (amp_enabled ? hil_io::ActuatorState::kEnabled : hil_io::ActuatorState::kDisabled);
    s.tick = static_cast<std::uint16_t>(tick & 0xFFFFU);
    const plant::PlantOutputs o = plant.evaluate(x, u_c, r.schedule->at(static_cast<double>(t_ns) * 1e-9));
    s.faults.amp_saturated = o.saturated;
    s.faults.over_current = over_current;
    s.faults.watchdog_tripped = watchdog.tripped();
    s.faults.end_stop_neg = o.at_end_stop && x.theta_L < 0.0;
    s.faults.end_stop_pos = o.at_end_stop && x.theta_L > 0.0;
    s.faults.safe_state = safe;
    s.faults.e2e_error_seen = e2e_seen;
    s.faults.sensor_fault = sensor_fault;
    const std::uint64_t e = rx.monitor().counters(hil_io::MessageId::kAmplifierCommand).errors();
    s.e2e_error_count = static_cast<std::uint8_t>(std::min<std::uint64_t>(e, 255));
    s.current_A = x.i_a;
    CanFrame f;
    if (hil_io::encode(s, f) != hil_io::EncodeStatus::kOk) return;
    send(f, t_ns);
    e2e_seen = false;
  }

  /// HB_ACTUATOR: Operational while the plant streams (Disabled, Enabled and Fault alike), Stopped with its last
  /// frames when it stops streaming on purpose (docs/actuator-contract.md §4).
  void send_heartbeat(std::int64_t t_ns, bool stopped = false) noexcept {
    CanFrame f;
    (void)hil_io::encode(hil_io::HeartbeatFrame{hil_io::NodeId::kActuator,
                                                 stopped ? hil_io::NmtState::kStopped : hil_io::NmtState::kOperational},
                         f);
    send(f, t_ns);
  }

  /// A protective stop (watchdog, controller lost, over-current …) announced at once: output off, ACT_STATUS
  /// with St_State Fault and the heartbeat, without waiting for their periods.
  void safe_now(const char* why, std::uint32_t tick, std::int64_t t_ns) noexcept {
    enter_safe(why, static_cast<double>(t_ns) * 1e-9);
    send_status(tick, t_ns);
    send_heartbeat(t_ns);
  }

  /// The run's last frames when the plant stops streaming after a stop request or a fault: the output is off
  /// (Disabled unless a fault latched Fault), ACT_STATUS says so, the heartbeat says Stopped.
  void send_final(std::uint32_t tick, std::int64_t t_ns) noexcept {
    if (final_sent) return;
    final_sent = true;
    u_c = 0.0;
    amp_enabled = false;
    send_status(tick, t_ns);
    send_heartbeat(t_ns, true);
  }

  /// A frame from the controller (AMP_CMD or HB_CONTROLLER): a sign of life of the peer.
  [[nodiscard]] static bool from_controller(const CanFrame& f) noexcept {
    return !f.extended && (f.id == hil_io::can_id::kAmplifierCommand ||
                           f.id == hil_io::can_id::heartbeat(hil_io::NodeId::kController));
  }

  /// Sample the sensors due at step s and send their frames (tick k).
  void sample_and_send(long s, std::uint32_t k, std::int64_t t_ns) noexcept {
    const double t = static_cast<double>(s) * r.dt;
    const bool pot_due = s % r.n_pot == 0, tach_due = s % r.n_tach == 0;
    if (!pot_due && !tach_due) return;
    if (!r.sensor_faults.empty()) {
      const plant::SensorFaults sf = faults_at(r.sensor_faults, t);
      sensors.set_faults(sf);
    }
    if (pot_due) {
      const plant::PotReading pr = sensors.sample_pot(x);
      hil_io::PotentiometerFrame pf;
      pf.counter = c_pot.next();
      pf.status.clip_low = pr.out_of_range && pr.counts == 0;
      pf.status.clip_high = pr.out_of_range && pr.counts != 0;
      pf.status.emulated = true;
      pf.tick = static_cast<std::uint16_t>(k & 0xFFFFU);
      pf.counts = static_cast<std::uint16_t>(pr.counts);
      pf.angle_rad = pr.fin_angle;
      CanFrame f;
      (void)hil_io::encode(pf, f);  // clamps to the signal ranges (reported as kClamped); sent anyway
      send(f, t_ns);
    }
    if (tach_due) {
      const plant::TachReading tr = sensors.sample_tach(x);  // drawn even when absent: same noise stream
      if (r.pp.tach.present && tr.valid) {
        hil_io::TachometerFrame tf;
        tf.counter = c_tach.next();
        tf.status.clip_low = tr.out_of_range && tr.counts < 0;
        tf.status.clip_high = tr.out_of_range && tr.counts > 0;
        tf.status.emulated = true;
        tf.tick = static_cast<std::uint16_t>(k & 0xFFFFU);
        tf.counts = static_cast<std::int16_t>(tr.counts);
        tf.speed_radps = tr.omega_m;
        CanFrame f;
        (void)hil_io::encode(tf, f);
        send(f, t_ns);
      }
    }
  }

  /// FIN_CMD(k): the plan's reference at t_k on the fin axis, as the vehicle's autopilot would command it.
  /// Like SYNC, never faulted (it is the rig's vehicle side, not the actuator's frames).
  void send_fin_cmd(std::uint32_t k) noexcept {
    const controller::RefSample ref = r.reference->motor(static_cast<double>(k) * r.T);
    const double g = r.pp.gear();
    hil_io::FinCommandFrame fc;
    fc.counter = c_fin.next();
    fc.rate_valid = true;
    fc.tick = static_cast<std::uint16_t>(k & 0xFFFFU);
    fc.angle_rad = ref.x1 * g;
    fc.rate_radps = ref.x2 * g;
    CanFrame f;
    (void)hil_io::encode(fc, f);  // clamps to the wire range (reported as kClamped); sent anyway
    send_now(f);
  }

  /// The watchdog's fault text, naming rejected amplifier frames (an external controller sending bad CRCs).
  const char* watchdog_reason() noexcept {
    const hil_io::E2eCounters& c = rx.monitor().counters(hil_io::MessageId::kAmplifierCommand);
    const std::uint64_t e = c[hil_io::E2eStatus::kWrongCrc] + c[hil_io::E2eStatus::kRepeated] +
                            c[hil_io::E2eStatus::kWrongSequence] + c[hil_io::E2eStatus::kMalformed];
    if (e == 0) return "watchdog: no valid amplifier frame";
    std::snprintf(wd_reason, sizeof wd_reason,
                  "watchdog: no valid amplifier frame (%llu AMP_CMD frames failed the E2E check: wrong CRC %llu)",
                  static_cast<unsigned long long>(e), static_cast<unsigned long long>(c[hil_io::E2eStatus::kWrongCrc]));
    return wd_reason;
  }
  char wd_reason[160] = {};

  void send_sync(std::uint32_t k) noexcept {
    hil_io::SyncFrame sf;
    sf.counter = c_sync.next();
    sf.tick = k;
    sf.period_s = r.T;
    CanFrame f;
    (void)hil_io::encode(sf, f);
    // SYNC is the emulator's lockstep clock, not a frame of the actuator's contract: CAN faults (even
    // `id: any`) never touch it, so a lost frame is a stale input of that tick, never a stopped clock.
    send_now(f);
  }

  /// Integrate [t_k, t_k+1) with u_c held (ZOH) — or, with `switches` (real time), switching u_c to each
  /// switch's command from its RK4 step on (an amplifier frame applied when it arrived); sensors faster than
  /// the control rate are sampled (and sent) at their own steps. Returns the truth row of tick k (state at t_k).
  TruthRow integrate_tick(std::uint64_t k, std::int64_t t_ns, bool first_sampled,
                          std::span<const CommandSwitch> switches = {}) noexcept {
    const long s0 = static_cast<long>(k) * r.n_ctrl;
    const double t0 = static_cast<double>(s0) * r.dt;
    const plant::Disturbance d0 = r.schedule->at(t0);
    const plant::PlantOutputs o = plant.evaluate(x, u_c, d0);
    TruthRow row{t0, x.theta_m, x.omega_m, x.i_a, x.theta_L, x.omega_L, o.T_L, o.u, o.u_c_applied, d0.U,
                 std::abs(r.e_scale * o.T_L), o.saturated, o.at_end_stop, safe};
    std::size_t next_switch = 0;
    for (long j = 0; j < r.n_ctrl; ++j) {
      const long s = s0 + j;
      for (; next_switch < switches.size() && switches[next_switch].step <= j; ++next_switch)
        if (!safe) u_c = switches[next_switch].u_c;
      if (j > 0 || !first_sampled) sample_and_send(s, static_cast<std::uint32_t>(k), t_ns);
      plant.step(x, u_c, j == 0 ? d0 : r.schedule->at(static_cast<double>(s) * r.dt), &out);
      if (!safe && std::abs(x.i_a) > over_current_A) {
        over_current = true;
        enter_safe("over-current", static_cast<double>(s + 1) * r.dt);
      }
      // An external controller is not trusted: the actuator's own end-stop interlock (docs/controller-contract.md)
      if (!safe && r.external_controller && out.at_end_stop) enter_safe("end stop", static_cast<double>(s + 1) * r.dt);
    }
    for (; next_switch < switches.size(); ++next_switch)  // arrived after the last step: in force from t_k+1
      if (!safe) u_c = switches[next_switch].u_c;
    return row;
  }
};

// What both time modes' cycles share: the run, its cycle state, the counters the status thread reads.
struct Loop {
  PlantNode::Run& r;
  Cycle& cy;
  rt::NodeCounters& counters;
  const dds::RunContext& ctx;
  std::int64_t T_ns = 0, status_every = 1, hb_every = 1;
  std::uint64_t k_done = 0;

  // Truth rows to the publisher thread; lockstep blocks on a full ring (nothing may be lost), real time drops.
  void push_row(const TruthRow& row, bool block) {
    if (r.ring->push(row)) return;
    while (block && !r.ring->push(row)) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  void publish_counters(const rt::PeriodicLoop& loop) {
    counters.cycles.store(loop.stats().cycles, std::memory_order_relaxed);
    counters.deadline_misses.store(loop.stats().deadline_misses, std::memory_order_relaxed);
    counters.can_tx.store(cy.tx, std::memory_order_relaxed);
    counters.can_rx.store(cy.rx_n, std::memory_order_relaxed);
    counters.can_errors.store(cy.tx_fail, std::memory_order_relaxed);
    counters.e2e_errors.store(cy.rx.monitor().total_errors(), std::memory_order_relaxed);
    counters.e2e_timeouts.store(cy.rx.monitor().total_timeouts(), std::memory_order_relaxed);
    counters.watchdog_trips.store(cy.watchdog.trip_count(), std::memory_order_relaxed);
  }
  // ACT_STATUS every 10 ms and the heartbeat every 100 ms of run time.
  void periodic_frames(std::uint64_t k, std::int64_t t_ns) {
    if (static_cast<std::int64_t>(k) % status_every == 0) cy.send_status(static_cast<std::uint32_t>(k), t_ns);
    if (static_cast<std::int64_t>(k) % hb_every == 0) cy.send_heartbeat(t_ns);
  }
};


/// Lockstep (plant_node_lockstep.cpp): the plant is the time master; ends the run's report on a timeout.
void run_lockstep(Loop& l, const PlantNodeOptions& opt, const std::string& node_name, dds::RunReport& rep);
/// Real time (plant_node_realtime.cpp): absolute-deadline cycles from start_monotonic_ns, amplifier frames
/// applied at their arrival.
void run_realtime(Loop& l, const PlantNodeOptions& opt, std::int64_t start_monotonic_ns);

}  // namespace finhil::plant_node
