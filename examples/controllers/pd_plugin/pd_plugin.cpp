// A PD controller as a finhil controller plugin (docs/controller-plugins.md), built out of tree against an
// installed finhil:  find_package(finhil REQUIRED) + target_link_libraries(... finhil::plugin_abi).
//
//   u_c = kp (θd − θ) + kd (θ̇d − θ̂̇) + ff (θ̈d − a1 θ̇d) / b1,   clipped to ±u_c,max
//
// θ̂̇ is the tachometer (use_tach=1) or a filtered derivative of the measured angle. Parameters (all
// optional): kp [V/rad], kd [V s/rad] (default: both from wn_hz [Hz] and zeta on the nominal plant),
// use_tach 0|1, deriv_tau_s, feedforward 0|1, and the declared certificate:
//   declare_fin_bound_deg=B        claim |θL − θLd| ≤ B for t ≥ declare_entry_time_s (default 0.5 s)
//   declare_noise_theta_m_rad=N    noise bound beyond quantisation the claim assumes (unset: not assumed)
// Without declare_fin_bound_deg the plugin declares no certificate.
#include <finhil/controller/plugin_abi.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

namespace {

struct Pd {
  // parameters (set once in create)
  double T = 1e-3, kp = 0, kd = 0, tau = 2e-3, a1 = 0, b1 = 1, u_max = 10, pot_q = 0;
  bool use_tach = false, ff = true;
  double cert_bound_deg = -1, cert_entry_s = 0.5, cert_noise = -1;
  // state (reset)
  double theta_prev = 0, omega_f = 0;
  bool have_prev = false;
};

bool parse_number(const char* key, const char* text, double& out, char* error, std::size_t n) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno != 0 || !std::isfinite(v)) {
    std::snprintf(error, n, "parameter '%s': value '%s' is not a number", key, text);
    return false;
  }
  out = v;
  return true;
}

int create(const finhil_plugin_create_args* a, void** handle, finhil_plugin_info* info, char* error, std::size_t n) {
  Pd p;
  p.T = a->control_period_s;
  p.a1 = a->plant->a1;
  p.b1 = a->plant->b1;
  p.u_max = a->plant->u_c_max;
  p.pot_q = 0.5 * a->plant->pot_lsb_motor_rad;
  double wn_hz = 20.0, zeta = 1.0, kp = -1, kd = -1, use_tach = 0, ff = 1;
  for (std::size_t i = 0; i < a->n_params; ++i) {
    const char* k = a->params[i].key;
    const char* v = a->params[i].value;
    double* dst = nullptr;
    if (std::strcmp(k, "library") == 0) continue;
    if (std::strcmp(k, "kp") == 0) dst = &kp;
    else if (std::strcmp(k, "kd") == 0) dst = &kd;
    else if (std::strcmp(k, "wn_hz") == 0) dst = &wn_hz;
    else if (std::strcmp(k, "zeta") == 0) dst = &zeta;
    else if (std::strcmp(k, "use_tach") == 0) dst = &use_tach;
    else if (std::strcmp(k, "feedforward") == 0) dst = &ff;
    else if (std::strcmp(k, "deriv_tau_s") == 0) dst = &p.tau;
    else if (std::strcmp(k, "declare_fin_bound_deg") == 0) dst = &p.cert_bound_deg;
    else if (std::strcmp(k, "declare_entry_time_s") == 0) dst = &p.cert_entry_s;
    else if (std::strcmp(k, "declare_noise_theta_m_rad") == 0) dst = &p.cert_noise;
    if (dst == nullptr) {
      std::snprintf(error, n, "unknown parameter '%s' (pd_plugin accepts kp, kd, wn_hz, zeta, use_tach, feedforward, "
                              "deriv_tau_s, declare_fin_bound_deg, declare_entry_time_s, declare_noise_theta_m_rad)", k);
      return 1;
    }
    if (!parse_number(k, v, *dst, error, n)) return 1;
  }
  if (!(wn_hz > 0) || !(zeta > 0) || !(p.tau > 0)) {
    std::snprintf(error, n, "wn_hz, zeta and deriv_tau_s must be > 0");
    return 1;
  }
  if (use_tach != 0 && a->plant->has_tachometer == 0) {
    std::snprintf(error, n, "parameter 'use_tach': value '1': the plant card has no tachometer");
    return 1;
  }
  const double wn = 2.0 * 3.14159265358979323846 * wn_hz;
  p.kp = kp >= 0 ? kp : wn * wn / p.b1;                                   // s² + (−a1 + b1 kd) s + b1 kp
  p.kd = kd >= 0 ? kd : std::fmax(0.0, (2.0 * zeta * wn + p.a1) / p.b1);
  p.use_tach = use_tach != 0;
  p.ff = ff != 0;
  if (p.cert_bound_deg == 0 || (p.cert_bound_deg < 0 && p.cert_bound_deg != -1)) {
    std::snprintf(error, n, "parameter 'declare_fin_bound_deg': must be > 0");
    return 1;
  }
  auto* h = new (std::nothrow) Pd(p);
  if (h == nullptr) {
    std::snprintf(error, n, "out of memory");
    return 1;
  }
  *handle = h;
  info->uses_tachometer = p.use_tach ? 1 : 0;
  info->reports_rho = 0;
  return 0;
}

// REAL-TIME: arithmetic on the handle's fixed state only.
int update(void* handle, const finhil_measurement* m, const finhil_reference* r, finhil_command* c) {
  Pd& p = *static_cast<Pd*>(handle);
  int code = FINHIL_PLUGIN_OK;
  double omega = p.omega_f;
  if (p.use_tach && m->omega_m_valid) {
    omega = m->omega_m_radps;
  } else if (m->theta_m_valid) {
    if (p.have_prev) {  // first-order filtered derivative (Tustin-free backward difference)
      const double raw = (m->theta_m_rad - p.theta_prev) / p.T;
      const double alpha = p.T / (p.tau + p.T);
      p.omega_f += alpha * (raw - p.omega_f);
    }
    omega = p.omega_f;
    if (p.use_tach) code = FINHIL_PLUGIN_NO_VELOCITY;
  }
  if (m->theta_m_valid) {
    p.theta_prev = m->theta_m_rad;
    p.have_prev = true;
  } else {
    code = FINHIL_PLUGIN_STALE_ANGLE;
  }
  const double theta = p.theta_prev;
  const double u_ff = p.ff ? (r->alpha_m_radps2 - p.a1 * r->omega_m_radps) / p.b1 : 0.0;
  const double u = p.kp * (r->theta_m_rad - theta) + p.kd * (r->omega_m_radps - omega) + u_ff;
  const double uc = std::fmax(-p.u_max, std::fmin(p.u_max, u));
  if (uc != u) code = FINHIL_PLUGIN_SATURATED;
  c->u_c_V = uc;
  c->u_unsat_V = u;
  c->xhat1_rad = theta;
  c->xhat2_radps = omega;
  c->mu = c->p_V = c->rho_V = 0.0;
  return code;
}

void reset(void* handle, double theta_m0, double omega_m0) {
  Pd& p = *static_cast<Pd*>(handle);
  p.theta_prev = theta_m0;
  p.omega_f = omega_m0;
  p.have_prev = true;
}

void destroy(void* handle) { delete static_cast<Pd*>(handle); }

int certificate(void* handle, finhil_certificate* out) {
  const Pd& p = *static_cast<const Pd*>(handle);
  if (p.cert_bound_deg < 0) return 0;  // nothing declared
  out->form = FINHIL_CERT_FIN_BOUND;
  out->fin_bound_deg = p.cert_bound_deg;
  out->entry_time_s = p.cert_entry_s;
  out->T_s = p.T;
  if (p.cert_noise >= 0) {  // the measurement-noise assumption, checked on the records: |y - x| <= q + noise
    out->quant_theta_m_rad = p.pot_q;
    out->noise_theta_m_rad = p.cert_noise;
  }
  out->saturation_free = 0;   // the claim does not assume an unsaturated command
  out->no_can_loss = 1;
  out->no_stale_samples = 1;
  std::snprintf(out->note, sizeof out->note, "pd_plugin: fin error within %g deg after %g s (owner's claim)",
                p.cert_bound_deg, p.cert_entry_s);
  return 1;
}

const finhil_plugin_table kTable = {FINHIL_PLUGIN_ABI_VERSION, 0, "pd_plugin", create, update, reset, destroy,
                                    certificate};

}  // namespace

extern "C" FINHIL_PLUGIN_EXPORT const finhil_plugin_table* finhil_controller_plugin_v1(void) { return &kTable; }
