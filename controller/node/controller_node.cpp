#include "controller_node.hpp"
#include "controller_cycle.hpp"  // the per-run computation (shared with finhil replay)
#include "safety_gate.hpp"  // actuator safety interlocks

#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include <finhil/controller/controller.hpp>
#include <finhil/controller/design.hpp>
#include <finhil/controller/plugin.hpp>  // controller name "plugin" (docs/controller-plugins.md)
#include <finhil/controller/reference.hpp>
#include <finhil/dds/reference_def.hpp>
#include <finhil/hil_io/bus.hpp>
#include <finhil/hil_io/bus_uri.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/hil_io/e2e.hpp>
#include <finhil/hil_io/rt/runtime.hpp>
#include <finhil/plant/sensor_calibration.hpp>
#include <finhil/plant/plant_card.hpp>

namespace finhil::controller_node {

namespace rt = hil_io::rt;
namespace ctl = finhil::controller;
using hil_io::CanFrame;

const std::set<std::string>& controller_config_keys() {
  static const std::set<std::string> k{"controller.pot_source",     "controller.lockstep_timeout_s",
                                       "controller.rt_trigger_timeout_s", "controller.telemetry_batch",
                                       "controller.publish_period_s", "realtime.defaults"};
  return k;
}

ControllerNodeOptions controller_options_from(const dds::NodeConfigFile& f) {
  ControllerNodeOptions o;
  if (auto v = f.text("controller.pot_source")) {
    if (*v != "counts" && *v != "angle")
      throw dds::ConfigError(f.path() + ": key 'controller.pot_source': value '" + *v + "': must be counts or angle");
    o.pot_from_counts = *v == "counts";
  }
  if (auto v = f.number("controller.lockstep_timeout_s", 0.01, 600.0)) o.lockstep_timeout_s = *v;
  if (auto v = f.number("controller.rt_trigger_timeout_s", 0.0, 0.05)) o.rt_trigger_timeout_s = *v;
  if (auto v = f.boolean("realtime.defaults")) o.realtime_defaults = *v;
  if (auto v = f.integer("controller.telemetry_batch", 1, 1000)) o.telemetry_batch = static_cast<std::size_t>(*v);
  if (auto v = f.number("controller.publish_period_s", 1e-3, 0.5)) o.publish_period_s = *v;
  return o;
}

struct ControllerNode::Run : ControllerSetup {
  explicit Run(ControllerSetup&& s) : ControllerSetup(std::move(s)) {}
  std::unique_ptr<boost::asio::io_context> io;
  std::unique_ptr<hil_io::Bus> bus;
  std::uint32_t batch_index = 0;  // before pub: the publisher's final drain (in its destructor) still counts
  std::unique_ptr<rt::SpscRing<TelemetryRow>> ring;
  std::unique_ptr<rt::Publisher> pub;
};

namespace {

std::unique_ptr<ControllerNode::Run> build_run(const msg::Plan& p, const dds::NodeCommonOptions& common) {
  return std::make_unique<ControllerNode::Run>(build_setup(p, common.can_uri));
}

/// The controller's view of the bus in one run, with the node's bus.
struct Inputs : CycleInputs {
  ControllerNode::Run& r;
  std::array<CanFrame, 64> buf{};

  Inputs(ControllerNode::Run& run, const ControllerNodeOptions& o) : CycleInputs(run, o.pot_from_counts), r(run) {}

  void drain(std::int64_t now_ns) noexcept {
    for (;;) {
      const std::size_t n = r.bus->poll(buf.data(), buf.size());
      for (std::size_t i = 0; i < n; ++i) on_frame(buf[i], now_ns);
      if (n < buf.size()) return;
    }
  }
};

/// HB_CONTROLLER (0x702, NMT Operational): this node's life sign on the bus.
void send_controller_heartbeat(hil_io::Bus& bus) noexcept {
  CanFrame f;
  (void)hil_io::encode(hil_io::HeartbeatFrame{hil_io::NodeId::kController, hil_io::NmtState::kOperational}, f);
  (void)bus.send(f);
}

/// Lockstep: a tick is the arrival of SYNC(k) (the plant sends it after tick k's sensor frames).
class SyncTickSource final : public rt::TickSource {
 public:
  SyncTickSource(Inputs& in, const std::atomic<int>& stop) : in_(in), stop_(stop) {}
  rt::TickEvent wait_tick(std::int64_t timeout_ns) noexcept override {
    const std::int64_t deadline = rt::monotonic_ns() + timeout_ns;
    last_frame_ns_ = rt::monotonic_ns();  // the answer to the previous tick was just sent
    for (;;) {
      // Frames one at a time so the measurement is the one of the SYNC's tick.
      const std::size_t n = in_.r.bus->poll(&f_, 1);
      if (n == 1) {
        last_frame_ns_ = rt::monotonic_ns();
        in_.on_frame(f_, 0);
        if (in_.sync_seen) {
          in_.sync_seen = false;
          return rt::TickEvent{rt::TickEvent::Status::kTick, in_.sync_tick};
        }
        continue;
      }
      if (stop_.load(std::memory_order_relaxed) != 0) return rt::TickEvent{rt::TickEvent::Status::kStop, 0};
      const std::int64_t now = rt::monotonic_ns();
      if (now >= deadline) return rt::TickEvent{rt::TickEvent::Status::kTimeout, 0};
      // Waiting for SYNC longer than a heartbeat period: HB_CONTROLLER tells the plant (waiting for an answer
      // that may be lost) that this node lives, so it keeps the lockstep timeout instead of declaring it dead.
      if (now - last_frame_ns_ >= kHeartbeatNs && now - last_hb_ns_ >= kHeartbeatNs) {
        send_controller_heartbeat(*in_.r.bus);
        last_hb_ns_ = now;
      }
      // Spin (non-blocking reactor polls) for a short while before blocking: the plant's next frames come
      // within microseconds, and a blocked receiver makes each of the plant's sendto() calls pay a wake-up
      // (and often a context switch) — the dominant lockstep cost. Bounded, so a stalled plant costs no CPU.
      if (now - last_frame_ns_ < kSpinNs) {
        (void)in_.r.io->poll();
        if (in_.r.io->stopped()) in_.r.io->restart();
        rt::spin_pause();
        continue;
      }
      in_.r.io->run_one_for(std::chrono::nanoseconds(std::min<std::int64_t>(deadline - now, 5'000'000)));
      if (in_.r.io->stopped()) in_.r.io->restart();
    }
  }

 private:
  Inputs& in_;
  const std::atomic<int>& stop_;
  CanFrame f_{};
  const std::int64_t kSpinNs = rt::lockstep_spin_budget_ns();  // FINHIL_LOCKSTEP_SPIN_US
  static constexpr std::int64_t kHeartbeatNs = 20'000'000;     // lockstep: HB_CONTROLLER while waiting, 50 Hz
  std::int64_t last_frame_ns_ = rt::monotonic_ns();
  std::int64_t last_hb_ns_ = 0;
};

/// Real time: the cycle of tick k starts when tick k's sensor frames are in — POT(k), and TACH(k) for a
/// controller that uses the tachometer — or on SYNC(k) from an actuator that sends one, like a CANopen
/// SYNC-driven drive. It waits in epoll on the cycle thread (the bus runs on this thread's io_context), so the
/// frame wakes the cycle directly; the loop's clock is the timeout. A sensor frame of a later tick ends the wait
/// at once without a trigger (tick k's frame was lost or is late) and is kept for the cycle of its own tick.
class FrameTrigger final : public rt::CycleTrigger {
 public:
  FrameTrigger(Inputs& in, std::int64_t trigger_timeout_ns, std::int64_t period_ns)
      : in_(in), timeout_ns_(trigger_timeout_ns), period_ns_(period_ns) {}
  rt::TriggerWait wait_trigger(std::uint64_t tick, std::int64_t until_ns) noexcept override {
    // An actuator with its own tick base samples at a phase of its own: the windows [d_k − 3T/4, d_k + T/4)
    // tile the controller's clock, so every sample falls in exactly one tick's window and triggers that cycle
    // within microseconds of arriving, whatever the two clocks' phase (a window that ends at d_k would leave
    // samples arriving just after d_k untriggered for good, each cycle then running on a sample almost a
    // period old). Only a sample read inside the window triggers: one that came after the previous cycle had run
    // is that window's late sample, and a cycle that took it at its window's opening would lock one period
    // behind the actuator for good (each cycle then running just before the next sample arrives). Before START
    // and ahead of the clock frames only refresh the sample; d_k + T/4 is the timeout.
    if (own_base_) until_ns += own_base_shift();
    window_open_ns_ = until_ns - period_ns_;
    for (;;) {
      (void)in_.r.io->poll();
      if (in_.r.io->stopped()) in_.r.io->restart();
      // Frames one at a time, and none after tick k's trigger: a cycle that runs late (the next tick's frames
      // already queued) still computes from tick k's frames, and the next cycle finds its own trigger queued.
      const std::int64_t now = rt::monotonic_ns();
      const bool may_trigger = !own_base_ || now >= window_open_ns_;
      if (may_trigger && arrived(tick)) return rt::TriggerWait::kTriggered;
      while (have_pending_ || in_.r.bus->poll(&f_, 1) == 1) {
        if (!have_pending_ && align(f_, tick)) {
          until_ns += own_base_shift();  // own base from now on: this tick's window
          window_open_ns_ = until_ns - period_ns_;
          have_pending_ = false;
          feed(now);
          break;
        }
        if (later_tick(f_, tick)) {
          have_pending_ = true;
          return rt::TriggerWait::kTimeout;
        }
        have_pending_ = false;
        feed(now);
        if (may_trigger && arrived(tick)) return rt::TriggerWait::kTriggered;
      }
      if (now >= until_ns) return rt::TriggerWait::kTimeout;
      if (own_base_) {
        // Its own clock: short sleeps to the deadline, the frames drained on every wake.
        const timespec ts{0, static_cast<long>(std::min<std::int64_t>(until_ns - now, 100'000))};
        ::nanosleep(&ts, nullptr);
        continue;
      }
      in_.r.io->run_one_for(std::chrono::nanoseconds(until_ns - now));
      if (in_.r.io->stopped()) in_.r.io->restart();
    }
  }

  /// A sensor or SYNC tick of the actuator in the controller's tick base, unwrapped near k. The emulator stamps
  /// the bench's ticks (offset 0); an external actuator counts from its own start: the first sensor frame more
  /// than kAlignWindow ticks away from the tick waited for fixes the offset and switches to its own base.
  [[nodiscard]] std::uint64_t local_tick(std::uint64_t k, std::uint16_t t16) const noexcept {
    return rt::unwrap_tick16(k, static_cast<std::uint16_t>(t16 - offset_));
  }
  /// The actuator counts its own ticks (an external one): its frames are matched by freshness, not by tick,
  /// and its ticks can drift against the controller's clock.
  [[nodiscard]] bool own_base() const noexcept { return own_base_; }

 private:
  static constexpr int kAlignWindow = 64;  // ticks: far more than an emulator's sample can lead or lag

  // The loop passes d_k + timeout; an own-base tick's window ends at d_k + T/4.
  [[nodiscard]] std::int64_t own_base_shift() const noexcept { return period_ns_ / 4 - timeout_ns_; }
  // f_ to the inputs; a POT frame's read time is its sample's arrival for the own-base window.
  void feed(std::int64_t now) noexcept {
    in_.on_frame(f_, now);
    if (!f_.extended && f_.id == hil_io::can_id::kPotentiometer) pot_read_ns_ = rt::monotonic_ns();
  }

  [[nodiscard]] static bool sensor_frame(const CanFrame& f) noexcept {
    return !f.extended && f.dlc >= 4 &&
           (f.id == hil_io::can_id::kPotentiometer || f.id == hil_io::can_id::kTachometer);
  }
  [[nodiscard]] static std::uint16_t frame_tick(const CanFrame& f) noexcept {
    return static_cast<std::uint16_t>(f.data[2] | (f.data[3] << 8U));  // Pot_Tick / Tach_Tick: bytes 2-3
  }
  // Returns true when this frame switched the trigger to the actuator's own tick base.
  bool align(const CanFrame& f, std::uint64_t k) noexcept {
    if (own_base_ || !sensor_frame(f)) return false;
    const std::uint16_t t16 = frame_tick(f);
    const auto k16 = static_cast<std::uint16_t>(k & 0xFFFFU);
    const auto d = static_cast<std::int16_t>(static_cast<std::uint16_t>(t16 - k16));
    if (d <= kAlignWindow && d >= -kAlignWindow) return false;
    offset_ = static_cast<std::uint16_t>(t16 - k16);
    own_base_ = true;
    return true;
  }
  // A POT or TACH frame whose tick is later than k (the bench's tick base only).
  [[nodiscard]] bool later_tick(const CanFrame& f, std::uint64_t k) const noexcept {
    return !own_base_ && sensor_frame(f) && local_tick(k, frame_tick(f)) > k;
  }
  [[nodiscard]] bool arrived(std::uint64_t k) const noexcept {
    // Own base: POT and TACH of the same actuator sample (a TACH left over from the previous sample while this
    // sample's TACH is still on its way is not this sample's speed).
    if (own_base_)
      return in_.sync_seen ||
             (in_.pot_fresh && pot_read_ns_ >= window_open_ns_ &&
              (!in_.use_tach || (in_.tach_fresh && in_.rx.tachometer().tick == in_.rx.potentiometer().tick)));
    if (in_.sync_seen && local_tick(k, static_cast<std::uint16_t>(in_.sync_tick & 0xFFFFU)) >= k) return true;
    if (!in_.pot_fresh || local_tick(k, in_.rx.potentiometer().tick) != k) return false;
    return !in_.use_tach || (in_.tach_fresh && local_tick(k, in_.rx.tachometer().tick) == k);
  }
  Inputs& in_;
  CanFrame f_{};
  const std::int64_t timeout_ns_, period_ns_;
  bool have_pending_ = false;   // f_ is a later tick's frame, not fed yet
  std::int64_t window_open_ns_ = 0, pot_read_ns_ = 0;  // own base: this tick's window opens; the last POT read
  bool own_base_ = false;
  std::uint16_t offset_ = 0;    // actuator tick − controller tick (mod 2^16)
};

/// The cycles of one run in either time mode: one control step, the counters the status thread reads, the
/// lockstep loop (SYNC-driven) and the real-time loop (frame-triggered).
struct RunCycles {
  ControllerNode::Run& r;
  Inputs& in;
  SafetyGate& gate;
  rt::NodeCounters& counters;
  const ControllerNodeOptions& opt;
  hil_io::AliveCounter amp_counter{};
  std::uint64_t tx = 0, tx_fail = 0, k_done = 0, stale_ticks = 0, trigger_timeouts = 0;
  bool timed_out = false;

  void publish(const rt::PeriodicLoop& loop) noexcept {
    counters.cycles.store(loop.stats().cycles, std::memory_order_relaxed);
    counters.deadline_misses.store(loop.stats().deadline_misses, std::memory_order_relaxed);
    counters.can_tx.store(tx, std::memory_order_relaxed);
    counters.can_rx.store(in.rx_n, std::memory_order_relaxed);
    counters.can_errors.store(tx_fail, std::memory_order_relaxed);
    counters.e2e_errors.store(in.rx.monitor().total_errors(), std::memory_order_relaxed);
    counters.e2e_timeouts.store(in.rx.monitor().total_timeouts(), std::memory_order_relaxed);
  }
  /// One control cycle for tick k (same code in both modes). `answer_tick`: tick echoed in the frame.
  void control(std::uint64_t k, std::uint16_t answer_tick, bool block) {
    const std::int64_t c0 = rt::monotonic_ns();
    CycleOutput out = control_cycle(in, gate, amp_counter, k, answer_tick);
    if (r.bus->send(out.frame) == hil_io::SendResult::kOk) ++tx;
    else ++tx_fail;
    out.row.compute_ns = static_cast<std::uint32_t>(std::min<std::int64_t>(rt::monotonic_ns() - c0, 0xFFFFFFFF));
    if (!r.ring->push(out.row))
      while (block && !r.ring->push(out.row)) std::this_thread::sleep_for(std::chrono::microseconds(200));
    in.sync_seen = false;
  }

  /// Real time: a sample of an earlier tick (it came after that tick's cycle had run on the clock) is not tick
  /// k's sample: tick k has no fresh measurement (as a lost frame in lockstep), counted in stale_ticks.
  void drop_older_samples(std::uint64_t k, const FrameTrigger& trigger) noexcept {
    bool stale = !in.pot_fresh;
    if (trigger.own_base()) {
      if (stale) ++stale_ticks;
      return;
    }
    if (in.pot_fresh && trigger.local_tick(k, in.rx.potentiometer().tick) < k) {
      in.pot_fresh = false;
      stale = true;
    }
    if (in.tach_fresh && trigger.local_tick(k, in.rx.tachometer().tick) < k) in.tach_fresh = false;
    if (stale) ++stale_ticks;
  }

  void run_lockstep(const dds::RunContext& ctx) {
    SyncTickSource src(in, ctx.stop);
    rt::LoopConfig lc;
    lc.period_ns = std::llround(r.T * 1e9);
    lc.max_cycles = r.N;
    lc.lockstep_timeout_ns = std::llround(opt.lockstep_timeout_s * 1e9);
    rt::PeriodicLoop loop(lc, src);
    const auto res = loop.run([&](const rt::CycleInfo& ci) {
      if (!in.pot_fresh || in.pot_tick != static_cast<std::uint16_t>(ci.tick & 0xFFFFU)) ++stale_ticks;
      control(ci.tick, static_cast<std::uint16_t>(ci.tick & 0xFFFFU), true);
      k_done = ci.tick + 1;
      if ((ci.tick & 63U) == 0) publish(loop);
      return k_done >= r.N ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
    });
    timed_out = res == rt::RunResult::kTimeout;
    publish(loop);
    counters.push_summary(loop.summary());
  }

  void run_realtime(const dds::RunContext& ctx, std::int64_t start_monotonic_ns) {
    rt::LoopConfig lc;
    lc.period_ns = std::llround(r.T * 1e9);
    lc.max_cycles = 0;  // ends after tick N − 1
    lc.overrun = rt::OverrunPolicy::kCatchUp;  // one telemetry sample per tick: late ticks run back to back
    lc.start_ns = start_monotonic_ns;
    lc.trigger_timeout_ns = std::llround(opt.rt_trigger_timeout_s * 1e9);
    in.rx.monitor().reset(start_monotonic_ns > 0 ? start_monotonic_ns : rt::monotonic_ns());  // timeouts from tick 0
    const std::uint64_t hb_every = static_cast<std::uint64_t>(std::max<long long>(1, std::llround(0.1 / r.T)));
    rt::MonotonicClock clock;
    FrameTrigger trigger(in, lc.trigger_timeout_ns, lc.period_ns);
    rt::PeriodicLoop loop(lc, clock, trigger);
    (void)loop.run([&](const rt::CycleInfo& ci) {
      if (ci.tick < r.N && gate.stopping_for(ctx.stop.load(std::memory_order_relaxed), rt::monotonic_ns())) {
        control(ci.tick, in.pot_tick, false);  // ramp down (then Amp_Enable = 0) before leaving on STOP/ABORT
        k_done = ci.tick + 1;
        return rt::CycleAction::kContinue;
      }
      if (ctx.stop.load(std::memory_order_relaxed) != 0 || ci.tick >= r.N) return rt::CycleAction::kStop;
      drop_older_samples(ci.tick, trigger);
      control(ci.tick, in.pot_tick, false);
      if (ci.tick % hb_every == 0) send_controller_heartbeat(*r.bus);  // HB_CONTROLLER, 10 Hz
      k_done = ci.tick + 1;
      if ((ci.tick & 127U) == 0) {
        publish(loop);
        counters.push_summary(loop.summary());
      }
      return k_done >= r.N ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
    });
    trigger_timeouts = loop.stats().trigger_timeouts;
    publish(loop);
    counters.push_summary(loop.summary());
  }

  void print_summary(const std::string& node_name) const {
    const hil_io::BusCounters bc = r.bus->counters();
    std::fprintf(stderr,
                 "%s: run %s CAN summary: {\"rx\": %llu, \"tx\": %llu, \"filtered\": %llu, \"tach_frames_seen\": %llu, "
                 "\"pot_updates\": %llu, \"tach_updates\": %llu, \"uses_tachometer\": %s, \"dropped\": %llu, "
                 "\"stale_ticks\": %llu, \"trigger_timeouts\": %llu, \"e2e_errors\": %llu, \"e2e_timeouts\": %llu}\n",
                 node_name.c_str(), r.plan.run_id().c_str(), static_cast<unsigned long long>(bc.rx),
                 static_cast<unsigned long long>(bc.tx), static_cast<unsigned long long>(bc.filtered),
                 static_cast<unsigned long long>(in.tach_seen),
                 static_cast<unsigned long long>(in.rx.updates(hil_io::MessageId::kPotentiometer)),
                 static_cast<unsigned long long>(in.rx.updates(hil_io::MessageId::kTachometer)),
                 in.use_tach ? "true" : "false", static_cast<unsigned long long>(bc.dropped),
                 static_cast<unsigned long long>(stale_ticks), static_cast<unsigned long long>(trigger_timeouts),
                 static_cast<unsigned long long>(in.rx.monitor().total_errors()),
                 static_cast<unsigned long long>(in.rx.monitor().total_timeouts()));
  }
};

}  // namespace

ControllerNode::ControllerNode(dds::Participant& participant, const dds::NodeCommonOptions& common,
                               const ControllerNodeOptions& opt)
    : participant_(participant), common_(common), opt_(opt) {
  telemetry_writer_ = std::make_unique<dds::TelemetryWriter>(participant_);
  design_writer_ = std::make_unique<dds::DesignWriter>(participant_);
}

ControllerNode::~ControllerNode() { disarm(); }

std::string ControllerNode::validate(const msg::Plan& plan) {
  try {
    (void)build_run(plan, common_);
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

void ControllerNode::arm(const msg::Plan& plan) {
  disarm();
  counters_.reset();  // NodeStatus in ARMED shows this run's counters, not the previous run's
  auto r = build_run(plan, common_);
  // Both time modes drive the bus on the cycle thread (real time: a sensor frame wakes the cycle in epoll).
  hil_io::BusOptions bo;
  r->io = std::make_unique<boost::asio::io_context>(1);
  bo.io = r->io.get();
  r->bus = hil_io::make_bus(r->can_uri, bo);
  r->bus->set_filters(input_filters(*r));  // only the frames this controller may use reach it
  r->bus->open();
  r->ring = std::make_unique<rt::SpscRing<TelemetryRow>>(rt::ring_capacity_for(r->N));
  r->pub = std::make_unique<rt::Publisher>(
      std::chrono::nanoseconds(static_cast<std::int64_t>(opt_.publish_period_s * 1e9)), "ctl-pub");
  rt::add_batch_channel<msg::TelemetryBatch>(
      *r->pub, "telemetry", *r->ring, opt_.telemetry_batch, r->plan.run_id(), r->batch_index,
      [](const TelemetryRow& w) {
        msg::TelemetrySample s;
        s.t_s(w.t_s);
        s.u_c(w.u_c);
        s.y_theta_m(w.y_theta_m);
        s.y_omega_m(w.y_omega_m);
        s.xd1(w.xd1);
        s.xd2(w.xd2);
        s.xd2_dot(w.xd2_dot);
        s.xhat1(w.xhat1);
        s.xhat2(w.xhat2);
        s.mu(w.mu);
        s.p(w.p);
        s.rho(w.rho);
        s.compute_ns(w.compute_ns);
        s.flags(w.flags);
        return s;
      },
      [this](const msg::TelemetryBatch& b) { telemetry_writer_->write(b); });
  // The design this controller runs — the certificate the reporter scores against (transient-local).
  msg::Design d;
  const ctl::Design& g = r->design;
  d.run_id(plan.run_id());
  d.controller(g.controller);
  d.json(r->design_json);
  if (!design_writer_->write(d)) throw std::runtime_error("Design write refused for run '" + plan.run_id() + "'");
  telemetry_writer_->wait_for_matched(1, std::chrono::milliseconds(2000));
  run_ = std::move(r);
}

void ControllerNode::disarm() noexcept {
  if (!run_) return;
  if (run_->pub) run_->pub->stop();
  if (run_->bus) run_->bus->close();
  run_.reset();
}

dds::RunReport ControllerNode::run(const dds::RunContext& ctx) {
  if (!run_) throw std::logic_error("run() without arm()");
  Run& r = *run_;
  Inputs in(r, opt_);
  // ---- safety interlocks (pre-run gate, soft limits, E2E burst, node loss, ramp-down + disable)
  SafetyGate gate(SafetyGate::resolve(opt_.safety_kv, opt_.safety_sensors_from_card, r.card, r.lockstep, r.T,
                                      r.controller->uses_tachometer()),
                  r.lockstep, std::llround(r.T * 1e9));
  in.gate = &gate;
  if (!opt_.safety_sensors_from_card) in.declared = &gate.supervisor().config();
  if (!r.lockstep) {  // frames queued since ARM are old: the pre-run window starts now, at START
    do {
      (void)r.io->poll();
      if (r.io->stopped()) r.io->restart();
    } while (r.bus->poll(in.buf.data(), in.buf.size()) > 0);
  }
  counters_.cycles = 0;
  counters_.deadline_misses = 0;
  RunCycles cy{r, in, gate, counters_, opt_};
  dds::RunReport rep;
  r.pub->start();
  if (r.lockstep) {
    cy.run_lockstep(ctx);
  } else {
    configure_realtime_once();
    const std::int64_t start_rt = ctx.start_time_ns + std::llround(r.plan.start_delay_s() * 1e9);
    cy.run_realtime(ctx, start_rt > 0 ? rt::realtime_to_monotonic_ns(start_rt) : 0);
  }
  r.pub->stop();
  gate.send_disable(*r.bus, cy.amp_counter, in.pot_tick);  // leave the actuator Disabled
  telemetry_writer_->wait_for_acknowledgments(std::chrono::milliseconds(3000));
  cy.print_summary(common_.host.node_name);
  const std::uint64_t k_done = cy.k_done;
  const bool timed_out = cy.timed_out;
  rep.t_end_s = static_cast<double>(k_done) * r.T;
  const int s = ctx.stop.load();
  if (timed_out) {
    rep.outcome = msg::OUTCOME_ERROR;
    rep.reason = "lockstep: no SYNC(" + std::to_string(k_done) + ") within " +
                 std::to_string(opt_.lockstep_timeout_s) + " s wall clock";
  } else if (s != 0) {
    rep.outcome = msg::OUTCOME_ABORTED;
    rep.reason = dds::stop_reason(s);
  }
  if (gate.tripped()) {  // the interlock's stop reason reaches RunResult → run.json / status.json
    if (rep.outcome == msg::OUTCOME_COMPLETED) rep.outcome = msg::OUTCOME_ABORTED;
    rep.reason += (rep.reason.empty() ? "" : "; ") + gate.reason();
  }
  if (const std::uint32_t n = gate.supervisor().fault_resets_sent(); n != 0)
    rep.reason += (rep.reason.empty() ? "" : "; ") + std::string("pre-run: the actuator reported Fault; ") +
                  std::to_string(n) + " AMP_CMD with Amp_FaultReset sent, " +
                  (gate.supervisor().fault_reset_done() ? "it reported Disabled" : "it stayed in Fault");
  if (r.ring->dropped() != 0)
    rep.reason += (rep.reason.empty() ? "" : "; ") + std::to_string(r.ring->dropped()) + " telemetry samples dropped";
  if (const auto* pc = dynamic_cast<const ctl::PluginController*>(r.controller.get()); pc && pc->error_cycles() != 0)
    rep.reason += (rep.reason.empty() ? "" : "; ") + std::string("controller plugin '") + pc->plugin_name() + "': " +
                  std::to_string(pc->error_cycles()) + " cycles without a valid command (0 V commanded)";
  return rep;
}

void ControllerNode::configure_realtime_once() {
  if (realtime_configured_) return;  // SCHED_FIFO 80 + mlockall by default; refusals reach NodeStatus.realtime
  const rt::RealtimeReport rr = rt::configure_realtime(
      rt::node_realtime_options(common_.fifo_priority, common_.cpus, common_.lock_memory, opt_.realtime_defaults));
  std::fprintf(stderr, "%s: realtime setup: %s", common_.host.node_name.c_str(), rr.to_string().c_str());
  const std::lock_guard<std::mutex> lk(realtime_mu_);
  realtime_refused_ = rr.refused();
  realtime_configured_ = true;
}

void ControllerNode::fill_status(msg::NodeStatus& s) {
  dds::fill_counters(s, counters_.read());
  const std::lock_guard<std::mutex> lk(realtime_mu_);
  s.realtime(realtime_refused_);
}

}  // namespace finhil::controller_node
