#include "plant_node.hpp"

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

namespace rt = hil_io::rt;
using hil_io::CanFrame;

namespace {

constexpr std::size_t kMaxDelayed = 4096;
/// One ground-truth row (trivially copyable: goes through the SPSC ring).
struct TruthRow {
  double t_s, theta_m, omega_m, i_a, theta_L, omega_L, T_L, u_amp, u_c_applied, U, e_bound;
  bool saturated, at_end_stop, safe_state;
};

struct SensorFaultDef {
  msg::SensorFaultKind kind;
  double t0, t1, value;
};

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
         id == hil_io::can_id::kActuatorStatus || id == hil_io::can_id::heartbeat(hil_io::NodeId::kActuator);
}

}  // namespace

const std::set<std::string>& plant_config_keys() {
  static const std::set<std::string> k{"safety.watchdog_s", "safety.over_current_A", "plant.lockstep_timeout_factor",
                                       "plant.truth_batch", "plant.publish_period_s", "plant.start_lead_s"};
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
  return o;
}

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

plant::SensorFaults faults_at(const std::vector<SensorFaultDef>& defs, double t) noexcept {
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
  auto r = build_run(plan, common_, opt_);
  hil_io::BusOptions bo;
  if (r->lockstep) {
    r->io = std::make_unique<boost::asio::io_context>(1);
    bo.io = r->io.get();
  }
  std::unique_ptr<hil_io::Bus> bus = hil_io::make_bus(r->can_uri, bo);
  // The plant listens to the controller's amplifier frames only (its own frames are not looped back).
  bus->set_filters({hil_io::IdFilter{hil_io::can_id::kAmplifierCommand, 0x7FF | CanFrame::kExtendedFlag, false}});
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
  if (r->own_barrier) r->udp = dynamic_cast<hil_io::UdpBus*>(bus.get());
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

namespace {

/// The cycle state of one run (plain data; nothing here allocates after construction).
struct Cycle {
  PlantNode::Run& r;
  const plant::FinActuator& plant;
  plant::Sensors sensors;
  plant::PlantState x;
  hil_io::ContractReceiver rx;
  rt::Watchdog watchdog;
  hil_io::AliveCounter c_sync, c_pot, c_tach, c_status, c_fin;
  double u_c = 0.0;            // command in force (ZOH)
  bool amp_enabled = false;
  bool safe = false;           // latched safe state (watchdog / over-current)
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
  bool accept(const CanFrame& f, std::int64_t now_ns) noexcept {
    const hil_io::FrameCheck c = rx.on_frame(f, now_ns);
    if (c.message == nullptr || c.message->message != hil_io::MessageId::kAmplifierCommand) return false;
    if (!hil_io::is_usable(c.status)) {
      e2e_seen = true;
      return false;
    }
    const hil_io::AmplifierCommand& a = rx.amplifier_command();
    amp_enabled = a.enable;
    if (!safe) u_c = a.enable ? a.u_c_V : 0.0;
    watchdog.feed(now_ns);
    return true;
  }
  /// A frame arrived from the wire: lockstep applies the rx fault engine first.
  bool on_wire(const CanFrame& f, std::int64_t now_ns) noexcept {
    ++rx_n;
    if (!r.rx_engine) return accept(f, now_ns);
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

  void send_heartbeat(std::int64_t t_ns) noexcept {
    CanFrame f;
    (void)hil_io::encode(hil_io::HeartbeatFrame{hil_io::NodeId::kActuator,
                                                 safe ? hil_io::NmtState::kStopped : hil_io::NmtState::kOperational},
                         f);
    send(f, t_ns);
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

  /// Integrate [t_k, t_k+1) with u_c held (ZOH); sensors faster than the control rate are sampled (and
  /// sent) at their own steps. Returns the truth row of tick k (state at t_k).
  TruthRow integrate_tick(std::uint64_t k, std::int64_t t_ns, bool first_sampled) noexcept {
    const long s0 = static_cast<long>(k) * r.n_ctrl;
    const double t0 = static_cast<double>(s0) * r.dt;
    const plant::Disturbance d0 = r.schedule->at(t0);
    const plant::PlantOutputs o = plant.evaluate(x, u_c, d0);
    TruthRow row{t0, x.theta_m, x.omega_m, x.i_a, x.theta_L, x.omega_L, o.T_L, o.u, o.u_c_applied, d0.U,
                 std::abs(r.e_scale * o.T_L), o.saturated, o.at_end_stop, safe};
    for (long j = 0; j < r.n_ctrl; ++j) {
      const long s = s0 + j;
      if (j > 0 || !first_sampled) sample_and_send(s, static_cast<std::uint32_t>(k), t_ns);
      plant.step(x, u_c, j == 0 ? d0 : r.schedule->at(static_cast<double>(s) * r.dt), &out);
      if (!safe && std::abs(x.i_a) > over_current_A) {
        over_current = true;
        enter_safe("over-current", static_cast<double>(s + 1) * r.dt);
      }
      // An external controller is not trusted: the actuator's own end-stop interlock (docs/controller-contract.md)
      if (!safe && r.external_controller && out.at_end_stop) enter_safe("end stop", static_cast<double>(s + 1) * r.dt);
    }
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
    counters.watchdog_trips.store(cy.watchdog.trip_count(), std::memory_order_relaxed);
  }
  // ACT_STATUS every 10 ms and the heartbeat every 100 ms of run time.
  void periodic_frames(std::uint64_t k, std::int64_t t_ns) {
    if (static_cast<std::int64_t>(k) % status_every == 0) cy.send_status(static_cast<std::uint32_t>(k), t_ns);
    if (static_cast<std::int64_t>(k) % hb_every == 0) cy.send_heartbeat(t_ns);
  }
};

// ---------------- lockstep: the plant is the time master ----------------
class LockstepCycle {
 public:
  LockstepCycle(Loop& l, const PlantNodeOptions& opt)
      : l_(l),
        spin_ns_(rt::lockstep_spin_budget_ns()),
        wall_timeout_ns_(std::llround(std::max(l.r.watchdog_s, 1e-3) * opt.lockstep_timeout_factor * 1e9)),
        answer_deadline_ns_(std::llround(l.r.answer_deadline_s * 1e9)) {}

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
    l_.periodic_frames(k, t_ns);
    cy.send_fin_cmd(static_cast<std::uint32_t>(k));  // the autopilot's command of tick k (before SYNC(k))
    if (r.udp != nullptr && r.udp->flush() != hil_io::SendResult::kOk) ++cy.tx_fail;
    delivery_barrier();
    cy.send_sync(static_cast<std::uint32_t>(k));  // closes tick k: its sensor frames precede it
    const std::int64_t w0 = rt::monotonic_ns();
    send_ns_ += w0 - ci.wake_ns;
    if (!wait_for_answer(k, t_ns, w0 + (r.external_controller ? answer_deadline_ns_ : wall_timeout_ns_), w0)) {
      timed_out_ = true;
      timeout_tick_ = k;
      cy.u_c = 0.0;
      cy.enter_safe(r.external_controller ? "controller timeout" : "lockstep timeout", static_cast<double>(t_ns) * 1e-9);
      cy.send_status(static_cast<std::uint32_t>(k), t_ns);
      return rt::CycleAction::kStop;
    }
    if (cy.watchdog.update(t_ns) == rt::WatchdogEvent::kTripped) {
      cy.enter_safe(cy.watchdog_reason(), static_cast<double>(t_ns) * 1e-9);
      cy.send_status(static_cast<std::uint32_t>(k), t_ns);
    }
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
    if (!timed_out_) return;
    rep.outcome = msg::OUTCOME_ERROR;
    const std::string k = std::to_string(timeout_tick_);
    if (l_.r.external_controller)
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

  // Wait (wall clock, until `deadline`) for the controller's answer to tick k; false: none came.
  bool wait_for_answer(std::uint64_t k, std::int64_t t_ns, std::int64_t deadline, std::int64_t w0) {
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
        cy.on_wire(f, t_ns);
        answered = answered || for_k;
      }
      if (answered) return true;
      const std::int64_t now = rt::monotonic_ns();
      if (now >= deadline) return false;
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
  const std::int64_t spin_ns_, wall_timeout_ns_, answer_deadline_ns_;
  std::int64_t send_ns_ = 0, wait_ns_ = 0, integrate_ns_ = 0;
  std::uint64_t barrier_timeouts_ = 0;
  bool timed_out_ = false;
  std::uint64_t timeout_tick_ = 0;
};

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

// ---------------- real time: absolute-deadline cycle at the control period ----------------
void run_realtime(Loop& l, std::int64_t start_monotonic_ns) {
  rt::LoopConfig lc;
  lc.period_ns = l.T_ns;
  lc.max_cycles = l.r.N;
  lc.start_ns = start_monotonic_ns;
  lc.overrun = rt::OverrunPolicy::kCatchUp;  // the physics needs every period (late ones run back to back)
  rt::MonotonicClock clock;
  rt::PeriodicLoop loop(lc, clock);
  PlantNode::Run& r = l.r;
  Cycle& cy = l.cy;
  bool armed = false;
  (void)loop.run(
      [&](const rt::CycleInfo& ci) {
        const std::uint64_t k = ci.tick;
        const std::int64_t t_ns = static_cast<std::int64_t>(k) * l.T_ns;
        if (l.ctx.stop.load(std::memory_order_relaxed) != 0) return rt::CycleAction::kStop;
        const std::int64_t now = ci.wake_ns;
        if (!armed) {
          cy.watchdog.arm(now);
          armed = true;
        }
        const std::size_t n = r.bus->poll(cy.buf.data(), cy.buf.size());
        for (std::size_t i = 0; i < n; ++i) cy.on_wire(cy.buf[i], now);
        if (cy.watchdog.update(now) == rt::WatchdogEvent::kTripped) {
          cy.enter_safe(cy.watchdog_reason(), static_cast<double>(t_ns) * 1e-9);
          cy.send_status(static_cast<std::uint32_t>(k), t_ns);  // the fault frame, at once
        }
        cy.sample_and_send(static_cast<long>(k) * r.n_ctrl, static_cast<std::uint32_t>(k), t_ns);
        cy.send_fin_cmd(static_cast<std::uint32_t>(k));
        l.periodic_frames(k, t_ns);
        l.push_row(cy.integrate_tick(k, t_ns, true), false);
        l.k_done = k + 1;
        if ((k & 127U) == 0) {
          l.publish_counters(loop);
          l.counters.push_summary(loop.summary());
        }
        return l.k_done >= r.N ? rt::CycleAction::kStop : rt::CycleAction::kContinue;
      },
      nullptr);
  l.publish_counters(loop);
  l.counters.push_summary(loop.summary());
}

}  // namespace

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
    const std::int64_t start_rt = ctx.start_time_ns + std::llround((r.plan.start_delay_s() + opt_.start_lead_s) * 1e9);
    run_realtime(l, start_rt > 0 ? rt::realtime_to_monotonic_ns(start_rt) : 0);
  }
  r.pub->stop();
  truth_writer_->wait_for_acknowledgments(std::chrono::milliseconds(3000));
  rep.t_end_s = static_cast<double>(l.k_done) * r.T;
  if (rep.outcome == msg::OUTCOME_COMPLETED) {
    const int s = ctx.stop.load();
    if (s != 0) {
      rep.outcome = msg::OUTCOME_ABORTED;
      rep.reason = s == static_cast<int>(dds::StopRequest::kStop) ? "STOP received"
                   : s == static_cast<int>(dds::StopRequest::kAbort) ? "ABORT received"
                                                                      : "node shutting down (signal)";
    } else if (cy.safe) {
      rep.outcome = msg::OUTCOME_ERROR;
      rep.reason = "plant safe state: " + cy.fault_reason;
    }
  }
  if (r.ring->dropped() != 0)
    rep.reason += (rep.reason.empty() ? "" : "; ") + std::to_string(r.ring->dropped()) + " truth samples dropped";
  return rep;
}

void PlantNode::fill_status(msg::NodeStatus& s) {
  dds::fill_counters(s, counters_.read());
}

}  // namespace finhil::plant_node
