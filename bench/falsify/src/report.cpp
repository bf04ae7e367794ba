// Output builders of `finhil bench falsify`: falsify.json, worst.yaml, the HTML page (pure string building).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "finhil/falsify/falsify.hpp"

namespace finhil::falsify {

namespace {
namespace fb = finhil::bench;
constexpr double kDeg = std::numbers::pi / 180.0;

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string g(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  return std::string(buf, r.ptr);
}
/// Degrees the loader turns back into exactly `rad` (deg × π/180), when one exists near rad / (π/180).
std::string deg(double rad) {
  double d = rad / kDeg;
  if (d * kDeg != rad) {
    double up = d, dn = d;
    for (int i = 0; i < 8; ++i) {
      up = std::nextafter(up, HUGE_VAL);
      dn = std::nextafter(dn, -HUGE_VAL);
      if (up * kDeg == rad) { d = up; break; }
      if (dn * kDeg == rad) { d = dn; break; }
    }
  }
  return g(d);
}
/// The scenario seed whose run 0 (no sweep) gets the run seed `run_seed`: the loader sets run seed =
/// splitmix64(scenario seed) (bench/src/scenario.cpp), a bijection; this is its inverse.
std::uint64_t unxorshift(std::uint64_t y, int k) {
  std::uint64_t x = y;
  for (int i = 0; i < 64 / k + 1; ++i) x = y ^ (x >> k);
  return x;
}
std::uint64_t inverse_odd(std::uint64_t a) {
  std::uint64_t x = a;  // Newton: x = x (2 - a x), doubles the correct bits each step
  for (int i = 0; i < 6; ++i) x *= 2 - a * x;
  return x;
}
std::uint64_t scenario_seed_for(std::uint64_t run_seed) {
  std::uint64_t z = unxorshift(run_seed, 31);
  z *= inverse_odd(0x94D049BB133111EBull);
  z = unxorshift(z, 27);
  z *= inverse_odd(0xBF58476D1CE4E5B9ull);
  z = unxorshift(z, 30);
  return z - 0x9E3779B97F4A7C15ull;
}
std::string esc(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}
std::string quoted(const std::string& s) {
  std::string o = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}
}  // namespace

std::string result_json(const Result& r, const std::string& suite, const std::string& scenario) {
  nlohmann::json j;
  j["schema"] = "finhil.falsify/1";
  j["suite"] = suite;
  j["scenario"] = scenario;
  j["search"] = r.search;
  j["objective"] = to_string(r.objective);
  j["seed"] = r.seed;
  j["budget"] = r.budget;
  j["jobs"] = r.jobs;
  j["falsified"] = r.falsified;
  j["evaluations"] = r.records.size();
  j["outside_assumptions"] = r.outside;
  j["outside_note"] = r.objective == Objective::kCertificate
                          ? "runs outside the certificate's assumptions are recorded but never count as a violation of the certificate (use --objective criteria)"
                          : "runs outside the certificate's assumptions count for the criteria";
  j["wall_s"] = r.wall_s;
  j["simulated_s"] = r.simulated_s;
  j["sim_s_per_wall_s"] = r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0;
  j["certified_bound_fin_deg"] = num(r.certified_bound_fin_deg);
  j["worst_peak_fin_error_deg"] = r.worst_peak_fin_error_deg;
  j["bound_over_worst_peak"] = num(r.worst_peak_fin_error_deg > 0 ? r.certified_bound_fin_deg / r.worst_peak_fin_error_deg : NAN);
  nlohmann::json dims = nlohmann::json::array();
  for (const auto& d : r.dims) dims.push_back({{"name", d.name}, {"lo", d.lo}, {"hi", d.hi}});
  j["dimensions"] = dims;
  nlohmann::json ev = nlohmann::json::array();
  for (const auto& rc : r.records) {
    nlohmann::json p;
    for (std::size_t i = 0; i < r.dims.size(); ++i) p[r.dims[i].name] = rc.x[i];
    nlohmann::json e{{"index", rc.index},
                     {"parameters", p},
                     {"robustness", num(rc.robustness)},
                     {"counted", rc.counted},
                     {"certificate_margin", num(rc.ev.cert_margin)},
                     {"criteria_margin", num(rc.ev.criteria_margin)},
                     {"worst_criterion", rc.ev.worst_criterion},
                     {"peak_fin_error_deg", rc.ev.peak_fin_error_deg},
                     {"rms_fin_error_deg", rc.ev.rms_fin_error_deg},
                     {"saturation_fraction", rc.ev.saturation_fraction},
                     {"best_so_far", num(r.best_so_far[rc.index])},
                     {"wall_s", rc.wall_s}};
    if (rc.ev.outside_assumptions) e["outside_assumptions"] = rc.ev.outside_why;
    if (!rc.ev.ok) e["error"] = rc.ev.error;
    nlohmann::json cm;
    for (const auto& [k, v] : rc.ev.criteria) cm[k] = num(v);
    e["criteria"] = cm;
    ev.push_back(std::move(e));
  }
  j["evaluations_list"] = ev;
  if (r.best >= 0) {
    const Record& b = r.records[static_cast<std::size_t>(r.best)];
    nlohmann::json p;
    for (std::size_t i = 0; i < r.dims.size(); ++i) p[r.dims[i].name] = b.x[i];
    j["worst"] = {{"index", b.index}, {"robustness", num(b.robustness)}, {"parameters", p},
                  {"not_evaluated_in_process", b.ev.not_evaluated}};
  } else {
    j["worst"] = nullptr;
  }
  return j.dump(1) + "\n";
}

std::string worst_yaml(const fb::RunSpec& r, const std::string& name, bool falsified, const std::string& note,
                       const std::string& csv_name, std::string* csv_out) {
  const fb::Plan& p = r.plan;
  std::ostringstream y;
  y << "# finhil bench falsify: the worst case found. Replay: finhil bench run THIS_FILE\n";
  if (!note.empty()) y << "# " << note << "\n";
  y << "suite: " << quoted(p.suite.empty() ? "falsify" : p.suite + "_worst") << "\n";
  y << "scenarios:\n";
  y << "  - name: " << quoted(name) << "\n";
  y << "    description: " << quoted("worst case of " + p.scenario + (r.description.empty() ? "" : ": " + r.description)) << "\n";
  y << "    plant:\n      card: " << quoted(r.plant_card_path) << "\n";
  if (!p.plant_overrides.empty()) {
    y << "      overrides:\n";
    for (const auto& kv : p.plant_overrides) y << "        " << quoted(kv.key) << ": " << kv.value << "\n";
  }
  y << "    controller:\n      name: " << p.controller.name << "\n";
  if (!p.controller.params.empty()) {
    y << "      params:\n";
    for (const auto& kv : p.controller.params) y << "        " << quoted(kv.key) << ": " << quoted(kv.value) << "\n";
  }
  const fb::Reference& f = p.reference;
  y << "    reference:\n      kind: " << fb::to_string(f.kind) << "\n      axis: " << fb::to_string(f.axis) << "\n";
  if (f.offset_rad != 0.0) y << "      offset_deg: " << deg(f.offset_rad) << "\n";
  using K = fb::RefKind;
  const bool amp = f.kind != K::kConstant && f.kind != K::kTable;
  if (amp) y << "      amplitude_deg: " << deg(f.amplitude_rad) << "\n";
  if (f.kind == K::kSine || f.kind == K::kChirp || f.kind == K::kSquare) y << "      frequency_hz: " << g(f.frequency_hz) << "\n";
  if ((f.kind == K::kSine || f.kind == K::kChirp) && f.phase_rad != 0.0) y << "      phase_deg: " << deg(f.phase_rad) << "\n";
  if (f.kind == K::kChirp) y << "      frequency_end_hz: " << g(f.frequency_end_hz) << "\n      sweep_s: " << g(f.sweep_s) << "\n";
  if ((f.kind == K::kStep || f.kind == K::kChirp || f.kind == K::kTrapezoid) && f.t_start_s != 0.0)
    y << "      t_start_s: " << g(f.t_start_s) << "\n";
  if (f.kind == K::kTrapezoid || (f.kind == K::kSquare && f.ramp_s != 0.0)) y << "      ramp_s: " << g(f.ramp_s) << "\n";
  if (f.kind == K::kTrapezoid) y << "      hold_s: " << g(f.hold_s) << "\n";
  if (f.kind == K::kTable) {
    y << "      file: " << quoted(csv_name) << "\n";
    if (csv_out) {
      std::string c = "t_s,value_rad\n";
      for (std::size_t i = 0; i < f.table_t_s.size(); ++i) c += g(f.table_t_s[i]) + "," + g(f.table_value_rad[i]) + "\n";
      *csv_out = c;
    }
  }
  y << "    disturbance:\n      load:\n";
  for (const auto& l : p.load) {
    y << "        - {t_start_s: " << g(l.t_start_s) << ", model: " << fb::to_string(l.model);
    for (int i = 0; i < (l.model == fb::LoadModelKind::kEq14 ? 2 : 5); ++i)
      y << ", d" << (i + 1) << ": " << g(l.d[static_cast<std::size_t>(i)]);
    y << ", extra_torque_nm: " << g(l.extra_torque_nm) << "}\n";
  }
  if (!p.flow.empty()) {
    y << "      flow:\n";
    for (const auto& fl : p.flow)
      y << "        - {t_start_s: " << g(fl.t_start_s) << ", u_mps: " << g(fl.u_mps) << ", ramp_s: " << g(fl.ramp_s) << "}\n";
  }
  if (!p.sensor_faults.empty()) {
    y << "    sensor_faults:\n";
    for (const auto& s : p.sensor_faults) {
      y << "      - {kind: " << fb::to_string(s.kind) << ", t_start_s: " << g(s.t_start_s);
      if (s.t_end_s >= 0) y << ", t_end_s: " << g(s.t_end_s);
      switch (s.kind) {
        case fb::SensorFaultKind::kTachStuck: y << ", value_radps: " << g(s.value); break;
        case fb::SensorFaultKind::kTachNoiseBurst: y << ", sigma_radps: " << g(s.value); break;
        case fb::SensorFaultKind::kPotStuck: y << ", value_deg: " << deg(s.value); break;
        case fb::SensorFaultKind::kPotNoiseBurst: y << ", sigma_deg: " << deg(s.value); break;
        default: break;
      }
      y << "}\n";
    }
  }
  if (!p.can_faults.empty()) {
    y << "    can_faults:\n";
    for (const auto& c : p.can_faults) {
      y << "      - {kind: " << fb::to_string(c.kind);
      if (c.can_id != fb::kAnyCanId) y << ", id: " << c.can_id;
      if (c.node_id != 0) y << ", node: " << static_cast<int>(c.node_id);
      if (c.kind == fb::CanFaultKind::kDrop || c.kind == fb::CanFaultKind::kCorrupt || c.kind == fb::CanFaultKind::kRepeat)
        y << ", probability: " << g(c.probability);
      if (c.kind == fb::CanFaultKind::kDelay) y << ", delay_s: " << g(c.delay_s) << ", jitter_s: " << g(c.jitter_s);
      if (c.t_start_s != 0.0) y << ", t_start_s: " << g(c.t_start_s);
      if (c.t_end_s >= 0) y << ", t_end_s: " << g(c.t_end_s);
      y << "}\n";
    }
  }
  y << "    duration_s: " << g(p.duration_s) << "\n    time_mode: " << fb::to_string(p.time_mode)
    << "\n    control_period_s: " << g(p.control_period_s) << "\n    settle_time_s: " << g(p.settle_time_s)
    << "\n    watchdog_s: " << g(p.watchdog_s) << "\n    seed: " << scenario_seed_for(p.seed)
    << "   # the run's seed " << p.seed << " (run seed = splitmix64(scenario seed))\n";
  const fb::Criteria& C = r.criteria;
  y << "    criteria:\n";
  auto crit = [&](const char* k, const std::optional<double>& v) {
    if (v) y << "      " << k << ": " << g(*v) << "\n";
  };
  crit("rms_fin_error_deg_max", C.rms_fin_error_deg_max);
  crit("peak_fin_error_deg_max", C.peak_fin_error_deg_max);
  if (C.margin_min) crit("margin_min", C.margin_min);
  else if (C.margin_disabled) y << "      margin_min: null\n";
  crit("saturation_fraction_max", C.saturation_fraction_max);
  if (C.deadline_misses_max) y << "      deadline_misses_max: " << *C.deadline_misses_max << "\n";
  if (C.e2e_errors_max) y << "      e2e_errors_max: " << *C.e2e_errors_max << "\n";
  if (C.entered_certificate) y << "      entered_certificate: " << (*C.entered_certificate ? "true" : "false") << "\n";
  for (const auto& [k, v] : C.more) {
    const bool integer = k == "can_errors_max" || k == "watchdog_trips_max";
    y << "      " << k << ": " << (integer ? std::to_string(static_cast<long long>(v)) : g(v)) << "\n";
  }
  y << "    expect: " << (falsified ? "fail" : "pass") << "\n";
  if (!r.requires_caps.empty()) {
    y << "    requires: [";
    for (std::size_t i = 0; i < r.requires_caps.size(); ++i) y << (i ? ", " : "") << r.requires_caps[i];
    y << "]\n";
  }
  return y.str();
}

std::string report_html(const std::vector<Result>& results, const std::string& title) {
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>" << esc(title)
    << "</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
       "padding:2px 8px}svg{background:#fafafa;border:1px solid #ddd}.fail{color:#b00}.pass{color:#070}</style></head><body>\n";
  h << "<h1>" << esc(title) << "</h1>\n<table><tr><th>search</th><th>objective</th><th>seed</th><th>evaluations</th>"
       "<th>worst robustness</th><th>verdict</th><th>outside assumptions</th><th>sim s / wall s</th></tr>\n";
  for (const auto& r : results) {
    const double b = r.best >= 0 ? r.records[static_cast<std::size_t>(r.best)].robustness : NAN;
    h << "<tr><td>" << esc(r.search) << "</td><td>" << to_string(r.objective) << "</td><td>" << r.seed << "</td><td>"
      << r.records.size() << "</td><td>" << g(b) << "</td><td class=\"" << (r.falsified ? "fail\">FALSIFIED" : "pass\">not falsified")
      << "</td><td>" << r.outside << "</td><td>" << g(r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0) << "</td></tr>\n";
  }
  h << "</table>\n";
  // Convergence plot: best robustness so far vs evaluation number, one polyline per result; 0 = the violation line.
  const double W = 720, H = 360, L = 60, Rm = 20, T = 20, B = 40;
  double lo = 0.0, hi = 0.0;
  std::size_t n = 1;
  bool any = false;
  for (const auto& r : results) {
    n = std::max(n, r.best_so_far.size());
    for (const double v : r.best_so_far)
      if (std::isfinite(v)) {
        lo = any ? std::min(lo, v) : std::min(0.0, v);
        hi = any ? std::max(hi, v) : std::max(0.0, v);
        any = true;
      }
  }
  if (hi - lo < 1e-12) hi = lo + 1.0;
  const double pad = 0.05 * (hi - lo);
  lo -= pad;
  hi += pad;
  auto X = [&](double i) { return L + (W - L - Rm) * (n > 1 ? i / static_cast<double>(n - 1) : 0.0); };
  auto Y = [&](double v) { return T + (H - T - B) * (hi - v) / (hi - lo); };
  static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"};
  h << "<h2>Convergence</h2>\n<p>Best (smallest) robustness found so far against the number of evaluations. Below the "
       "dashed line at 0 the scenario is falsified; a curve that drops early and stays flat has found its worst case.</p>\n";
  h << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" role=\"img\">\n";
  h << "<line x1=\"" << L << "\" y1=\"" << Y(0) << "\" x2=\"" << W - Rm << "\" y2=\"" << Y(0)
    << "\" stroke=\"#888\" stroke-dasharray=\"4 3\"/>\n";
  h << "<line x1=\"" << L << "\" y1=\"" << T << "\" x2=\"" << L << "\" y2=\"" << H - B << "\" stroke=\"#000\"/>\n";
  h << "<line x1=\"" << L << "\" y1=\"" << H - B << "\" x2=\"" << W - Rm << "\" y2=\"" << H - B << "\" stroke=\"#000\"/>\n";
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4.0;
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", v);
    h << "<text x=\"" << L - 5 << "\" y=\"" << Y(v) + 4 << "\" font-size=\"11\" text-anchor=\"end\">" << b << "</text>\n";
  }
  h << "<text x=\"" << (L + W - Rm) / 2 << "\" y=\"" << H - 8 << "\" font-size=\"12\" text-anchor=\"middle\">evaluations (1.."
    << n << ")</text>\n";
  for (std::size_t ri = 0; ri < results.size(); ++ri) {
    const auto& r = results[ri];
    std::string pts;
    for (std::size_t i = 0; i < r.best_so_far.size(); ++i)
      if (std::isfinite(r.best_so_far[i])) {
        char b[64];
        std::snprintf(b, sizeof b, "%.1f,%.1f ", X(static_cast<double>(i)), Y(r.best_so_far[i]));
        pts += b;
      }
    const char* col = colors[ri % 6];
    h << "<polyline fill=\"none\" stroke=\"" << col << "\" stroke-width=\"2\" points=\"" << pts << "\"><title>"
      << esc(r.search) << " seed " << r.seed << "</title></polyline>\n";
    h << "<text x=\"" << W - Rm - 5 << "\" y=\"" << T + 14 * (static_cast<double>(ri) + 1) << "\" font-size=\"12\" text-anchor=\"end\" fill=\""
      << col << "\">" << esc(r.search) << " (seed " << r.seed << ")</text>\n";
  }
  h << "</svg>\n";
  for (const auto& r : results)
    if (r.outside > 0 && r.objective == Objective::kCertificate)
      h << "<p>" << esc(r.search) << ": " << r.outside
        << " evaluation(s) ran outside the certificate's assumptions; they are recorded in falsify.json but count only for "
           "<code>--objective criteria</code>.</p>\n";
  h << "</body></html>\n";
  return h.str();
}

}  // namespace finhil::falsify
