// The in-process evaluator of `finhil bench falsify`: plant + sensors + controller, scored like the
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
  fc::Design d = plugins_ ? plugins_->design(run, key, params_of(run), run.plan.reference) : fc::make_design(run.plan.controller.name, pp, params_of(run), run.plan.control_period_s,
                                 run.plan.reference);
  auto prep = std::make_shared<const Prepared>(std::move(pp), std::move(d));
  std::lock_guard<std::mutex> lk(mu_);
  return cache_.emplace(key, std::move(prep)).first->second;
}

std::shared_ptr<const fc::Design> Evaluator::design_for(const fb::RunSpec& run) const {
  std::shared_ptr<const Prepared> p = prepare(run);
  return {p, &p->design};
}

namespace {

// What the in-process loop accumulates over a run (the metrics' sums, the certificate's sup V/c and the
// assumptions' observations).
struct LoopStats {
  double se2 = 0.0, se2m = 0.0, su2 = 0.0, qmax = -1.0, noise_excess = 0.0;
  long n_err = 0, n_sat = 0, cycles = 0, n_total = 0;
  bool noise_out = false, sat_any = false;
};

// The in-process closed loop of one run: the plant at its step, the sensors and the controller at their own
// periods (as the plant and controller nodes step them in lockstep), the command quantised like AMP_CMD.
class InProcessLoop {
 public:
  InProcessLoop(const fp::PlantParams& pp, const fp::FinActuator& plant, const fc::Design& d,
                const fb::RunSpec& run, fc::Controller& ctl)
      : pp_(pp), plant_(plant), d_(d), run_(run), ctl_(ctl), sensors_(pp.pot, pp.tach, pp.gear(), run.plan.seed),
        sched_(schedule(pp, run)), ref_(run.plan.reference, pp.gear()), dt_(pp.dt), gear_(pp.gear()),
        cert_(d.certificate == fc::CertificateKind::kSampledEllipsoid && d.sampled.ellipse.c > 0.0),
        q_pot_(d.sampled.quantisation(0) + d.sampled.noise_bound(0) + 1e-9),
        q_tach_(d.sampled.quantisation(1) + d.sampled.noise_bound(1) + 1e-9) {
    for (const auto& s : run.plan.load) load_starts_.push_back(s.t_start_s);
  }

  [[nodiscard]] bool certified() const noexcept { return cert_; }

  LoopStats run(Evaluation& E) {
    auto steps = [&](double period) { return std::max(1L, std::lround(period / dt_)); };
    const long n_ctrl = steps(run_.plan.control_period_s), n_pot = steps(1.0 / pp_.pot.rate_hz),
               n_tach = steps(1.0 / pp_.tach.rate_hz);
    LoopStats st;
    st.n_total = std::lround(run_.plan.duration_s / dt_);
    // The disturbance of each step of a chunk when it changes within the chunk (a U(t) ramp): sized once here,
    // so the loop below allocates nothing.
    dist_.resize(static_cast<std::size_t>(std::min(std::min(n_pot, n_tach), n_ctrl)));
    x_ = plant_.initial_state(0.0);
    long c_pot = 0, c_tach = 0, c_ctrl = 0;
    for (long s = 0; s < st.n_total;) {
      const bool ev_pot = c_pot == 0, ev_tach = c_tach == 0, ev_ctrl = c_ctrl == 0;
      c_pot = (ev_pot ? n_pot : c_pot) - 1;
      c_tach = (ev_tach ? n_tach : c_tach) - 1;
      c_ctrl = (ev_ctrl ? n_ctrl : c_ctrl) - 1;
      const double t = static_cast<double>(s) * dt_;
      if (ev_pot) sample_pot(st);
      if (ev_tach) sample_tach(st);
      if (s == 0) ctl_.reset(meas_.theta_m, 0.0);
      if (ev_ctrl) control(t, st, E);
      const long n_adv = std::min(std::min(c_pot, c_tach), c_ctrl) + 1;
      const long n_run = std::min(n_adv, st.n_total - s);
      advance(s, n_run);
      c_pot -= n_run - 1;
      c_tach -= n_run - 1;
      c_ctrl -= n_run - 1;
      s += n_run;
    }
    return st;
  }

 private:
  const fp::PlantParams& pp_;
  const fp::FinActuator& plant_;
  const fc::Design& d_;
  const fb::RunSpec& run_;
  fc::Controller& ctl_;
  fp::Sensors sensors_;
  const fp::DisturbanceSchedule sched_;
  const fc::ReferenceGenerator ref_;
  const double dt_, gear_;
  const bool cert_;
  const double q_pot_, q_tach_;
  std::vector<double> load_starts_;
  std::vector<fp::Disturbance> dist_;
  fp::PlantState x_{};
  fc::Measurement meas_{};
  double u_c_ = 0.0;

  static fp::DisturbanceSchedule schedule(const fp::PlantParams& pp, const fb::RunSpec& run) {
    std::vector<fp::LoadSegment> load;
    for (const auto& s : run.plan.load)
      load.push_back({s.t_start_s, s.model == fb::LoadModelKind::kEq14 ? fp::LoadModel::kEq14 : fp::LoadModel::kEq15,
                      s.d, s.extra_torque_nm});
    std::vector<fp::FlowSegment> flow;
    for (const auto& s : run.plan.flow) flow.push_back({s.t_start_s, s.u_mps, s.ramp_s});
    return fp::DisturbanceSchedule(pp.load, std::move(load), std::move(flow));
  }

  void sample_pot(LoopStats& st) {
    const fp::PotReading pr = sensors_.sample_pot(x_);
    meas_.theta_m = pr.fin_angle / gear_;
    meas_.theta_m_valid = !pr.out_of_range;
    const double err = std::abs(meas_.theta_m - x_.theta_m);
    if (cert_ && err > q_pot_) {
      st.noise_out = true;
      st.noise_excess = std::max(st.noise_excess, err / q_pot_);
    }
  }

  void sample_tach(LoopStats& st) {
    const fp::TachReading tr = sensors_.sample_tach(x_);
    meas_.omega_m = pp_.tach.present ? tr.omega_m : 0.0;
    meas_.omega_m_valid = pp_.tach.present && tr.valid && !tr.out_of_range;
    const double err = std::abs(meas_.omega_m - x_.omega_m);
    if (cert_ && d_.uses_tachometer && meas_.omega_m_valid && err > q_tach_) {
      st.noise_out = true;
      st.noise_excess = std::max(st.noise_excess, err / q_tach_);
    }
  }

  void control(double t, LoopStats& st, Evaluation& E) {
    meas_.t = t;
    const fc::RefSample r = ref_.motor(t);
    const fc::Command cmd = ctl_.update(meas_, r);
    // The command as the plant node receives it: AMP_CMD's Amp_Uc is a 16-bit signal of 1 mV
    // (hil_io/fin_actuator.dbc; hil_io::physical_to_raw rounds to nearest and clamps).
    u_c_ = static_cast<double>(std::clamp<long long>(std::llround(cmd.u_c / kAmpUcLsb), -32768, 32767)) * kAmpUcLsb;
    ++st.cycles;
    const bool sat = cmd.result == fc::ControlResult::kSaturated;
    st.n_sat += sat ? 1 : 0;
    st.sat_any = st.sat_any || sat;
    E.u_peak_V = std::max(E.u_peak_V, std::abs(u_c_));
    st.su2 += u_c_ * u_c_;
    const double e1 = x_.theta_m - r.x1, e2 = x_.omega_m - r.x2;
    if (t < run_.plan.settle_time_s - 1e-12) return;
    if (cert_) {
      const Eigen::Matrix2d& M = d_.sampled.ellipse.M;
      st.qmax = std::max(st.qmax, (M(0, 0) * e1 * e1 + 2.0 * 0.5 * (M(0, 1) + M(1, 0)) * e1 * e2 + M(1, 1) * e2 * e2) /
                                      d_.sampled.ellipse.c);
    }
    const double ef = x_.theta_L - gear_ * r.x1;
    st.se2 += ef * ef;
    st.se2m += e1 * e1;
    E.peak_fin_error_deg = std::max(E.peak_fin_error_deg, std::abs(ef) * kR2D);
    E.peak_motor_error_deg = std::max(E.peak_motor_error_deg, std::abs(e1) * kR2D);
    ++st.n_err;
  }

  // Disturbance constant over the chunk: one advance_steps (the plant's fast path); otherwise the schedule at
  // each step's start (as the plant node steps it), advanced in one call (bitwise the same as step by step).
  void advance(long s, long n_run) {
    const double t = static_cast<double>(s) * dt_;
    const double t_end = static_cast<double>(s + n_run - 1) * dt_;
    const fp::Disturbance da = sched_.at(t), db = sched_.at(t_end);
    bool constant = same(da, db);
    for (const double ts : load_starts_) constant = constant && !(ts > t && ts <= t_end);
    if (constant) {
      plant_.advance_steps(x_, n_run, u_c_, da, nullptr);
      return;
    }
    for (long j = 0; j < n_run; ++j) dist_[static_cast<std::size_t>(j)] = sched_.at(static_cast<double>(s + j) * dt_);
    plant_.advance_steps_varying(x_, n_run, u_c_, dist_.data());
  }
};

void finish_metrics(Evaluation& E, const LoopStats& st, double dt, bool cert) {
  E.simulated_s = static_cast<double>(st.n_total) * dt;
  if (st.n_err > 0) {
    E.rms_fin_error_deg = std::sqrt(st.se2 / static_cast<double>(st.n_err)) * kR2D;
    E.rms_motor_error_deg = std::sqrt(st.se2m / static_cast<double>(st.n_err)) * kR2D;
  }
  if (st.cycles > 0) {
    E.saturation_fraction = static_cast<double>(st.n_sat) / static_cast<double>(st.cycles);
    E.u_rms_V = std::sqrt(st.su2 / static_cast<double>(st.cycles));
  }
  if (cert && st.qmax >= 0.0) {
    E.sup_ratio = std::sqrt(std::max(0.0, st.qmax));
    E.cert_margin = 1.0 - E.sup_ratio;
  }
}

// Certificate assumptions (reports/src/score_assumptions.cpp): noise within the declared bound, no saturation,
// the load inside the card's model and box (an extra torque step is outside the load model).
void check_assumptions(Evaluation& E, const LoopStats& st, const fb::RunSpec& run, const fc::Design& d, bool cert,
                       bool declared) {
  std::vector<std::string> why;
  if (st.noise_out) {
    std::ostringstream os;
    os.precision(3);
    os << "measurement noise beyond quantisation + the design's declared noise bound (x" << st.noise_excess << ")";
    why.push_back(os.str());
  }
  // A declared certificate is outside only when it assumes no saturation (the reporter checks saturation_free
  // only then; a plugin's export states it, a profile's block leaves it assumed).
  if (cert && st.sat_any && !d.sampled.saturation_free && !declared) why.push_back("the command saturated");
  if (cert && st.sat_any && d.sampled.saturation_free) why.push_back("the command saturated (the proof assumes it does not)");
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
}

// Criteria (docs/reports.md): margin normalised by |limit|; > 0 holds.
void score_criteria(Evaluation& E, const fb::RunSpec& run, const fc::Design& d, bool cert) {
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
}

}  // namespace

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
  const ControllerLease ctl =
      plugins_ ? plugins_->acquire(design_key(run)) : ControllerLease(fc::make_controller(prep->design));
  InProcessLoop loop(prep->params, prep->plant, prep->design, run, *ctl.operator->());
  const LoopStats st = loop.run(E);
  finish_metrics(E, st, prep->params.dt, loop.certified());
  check_assumptions(E, st, run, prep->design, loop.certified(), declared_);
  score_criteria(E, run, prep->design, loop.certified());
  return E;
}

}  // namespace finhil::falsify
