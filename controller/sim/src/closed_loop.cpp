#include "finhil/sim/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <numbers>
#include <sstream>

namespace finhil::sim {

using namespace finhil::controller;

namespace {
constexpr double kRad2Deg = 180.0 / std::numbers::pi;

long steps_per(double period, double dt, const char* what) {
  const double r = period / dt;
  const long n = std::lround(r);
  if (n < 1 || std::abs(r - static_cast<double>(n)) > 1e-6 * std::max(1.0, r)) {
    std::ostringstream os;
    os << "closed loop: " << what << " period " << period << " s is not a multiple of the plant step " << dt << " s";
    throw DesignError(os.str());
  }
  return n;
}
}  // namespace

LoopResult run_closed_loop(const plant::PlantParams& pp, Controller& ctl, const ReferenceGenerator& ref,
                           const LoopConfig& cfg) {
  const plant::FinActuator plant(pp);
  plant::Sensors sensors(pp.pot, pp.tach, pp.gear(), cfg.seed);
  const plant::Disturbance dist = plant.nominal_disturbance();
  const double dt = pp.dt;
  const long n_ctrl = steps_per(ctl.control_period(), dt, "control");
  const long n_pot = steps_per(1.0 / pp.pot.rate_hz, dt, "potentiometer");
  const long n_tach = steps_per(1.0 / pp.tach.rate_hz, dt, "tachometer");
  const long n_total = std::lround(cfg.duration / dt);
  const bool tach_on = pp.tach.present && !cfg.tach_absent;
  const Design& d = ctl.design();

  plant::PlantState x = plant.initial_state(cfg.theta_L0);
  Measurement meas;
  LoopResult res;
  if (cfg.record) res.samples.reserve(static_cast<std::size_t>(n_total / n_ctrl + 1));

  // Sample the sensors at t = 0 and reset the controller to what it sees.
  double u_c = 0.0;
  LoopMetrics& M = res.metrics;
  M.has_certificate = d.certificate != CertificateKind::kNone;
  M.bound = d.V_bound;
  const Eigen::Matrix2d& Mc = d.sampled.ellipse.M;  // the certificate's shape (kind kSampledEllipsoid)
  double se2 = 0.0, se2m = 0.0, est_t2 = 0.0, est_w2 = 0.0;
  long n_err = 0, n_est = 0, n_sat = 0;
  bool inside_all_since_entry = true;
  long c_pot = 0, c_tach = 0, c_ctrl = 0;  // steps until the next event (countdowns: no division per step)
  // Event-driven: at an event step (sensor sample or control tick) the sensors / controller run, then the plant
  // advances to the next event in one advance_steps() call (the integrator loop stays inside the plant; the
  // same steps as stepping one at a time, so the results are bit for bit those of per-step stepping).
  for (long s = 0; s < n_total;) {
    const bool ev_pot = c_pot == 0, ev_tach = c_tach == 0, ev_ctrl = c_ctrl == 0;
    c_pot = (ev_pot ? n_pot : c_pot) - 1;
    c_tach = (ev_tach ? n_tach : c_tach) - 1;
    c_ctrl = (ev_ctrl ? n_ctrl : c_ctrl) - 1;
    const double t = static_cast<double>(s) * dt;
    if (ev_pot) {
      const plant::PotReading pr = sensors.sample_pot(x);
      meas.theta_m = pr.fin_angle / pp.gear();
      meas.theta_m_valid = !pr.out_of_range;
    }
    if (ev_tach) {
      // Sampled even when forced absent so that the noise stream (shared generator) is the same.
      const plant::TachReading tr = sensors.sample_tach(x);
      meas.omega_m = tach_on ? tr.omega_m : 0.0;
      meas.omega_m_valid = tach_on && tr.valid && !tr.out_of_range;
    }
    if (s == 0) ctl.reset(meas.theta_m + cfg.estimate_offset, cfg.estimate_omega_offset);
    if (ev_ctrl) {
      meas.t = t;
      const RefSample r = ref.motor(t);
      const Command c = ctl.update(meas, r);
      u_c = c.u_c;
      ++M.cycles;
      const bool sat = c.result == ControlResult::kSaturated;
      n_sat += sat ? 1 : 0;
      M.peak_u_c = std::max(M.peak_u_c, std::abs(c.u_c));
      const double e1 = x.theta_m - r.x1, e2 = x.omega_m - r.x2;
      const double V = Mc(0, 0) * e1 * e1 + 2.0 * Mc(0, 1) * e1 * e2 + Mc(1, 1) * e2 * e2;
      if (M.has_certificate) {
        const bool inside = V <= M.bound;
        if (inside && !M.entered) {
          M.entered = true;
          M.entry_time = t;
        }
        if (M.entered && !inside) inside_all_since_entry = false;
        if (inside && M.final_entry_time < 0.0) M.final_entry_time = t;
        if (!inside) M.final_entry_time = -1.0;
      }
      M.V_final = V;
      if (t >= cfg.metrics_after - 1e-12) {
        const double ef = x.theta_L - pp.gear() * r.x1;
        se2 += ef * ef;
        se2m += e1 * e1;
        M.peak_err_fin_deg = std::max(M.peak_err_fin_deg, std::abs(ef) * kRad2Deg);
        ++n_err;
      }
      const double et = x.theta_m - c.xhat1, ew = x.omega_m - c.xhat2;
      if (t <= 0.01) {
        M.est_err_theta_first = std::max(M.est_err_theta_first, std::abs(et));
        M.est_err_omega_first = std::max(M.est_err_omega_first, std::abs(ew));
      }
      if (t >= 0.5 * cfg.duration) {
        est_t2 += et * et;
        est_w2 += ew * ew;
        ++n_est;
      }
      if (cfg.record) {
        LoopSample ls;
        ls.t = t;
        ls.theta_m = x.theta_m;
        ls.omega_m = x.omega_m;
        ls.i_a = x.i_a;
        ls.theta_L = x.theta_L;
        ls.T_L = plant.evaluate(x, u_c, dist).T_L;
        ls.theta_d_m = r.x1;
        ls.omega_d_m = r.x2;
        ls.alpha_d_m = r.x2_dot;
        ls.y_theta_m = meas.theta_m;
        ls.y_omega_m = meas.omega_m;
        ls.y_omega_valid = meas.omega_m_valid;
        ls.cmd = c;
        ls.V = V;
        ls.saturated = sat;
        res.samples.push_back(ls);
      }
    }
    // Steps until the next event of any kind (this step included), not past the end.
    const long n_adv = std::min(std::min(c_pot, c_tach), c_ctrl) + 1;
    const long n_run = std::min(n_adv, n_total - s);
    plant.advance_steps(x, n_run, u_c, dist, nullptr);
    c_pot -= n_run - 1;
    c_tach -= n_run - 1;
    c_ctrl -= n_run - 1;
    s += n_run;
  }
  M.stayed = M.entered && inside_all_since_entry;
  M.saturation_fraction = M.cycles ? static_cast<double>(n_sat) / static_cast<double>(M.cycles) : 0.0;
  if (n_err > 0) {
    M.rms_err_fin_deg = std::sqrt(se2 / static_cast<double>(n_err)) * kRad2Deg;
    M.rms_err_motor_deg = std::sqrt(se2m / static_cast<double>(n_err)) * kRad2Deg;
  }
  if (n_est > 0) {
    M.est_err_theta_last = std::sqrt(est_t2 / static_cast<double>(n_est));
    M.est_err_omega_last = std::sqrt(est_w2 / static_cast<double>(n_est));
  }
  return res;
}

std::string loop_csv(const LoopResult& r) {
  std::string out =
      "t_s,theta_m_rad,omega_m_radps,theta_d_m_rad,omega_d_m_radps,alpha_d_m_radps2,u_c_V,xhat1_rad,xhat2_radps,"
      "T_L_Nm,theta_L_rad,i_a_A,y_theta_m_rad,y_omega_m_radps,mu_au,p_V,rho_V,cert_value_au,saturated\n";
  out.reserve(out.size() + r.samples.size() * 320);
  char buf[64];
  auto put = [&](double v, bool last = false) {
    std::snprintf(buf, sizeof buf, "%.17g", v);
    out += buf;
    out += last ? '\n' : ',';
  };
  for (const auto& s : r.samples) {
    put(s.t);
    put(s.theta_m);
    put(s.omega_m);
    put(s.theta_d_m);
    put(s.omega_d_m);
    put(s.alpha_d_m);
    put(s.cmd.u_c);
    put(s.cmd.xhat1);
    put(s.cmd.xhat2);
    put(s.T_L);
    put(s.theta_L);
    put(s.i_a);
    put(s.y_theta_m);
    if (s.y_omega_valid) put(s.y_omega_m); else out += ',';
    put(s.cmd.mu);
    put(s.cmd.p);
    put(s.cmd.rho);
    put(s.V);
    out += s.saturated ? "1\n" : "0\n";
  }
  return out;
}

std::vector<ScenarioRow> run_paper_scenario(const plant::PlantParams& plant, const LoopConfig& cfg,
                                            double control_period, const std::map<std::string, ParamMap>& params) {
  std::vector<ScenarioRow> rows;
  for (const RefAxis axis : {RefAxis::kMotor, RefAxis::kFin}) {
    const Reference refdef = paper_reference(axis);
    const ReferenceGenerator gen(refdef, plant.gear());
    for (const auto& name : controller_names()) {
      const auto it = params.find(name);
      ScenarioRow row;
      row.controller = name;
      row.axis = axis;
      row.design = make_design(name, plant, it == params.end() ? ParamMap{} : it->second, control_period, refdef);
      auto ctl = make_controller(row.design);
      row.result = run_closed_loop(plant, *ctl, gen, cfg);
      row.metrics = row.result.metrics;
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

std::string scenario_table(const std::vector<ScenarioRow>& rows) {
  std::ostringstream os;
  os << std::left << std::setw(6) << "axis" << std::setw(19) << "controller" << std::right << std::setw(12)
     << "rms_fin_deg" << std::setw(13) << "peak_fin_deg" << std::setw(10) << "peak_uc_V" << std::setw(8) << "sat_%"
     << std::setw(19) << "certificate" << std::setw(9) << "entered" << std::setw(8) << "stayed" << std::setw(11)
     << "t_entry_s" << std::setw(13) << "bound" << std::setw(13) << "final_value" << "\n";
  for (const auto& r : rows) {
    const auto& m = r.metrics;
    os << std::left << std::setw(6) << to_string(r.axis) << std::setw(19) << r.controller << std::right
       << std::setprecision(4) << std::setw(12) << m.rms_err_fin_deg << std::setw(13) << m.peak_err_fin_deg
       << std::setw(10) << m.peak_u_c << std::setw(8) << 100.0 * m.saturation_fraction << std::setw(19)
       << to_string(r.design.certificate);
    if (m.has_certificate) {
      os << std::setw(9) << (m.entered ? "yes" : "no") << std::setw(8) << (m.stayed ? "yes" : "no") << std::setw(11)
         << m.entry_time << std::setw(13) << m.bound << std::setw(13) << m.V_final;
    } else {
      os << std::setw(9) << "-" << std::setw(8) << "-" << std::setw(11) << "-" << std::setw(13) << "-"
         << std::setw(13) << "-";
    }
    os << "\n";
  }
  return os.str();
}

}  // namespace finhil::sim
