#include "controller_node.hpp"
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
#include <finhil/plant/fin_actuator.hpp>
#include <finhil/plant/plant_card.hpp>

namespace finhil::controller_node {

namespace rt = hil_io::rt;
namespace ctl = finhil::controller;
using hil_io::CanFrame;

namespace {

struct TelemetryRow {  // trivially copyable (SPSC ring)
  double t_s, u_c, y_theta_m, y_omega_m, xd1, xd2, xd2_dot, xhat1, xhat2, mu, p, rho;
  std::uint32_t compute_ns, flags;
};

hil_io::IdFilter exact(std::uint32_t id) { return hil_io::IdFilter{id, 0x7FFU | CanFrame::kExtendedFlag, false}; }

}  // namespace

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

struct ControllerNode::Run {
  msg::Plan plan;
  plant::PlantParams card;  // the design model: the card's nominal values (overrides are the plant's secret)
  ctl::Design design;
  std::unique_ptr<ctl::Controller> controller;
  std::unique_ptr<ctl::ReferenceGenerator> reference;
  std::string design_json;
  bool rho_recorded = false;  // telemetry rho: a built-in with a bounding function, or a plugin reporting one
  bool ref_from_fin_cmd = false;  // param reference_source=fin_cmd: the reference is FIN_CMD, like an ECU
  bool lockstep = true;
  double T = 1e-3;
  std::uint64_t N = 0;
  std::string can_uri;
  std::unique_ptr<boost::asio::io_context> io;
  std::unique_ptr<hil_io::Bus> bus;
  std::uint32_t batch_index = 0;  // before pub: the publisher's final drain (in its destructor) still counts
  std::unique_ptr<rt::SpscRing<TelemetryRow>> ring;
  std::unique_ptr<rt::Publisher> pub;
};

namespace {

std::unique_ptr<ControllerNode::Run> build_run(const msg::Plan& p, const dds::NodeCommonOptions& common) {
  auto r = std::make_unique<ControllerNode::Run>();
  r->plan = p;
  const auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("plan." + field + ": " + why);
  };
  const dds::PlanBasics basics = dds::plan_basics(p, common.can_uri, static_cast<int>(hil_io::NodeId::kController));
  r->lockstep = basics.lockstep;
  r->T = basics.T;
  r->N = basics.N;
  if (p.controller().name().empty()) bad("controller.name", "empty");
  if (p.plant_card_yaml().empty()) bad("plant_card_yaml", "empty");
  try {
    r->card = plant::parse_plant_card(p.plant_card_yaml(), "plan.plant_card_yaml");
  } catch (const std::exception& e) {
    throw std::invalid_argument(e.what());
  }
  const ctl::Reference ref = dds::reference_from_plan(p.reference());
  try {
    r->reference = std::make_unique<ctl::ReferenceGenerator>(ref, r->card.gear());
  } catch (const std::exception& e) {
    bad("reference", e.what());
  }
  // `reference_source` (plan | fin_cmd) is the node's, not the design's: read it, pass the rest on.
  auto params = dds::to_map(p.controller().params());
  if (auto it = params.find("reference_source"); it != params.end()) {
    if (it->second != "plan" && it->second != "fin_cmd")
      bad("controller.params.reference_source", "'" + it->second + "': must be plan or fin_cmd");
    r->ref_from_fin_cmd = it->second == "fin_cmd";
    params.erase(it);
  }
  if (p.controller().name() == ctl::kPluginControllerName) {  // a shared library through the C ABI
    try {
      auto pc = ctl::load_plugin(params, r->card, p.plant_card_yaml(), r->T, ref);
      r->design = pc->design();
      r->design_json = ctl::plugin_design_json(*pc);
      r->rho_recorded = pc->reports_rho();
      r->controller = std::move(pc);
    } catch (const std::exception& e) {
      bad("controller", e.what());
    }
  } else {
    try {
      r->design = ctl::make_design(p.controller().name(), r->card, params, r->T, ref);
    } catch (const std::exception& e) {
      bad("controller", e.what());
    }
    r->controller = ctl::make_controller(r->design);
    r->design_json = ctl::design_to_json(r->design);
    r->rho_recorded = r->design.kind != ctl::ControllerKind::kPid;
  }
  r->can_uri = basics.can_uri;
  try {
    (void)hil_io::parse_bus_uri(r->can_uri);
  } catch (const std::exception& e) {
    bad("can_uri", e.what());
  }
  return r;
}

/// The controller's view of the bus in one run: the contract receiver + the latest measurement.
struct Inputs {
  ControllerNode::Run& r;
  const ControllerNodeOptions& opt;
  hil_io::ContractReceiver rx;
  std::array<CanFrame, 64> buf{};
  bool use_tach;
  // fresh since the last control cycle
  bool pot_fresh = false, tach_fresh = false, e2e_error = false;
  std::uint16_t pot_tick = 0;
  ctl::Measurement meas{};
  bool sync_seen = false;
  std::uint32_t sync_tick = 0;
  ctl::RefSample fin_ref{};  // the latest FIN_CMD on the motor side (x2_dot: difference of rates)
  std::uint16_t fin_tick = 0;
  bool fin_have = false;
  std::uint64_t rx_n = 0, tach_seen = 0;
  SafetyGate* gate = nullptr;  // sees every classified frame

  Inputs(ControllerNode::Run& run, const ControllerNodeOptions& o)
      : r(run), opt(o), rx(0), use_tach(run.controller->uses_tachometer()) {}

  void on_frame(const CanFrame& f, std::int64_t now_ns) noexcept {
    ++rx_n;
    const hil_io::FrameCheck c = rx.on_frame(f, now_ns);
    if (gate != nullptr) gate->on_frame(c, rx, now_ns);
    if (c.message == nullptr) return;
    const bool ok = hil_io::is_usable(c.status);
    if (!ok) {
      e2e_error = true;
      return;
    }
    switch (c.message->message) {
      case hil_io::MessageId::kPotentiometer: {
        const hil_io::PotentiometerFrame& pf = rx.potentiometer();
        const auto& pot = r.card.pot;
        double fin = pf.angle_rad;
        if (opt.pot_from_counts) {
          // Same arithmetic as the actuator's calibration (plant::Sensors): angle of the measured shaft.
          const double a = plant::Sensors::pot_counts_to_angle(pot, pf.counts);
          fin = pot.shaft == plant::PotentiometerParams::Shaft::kFin ? a : a * r.card.gear();
        }
        meas.theta_m = fin / r.card.gear();
        meas.theta_m_valid = !(pf.status.fault || pf.status.clip_low || pf.status.clip_high);
        pot_tick = pf.tick;
        pot_fresh = true;
        break;
      }
      case hil_io::MessageId::kTachometer: {
        ++tach_seen;
        if (!use_tach) break;
        const hil_io::TachometerFrame& tf = rx.tachometer();
        meas.omega_m = opt.pot_from_counts ? plant::Sensors::tach_counts_to_omega(r.card.tach, tf.counts)
                                           : tf.speed_radps;
        meas.omega_m_valid = !(tf.status.fault || tf.status.clip_low || tf.status.clip_high);
        tach_fresh = true;
        break;
      }
      case hil_io::MessageId::kSync:
        sync_seen = true;
        sync_tick = rx.sync().tick;
        break;
      case hil_io::MessageId::kFinCommand: {  // the autopilot's command (reference_source=fin_cmd)
        const hil_io::FinCommandFrame& fc = rx.fin_command();
        const double g = r.card.gear();
        const double x1 = fc.angle_rad / g;
        const double x2 = fc.rate_valid ? fc.rate_radps / g : (fin_have ? (x1 - fin_ref.x1) / r.T : 0.0);
        const auto dk = static_cast<std::uint16_t>(fc.tick - fin_tick);
        if (fin_have && dk > 0) fin_ref.x2_dot = (x2 - fin_ref.x2) / (static_cast<double>(dk) * r.T);
        fin_ref.x1 = x1;
        fin_ref.x2 = x2;
        fin_tick = fc.tick;
        fin_have = true;
        break;
      }
      default: break;
    }
  }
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
  // Only the frames this controller may use reach it: no tachometer for output / observer controllers.
  std::vector<hil_io::IdFilter> filters{exact(hil_io::can_id::kSync), exact(hil_io::can_id::kPotentiometer),
                                        exact(hil_io::can_id::kActuatorStatus),
                                        exact(hil_io::can_id::heartbeat(hil_io::NodeId::kActuator))};
  if (r->controller->uses_tachometer()) filters.push_back(exact(hil_io::can_id::kTachometer));
  if (r->ref_from_fin_cmd) filters.push_back(exact(hil_io::can_id::kFinCommand));
  r->bus->set_filters(filters);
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
  if (!r.lockstep) {  // frames queued since ARM are old: the pre-run window starts now, at START
    while (r.bus->poll(in.buf.data(), in.buf.size()) > 0) {
    }
  }
  ctl::Controller& c = *r.controller;
  hil_io::AliveCounter amp_counter;
  std::uint64_t tx = 0, tx_fail = 0;
  counters_.cycles = 0;
  counters_.deadline_misses = 0;
  const std::int64_t T_ns = std::llround(r.T * 1e9);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const bool has_bound = r.rho_recorded;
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
    const double t = static_cast<double>(k) * r.T;
    ctl::Measurement m = in.meas;
    m.t = t;
    if (!in.pot_fresh) m.theta_m_valid = false;
    if (!in.use_tach || !in.tach_fresh) m.omega_m_valid = false;
    if (k == 0) c.reset(m.theta_m, 0.0);
    if (gate.begin(k)) c.reset(m.theta_m, 0.0);  // enabled late by the pre-run gate: start from rest
    const ctl::RefSample ref = r.ref_from_fin_cmd ? in.fin_ref : r.reference->motor(t);  // FIN_CMD
    const ctl::Command cmd = c.update(m, ref);
    hil_io::AmplifierCommand a;
    a.counter = amp_counter.next();
    const hil_io::AmpOutput g = gate.command(cmd.u_c);  // the interlocks own Amp_Enable
    a.enable = g.enable;
    a.tick = answer_tick;
    a.u_c_V = g.u_c_V;
    CanFrame f;
    (void)hil_io::encode(a, f);
    if (r.bus->send(f) == hil_io::SendResult::kOk) ++tx;
    else ++tx_fail;
    const auto compute = static_cast<std::uint32_t>(std::min<std::int64_t>(rt::monotonic_ns() - c0, 0xFFFFFFFF));
    const std::uint32_t flags = (m.theta_m_valid ? 0U : 1U) | (in.e2e_error ? 2U : 0U) |
                                (cmd.result == ctl::ControlResult::kSaturated ? 4U : 0U);
    const TelemetryRow row{t,     g.u_c_V,   m.theta_m, in.use_tach && m.omega_m_valid ? m.omega_m : nan,
                           ref.x1, ref.x2,    ref.x2_dot, cmd.xhat1, cmd.xhat2, cmd.mu, cmd.p,
                           has_bound ? cmd.rho : nan,  // PID: no bounding function → ρ unavailable
                           compute, flags};
    if (!r.ring->push(row))
      while (block && !r.ring->push(row)) std::this_thread::sleep_for(std::chrono::microseconds(200));
    in.pot_fresh = in.tach_fresh = in.e2e_error = false;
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
