// The in-process evaluator of `finhil bench falsify` (issue 10): plant + sensors + controller, scored like the
// reporter (reports/src/score_certificate.cpp, score_criteria.cpp).
#include "finhil/falsify/evaluate.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "finhil/controller/controller.hpp"
#include "finhil/controller/reference.hpp"
#include "finhil/plant/disturbance_schedule.hpp"
#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/plant_card.hpp"
#include "evaluate_plugin.hpp"
#include "finhil/falsify/evaluate_bench.hpp"

namespace finhil::falsify {

namespace {
namespace fb = finhil::bench;
namespace fc = finhil::controller;
namespace fp = finhil::plant;
constexpr double kR2D = 180.0 / std::numbers::pi;
constexpr double kAmpUcLsb = 0.001;  // [V] AMP_CMD Amp_Uc scale

fp::PlantParams plant_of(const fb::RunSpec& r) {
  fp::PlantParams pp = fp::parse_plant_card(r.plan.plant_card_yaml, r.plant_card_path.empty() ? "plan" : r.plant_card_path);
  std::map<std::string, std::string> ov;
  for (const auto& kv : r.plan.plant_overrides) ov[kv.key] = kv.value;
  if (!ov.empty()) fp::apply_overrides(pp, ov, r.plant_card_path);
  return pp;
}

fc::Reference reference_of(const fb::Reference& b) {
  fc::Reference o;
  o.kind = static_cast<fc::RefKind>(static_cast<int>(b.kind));
  o.axis = b.axis == fb::RefAxis::kFin ? fc::RefAxis::kFin : fc::RefAxis::kMotor;
  o.amplitude_rad = b.amplitude_rad;
  o.offset_rad = b.offset_rad;
  o.frequency_hz = b.frequency_hz;
  o.frequency_end_hz = b.frequency_end_hz;
  o.phase_rad = b.phase_rad;
  o.t_start_s = b.t_start_s;
  o.ramp_s = b.ramp_s;
  o.hold_s = b.hold_s;
  o.sweep_s = b.sweep_s;
  o.table_t_s = b.table_t_s;
  o.table_value_rad = b.table_value_rad;
  return o;
}

fc::ParamMap params_of(const fb::RunSpec& r) {
  fc::ParamMap m;
  for (const auto& kv : r.plan.controller.params) m[kv.key] = kv.value;
  return m;
}

std::string design_key(const fb::RunSpec& r) {
  std::ostringstream os;
  os.precision(17);
  os << r.plan.controller.name << '|' << r.plan.control_period_s << '|';
  for (const auto& kv : r.plan.controller.params) os << kv.key << '=' << kv.value << ';';
  os << '|';
  for (const auto& kv : r.plan.plant_overrides) os << kv.key << '=' << kv.value << ';';
  const auto& f = r.plan.reference;
  os << '|' << static_cast<int>(f.kind) << ',' << static_cast<int>(f.axis) << ',' << f.amplitude_rad << ',' << f.offset_rad
     << ',' << f.frequency_hz << ',' << f.frequency_end_hz << ',' << f.phase_rad << ',' << f.t_start_s << ',' << f.ramp_s
     << ',' << f.hold_s << ',' << f.sweep_s << ',' << f.table_t_s.size();
  for (std::size_t i = 0; i < f.table_t_s.size(); ++i) os << ',' << f.table_t_s[i] << ':' << f.table_value_rad[i];
  os << '|' << r.plan.plant_card_yaml.size() << ':' << fb::fnv1a64(r.plan.plant_card_yaml);
  return os.str();
}

bool same(const fp::Disturbance& a, const fp::Disturbance& b) {
  return a.model == b.model && a.d == b.d && a.U == b.U && a.extra_torque == b.extra_torque;
}

void criterion(Evaluation& e, const std::string& name, double m) {
  e.criteria[name] = m;
  if (m < e.criteria_margin || e.worst_criterion.empty()) {
    e.criteria_margin = m;
    e.worst_criterion = name;
  }
}
double norm_max(double limit, double value) { return limit != 0.0 ? (limit - value) / std::abs(limit) : limit - value; }
}  // namespace

Evaluator::Evaluator(const fb::RunSpec& base) {
  if (base.controller_profile.kind == "external" || base.plan.controller.name == "external")
    throw std::runtime_error("controller profile '" + base.controller_profile.name + "' is external: the in-process "
                             "loop cannot run it; each evaluation must be a bench run (BenchEvalOptions)");
  if (base.plan.controller.name == fc::kPluginControllerName) plugins_ = std::make_shared<PluginPool>();
  // Not applied by the in-process loop: refuse rather than search a different system.
  if (!base.plan.sensor_faults.empty())
    throw std::runtime_error("scenario '" + base.plan.scenario + "' has sensor_faults: the in-process loop does not apply "
                             "them yet; search without them (worst.yaml can be edited to add them for the bench)");
  if (!base.plan.can_faults.empty())
    throw std::runtime_error("scenario '" + base.plan.scenario + "' has can_faults: the in-process loop has no CAN bus; "
                             "search without them, or use a monte_carlo sweep on the bench");
  nominal_ = design_for(base);
  declared_ = plugins_ && has_certificate();
}

bool Evaluator::has_certificate() const noexcept {
  return nominal_->certificate == fc::CertificateKind::kSampledEllipsoid && nominal_->sampled.ellipse.c > 0.0;
}
double Evaluator::certified_bound_fin_deg() const noexcept {
  return has_certificate() ? nominal_->sampled.ellipse.bound_motor_rad * kR2D * nominal_->gear : kNaN;
}

// One distinct design input (card text, overrides, controller, period, reference): the parsed plant, the model
// (its exponential-integrator coefficients are computed by the constructor) and the design — made once, shared
// read-only by every evaluation and thread.
struct Evaluator::Prepared {
  fp::PlantParams params;
  fp::FinActuator plant;
  fc::Design design;
  Prepared(fp::PlantParams pp, fc::Design d) : params(pp), plant(std::move(pp)), design(std::move(d)) {}
};

std::shared_ptr<const Evaluator::Prepared> Evaluator::prepare(const fb::RunSpec& run) const {
  const std::string key = design_key(run);
  {
    std::lock_guard<std::mutex> lk(mu_);
    if (auto it = cache_.find(key); it != cache_.end()) return it->second;
  }
  fp::PlantParams pp = plant_of(run);
  fc::Design d = plugins_ ? plugins_->design(run, key, params_of(run), reference_of(run.plan.reference)) : fc::make_design(run.plan.controller.name, pp, params_of(run), run.plan.control_period_s,
                                 reference_of(run.plan.reference));
  auto prep = std::make_shared<const Prepared>(std::move(pp), std::move(d));
  std::lock_guard<std::mutex> lk(mu_);
  return cache_.emplace(key, std::move(prep)).first->second;
}

std::shared_ptr<const fc::Design> Evaluator::design_for(const fb::RunSpec& run) const {
  std::shared_ptr<const Prepared> p = prepare(run);
  return {p, &p->design};
}

Evaluation Evaluator::evaluate(const fb::RunSpec& run) const {
  if (bench_) return bench_->evaluate(run);  // an external controller: a bench run
  Evaluation E;
  std::shared_ptr<const Prepared> prep;
  try {
    prep = prepare(run);
  } catch (const std::exception& ex) {
    E.ok = false;
    E.error = ex.what();
    return E;
  }
  const fc::Design& d = prep->design;
  const fp::PlantParams& pp = prep->params;
  const fp::FinActuator& plant = prep->plant;
  const ControllerLease ctl = plugins_ ? plugins_->acquire(design_key(run)) : ControllerLease(fc::make_controller(d));
  fp::Sensors sensors(pp.pot, pp.tach, pp.gear(), run.plan.seed);
  std::vector<fp::LoadSegment> load;
  for (const auto& s : run.plan.load)
    load.push_back({s.t_start_s, s.model == fb::LoadModelKind::kEq14 ? fp::LoadModel::kEq14 : fp::LoadModel::kEq15, s.d,
                    s.extra_torque_nm});
  std::vector<fp::FlowSegment> flow;
  for (const auto& s : run.plan.flow) flow.push_back({s.t_start_s, s.u_mps, s.ramp_s});
  std::vector<double> load_starts;
  for (const auto& s : load) load_starts.push_back(s.t_start);
  const fp::DisturbanceSchedule sched(pp.load, std::move(load), std::move(flow));
  const fc::ReferenceGenerator ref(reference_of(run.plan.reference), pp.gear());

  const double dt = pp.dt;
  auto steps = [&](double period) { return std::max(1L, std::lround(period / dt)); };
  const long n_ctrl = steps(run.plan.control_period_s), n_pot = steps(1.0 / pp.pot.rate_hz),
             n_tach = steps(1.0 / pp.tach.rate_hz);
  const long n_total = std::lround(run.plan.duration_s / dt);
  const double settle = run.plan.settle_time_s;
  const bool cert = d.certificate == fc::CertificateKind::kSampledEllipsoid && d.sampled.ellipse.c > 0.0;
  const Eigen::Matrix2d& M = d.sampled.ellipse.M;
  const double c = d.sampled.ellipse.c;
  const double q_pot = d.sampled.quantisation(0) + d.sampled.noise_bound(0) + 1e-9;
  const double q_tach = d.sampled.quantisation(1) + d.sampled.noise_bound(1) + 1e-9;
  const bool check_tach = d.uses_tachometer;
  const double gear = pp.gear();

  // The disturbance of each step of a chunk when it changes within the chunk (a U(t) ramp): sized once here, so
  // the loop below allocates nothing.
  std::vector<fp::Disturbance> dist(static_cast<std::size_t>(std::min(std::min(n_pot, n_tach), n_ctrl)));
  fp::PlantState x = plant.initial_state(0.0);
  fc::Measurement meas;
  double u_c = 0.0, se2 = 0.0, se2m = 0.0, su2 = 0.0, qmax = -1.0;
  long n_err = 0, n_sat = 0, cycles = 0;
  bool noise_out = false, sat_any = false;
  double noise_excess = 0.0;
  long c_pot = 0, c_tach = 0, c_ctrl = 0;
  for (long s = 0; s < n_total;) {
    const bool ev_pot = c_pot == 0, ev_tach = c_tach == 0, ev_ctrl = c_ctrl == 0;
    c_pot = (ev_pot ? n_pot : c_pot) - 1;
    c_tach = (ev_tach ? n_tach : c_tach) - 1;
    c_ctrl = (ev_ctrl ? n_ctrl : c_ctrl) - 1;
    const double t = static_cast<double>(s) * dt;
    if (ev_pot) {
      const fp::PotReading pr = sensors.sample_pot(x);
      meas.theta_m = pr.fin_angle / gear;
      meas.theta_m_valid = !pr.out_of_range;
      const double err = std::abs(meas.theta_m - x.theta_m);
      if (cert && err > q_pot) {
        noise_out = true;
        noise_excess = std::max(noise_excess, err / q_pot);
      }
    }
    if (ev_tach) {
      const fp::TachReading tr = sensors.sample_tach(x);
      meas.omega_m = pp.tach.present ? tr.omega_m : 0.0;
      meas.omega_m_valid = pp.tach.present && tr.valid && !tr.out_of_range;
      if (cert && check_tach && meas.omega_m_valid && std::abs(meas.omega_m - x.omega_m) > q_tach) {
        noise_out = true;
        noise_excess = std::max(noise_excess, std::abs(meas.omega_m - x.omega_m) / q_tach);
      }
    }
    if (s == 0) ctl->reset(meas.theta_m, 0.0);
    if (ev_ctrl) {
      meas.t = t;
      const fc::RefSample r = ref.motor(t);
      const fc::Command cmd = ctl->update(meas, r);
      // The command as the plant node receives it: AMP_CMD's Amp_Uc is a 16-bit signal of 1 mV
      // (hil_io/fin_actuator.dbc; hil_io::physical_to_raw rounds to nearest and clamps).
      u_c = static_cast<double>(std::clamp<long long>(std::llround(cmd.u_c / kAmpUcLsb), -32768, 32767)) * kAmpUcLsb;
      ++cycles;
      const bool sat = cmd.result == fc::ControlResult::kSaturated;
      n_sat += sat ? 1 : 0;
      sat_any = sat_any || sat;
      E.u_peak_V = std::max(E.u_peak_V, std::abs(u_c));
      su2 += u_c * u_c;
      const double e1 = x.theta_m - r.x1, e2 = x.omega_m - r.x2;
      if (t >= settle - 1e-12) {
        if (cert) qmax = std::max(qmax, (M(0, 0) * e1 * e1 + 2.0 * 0.5 * (M(0, 1) + M(1, 0)) * e1 * e2 + M(1, 1) * e2 * e2) / c);
        const double ef = x.theta_L - gear * r.x1;
        se2 += ef * ef;
        se2m += e1 * e1;
        E.peak_fin_error_deg = std::max(E.peak_fin_error_deg, std::abs(ef) * kR2D);
        E.peak_motor_error_deg = std::max(E.peak_motor_error_deg, std::abs(e1) * kR2D);
        ++n_err;
      }
    }
    const long n_adv = std::min(std::min(c_pot, c_tach), c_ctrl) + 1;
    const long n_run = std::min(n_adv, n_total - s);
    // Disturbance constant over the chunk: one advance_steps (the plant's fast path); otherwise the schedule at
    // each step's start (as the plant node steps it), advanced in one call (bitwise the same as step by step).
    const fp::Disturbance da = sched.at(t), db = sched.at(static_cast<double>(s + n_run - 1) * dt);
    const double t_end = static_cast<double>(s + n_run - 1) * dt;
    bool constant = same(da, db);
    for (const double ts : load_starts) constant = constant && !(ts > t && ts <= t_end);
    if (constant) {
      plant.advance_steps(x, n_run, u_c, da, nullptr);
    } else {
      for (long j = 0; j < n_run; ++j) dist[static_cast<std::size_t>(j)] = sched.at(static_cast<double>(s + j) * dt);
      plant.advance_steps_varying(x, n_run, u_c, dist.data());
    }
    c_pot -= n_run - 1;
    c_tach -= n_run - 1;
    c_ctrl -= n_run - 1;
    s += n_run;
  }
  E.simulated_s = static_cast<double>(n_total) * dt;
  if (n_err > 0) {
    E.rms_fin_error_deg = std::sqrt(se2 / static_cast<double>(n_err)) * kR2D;
    E.rms_motor_error_deg = std::sqrt(se2m / static_cast<double>(n_err)) * kR2D;
  }
  if (cycles > 0) {
    E.saturation_fraction = static_cast<double>(n_sat) / static_cast<double>(cycles);
    E.u_rms_V = std::sqrt(su2 / static_cast<double>(cycles));
  }
  if (cert && qmax >= 0.0) {
    E.sup_ratio = std::sqrt(std::max(0.0, qmax));
    E.cert_margin = 1.0 - E.sup_ratio;
  }
  // Certificate assumptions (reports/src/score_assumptions.cpp): noise within the declared bound, no
  // saturation, the load inside the card's model and box (an extra torque step is outside the load model).
  std::vector<std::string> why;
  if (noise_out) {
    std::ostringstream os;
    os.precision(3);
    os << "measurement noise beyond quantisation + the design's declared noise bound (x" << noise_excess << ")";
    why.push_back(os.str());
  }
  // A declared certificate is outside only when it assumes no saturation (the reporter checks saturation_free only
  // then; a plugin's export states it, a profile's block leaves it assumed).
  if (cert && sat_any && !d.sampled.saturation_free && !declared_) why.push_back("the command saturated");
  if (cert && sat_any && d.sampled.saturation_free) why.push_back("the command saturated (the proof assumes it does not)");
  for (const auto& s : run.plan.load)
    if (s.extra_torque_nm != 0.0) {
      why.push_back("an extra load torque step (outside the card's load model the certificate covers)");
      break;
    }
  for (const auto& f : run.plan.can_faults)
    if (f.kind == fb::CanFaultKind::kDrop) why.push_back("CAN frame loss");
  for (const auto& s : run.outside_box) why.push_back("outside the box: " + s);
  E.outside_assumptions = !why.empty();
  for (const auto& w : why) E.outside_why += (E.outside_why.empty() ? "" : "; ") + w;

  // Criteria (docs/reports.md): margin normalised by |limit|; > 0 holds.
  const fb::Criteria& C = run.criteria;
  if (C.rms_fin_error_deg_max) criterion(E, "rms_fin_error_deg_max", norm_max(*C.rms_fin_error_deg_max, E.rms_fin_error_deg));
  if (C.peak_fin_error_deg_max) criterion(E, "peak_fin_error_deg_max", norm_max(*C.peak_fin_error_deg_max, E.peak_fin_error_deg));
  if (C.saturation_fraction_max) criterion(E, "saturation_fraction_max", norm_max(*C.saturation_fraction_max, E.saturation_fraction));
  if (cert) {
    const double lim = C.margin_min ? *C.margin_min : 0.0;
    if ((C.margin_min || !C.margin_disabled) && std::isfinite(E.cert_margin))
      criterion(E, "margin_min", lim != 0.0 ? (E.cert_margin - lim) / std::abs(lim) : E.cert_margin - lim);
    if (C.entered_certificate && std::isfinite(E.cert_margin))
      criterion(E, "entered_certificate", *C.entered_certificate ? E.cert_margin : -E.cert_margin);
  }
  for (const auto& [k, lim] : C.more) {
    if (k == "certified_bound_deg_max") {
      criterion(E, k, cert ? norm_max(lim, d.sampled.ellipse.bound_motor_rad * kR2D * d.gear) : -1.0);
    } else if (k == "rms_motor_error_deg_max") {
      criterion(E, k, norm_max(lim, E.rms_motor_error_deg));
    } else if (k == "peak_motor_error_deg_max") {
      criterion(E, k, norm_max(lim, E.peak_motor_error_deg));
    } else if (k == "u_peak_V_max") {
      criterion(E, k, norm_max(lim, E.u_peak_V));
    } else if (k == "u_rms_V_max") {
      criterion(E, k, norm_max(lim, E.u_rms_V));
    } else {
      E.not_evaluated.push_back(k);
    }
  }
  if (C.deadline_misses_max) E.not_evaluated.push_back("deadline_misses_max");
  if (C.e2e_errors_max) E.not_evaluated.push_back("e2e_errors_max");
  return E;
}

}  // namespace finhil::falsify
