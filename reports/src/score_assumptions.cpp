// Scoring stage 3: the certificate's assumptions, each checked on this run's records (docs/reports.md
// §Assumption scope). A violated assumption makes the run OUTSIDE_CERTIFICATE (never a certificate PASS or FAIL).
#include <algorithm>
#include <sstream>

#include "finhil/controller/bounding.hpp"
#include "finhil/plant/plant_card.hpp"
#include "score_internal.hpp"

namespace finhil::reports::detail {

namespace {

constexpr double kRelTol = 1e-9;     // |e| > rho (1 + kRelTol) + kAbsTol counts as a violation
constexpr double kAbsTol = 1e-12;
constexpr double kNoiseTol = 1e-9;   // measurement noise: |y − x| > bound + kNoiseTol (rad or rad/s)

bool exceeds(double e, double rho) { return e > rho * (1.0 + kRelTol) + kAbsTol; }
double ratio(double e, double rho) { return rho > 0 ? e / rho : (e > 0 ? INFINITY : 0.0); }

// Sample-by-sample |e| against ρ into the Assumption-2 record.
void judge(Assumption& a, const std::vector<double>& t, const std::vector<double>& e_abs, const std::vector<double>& rho,
           const std::string& what, std::vector<double>& ratio_out) {
  std::size_t viol = 0;
  double mr = 0.0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (!finite(e_abs[k]) || !finite(rho[k])) continue;
    ++a.samples;
    ratio_out[k] = ratio(e_abs[k], rho[k]);
    mr = std::max(mr, ratio_out[k]);
    if (exceeds(e_abs[k], rho[k])) {
      if (viol == 0) a.first_violation_t_s = t[k];
      ++viol;
    }
  }
  if (a.samples == 0) {
    a.status = AssumptionStatus::unavailable;
    a.detail = "assumption check unavailable: no row with both " + what;
    return;
  }
  a.max_ratio = mr;
  a.violation_fraction = static_cast<double>(viol) / static_cast<double>(a.samples);
  a.status = viol > 0 ? AssumptionStatus::violated : AssumptionStatus::held;
  std::ostringstream o;
  if (viol > 0)
    o << what << ": |e| exceeded rho in " << viol << " of " << a.samples << " samples (first at t = "
      << fmt(a.first_violation_t_s) << " s, max |e|/rho = " << fmt(mr) << ")";
  else
    o << what << ": |e| <= rho in all " << a.samples << " samples (max |e|/rho = " << fmt(mr) << ")";
  a.detail = o.str();
}

// The design's bounding function at the TRUE state (plant card + overrides from plan.json), and the true e of
// the same lumping. Throws RecordError when the plant cannot be rebuilt (a malformed record).
void bounding_function_check(ScoredRun& r, Scoring& s, std::vector<double>& e_abs) {
  const Table& T = s.ts;
  Assumption& a = r.assumption;
  const bool has_TL = T.available("T_L_Nm");
  plant::PlantParams pp;
  try {
    pp = plant::parse_plant_card(s.card_yaml, s.f_plan + ": key 'plant_card_yaml'");
    plant::apply_overrides(pp, s.overrides, s.f_plan + ": key 'plant_overrides'");
  } catch (const std::exception& ex) {  // the bench accepted this card: a failure here is a malformed record
    a.status = AssumptionStatus::unavailable;
    a.detail = std::string("assumption check: cannot rebuild the plant from plan.json: ") + ex.what();
    throw RecordError(s.f_plan + ": " + a.detail);
  }
  const auto lump = s.rho_lumping == "paper" ? controller::Lumping::kPaper : controller::Lumping::kFeedforward;
  const controller::BoundingFunction bf(pp, lump, s.rho_margin, s.rho_extra);
  const auto& th = *T.find("theta_m_rad");
  const auto& om = *T.find("omega_m_radps");
  const auto& th_d = *T.find("theta_d_m_rad");
  const auto& om_d = *T.find("omega_d_m_radps");
  const auto al_d = T.get_or_nan("alpha_d_m_radps2");
  const auto TL = T.get_or_nan("T_L_Nm");
  const auto e_true = T.get_or_nan("e_true_V");
  const double b1 = pp.b1(), c1 = pp.c1(), gr = pp.gear();
  std::vector<double> rho_t(T.rows, kNaN);
  e_abs.assign(T.rows, kNaN);
  std::size_t no_alpha = 0;
  for (std::size_t k = 0; k < T.rows; ++k) {
    const controller::RefSample ref{th_d[k], om_d[k], finite(al_d[k]) ? al_d[k] : 0.0};
    if (!finite(al_d[k]) && lump == controller::Lumping::kPaper) ++no_alpha;
    if (has_TL) {
      e_abs[k] = std::fabs((bf.known_term(ref) + c1 * TL[k]) / b1);  // full e of the lumping: (k + c1 T_L)/b1
      rho_t[k] = bf(th[k], om[k], ref);
    } else if (lump == controller::Lumping::kFeedforward) {
      e_abs[k] = std::fabs(e_true[k]);  // = |c1 T_L / b1| = |e| for this lumping
      rho_t[k] = bf(th[k], om[k], ref);
    } else {
      // Paper lumping without T_L_Nm: e_true is the load part |c1 T_L / b1| only; compare it with the load part of
      // the bound, margin · max_box |c1 T_L| / b1 + extra.
      e_abs[k] = std::fabs(e_true[k]);
      const controller::Interval TLr = bf.load_torque_range(gr * th[k], gr * om[k]);
      rho_t[k] = s.rho_margin * std::max(std::fabs(c1 * TLr.lo), std::fabs(c1 * TLr.hi)) / b1 + s.rho_extra;
    }
  }
  if (no_alpha > 0)
    r.notes.push_back("assumption check: alpha_d_m_radps2 missing in " + std::to_string(no_alpha) +
                      " rows, taken as 0 in the paper lumping's known term");
  a.method = std::string("bounding function at the true state (") + s.rho_lumping + " lumping, " +
             (has_TL ? "e from T_L_Nm"
                     : (lump == controller::Lumping::kFeedforward ? "e = e_true" : "load part: e_true vs margin*max_box|c1 T_L|/b1 + extra")) +
             ")";
  judge(a, s.t, e_abs, rho_t, "rho(true state) vs true e", s.e_over_rho);
  if (!has_TL && lump == controller::Lumping::kPaper) e_abs.assign(T.rows, kNaN);  // load part only: not the full e
}

// Assumption 2 (the `assumption` record); e_abs receives the full true e when it could be computed.
void check_assumption2(ScoredRun& r, Scoring& s, std::vector<double>& e_abs) {
  const Table& T = s.ts;
  Assumption& a = r.assumption;
  const bool has_e = T.available("e_true_V"), has_rho_tel = T.available("rho_V"), has_TL = T.available("T_L_Nm");
  const bool have_bf = !s.card_yaml.empty() && !s.rho_lumping.empty() && finite(s.rho_margin) && finite(s.rho_extra);
  if (r.certificate.kind == CertificateKind::kNone) {
    a.status = AssumptionStatus::not_applicable;
    a.detail = "controller has no certificate (no set to leave, no assumption to check)";
  } else if (!r.truth) {
    a.status = AssumptionStatus::unavailable;
    a.detail = "assumption check unavailable: no ground truth (measured, not true state)";
  } else if (have_bf && (has_TL || has_e)) {
    try {
      bounding_function_check(r, s, e_abs);
    } catch (const RecordError& e) {
      s.bad(r, e.what());
    }
  } else if (!has_rho_tel) {
    a.status = AssumptionStatus::unavailable;
    a.detail = "assumption check unavailable: no bounding function (plan.json plant_card_yaml / design.json rho) and column rho not recorded";
  } else if (!has_e) {
    a.status = AssumptionStatus::unavailable;
    a.detail = "assumption check unavailable: column e_true_V not recorded";
  } else {
    // Records without the plant card or design rho: the telemetry column is all there is.
    a.method = "telemetry rho (records give no plant card / design rho: controller-state rho, approximate)";
    const auto& e = *T.find("e_true_V");
    std::vector<double> ea(T.rows);
    for (std::size_t k = 0; k < T.rows; ++k) ea[k] = std::fabs(e[k]);
    std::vector<double> scratch(T.rows, kNaN);
    judge(a, s.t, ea, *T.find("rho_V"), "telemetry rho vs e_true", scratch);
  }
}

// (a) the uncertainty inside the box at the true state: Assumption 2 with the bounding function.
AssumptionCheck uncertainty_in_box(const ScoredRun& r) {
  const Assumption& a = r.assumption;
  AssumptionCheck c{"uncertainty_in_box", std::nullopt, a.max_ratio, 1.0, a.detail};
  if (a.method.rfind("bounding function", 0) == 0 && a.status != AssumptionStatus::unavailable) {
    c.held = a.status == AssumptionStatus::held;
    c.detail = "max |e|/rho(true state) = " + fmt(a.max_ratio) + " (limit 1): " + a.detail;
  } else if (a.method.rfind("telemetry", 0) == 0) {
    c.value = kNaN;
    c.detail = "unavailable: no plant card / design rho to evaluate the bounding function at the true state "
               "(the telemetry comparison is e_within_rho)";
  }
  return c;
}

// (b) |e| ≤ ρ_k + δ_ρ with the controller's telemetry rho column (the ρ_k the control law used) and the
// certificate's δ_ρ (assumptions.delta_rho: its allowance for ρ changing within a step and ρ evaluated at the
// measured state; 0 when not stated). The proof covers |w| ≤ ρ_k + δ, δ = δ_ff + δ_ρ, and w = e + the
// feed-forward's change within the step (≤ δ_ff), so |e| ≤ ρ_k + δ_ρ is what it needs of e.
AssumptionCheck e_within_rho(ScoredRun& r, Scoring& s, const std::vector<double>& e_full) {
  AssumptionCheck c{"e_within_rho", std::nullopt, kNaN, 1.0, ""};
  const Table& T = s.ts;
  if (!r.truth) {
    c.detail = "unavailable: no ground truth (measured, not true state)";
    return c;
  }
  if (!T.available("rho_V") || (!T.available("e_true_V") && e_full.empty())) {
    c.detail = "unavailable: columns rho_V / e_true_V not recorded";
    return c;
  }
  const double d_rho = finite(r.certificate.assumptions.delta_rho) ? r.certificate.assumptions.delta_rho : 0.0;
  auto rho = T.get_or_nan("rho_V");
  for (double& v : rho) v += d_rho;
  const auto e_true = T.get_or_nan("e_true_V");
  const bool full = !e_full.empty();
  Assumption& a = r.assumption;
  double mr = 0.0, first = kNaN;
  for (std::size_t k = 0; k < T.rows; ++k) {
    const double e = full ? e_full[k] : std::fabs(e_true[k]);
    if (!finite(e) || !finite(rho[k])) continue;
    ++a.telemetry_samples;
    s.e_over_rho_tel[k] = ratio(e, rho[k]);
    mr = std::max(mr, s.e_over_rho_tel[k]);
    if (exceeds(e, rho[k])) {
      if (a.telemetry_exceed == 0) first = s.t[k];
      ++a.telemetry_exceed;
    }
  }
  if (a.telemetry_samples == 0) {
    c.detail = "unavailable: no row with both e and rho";
    return c;
  }
  a.telemetry_max_ratio = mr;
  c.value = mr;
  c.held = a.telemetry_exceed == 0;
  std::ostringstream o;
  o << (full ? "true e (T_L_Nm, design lumping)" : "|e_true|") << " vs telemetry rho + delta_rho ("
    << (finite(r.certificate.assumptions.delta_rho) ? fmt(d_rho) : std::string("0, not stated")) << "): max |e|/(rho + delta_rho) = " << fmt(mr);
  if (a.telemetry_exceed > 0)
    o << ", exceeded in " << a.telemetry_exceed << " of " << a.telemetry_samples << " samples (first at t = " << fmt(first) << " s)";
  else
    o << " in " << a.telemetry_samples << " samples";
  c.detail = o.str();
  return c;
}

// T_s of the proof against the plan's control period.
AssumptionCheck sample_period(const ScoredRun& r, const Scoring& s) {
  const double Ts = r.certificate.assumptions.T_s, Tp = s.control_period_s;
  AssumptionCheck c{"sample_period", std::nullopt, Tp, Ts, ""};
  if (!finite(Ts) || !finite(Tp)) {
    c.detail = !finite(Ts) ? "unavailable: the certificate states no assumptions.T_s" : "unavailable: plan.json has no control_period_s";
    return c;
  }
  c.held = std::fabs(Tp - Ts) <= kRelTol * Ts;
  c.detail = "plan control_period_s = " + fmt(Tp, 9) + " s, certificate T_s = " + fmt(Ts, 9) + " s";
  return c;
}

// (c) measurement noise within the declared bound: |y − x| ≤ quantisation + noise_bound (+ kNoiseTol).
AssumptionCheck noise(const ScoredRun& r, const Scoring& s, const char* name, const char* ycol, const char* xcol,
                      double quant, double nb, const char* unit) {
  AssumptionCheck c{name, std::nullopt, kNaN, kNaN, ""};
  if (!r.truth) {
    c.detail = "unavailable: no ground truth (measured, not true state)";
    return c;
  }
  if (!finite(quant)) {
    c.detail = std::string("unavailable: the certificate states no assumptions.quantisation.") + xcol;
    return c;
  }
  const double bound = quant + (finite(nb) ? nb : 0.0);
  c.limit = bound;
  const auto y = s.ts.get_or_nan(ycol), x = s.ts.get_or_nan(xcol);
  std::size_t n = 0, viol = 0, no_y = 0;
  double mx = 0.0, first = kNaN;
  for (std::size_t k = 0; k < s.ts.rows; ++k) {
    if (!finite(x[k])) continue;
    if (!finite(y[k])) {
      ++no_y;
      continue;
    }
    ++n;
    const double d = std::fabs(y[k] - x[k]);
    mx = std::max(mx, d);
    if (d > bound + kNoiseTol) {
      if (viol == 0) first = s.t[k];
      ++viol;
    }
  }
  if (n == 0) {
    c.detail = std::string("unavailable: no row with both ") + ycol + " and " + xcol;
    return c;
  }
  c.value = mx;
  c.held = viol == 0;
  std::ostringstream o;
  o << "max |" << ycol << " - " << xcol << "| = " << fmt(mx) << " " << unit << " over " << n << " samples, limit quantisation "
    << fmt(quant) << " + noise_bound " << (finite(nb) ? fmt(nb) : std::string("0 (not stated)")) << " = " << fmt(bound) << " " << unit;
  if (viol > 0) o << "; exceeded in " << viol << " samples (first at t = " << fmt(first) << " s)";
  if (no_y > 0) o << "; " << no_y << " rows without a measurement";
  c.detail = o.str();
  return c;
}

// Count of rows whose telemetry `flags` has the bit set; NaN when the column is absent.
double count_flag(const Table& T, unsigned bit) {
  const auto* f = T.find("flags");
  if (f == nullptr || !T.available("flags")) return kNaN;
  double n = 0;
  for (double v : *f)
    if (finite(v) && v >= 0 && ((static_cast<unsigned long long>(v) >> bit) & 1ULL) != 0) ++n;
  return n;
}

// Sum of a status.json node counter over the nodes that report it; NaN when none does.
double status_counter(const Scoring& s, const char* key) {
  if (!s.has_status || !s.status.contains("nodes")) return kNaN;
  double sum = kNaN;
  const json& nodes = s.status["nodes"];
  for (const auto& node : nodes)  // an array of nodes or an object keyed by node name: the values either way
    if (node.is_object() && node.contains(key) && node[key].is_number()) sum = (finite(sum) ? sum : 0.0) + node[key].get<double>();
  return sum;
}

// (d) no CAN loss: CAN and E2E errors (status.json, all nodes), bus error frames, telemetry E2E flags.
AssumptionCheck no_can_loss(const ScoredRun& r, const Scoring& s) {
  AssumptionCheck c{"no_can_loss", std::nullopt, kNaN, 0.0, ""};
  const double can = r.metrics.can_errors, e2e = r.metrics.e2e_errors, flag_e2e = count_flag(s.ts, 1);
  double bus_err = kNaN;
  if (s.has_status && s.status.contains("bus") && s.status["bus"].is_object() && s.status["bus"].contains("error_frames") &&
      s.status["bus"]["error_frames"].is_number())
    bus_err = s.status["bus"]["error_frames"].get<double>();
  double total = kNaN, status_sum = kNaN;
  for (double v : {can, e2e, bus_err})
    if (finite(v)) status_sum = (finite(status_sum) ? status_sum : 0.0) + v;
  // The telemetry flag and the E2E counter count the same events: the larger of the two.
  if (finite(status_sum) || finite(flag_e2e)) total = std::max(finite(status_sum) ? status_sum : 0.0, finite(flag_e2e) ? flag_e2e : 0.0);
  if (!finite(total)) {
    c.detail = "unavailable: no status.json counters and no flags column";
    return c;
  }
  c.value = total;
  c.held = total == 0.0;
  c.detail = "CAN errors " + fmt(can) + ", E2E errors " + fmt(e2e) + " (status.json, all nodes), bus error frames " +
             fmt(bus_err) + ", telemetry rows flagged E2E error " + fmt(flag_e2e);
  return c;
}

// (d) no stale samples: telemetry rows flagged stale input, ticks without a controller sample inside the run,
// controller samples without a tachometer reading when the design uses the tachometer (the law then is not the
// proof's), and any stale/missed counters the nodes report. Deadline misses are reported, not counted (late,
// not stale).
AssumptionCheck no_stale_samples(const ScoredRun& r, const Scoring& s) {
  AssumptionCheck c{"no_stale_samples", std::nullopt, kNaN, 0.0, ""};
  const Table& T = s.ts;
  const double flagged = count_flag(T, 0);
  const auto& u = *T.find("u_c_V");
  std::size_t first = T.rows, last = 0, gaps = 0;
  for (std::size_t k = 0; k < T.rows; ++k)
    if (finite(u[k])) {
      first = std::min(first, k);
      last = k;
    }
  for (std::size_t k = first; k < last; ++k)
    if (!finite(u[k])) ++gaps;
  std::size_t no_tach = 0;
  const bool tach = r.uses_tachometer.value_or(false);
  if (tach) {
    const auto w = T.get_or_nan("y_omega_m_radps");
    for (std::size_t k = 0; k < T.rows; ++k)
      if (finite(u[k]) && !finite(w[k])) ++no_tach;
  }
  double counters = kNaN;
  for (const char* key : {"stale_ticks", "stale_samples", "missed_samples"})
    if (const double v = status_counter(s, key); finite(v)) counters = (finite(counters) ? counters : 0.0) + v;
  const double total = (finite(flagged) ? flagged : 0.0) + static_cast<double>(gaps + no_tach) + (finite(counters) ? counters : 0.0);
  c.value = total;
  c.detail = "telemetry rows flagged stale input " + fmt(flagged) + ", ticks without a controller sample " +
             std::to_string(gaps) + (tach ? ", controller samples without a tachometer reading " + std::to_string(no_tach) : "") +
             ", node stale/missed counters " + fmt(counters) + "; deadline misses " +
             fmt(r.metrics.deadline_misses) + " (not counted: judged by deadline_misses_max)";
  if (!finite(flagged) && !finite(counters) && gaps == 0 && no_tach == 0) {
    c.value = kNaN;
    c.detail = "unavailable: no flags column and no stale counters (" + c.detail + ")";
    return c;
  }
  c.held = total == 0.0;
  return c;
}

// (e) no saturation: the plant's saturated column, |u_c_V| ≥ u_c_max, the controller's saturated flag.
AssumptionCheck saturation_free(const ScoredRun& r, const Scoring& s) {
  AssumptionCheck c{"saturation_free", std::nullopt, kNaN, 0.0, ""};
  const Table& T = s.ts;
  double umax = r.certificate.assumptions.u_c_max_V;
  if (!finite(umax)) umax = s.u_c_max;
  double sat_col = kNaN, at_limit = kNaN;
  if (T.available("saturated")) {
    sat_col = 0;
    for (double v : *T.find("saturated"))
      if (finite(v) && v != 0.0) ++sat_col;
  }
  if (finite(umax)) {
    at_limit = 0;
    for (double v : *T.find("u_c_V"))
      if (finite(v) && std::fabs(v) >= umax * (1.0 - kRelTol)) ++at_limit;
  }
  const double flagged = count_flag(T, 2);
  if (!finite(sat_col) && !finite(at_limit) && !finite(flagged)) {
    c.detail = "unavailable: no saturated column, no u_c_max and no flags column";
    return c;
  }
  c.value = std::max({finite(sat_col) ? sat_col : 0.0, finite(at_limit) ? at_limit : 0.0, finite(flagged) ? flagged : 0.0});
  c.held = c.value == 0.0;
  c.detail = "rows saturated (plant) " + fmt(sat_col) + ", |u_c_V| >= u_c_max " + fmt(umax) + " V: " + fmt(at_limit) +
             ", controller saturated flag " + fmt(flagged);
  return c;
}

}  // namespace

void check_assumptions(ScoredRun& r, Scoring& s) {
  s.e_over_rho.assign(s.t.size(), kNaN);
  s.e_over_rho_tel.assign(s.t.size(), kNaN);
  std::vector<double> e_full;  // full true e of the design's lumping, when it could be computed
  check_assumption2(r, s, e_full);
  const Certificate& cert = r.certificate;
  if (cert.kind == CertificateKind::kNone) {
    r.assumptions_status = AssumptionStatus::not_applicable;
    return;
  }
  const CertificateAssumptions& A = cert.assumptions;
  auto& L = r.assumptions;
  L.push_back(sample_period(r, s));
  L.push_back(uncertainty_in_box(r));
  L.push_back(e_within_rho(r, s, e_full));
  L.push_back(noise(r, s, "noise_theta_m", "y_theta_m_rad", "theta_m_rad", A.quant_theta_m_rad, A.noise_theta_m_rad, "rad"));
  if (r.uses_tachometer.value_or(false))
    L.push_back(noise(r, s, "noise_omega_m", "y_omega_m_radps", "omega_m_radps", A.quant_omega_m_radps, A.noise_omega_m_radps, "rad/s"));
  // A flag the certificate states as false is not assumed by its proof: not checked.
  if (A.no_can_loss.value_or(true)) L.push_back(no_can_loss(r, s));
  if (A.no_stale_samples.value_or(true)) L.push_back(no_stale_samples(r, s));
  if (A.saturation_free.value_or(true)) L.push_back(saturation_free(r, s));
  if (!A.given) r.notes.push_back("design.json certificate has no assumptions block: T_s, quantisation and noise checks unavailable");
  const bool any_false = std::any_of(L.begin(), L.end(), [](const AssumptionCheck& c) { return c.held == false; });
  const bool any_null = std::any_of(L.begin(), L.end(), [](const AssumptionCheck& c) { return !c.held.has_value(); });
  r.assumptions_status = any_false ? AssumptionStatus::violated : (any_null ? AssumptionStatus::unavailable : AssumptionStatus::held);
}

}  // namespace finhil::reports::detail
