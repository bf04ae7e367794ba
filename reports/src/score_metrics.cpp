// Scoring stage 4: the run's metrics (docs/reports.md §Other metrics) and the decimated plot series.
#include <algorithm>
#include <set>

#include "score_internal.hpp"

namespace finhil::reports::detail {

namespace {

struct RmsPeak {
  double sum2 = 0, peak = 0;
  std::size_t n = 0;
  void add(double v) {
    if (!finite(v)) return;
    sum2 += v * v;
    peak = std::max(peak, std::fabs(v));
    ++n;
  }
  double rms() const { return n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : kNaN; }
  double pk() const { return n > 0 ? peak : kNaN; }
};

void tracking_error(ScoredRun& r, const Scoring& s) {
  RmsPeak fin, mot;
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    if (s.t[k] < r.settle_time_s) continue;
    fin.add(s.err_fin[k] * kRad2Deg);
    mot.add(s.x1[k] * kRad2Deg);
  }
  r.metrics.rms_fin_error_deg = fin.rms();
  r.metrics.peak_fin_error_deg = fin.pk();
  r.metrics.rms_motor_error_deg = mot.rms();
  r.metrics.peak_motor_error_deg = mot.pk();
}

void effort_and_saturation(ScoredRun& r, const Scoring& s) {
  const Table& T = s.ts;
  Metrics& m = r.metrics;
  const auto& u = *T.find("u_c_V");
  RmsPeak ue;
  for (double v : u) ue.add(v);
  m.u_rms_V = ue.rms();
  m.u_peak_V = ue.pk();
  if (r.truth && T.available("saturated")) {
    std::size_t n = 0, ns = 0;
    for (double v : *T.find("saturated"))
      if (finite(v)) {
        ++n;
        if (v != 0.0) ++ns;
      }
    m.saturation_fraction = static_cast<double>(ns) / static_cast<double>(n);
    m.saturation_source = "saturated column (ground truth)";
  } else if (finite(s.u_c_max) && ue.n > 0) {
    std::size_t ns = 0;
    for (double v : u)
      if (finite(v) && std::fabs(v) >= s.u_c_max * (1.0 - 1e-9)) ++ns;
    m.saturation_fraction = static_cast<double>(ns) / static_cast<double>(ue.n);
    m.saturation_source = "|u_c_V| >= u_c_max_V = " + fmt(s.u_c_max);
  }
}

// Observer estimation error x̂ − x (truth only), t ≥ T_settle.
void observer_error(ScoredRun& r, const Scoring& s) {
  const Table& T = s.ts;
  if (!r.truth || !T.available("xhat1_rad")) return;
  const auto& xh1 = *T.find("xhat1_rad");
  const auto xh2 = T.get_or_nan("xhat2_radps");
  const auto& th = *T.find("theta_m_rad");
  const auto& om = *T.find("omega_m_radps");
  RmsPeak e1, e2;
  for (std::size_t k = 0; k < T.rows; ++k) {
    if (s.t[k] < r.settle_time_s) continue;
    e1.add((xh1[k] - th[k]) * kRad2Deg);
    e2.add(xh2[k] - om[k]);
  }
  r.metrics.observer_rms_error_deg = e1.rms();
  r.metrics.observer_peak_error_deg = e1.pk();
  r.metrics.observer_rms_speed_error_radps = e2.rms();
}

// Index-based min/max bucket decimation over several signals (peaks survive).
std::vector<std::size_t> decimate(std::size_t n, std::size_t buckets, const std::vector<const std::vector<double>*>& sig) {
  std::vector<std::size_t> idx;
  if (n <= 2 * buckets || buckets == 0) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t lo = b * n / buckets, hi = (b + 1) * n / buckets;
    std::set<std::size_t> pick{lo, hi - 1};
    for (const auto* sg : sig) {
      std::size_t imin = lo, imax = lo;
      bool any = false;
      for (std::size_t i = lo; i < hi; ++i) {
        const double v = (*sg)[i];
        if (!finite(v)) {
          pick.insert(i);  // keep gaps visible
          continue;
        }
        if (!any || v < (*sg)[imin]) imin = i;
        if (!any || v > (*sg)[imax]) imax = i;
        any = true;
      }
      if (any) {
        pick.insert(imin);
        pick.insert(imax);
      }
    }
    idx.insert(idx.end(), pick.begin(), pick.end());
  }
  return idx;
}

}  // namespace

void compute_metrics(ScoredRun& r, const Scoring& s) {
  tracking_error(r, s);
  effort_and_saturation(r, s);
  observer_error(r, s);
  if (const auto* c = s.ts.find("compute_ns"))
    for (double v : *c)
      if (finite(v)) r.metrics.compute_ns_max = finite(r.metrics.compute_ns_max) ? std::max(r.metrics.compute_ns_max, v) : v;
}

void compute_plot(ScoredRun& r, const Scoring& s, const ScoreOptions& opt) {
  const Table& T = s.ts;
  const double g = finite(r.gear_ratio) ? r.gear_ratio : 1.0;
  std::vector<double> ref(T.rows), act(T.rows), errd(T.rows);
  const auto& th_d = *T.find("theta_d_m_rad");
  const auto& u = *T.find("u_c_V");
  for (std::size_t k = 0; k < T.rows; ++k) {
    ref[k] = g * th_d[k] * kRad2Deg;
    errd[k] = (finite(r.gear_ratio) ? s.err_fin[k] : s.x1[k]) * kRad2Deg;
    act[k] = ref[k] + errd[k];
  }
  const auto idx = decimate(T.rows, opt.plot_buckets, {&act, &errd, &u, &s.V_over_c, &s.e_over_rho, &s.e_over_rho_tel});
  PlotData& p = r.plot;
  for (std::size_t k : idx) {
    p.t_s.push_back(s.t[k]);
    p.ref_fin_deg.push_back(ref[k]);
    p.fin_deg.push_back(act[k]);
    p.err_fin_deg.push_back(errd[k]);
    p.u_c_V.push_back(u[k]);
    p.V_over_c.push_back(s.V_over_c[k]);
    p.e_over_rho.push_back(s.e_over_rho[k]);
    p.e_over_rho_tel.push_back(s.e_over_rho_tel[k]);
  }
  for (auto* v : {&p.V_over_c, &p.e_over_rho, &p.e_over_rho_tel})  // a signal the run does not have: no series
    if (std::none_of(v->begin(), v->end(), [](double x) { return finite(x); })) v->clear();
  if (!finite(r.gear_ratio)) r.notes.push_back("plots show motor angles (no gear ratio)");
}

}  // namespace finhil::reports::detail

namespace finhil::reports {

std::string loop_latency_text(const ScoredRun& r) {
  const Metrics& m = r.metrics;
  if (!detail::finite(m.loop_latency_p99_ms)) return "";
  return "AMP_CMD → applied (ACT_APPLIED echo): p50 " + detail::fmt(m.loop_latency_p50_ms) + " ms, p99 " +
         detail::fmt(m.loop_latency_p99_ms) + " ms, max " + detail::fmt(m.loop_latency_max_ms) + " ms";
}

std::vector<std::string> fault_reset_texts(const ScoredRun& r) {
  std::vector<std::string> v;
  for (const auto& f : r.fault_resets) {
    if (!f.is_object()) continue;
    const auto n = [&](const char* k) { return f.contains(k) && f[k].is_number() ? f[k].get<double>() : kNaN; };
    const double dis = n("disabled_after_ms"), en = n("enable_after_s");
    v.push_back("pre-run at " + f.value("at", std::string("?")) + ": the actuator reported " +
                f.value("fault", std::string("Fault")) + "; " + detail::fmt(n("reset_frames")) +
                " AMP_CMD with Amp_FaultReset, " +
                (detail::finite(dis) ? "Disabled " + detail::fmt(dis) + " ms after the first" : "it never reported Disabled") +
                (detail::finite(en) ? ", enabled " + detail::fmt(en) + " s after it" : ""));
  }
  return v;
}

}  // namespace finhil::reports
