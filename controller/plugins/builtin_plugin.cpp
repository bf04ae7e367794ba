// finhil_builtin_plugin: the four built-in controllers (pid, robust_full_state, robust_output,
// robust_observer) behind the plugin C ABI (plugin_abi.h). create() runs make_design + make_controller on
// the plant card and reference the loader passes; update() forwards to Controller::update. It proves the ABI
// carries what the built-ins need (test_plugin.cpp compares its commands with the direct path).
//
// Parameters: controller=NAME (required) plus that controller's design parameters; declare_certificate=0
// keeps a derived certificate from being exported (by default a sampled-data certificate is declared).
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>

#include "finhil/controller/controller.hpp"
#include "finhil/controller/plugin_abi.h"
#include "finhil/plant/plant_card.hpp"

namespace {

namespace ctl = finhil::controller;

struct Instance {
  std::unique_ptr<ctl::Controller> c;
  bool declare = true;
};

void message(char* error, std::size_t n, const std::string& s) {
  if (error == nullptr || n == 0) return;
  std::snprintf(error, n, "%s", s.c_str());
}

ctl::Reference to_reference(const finhil_reference_def& d) {
  ctl::Reference r;
  if (d.kind < FINHIL_REF_CONSTANT || d.kind > FINHIL_REF_TABLE)
    throw ctl::DesignError("reference.kind: unknown value " + std::to_string(d.kind));
  r.kind = static_cast<ctl::RefKind>(d.kind);
  r.axis = d.axis_fin != 0 ? ctl::RefAxis::kFin : ctl::RefAxis::kMotor;
  r.amplitude_rad = d.amplitude_rad;
  r.offset_rad = d.offset_rad;
  r.frequency_hz = d.frequency_hz;
  r.frequency_end_hz = d.frequency_end_hz;
  r.phase_rad = d.phase_rad;
  r.t_start_s = d.t_start_s;
  r.ramp_s = d.ramp_s;
  r.hold_s = d.hold_s;
  r.sweep_s = d.sweep_s;
  if (d.n_table > 0 && d.table_t_s != nullptr && d.table_value_rad != nullptr) {
    r.table_t_s.assign(d.table_t_s, d.table_t_s + d.n_table);
    r.table_value_rad.assign(d.table_value_rad, d.table_value_rad + d.n_table);
  }
  return r;
}

int create(const finhil_plugin_create_args* a, void** handle, finhil_plugin_info* info, char* error,
           std::size_t error_size) {
  try {
    if (a == nullptr || a->plant == nullptr) throw ctl::DesignError("no create arguments");
    if (a->plant->plant_card_yaml == nullptr)
      throw ctl::DesignError("the built-in plugin needs the full plant card (plant_card_yaml is NULL)");
    ctl::ParamMap params;
    std::string name;
    auto inst = std::make_unique<Instance>();
    for (std::size_t i = 0; i < a->n_params; ++i) {
      const std::string k = a->params[i].key, v = a->params[i].value;
      if (k == "library") continue;  // the loader's
      if (k == "controller") {
        name = v;
      } else if (k == "declare_certificate") {
        if (v != "0" && v != "1") throw ctl::DesignError("parameter 'declare_certificate': value '" + v + "': must be 0 or 1");
        inst->declare = v == "1";
      } else {
        params[k] = v;
      }
    }
    if (name.empty())
      throw ctl::DesignError("parameter 'controller' missing (one of pid, robust_full_state, robust_output, robust_observer)");
    const finhil::plant::PlantParams card = finhil::plant::parse_plant_card(a->plant->plant_card_yaml, "plant card");
    std::optional<ctl::Reference> ref;
    if (a->reference != nullptr) ref = to_reference(*a->reference);
    inst->c = ctl::make_controller(name, card, params, a->control_period_s, ref);
    info->uses_tachometer = inst->c->uses_tachometer() ? 1 : 0;
    info->reports_rho = inst->c->design().kind != ctl::ControllerKind::kPid ? 1 : 0;
    *handle = inst.release();
    return 0;
  } catch (const std::exception& e) {
    message(error, error_size, e.what());
    return 1;
  } catch (...) {
    message(error, error_size, "unknown exception");
    return 1;
  }
}

int update(void* h, const finhil_measurement* m, const finhil_reference* r, finhil_command* out) {
  auto* inst = static_cast<Instance*>(h);
  ctl::Measurement mm;
  mm.t = m->t_s;
  mm.theta_m = m->theta_m_rad;
  mm.theta_m_valid = m->theta_m_valid != 0;
  mm.omega_m = m->omega_m_radps;
  mm.omega_m_valid = m->omega_m_valid != 0;
  const ctl::Command c = inst->c->update(mm, ctl::RefSample{r->theta_m_rad, r->omega_m_radps, r->alpha_m_radps2});
  out->u_c_V = c.u_c;
  out->xhat1_rad = c.xhat1;
  out->xhat2_radps = c.xhat2;
  out->mu = c.mu;
  out->p_V = c.p;
  out->rho_V = c.rho;
  out->u_unsat_V = c.u_unsat;
  switch (c.result) {
    case ctl::ControlResult::kSaturated: return FINHIL_PLUGIN_SATURATED;
    case ctl::ControlResult::kStaleAngle: return FINHIL_PLUGIN_STALE_ANGLE;
    case ctl::ControlResult::kNoVelocity: return FINHIL_PLUGIN_NO_VELOCITY;
    case ctl::ControlResult::kOk: break;
  }
  return FINHIL_PLUGIN_OK;
}

void reset(void* h, double theta_m0, double omega_m0) { static_cast<Instance*>(h)->c->reset(theta_m0, omega_m0); }

void destroy(void* h) { delete static_cast<Instance*>(h); }

int certificate(void* h, finhil_certificate* out) {
  const auto* inst = static_cast<Instance*>(h);
  const ctl::Design& d = inst->c->design();
  if (!inst->declare || d.certificate != ctl::CertificateKind::kSampledEllipsoid) return 0;
  const auto& s = d.sampled;
  out->form = FINHIL_CERT_ELLIPSOID;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) out->M[i][j] = s.ellipse.M(i, j);
  out->c = s.ellipse.c;
  out->T_s = s.loop.T;
  out->rho_max_V = s.loop.rho_max;
  out->delta_rho_V = s.delta_rho;
  out->quant_theta_m_rad = s.quantisation(0);
  out->quant_omega_m_radps = s.quantisation(1);
  out->noise_theta_m_rad = s.noise_bound(0);
  out->noise_omega_m_radps = s.noise_bound(1);
  out->u_c_max_V = d.u_c_max;
  out->saturation_free = s.saturation_free ? 1 : 0;
  out->no_can_loss = 1;
  out->no_stale_samples = 1;
  out->has_box = 1;
  for (int i = 0; i < 5; ++i) {
    out->box_d_min[i] = s.box.d_min[static_cast<std::size_t>(i)];
    out->box_d_max[i] = s.box.d_max[static_cast<std::size_t>(i)];
  }
  out->box_U_min = s.box.U_min;
  out->box_U_max = s.box.U_max;
  std::snprintf(out->note, sizeof out->note, "finhil's sampled-data certificate of %s, exported through the plugin ABI",
                d.controller.c_str());
  return 1;
}

const finhil_plugin_table kTable = {FINHIL_PLUGIN_ABI_VERSION, 0, "finhil_builtin", create, update, reset, destroy,
                                    certificate};

}  // namespace

extern "C" FINHIL_PLUGIN_EXPORT const finhil_plugin_table* finhil_controller_plugin_v1(void) { return &kTable; }
