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
                                       "controller.rt_phase_s",     "controller.rt_wait_s",
                                       "controller.telemetry_batch", "controller.publish_period_s"};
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
  if (auto v = f.number("controller.rt_phase_s", 0.0, 0.05)) o.rt_phase_s = *v;
  if (auto v = f.number("controller.rt_wait_s", 0.0, 0.05)) o.rt_wait_s = *v;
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
      // Spin (non-blocking reactor polls) for a short while before blocking: the plant's next frames come
      // within microseconds, and a blocked receiver makes each of the plant's sendto() calls pay a wake-up
      // (and often a context switch) — the dominant lockstep cost. Bounded, so a stalled plant costs no CPU.
      if (now - last_frame_ns_ < kSpinNs) {
        (void)in_.r.io->poll();
        if (in_.r.io->stopped()) in_.r.io->restart();
        rt::spin_pause();
        continue;
      }
      in_.r.io->run_one_for(std::chrono::nanoseconds(std::min<std::int64_t>(deadline - now, 20'000'000)));
      if (in_.r.io->stopped()) in_.r.io->restart();
    }
  }

 private:
  Inputs& in_;
  const std::atomic<int>& stop_;
  CanFrame f_{};
  const std::int64_t kSpinNs = rt::lockstep_spin_budget_ns();  // FINHIL_LOCKSTEP_SPIN_US
  std::int64_t last_frame_ns_ = rt::monotonic_ns();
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
  auto r = build_run(plan, common_);
  hil_io::BusOptions bo;
  if (r->lockstep) {
    r->io = std::make_unique<boost::asio::io_context>(1);
    bo.io = r->io.get();
  }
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
    while (r.bus->poll(in.buf.data(), in.buf.size()) > 0) {
    }
  }
  hil_io::AliveCounter amp_counter;
  std::uint64_t tx = 0, tx_fail = 0;
  counters_.cycles = 0;
  counters_.deadline_misses = 0;
  const std::int64_t T_ns = std::llround(r.T * 1e9);
  const auto publish_counters = [&](const rt::PeriodicLoop& loop) {
    counters_.cycles.store(loop.stats().cycles, std::memory_order_relaxed);
    counters_.deadline_misses.store(loop.stats().deadline_misses, std::memory_order_relaxed);
    counters_.can_tx.store(tx, std::memory_order_relaxed);
    counters_.can_rx.store(in.rx_n, std::memory_order_relaxed);
    counters_.can_errors.store(tx_fail, std::memory_order_relaxed);
    counters_.e2e_errors.store(in.rx.monitor().total_errors(), std::memory_order_relaxed);
  };
  /// One control cycle for tick k (same code in both modes). `answer_tick`: tick echoed in the frame.
  const auto control = [&](std::uint64_t k, std::uint16_t answer_tick, bool block) {
    const std::int64_t c0 = rt::monotonic_ns();
    CycleOutput out = control_cycle(in, gate, amp_counter, k, answer_tick);
    if (r.bus->send(out.frame) == hil_io::SendResult::kOk) ++tx;
    else ++tx_fail;
    out.row.compute_ns = static_cast<std::uint32_t>(std::min<std::int64_t>(rt::monotonic_ns() - c0, 0xFFFFFFFF));
    if (!r.ring->push(out.row))
      while (block && !r.ring->push(out.row)) std::this_thread::sleep_for(std::chrono::microseconds(200));
  };

  dds::RunReport rep;
  r.pub->start();
  std::uint64_t k_done = 0;
  bool timed_out = false;
  std::uint64_t stale_ticks = 0;
  if (r.lockstep) {
    SyncTickSource src(in, ctx.stop);
    rt::LoopConfig lc;
    lc.period_ns = T_ns;
    lc.max_cycles = r.N;
    lc.lockstep_timeout_ns = std::llround(opt_.lockstep_timeout_s * 1e9);
    rt::PeriodicLoop loop(lc, src);
    const auto res = loop.run([&](const rt::CycleInfo& ci) {
      if (!in.pot_fresh || in.pot_tick != static_cast<std::uint16_t>(ci.tick & 0xFFFFU)) ++stale_ticks;
      control(ci.tick, static_cast<std::uint16_t>(ci.tick & 0xFFFFU), true);
      k_done = ci.tick + 1;
      if ((ci.tick & 63U) == 0) publish_counters(loop);
      return k_done >= r.N ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
    });
    timed_out = res == rt::RunResult::kTimeout;
    publish_counters(loop);
    counters_.push_summary(loop.summary());
  } else {
    if (!realtime_configured_) {
      rt::RealtimeOptions ro;
      ro.fifo_priority = common_.fifo_priority;
      ro.cpus = common_.cpus;
      ro.lock_memory = common_.lock_memory;
      ro.prefault_stack_bytes = common_.lock_memory ? (256U << 10) : 0;
      ro.timer_slack_ns = 1;
      const rt::RealtimeReport rr = rt::configure_realtime(ro);
      std::fprintf(stderr, "%s: realtime setup: %s", common_.host.node_name.c_str(), rr.to_string().c_str());
      realtime_configured_ = true;
    }
    const std::int64_t start_rt = ctx.start_time_ns + std::llround(r.plan.start_delay_s() * 1e9);
    rt::LoopConfig lc;
    lc.period_ns = T_ns;
    lc.max_cycles = 0;  // ends after tick N − 1
    lc.overrun = rt::OverrunPolicy::kCatchUp;  // one telemetry sample per tick: late ticks run back to back
    lc.start_ns = start_rt > 0 ? rt::realtime_to_monotonic_ns(start_rt) + std::llround(opt_.rt_phase_s * 1e9) : 0;
    rt::MonotonicClock clock;
    rt::PeriodicLoop loop(lc, clock);
    const std::int64_t wait_ns = std::llround(opt_.rt_wait_s * 1e9);
    const auto res = loop.run([&](const rt::CycleInfo& ci) {
      if (ci.tick < r.N && gate.stopping_for(ctx.stop.load(std::memory_order_relaxed), rt::monotonic_ns())) {
        in.drain(ci.wake_ns);  // ramp down (then Amp_Enable = 0) before leaving on STOP/ABORT/signal
        control(ci.tick, in.pot_tick, false);
        k_done = ci.tick + 1;
        return rt::CycleAction::kContinue;
      }
      if (ctx.stop.load(std::memory_order_relaxed) != 0 || ci.tick >= r.N) return rt::CycleAction::kStop;
      in.drain(ci.wake_ns);
      // React to the period's sensor frame: spin (non-blocking polls) a bounded time for it.
      const std::int64_t until = ci.wake_ns + wait_ns;
      while (!in.pot_fresh && rt::monotonic_ns() < until) in.drain(rt::monotonic_ns());
      control(ci.tick, in.pot_tick, false);
      k_done = ci.tick + 1;
      if ((ci.tick & 127U) == 0) {
        publish_counters(loop);
        counters_.push_summary(loop.summary());
      }
      return k_done >= r.N ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
    });
    (void)res;
    publish_counters(loop);
    counters_.push_summary(loop.summary());
  }
  r.pub->stop();
  gate.send_disable(*r.bus, amp_counter, in.pot_tick);  // leave the actuator Disabled
  telemetry_writer_->wait_for_acknowledgments(std::chrono::milliseconds(3000));
  const hil_io::BusCounters bc = r.bus->counters();
  std::fprintf(stderr,
               "%s: run %s CAN summary: {\"rx\": %llu, \"tx\": %llu, \"filtered\": %llu, \"tach_frames_seen\": %llu, "
               "\"pot_updates\": %llu, \"tach_updates\": %llu, \"uses_tachometer\": %s, \"dropped\": %llu, \"stale_ticks\": %llu}\n",
               common_.host.node_name.c_str(), r.plan.run_id().c_str(), static_cast<unsigned long long>(bc.rx),
               static_cast<unsigned long long>(bc.tx), static_cast<unsigned long long>(bc.filtered),
               static_cast<unsigned long long>(in.tach_seen),
               static_cast<unsigned long long>(in.rx.updates(hil_io::MessageId::kPotentiometer)),
               static_cast<unsigned long long>(in.rx.updates(hil_io::MessageId::kTachometer)),
               in.use_tach ? "true" : "false", static_cast<unsigned long long>(bc.dropped),
               static_cast<unsigned long long>(stale_ticks));
  rep.t_end_s = static_cast<double>(k_done) * r.T;
  const int s = ctx.stop.load();
  if (timed_out) {
    rep.outcome = msg::OUTCOME_ERROR;
    rep.reason = "lockstep: no SYNC(" + std::to_string(k_done) + ") within " +
                 std::to_string(opt_.lockstep_timeout_s) + " s wall clock";
  } else if (s != 0) {
    rep.outcome = msg::OUTCOME_ABORTED;
    rep.reason = s == static_cast<int>(dds::StopRequest::kStop) ? "STOP received"
                 : s == static_cast<int>(dds::StopRequest::kAbort) ? "ABORT received"
                                                                    : "node shutting down (signal)";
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

void ControllerNode::fill_status(msg::NodeStatus& s) {
  dds::fill_counters(s, counters_.read());
}

}  // namespace finhil::controller_node
