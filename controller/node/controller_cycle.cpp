#include "controller_cycle.hpp"
#include "safety_gate.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include <finhil/certificate_cache/file_store.hpp>
#include <finhil/controller/plugin.hpp>  // controller name "plugin" (docs/controller-plugins.md)
#include <finhil/dds/node_host.hpp>
#include <finhil/dds/reference_def.hpp>
#include <finhil/hil_io/bus_uri.hpp>
#include <finhil/plant/sensor_calibration.hpp>
#include <finhil/plant/plant_card.hpp>

namespace finhil::controller_node {

namespace ctl = finhil::controller;
using hil_io::CanFrame;

namespace {
hil_io::IdFilter exact(std::uint32_t id) { return hil_io::IdFilter{id, 0x7FFU | CanFrame::kExtendedFlag, false}; }
}  // namespace

ControllerSetup build_setup(const msg::Plan& p, const std::string& default_can_uri) {
  ControllerSetup s;
  ControllerSetup* r = &s;
  r->plan = p;
  const auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("plan." + field + ": " + why);
  };
  const dds::PlanBasics basics = dds::plan_basics(p, default_can_uri, static_cast<int>(hil_io::NodeId::kController));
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
      // The certificate cache of earlier processes (file_store.hpp; FINHIL_NO_CACHE=1 turns it off).
      const auto store = finhil::certificate_cache::open_default(false);
      r->design = ctl::make_design(p.controller().name(), r->card, params, r->T, ref, store.get());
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
  return s;
}

std::vector<hil_io::IdFilter> input_filters(const ControllerSetup& s) {
  std::vector<hil_io::IdFilter> filters{exact(hil_io::can_id::kSync), exact(hil_io::can_id::kPotentiometer),
                                        exact(hil_io::can_id::kActuatorStatus),
                                        exact(hil_io::can_id::heartbeat(hil_io::NodeId::kActuator))};
  if (s.controller->uses_tachometer()) filters.push_back(exact(hil_io::can_id::kTachometer));
  if (s.ref_from_fin_cmd) filters.push_back(exact(hil_io::can_id::kFinCommand));
  return filters;
}

CycleInputs::CycleInputs(ControllerSetup& s, bool pot_counts)
    : setup(s), pot_from_counts(pot_counts), rx(0), use_tach(s.controller->uses_tachometer()) {}

void CycleInputs::on_frame(const CanFrame& f, std::int64_t now_ns) noexcept {
  ++rx_n;
  const hil_io::FrameCheck c = rx.on_frame(f, now_ns);
  if (gate != nullptr) gate->on_frame(c, rx, now_ns);
  if (c.message == nullptr) return;
  const bool ok = hil_io::is_usable(c.status);
  if (!ok) {
    e2e_error = true;
    return;
  }
  const plant::PlantParams& card = setup.card;
  switch (c.message->message) {
    case hil_io::MessageId::kPotentiometer: {
      const hil_io::PotentiometerFrame& pf = rx.potentiometer();
      const auto& pot = card.pot;
      double fin = pf.angle_rad;
      if (declared != nullptr) {  // the profile's calibration, never the card's, for a declared actuator
        if (declared->pot_source_counts) fin = hil_io::pot_counts_to_angle(*declared, pf.counts);
      } else if (pot_from_counts) {
        // Same arithmetic as the actuator's calibration (plant/sensor_calibration.hpp): angle of the measured shaft.
        const double a = plant::pot_counts_to_angle(pot, pf.counts);
        fin = pot.shaft == plant::PotentiometerParams::Shaft::kFin ? a : a * card.gear();
      }
      meas.theta_m = fin / card.gear();
      meas.theta_m_valid = !(pf.status.fault || pf.status.clip_low || pf.status.clip_high);
      pot_tick = pf.tick;
      pot_fresh = true;
      break;
    }
    case hil_io::MessageId::kTachometer: {
      ++tach_seen;
      if (!use_tach) break;
      const hil_io::TachometerFrame& tf = rx.tachometer();
      if (declared != nullptr)
        meas.omega_m = declared->pot_source_counts ? hil_io::tach_counts_to_speed(*declared, tf.counts)
                                                   : tf.speed_radps;
      else
        meas.omega_m = pot_from_counts ? plant::tach_counts_to_omega(card.tach, tf.counts) : tf.speed_radps;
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
      const double g = card.gear();
      const double x1 = fc.angle_rad / g;
      const double x2 = fc.rate_valid ? fc.rate_radps / g : (fin_have ? (x1 - fin_ref.x1) / setup.T : 0.0);
      const auto dk = static_cast<std::uint16_t>(fc.tick - fin_tick);
      if (fin_have && dk > 0) fin_ref.x2_dot = (x2 - fin_ref.x2) / (static_cast<double>(dk) * setup.T);
      fin_ref.x1 = x1;
      fin_ref.x2 = x2;
      fin_tick = fc.tick;
      fin_have = true;
      break;
    }
    default: break;
  }
}

CycleOutput control_cycle(CycleInputs& in, SafetyGate& gate, hil_io::AliveCounter& amp_counter, std::uint64_t k,
                          std::uint16_t answer_tick) noexcept {
  ControllerSetup& r = in.setup;
  ctl::Controller& c = *r.controller;
  const double nan = std::numeric_limits<double>::quiet_NaN();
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
  a.fault_reset = g.fault_reset;
  a.tick = answer_tick;
  a.u_c_V = g.u_c_V;
  CycleOutput out{};
  (void)hil_io::encode(a, out.frame);
  const std::uint32_t flags = (m.theta_m_valid ? 0U : 1U) | (in.e2e_error ? 2U : 0U) |
                              (cmd.result == ctl::ControlResult::kSaturated ? 4U : 0U);
  out.row = TelemetryRow{t,      g.u_c_V,   m.theta_m,  in.use_tach && m.omega_m_valid ? m.omega_m : nan,
                         ref.x1, ref.x2,    ref.x2_dot, cmd.xhat1, cmd.xhat2, cmd.mu, cmd.p,
                         r.rho_recorded ? cmd.rho : nan,  // PID: no bounding function → ρ unavailable
                         0U,     flags};
  in.pot_fresh = in.tach_fresh = in.e2e_error = false;
  return out;
}

}  // namespace finhil::controller_node
