#include "plant_node.hpp"
#include "plant_node_cycle.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include <finhil/dds/reference_def.hpp>
#include <finhil/hil_io/bus.hpp>
#include <finhil/hil_io/bus_uri.hpp>
#include <finhil/hil_io/codec.hpp>
#include <finhil/hil_io/e2e.hpp>
#include <finhil/hil_io/fault_injection.hpp>
#include <finhil/hil_io/rt/runtime.hpp>
#include <finhil/hil_io/udp_bus.hpp>
#include <finhil/controller/reference.hpp>
#include <finhil/plant/disturbance_schedule.hpp>
#include <finhil/plant/fin_actuator.hpp>
#include <finhil/plant/plan_limits.hpp>
#include <finhil/plant/plant_card.hpp>

namespace finhil::plant_node {

namespace {

long steps_per(double period, double dt, const std::string& what) {
  const long n = plant::limits::steps_per_period(period, dt);
  if (n == 0) {
    std::ostringstream os;
    os << what << ": period " << period << " s is not a multiple of the plant step dt = " << dt << " s";
    throw std::invalid_argument(os.str());
  }
  return n;
}

bool is_plant_tx_id(std::uint32_t id) {
  return id == hil_io::can_id::kSync || id == hil_io::can_id::kPotentiometer || id == hil_io::can_id::kTachometer ||
         id == hil_io::can_id::kActuatorStatus || id == hil_io::can_id::kAppliedCommand ||
         id == hil_io::can_id::heartbeat(hil_io::NodeId::kActuator);
}

}  // namespace

const std::set<std::string>& plant_config_keys() {
  static const std::set<std::string> k{"safety.watchdog_s", "safety.over_current_A", "plant.lockstep_timeout_factor",
                                       "plant.truth_batch", "plant.publish_period_s", "plant.start_lead_s",
                                       "plant.rt_answer_window_s", "plant.stop_grace_s", "plant.peer_timeout_s",
                                       "realtime.defaults"};
  return k;
}

PlantNodeOptions plant_options_from(const dds::NodeConfigFile& f) {
  PlantNodeOptions o;
  if (auto v = f.number("safety.watchdog_s", 1e-4, 10.0)) o.watchdog_s = *v;
  if (auto v = f.number("safety.over_current_A", 0.01, 1000.0)) o.over_current_A = *v;
  if (auto v = f.number("plant.lockstep_timeout_factor", 1.0, 1e4)) o.lockstep_timeout_factor = *v;
  if (auto v = f.integer("plant.truth_batch", 1, 1000)) o.truth_batch = static_cast<std::size_t>(*v);
  if (auto v = f.number("plant.publish_period_s", 1e-3, 0.5)) o.publish_period_s = *v;
  if (auto v = f.number("plant.start_lead_s", 0.0, 10.0)) o.start_lead_s = *v;
  if (auto v = f.number("plant.rt_answer_window_s", 0.0, 1.0)) o.rt_answer_window_s = *v;
  if (auto v = f.number("plant.stop_grace_s", 0.0, 10.0)) o.stop_grace_s = *v;
  if (auto v = f.number("plant.peer_timeout_s", 0.005, 60.0)) o.peer_timeout_s = *v;
  if (auto v = f.boolean("realtime.defaults")) o.realtime_defaults = *v;
  return o;
}

namespace {

/// Everything about a plan this node checks; throws std::invalid_argument naming the field.
std::unique_ptr<PlantNode::Run> build_run(const msg::Plan& p, const dds::NodeCommonOptions& common,
                                          const PlantNodeOptions& opt) {
  auto r = std::make_unique<PlantNode::Run>();
  r->plan = p;
  const auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("plan." + field + ": " + why);
  };
  const dds::PlanBasics basics = dds::plan_basics(p, common.can_uri, static_cast<int>(hil_io::NodeId::kActuator));
  r->lockstep = basics.lockstep;
  r->T = basics.T;
  r->N = basics.N;
  if (p.plant_card_yaml().empty()) bad("plant_card_yaml", "empty");
  try {
    r->pp = plant::parse_plant_card(p.plant_card_yaml(), "plan.plant_card_yaml");
    plant::apply_overrides(r->pp, dds::to_map(p.plant_overrides()), "plan.plant_overrides");
  } catch (const std::exception& e) {
    throw std::invalid_argument(e.what());
  }
  // the same limits `finhil scenario check` enforces first (plan_limits.hpp)
  for (const auto& pr : plant::limits::card_problems(r->pp, r->T)) bad(pr.field, pr.why);
  r->dt = r->pp.dt;
  r->n_ctrl = steps_per(r->T, r->dt, "plan.control_period_s");
  r->n_pot = steps_per(1.0 / r->pp.pot.rate_hz, r->dt, "plan.plant_card_yaml pot.rate_hz");
  r->n_tach = steps_per(1.0 / r->pp.tach.rate_hz, r->dt, "plan.plant_card_yaml tach.rate_hz");
  r->plant = std::make_unique<plant::FinActuator>(r->pp);
  std::vector<plant::LoadSegment> load;
  for (std::size_t i = 0; i < p.load().size(); ++i) {
    const auto& s = p.load()[i];
    plant::LoadSegment l;
    l.t_start = s.t_start_s();
    if (s.model() != msg::LOAD_EQ14 && s.model() != msg::LOAD_EQ15) bad("load[" + std::to_string(i) + "].model", "unknown");
    l.model = s.model() == msg::LOAD_EQ14 ? plant::LoadModel::kEq14 : plant::LoadModel::kEq15;
    for (std::size_t j = 0; j < 5; ++j) l.d[j] = s.d()[j];
    l.extra_torque = s.extra_torque_nm();
    load.push_back(l);
  }
  std::vector<plant::FlowSegment> flow;
  for (const auto& s : p.flow()) flow.push_back(plant::FlowSegment{s.t_start_s(), s.u_mps(), s.ramp_s()});
  try {
    r->schedule = std::make_unique<plant::DisturbanceSchedule>(r->pp.load, std::move(load), std::move(flow));
  } catch (const std::exception& e) {
    bad("load/flow", e.what());
  }
  for (std::size_t i = 0; i < p.sensor_faults().size(); ++i) {
    const auto& f = p.sensor_faults()[i];
    const std::string n = "sensor_faults[" + std::to_string(i) + "]";
    if (f.kind() > msg::SF_POT_NOISE_BURST) bad(n + ".kind", "unknown");
    if (!std::isfinite(f.t_start_s()) || f.t_start_s() < 0) bad(n + ".t_start_s", "must be finite and >= 0");
    if (!std::isfinite(f.t_end_s()) || (f.t_end_s() >= 0 && f.t_end_s() < f.t_start_s()))
      bad(n + ".t_end_s", "must be < 0 (until the end) or >= t_start_s");
    if (!std::isfinite(f.value()) ||
        ((f.kind() == msg::SF_TACH_NOISE_BURST || f.kind() == msg::SF_POT_NOISE_BURST) && f.value() < 0))
      bad(n + ".value", "must be finite (noise sigma >= 0)");
    r->sensor_faults.push_back(SensorFaultDef{f.kind(), f.t_start_s(), f.t_end_s(), f.value()});
  }
  for (std::size_t i = 0; i < p.can_faults().size(); ++i) {
    const auto& f = p.can_faults()[i];
    const std::string n = "can_faults[" + std::to_string(i) + "]";
    if (f.kind() > msg::CF_BUS_OFF) bad(n + ".kind", "unknown");
    if (!(f.probability() >= 0.0 && f.probability() <= 1.0)) bad(n + ".probability", "must be in [0, 1]");
    if (!(f.delay_s() >= 0.0 && f.delay_s() <= plant::limits::kMaxCanDelay_s)) bad(n + ".delay_s", "must be in [0, 10] s");
    if (!(f.jitter_s() >= 0.0 && f.jitter_s() <= f.delay_s() + 1e-12) && f.kind() == msg::CF_DELAY)
      bad(n + ".jitter_s", "must be in [0, delay_s]");
    if (!std::isfinite(f.t_start_s()) || !std::isfinite(f.t_end_s())) bad(n + ".t_start_s/t_end_s", "not finite");
    hil_io::CanFault c;
    c.kind = static_cast<hil_io::CanFaultKind>(static_cast<int>(f.kind()));
    c.can_id = f.can_id();
    c.node_id = f.node_id();
    c.probability = f.probability();
    c.delay_s = f.delay_s();
    c.jitter_s = f.jitter_s();
    c.t_start_s = f.t_start_s();
    c.t_end_s = f.t_end_s();
    // Which of the plant's paths the fault sits in: its own transmissions (node 1 or its ids) on send, the
    // controller's frames (node 2 or the amplifier id) on receive; "any node, any id" on both.
    const bool tx = c.node_id == 1 || (c.node_id == 0 && (c.can_id == hil_io::kAnyId || is_plant_tx_id(c.can_id)));
    const bool rx = c.node_id == 2 || (c.node_id == 0 && (c.can_id == hil_io::kAnyId || !is_plant_tx_id(c.can_id)));
    if (tx) r->can_faults_tx.push_back(c);
    if (rx) r->can_faults_rx.push_back(c);
  }
  r->watchdog_s = p.watchdog_s() > 0.0 ? p.watchdog_s() : opt.watchdog_s;
  if (!std::isfinite(r->watchdog_s) || r->watchdog_s > plant::limits::kMaxWatchdog_s) bad("watchdog_s", "must be in [0, 10] s");
  r->can_uri = basics.can_uri;
  try {
    const hil_io::BusUri bu = hil_io::parse_bus_uri(r->can_uri);
    r->own_barrier = r->lockstep && bu.kind == hil_io::BusKind::kUdp && !bu.receive_own && bu.bitrate == 0;
  } catch (const std::exception& e) {
    bad("can_uri", e.what());
  }
  r->e_scale = r->pp.c1() / r->pp.b1();
  try {
    r->reference = std::make_unique<controller::ReferenceGenerator>(dds::reference_from_plan(p.reference()), r->pp.gear());
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::exception& e) {
    bad("reference", e.what());
  }
  if (p.controller().name() == "external") {
    r->external_controller = true;
    r->answer_deadline_s = 0.2;
    for (const auto& kv : p.controller().params()) {
      if (kv.key() != "answer_deadline_s") continue;
      char* end = nullptr;
      const double v = std::strtod(kv.value().c_str(), &end);
      if (end == kv.value().c_str() || *end != '\0' || !(v > 0.0 && v <= 60.0))
        bad("controller.params.answer_deadline_s", "'" + kv.value() + "': must be a number in (0, 60] s");
      r->answer_deadline_s = v;
    }
  }
  return r;
}

}  // namespace

PlantNode::PlantNode(dds::Participant& participant, const dds::NodeCommonOptions& common,
                     const PlantNodeOptions& opt)
    : participant_(participant), common_(common), opt_(opt) {
  truth_writer_ = std::make_unique<dds::TruthWriter>(participant_);
}

PlantNode::~PlantNode() { disarm(); }

std::string PlantNode::validate(const msg::Plan& plan) {
  try {
    (void)build_run(plan, common_, opt_);
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

void PlantNode::arm(const msg::Plan& plan) {
  disarm();
  counters_.reset();  // NodeStatus in ARMED shows this run's counters, not the previous run's
  auto r = build_run(plan, common_, opt_);
  // Both time modes drive the bus on the cycle thread: real time waits in epoll for the amplifier frame.
  hil_io::BusOptions bo;
  r->io = std::make_unique<boost::asio::io_context>(1);
  bo.io = r->io.get();
  std::unique_ptr<hil_io::Bus> bus = hil_io::make_bus(r->can_uri, bo);
  // The plant listens to the controller's amplifier frames and its heartbeat (the peer's life sign) only; its
  // own frames are not looped back.
  bus->set_filters({hil_io::IdFilter{hil_io::can_id::kAmplifierCommand, 0x7FF | CanFrame::kExtendedFlag, false},
                    hil_io::IdFilter{hil_io::can_id::heartbeat(hil_io::NodeId::kController),
                                     0x7FF | CanFrame::kExtendedFlag, false}});
  if (r->lockstep) {
    // Faults in virtual time (deterministic): the pure engine in the node's own tx/rx paths.
    if (!r->can_faults_tx.empty())
      r->tx_engine = std::make_unique<hil_io::FaultEngine>(r->can_faults_tx, r->plan.seed() ^ 0x7478ULL,
                                                           hil_io::FaultPath::kSend, 1);
    if (!r->can_faults_rx.empty())
      r->rx_engine = std::make_unique<hil_io::FaultEngine>(r->can_faults_rx, r->plan.seed() ^ 0x7278ULL,
                                                           hil_io::FaultPath::kReceive, 1);
  } else {
    // Real time: the FaultInjector decorators (wall-clock windows from the run start).
    bus = hil_io::with_faults(std::move(bus), hil_io::FaultInjectorConfig{r->can_faults_rx, r->plan.seed() ^ 0x7278ULL,
                                                                          hil_io::FaultPath::kReceive, 1, kMaxDelayed});
    bus = hil_io::with_faults(std::move(bus), hil_io::FaultInjectorConfig{r->can_faults_tx, r->plan.seed() ^ 0x7478ULL,
                                                                          hil_io::FaultPath::kSend, 1, kMaxDelayed});
  }
  bus->open();
  // udp: a tick's frames leave in one sendmmsg (lockstep: also the delivery barrier before SYNC)
  if (r->own_barrier || !r->lockstep) r->udp = dynamic_cast<hil_io::UdpBus*>(bus.get());
  r->bus = std::move(bus);
  r->ring = std::make_unique<rt::SpscRing<TruthRow>>(rt::ring_capacity_for(r->N));
  r->pub = std::make_unique<rt::Publisher>(
      std::chrono::nanoseconds(static_cast<std::int64_t>(opt_.publish_period_s * 1e9)), "plant-pub");
  rt::add_batch_channel<msg::TruthBatch>(
      *r->pub, "truth", *r->ring, opt_.truth_batch, r->plan.run_id(), r->batch_index,
      [](const TruthRow& w) {
        msg::TruthSample s;
        s.t_s(w.t_s);
        s.theta_m(w.theta_m);
        s.omega_m(w.omega_m);
        s.i_a(w.i_a);
        s.theta_L(w.theta_L);
        s.omega_L(w.omega_L);
        s.T_L(w.T_L);
        s.u_amp(w.u_amp);
        s.u_c_applied(w.u_c_applied);
        s.U(w.U);
        s.e_bound(w.e_bound);
        s.saturated(w.saturated);
        s.at_end_stop(w.at_end_stop);
        s.safe_state(w.safe_state);
        return s;
      },
      [this](const msg::TruthBatch& b) { truth_writer_->write(b); });
  // The bench's truth reader exists before ARM (docs/run-protocol.md): make sure this writer knows it.
  truth_writer_->wait_for_matched(1, std::chrono::milliseconds(2000));
  run_ = std::move(r);
}

void PlantNode::disarm() noexcept {
  if (!run_) return;
  if (run_->pub) run_->pub->stop();
  if (run_->bus) run_->bus->close();
  run_.reset();
}

dds::RunReport PlantNode::run(const dds::RunContext& ctx) {
  if (!run_) throw std::logic_error("run() without arm()");
  Run& r = *run_;
  Cycle cy(r, opt_.over_current_A);
  counters_.cycles = 0;
  counters_.deadline_misses = 0;
  counters_.watchdog_trips = 0;
  Loop l{r, cy, counters_, ctx};
  l.T_ns = std::llround(r.T * 1e9);
  l.status_every = std::max<std::int64_t>(1, std::llround(0.01 / r.T));
  l.hb_every = std::max<std::int64_t>(1, std::llround(0.1 / r.T));
  dds::RunReport rep;
  r.pub->start();
  if (r.lockstep) {
    run_lockstep(l, opt_, common_.host.node_name, rep);
  } else {
    if (!realtime_configured_) {  // SCHED_FIFO 80 + mlockall by default; refusals reach NodeStatus.realtime
      const rt::RealtimeReport rr = rt::configure_realtime(rt::node_realtime_options(
          common_.fifo_priority, common_.cpus, common_.lock_memory, opt_.realtime_defaults));
      std::fprintf(stderr, "%s: realtime setup: %s", common_.host.node_name.c_str(), rr.to_string().c_str());
      const std::lock_guard<std::mutex> lk(realtime_mu_);
      realtime_refused_ = rr.refused();
      realtime_configured_ = true;
    }
    const std::int64_t start_rt = ctx.start_time_ns + std::llround((r.plan.start_delay_s() + opt_.start_lead_s) * 1e9);
    run_realtime(l, opt_, start_rt > 0 ? rt::realtime_to_monotonic_ns(start_rt) : 0);
  }
  const int s = ctx.stop.load();
  // A stopped or faulted run's last frames (output off, Disabled/Fault, heartbeat Stopped), whatever the bench
  // does next; real time sent them already when its output went off after the stop.
  if (s != 0 || cy.safe)
    cy.send_final(static_cast<std::uint32_t>(l.k_done == 0 ? 0 : l.k_done - 1), static_cast<std::int64_t>(l.k_done) * l.T_ns);
  r.pub->stop();
  truth_writer_->wait_for_acknowledgments(std::chrono::milliseconds(3000));
  rep.t_end_s = static_cast<double>(l.k_done) * r.T;
  if (rep.outcome == msg::OUTCOME_COMPLETED) {
    const std::string stop_why = dds::stop_reason(s);
    if (cy.safe) {  // the safe state is the run's cause, also when a stop request came before or after it
      rep.outcome = msg::OUTCOME_ERROR;
      rep.reason = "plant safe state: " + cy.fault_reason + (stop_why.empty() ? "" : "; " + stop_why);
    } else if (s != 0) {
      rep.outcome = msg::OUTCOME_ABORTED;
      rep.reason = stop_why;
    }
  }
  if (r.ring->dropped() != 0)
    rep.reason += (rep.reason.empty() ? "" : "; ") + std::to_string(r.ring->dropped()) + " truth samples dropped";
  return rep;
}

void PlantNode::fill_status(msg::NodeStatus& s) {
  dds::fill_counters(s, counters_.read());
  const std::lock_guard<std::mutex> lk(realtime_mu_);
  s.realtime(realtime_refused_);
}

}  // namespace finhil::plant_node
