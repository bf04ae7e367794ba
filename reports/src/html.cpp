// Self-contained HTML report: inline CSS/JS (reports/assets, embedded at build time) and inline SVG plots.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "finhil/reports/diff.hpp"
#include "finhil/reports/report.hpp"
#include "finhil_report_assets.hpp"  // generated: kReportCss, kReportJs
#include "html_plot.hpp"

namespace finhil::reports {

namespace {

std::string esc(std::string_view s) {
  std::string o;
  for (char ch : s) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += ch;
    }
  }
  return o;
}

std::string f4(double v, int prec = 4) {
  if (!std::isfinite(v)) return std::isnan(v) ? "n/a" : (v > 0 ? "inf" : "-inf");
  std::ostringstream o;
  o << std::setprecision(prec) << v;
  return o.str();
}

constexpr double kBandZoom = 4.0;  // a band wider than this × the error's extent does not set the scale

using detail::HLine;
using detail::PlotSpec;
using detail::Trace;

double nice_step(double range, int target) {
  if (!(range > 0)) return 1.0;
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double n = f < 1.5 ? 1 : (f < 3 ? 2 : (f < 7 ? 5 : 10));
  return n * mag;
}

std::string num1(double v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << v;
  return o.str();
}

std::string tick_label(double v, double step) {
  if (std::fabs(v) < step * 1e-9) v = 0.0;
  std::ostringstream o;
  o << std::setprecision(std::max(1, static_cast<int>(std::ceil(-std::log10(step))) + 1) > 6 ? 3 : 4) << v;
  return o.str();
}

double log_or_linear(const PlotSpec& p, double v) { return p.logy ? (v > 0 ? std::log10(v) : std::nan("")) : v; }

struct Range {
  double x0, x1, y0, y1;
};

// Axis ranges: the traces and horizontal lines; the band when it sets the scale (band_extends_range, or within
// kBandZoom × the traces' extent); 5 % padding; whole decades on a log axis.
Range plot_range(const PlotSpec& p) {
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  auto ty = [&](double v) { return log_or_linear(p, v); };
  for (const auto& tr : p.traces)
    for (std::size_t i = 0; i < tr.x->size() && i < tr.y->size(); ++i) {
      const double xv = (*tr.x)[i], yv = ty((*tr.y)[i]);
      if (!std::isfinite(xv) || !std::isfinite(yv)) continue;
      x0 = std::min(x0, xv);
      x1 = std::max(x1, xv);
      y0 = std::min(y0, yv);
      y1 = std::max(y1, yv);
    }
  for (const auto& h : p.hlines) {
    const double yv = ty(h.y);
    if (std::isfinite(yv)) {
      y0 = std::min(y0, yv);
      y1 = std::max(y1, yv);
    }
  }
  if (p.band && std::isfinite(p.band_lo) && std::isfinite(p.band_hi)) {
    const double extent = std::max(std::fabs(y0), std::fabs(y1));
    const bool near = std::isfinite(extent) && std::max(std::fabs(p.band_lo), std::fabs(p.band_hi)) <= kBandZoom * extent;
    if (p.band_extends_range || near || !std::isfinite(extent)) {
      y0 = std::min(y0, p.band_lo * 1.15);
      y1 = std::max(y1, p.band_hi * 1.15);
    }
  }
  if (!std::isfinite(x0)) {
    x0 = 0;
    x1 = 1;
  }
  if (!std::isfinite(y0)) {
    y0 = 0;
    y1 = 1;
  }
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) {
    y0 -= 0.5 * (std::fabs(y0) + 1e-12);
    y1 += 0.5 * (std::fabs(y1) + 1e-12);
  }
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad;
  y1 += pad;
  if (p.logy) {
    y0 = std::floor(y0);
    y1 = std::ceil(y1);
    if (y1 <= y0) y1 = y0 + 1;
  }
  return {x0, x1, y0, y1};
}

// Plot ids (SVG clip paths) count from 1 in every report, so rendering the same report twice gives the same bytes.
int& plot_counter() {
  static thread_local int n = 0;
  return n;
}

// Whether this report carries interactive plots (dygraphs found at render time): each plot then also gets its
// JSON data block.
bool& interactive() {
  static thread_local bool on = false;
  return on;
}

// One legend entry: a line sample and its label, or (no colour) a note such as an off-scale bound.
struct LegendItem {
  std::string label, color;
  bool dashed = false;
  double x = 0, y = 0;  // placed by layout_legend
};

// The legend sits in its own rows between the title and the plot area (it never covers a trace): entries left
// to right, wrapped at the plot's width. Returns the number of rows.
int layout_legend(std::vector<LegendItem>& items, double left, double width, double first_y) {
  double lx = left, ly = first_y;
  int rows = items.empty() ? 0 : 1;
  for (auto& it : items) {
    const double w = (it.color.empty() ? 8 : 30) + 6.2 * static_cast<double>(it.label.size());
    if (lx + w > left + width && lx > left) {
      lx = left;
      ly += 14;
      ++rows;
    }
    it.x = lx;
    it.y = ly;
    lx += w;
  }
  return rows;
}

std::string svg_plot(const PlotSpec& p) {
  const double W = 720, L = 72, R = 16, B = 44, ph = 196;
  const double pw = W - L - R;
  const Range rg = plot_range(p);
  const double x0 = rg.x0, x1 = rg.x1, y0 = rg.y0, y1 = rg.y1;
  auto ty = [&](double v) { return log_or_linear(p, v); };
  const bool band_ok = p.band && std::isfinite(p.band_lo) && std::isfinite(p.band_hi);
  std::vector<LegendItem> legend;
  for (const auto& tr : p.traces) legend.push_back({tr.label, tr.color, tr.dashed});
  for (const auto& h : p.hlines) legend.push_back({h.label, h.color, true});
  if (p.band) legend.push_back({p.band_label, "#2da44e", true});
  if (std::isfinite(p.vline) && !p.vline_label.empty()) legend.push_back({p.vline_label, "#8250df", true});
  if (band_ok) {  // off-scale edges of the band: say where they are
    const double extent = std::max(std::fabs(y0), std::fabs(y1));
    auto note = [&](double yb, const char* arrow) {
      legend.push_back({std::string(arrow) + " bound " + f4(yb) + " off scale (" + f4(std::fabs(yb) / extent, 3) +
                        "x the plotted range)", "", false});
    };
    if (p.band_hi > y1) note(p.band_hi, "\u2191");
    if (p.band_lo < y0) note(p.band_lo, "\u2193");
  }
  const int legend_rows = layout_legend(legend, L, pw, 36);
  const double T = 30 + 14.0 * legend_rows + (legend_rows ? 4 : 0), H = T + ph + B;
  auto X = [&](double v) { return L + (v - x0) / (x1 - x0) * pw; };
  auto Y = [&](double v) { return T + (y1 - v) / (y1 - y0) * ph; };
  std::ostringstream o;
  const int id = ++plot_counter();
  o << "<figure class=\"plot\" data-title=\"" << esc(p.title) << "\">";
  if (interactive()) o << "<script type=\"application/json\" class=\"plot-data\">" << detail::plot_data_json(p) << "</script>";
  o << "<svg class=\"static\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 "
    << W << " " << H << "\" role=\"img\"><title>" << esc(p.title) << "</title>\n";
  o << "<defs><clipPath id=\"clip" << id << "\"><rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph
    << "\"/></clipPath></defs>\n";
  o << "<text class=\"ptitle\" x=\"" << L << "\" y=\"18\"" << (p.title.size() > 72 ? " style=\"font-size:11px\"" : "") << ">"
    << esc(p.title) << "</text>\n";
  // Grid and ticks.
  const double xs = nice_step(x1 - x0, 8);
  for (double v = std::ceil(x0 / xs) * xs; v <= x1 + 1e-9 * xs; v += xs) {
    o << "<line class=\"grid\" x1=\"" << num1(X(v)) << "\" y1=\"" << T << "\" x2=\"" << num1(X(v)) << "\" y2=\"" << T + ph << "\"/>";
    o << "<text class=\"tick\" text-anchor=\"middle\" x=\"" << num1(X(v)) << "\" y=\"" << T + ph + 14 << "\">" << tick_label(v, xs) << "</text>\n";
  }
  if (p.logy) {
    for (double v = y0; v <= y1 + 1e-9; v += 1.0) {
      o << "<line class=\"grid\" x1=\"" << L << "\" y1=\"" << num1(Y(v)) << "\" x2=\"" << L + pw << "\" y2=\"" << num1(Y(v)) << "\"/>";
      o << "<text class=\"tick\" text-anchor=\"end\" x=\"" << L - 4 << "\" y=\"" << num1(Y(v) + 4) << "\">1e" << static_cast<int>(v) << "</text>\n";
    }
  } else {
    const double ys = nice_step(y1 - y0, 6);
    for (double v = std::ceil(y0 / ys) * ys; v <= y1 + 1e-9 * ys; v += ys) {
      o << "<line class=\"grid\" x1=\"" << L << "\" y1=\"" << num1(Y(v)) << "\" x2=\"" << L + pw << "\" y2=\"" << num1(Y(v)) << "\"/>";
      o << "<text class=\"tick\" text-anchor=\"end\" x=\"" << L - 4 << "\" y=\"" << num1(Y(v) + 4) << "\">" << tick_label(v, ys) << "</text>\n";
    }
  }
  o << "<rect class=\"axis\" x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph << "\"/>\n";
  o << "<text class=\"tick\" text-anchor=\"middle\" x=\"" << L + pw / 2 << "\" y=\"" << H - 6 << "\">" << esc(p.xlabel) << "</text>\n";
  o << "<text class=\"tick\" text-anchor=\"middle\" transform=\"translate(14 " << T + ph / 2 << ") rotate(-90)\">" << esc(p.ylabel)
    << "</text>\n";
  o << "<g clip-path=\"url(#clip" << id << ")\">\n";
  if (band_ok) {
    const double top = std::clamp(Y(p.band_hi), T - 2.0, T + ph + 2.0), bot = std::clamp(Y(p.band_lo), T - 2.0, T + ph + 2.0);
    o << "<rect class=\"band\" x=\"" << L << "\" y=\"" << num1(top) << "\" width=\"" << pw << "\" height=\"" << num1(bot - top)
      << "\" fill=\"#2da44e\" fill-opacity=\"0.12\" stroke=\"none\"/>\n";
    for (double yb : {p.band_lo, p.band_hi})  // the bound itself, as lines (when on the scale)
      if (yb >= y0 && yb <= y1)
        o << "<line x1=\"" << L << "\" x2=\"" << L + pw << "\" y1=\"" << num1(Y(yb)) << "\" y2=\"" << num1(Y(yb))
          << "\" stroke=\"#2da44e\" stroke-width=\"1.5\" stroke-dasharray=\"4 3\"/>\n";
  }
  for (const auto& h : p.hlines) {
    const double yv = ty(h.y);
    if (!std::isfinite(yv)) continue;
    o << "<line x1=\"" << L << "\" x2=\"" << L + pw << "\" y1=\"" << num1(Y(yv)) << "\" y2=\"" << num1(Y(yv)) << "\" stroke=\""
      << h.color << "\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n";
  }
  if (std::isfinite(p.vline) && p.vline >= x0 && p.vline <= x1) {
    o << "<line x1=\"" << num1(X(p.vline)) << "\" x2=\"" << num1(X(p.vline)) << "\" y1=\"" << T << "\" y2=\"" << T + ph
      << "\" stroke=\"#8250df\" stroke-width=\"1\" stroke-dasharray=\"3 3\"/>\n";
  }
  for (const auto& tr : p.traces) {
    std::string d;
    d.reserve(tr.x->size() * 14);
    bool pen = false;
    for (std::size_t i = 0; i < tr.x->size() && i < tr.y->size(); ++i) {
      const double xv = (*tr.x)[i], yv = ty((*tr.y)[i]);
      if (!std::isfinite(xv) || !std::isfinite(yv)) {
        pen = false;
        continue;
      }
      d += pen ? "L" : "M";
      d += num1(X(xv));
      d += ' ';
      d += num1(std::clamp(Y(yv), T - 1000.0, T + ph + 1000.0));
      pen = true;
    }
    if (d.empty()) continue;
    o << "<path class=\"trace\" stroke=\"" << tr.color << "\"" << (tr.dashed ? " stroke-dasharray=\"5 3\"" : "") << " d=\"" << d
      << "\"><title>" << esc(tr.label) << "</title></path>\n";
  }
  o << "</g>\n";
  for (const auto& it : legend) {
    if (!it.color.empty())
      o << "<line x1=\"" << it.x << "\" x2=\"" << it.x + 18 << "\" y1=\"" << it.y << "\" y2=\"" << it.y << "\" stroke=\""
        << it.color << "\" stroke-width=\"2\"" << (it.dashed ? " stroke-dasharray=\"5 3\"" : "") << "/>";
    o << "<text class=\"legend" << (it.color.empty() ? " offscale" : "") << "\" x=\"" << it.x + (it.color.empty() ? 0 : 22)
      << "\" y=\"" << it.y + 4 << "\">" << esc(it.label) << "</text>\n";
  }
  o << "</svg></figure>\n";
  return o.str();
}

const char* kPalette[] = {"#0969da", "#cf222e", "#1a7f37", "#8250df", "#bf8700", "#1b7c83", "#953800", "#57606a"};

// A summary-table cell's text: as is up to kFoldChars, else its start in a <details> fold with the whole text
// inside (the table fits 1400 px without rows hundreds of pixels tall).
constexpr std::size_t kFoldChars = 80;
std::string fold(const std::string& text) {
  if (text.size() <= kFoldChars) return esc(text);
  std::size_t cut = text.rfind(' ', kFoldChars - 8);
  if (cut == std::string::npos || cut < kFoldChars / 2) cut = kFoldChars - 8;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 character
  return "<details><summary>" + esc(text.substr(0, cut)) + " …</summary>" + esc(text) + "</details>";
}

std::string badge(Verdict v) { return std::string("<span class=\"badge v-") + to_string(v) + "\">" + to_string(v) + "</span>"; }

std::string run_anchor(std::size_t i) { return "run-" + std::to_string(i); }

bool uses_log(const std::vector<double>& v, double bound) {
  double mn = INFINITY, mx = 0;
  for (double x : v)
    if (std::isfinite(x) && x > 0) {
      mn = std::min(mn, x);
      mx = std::max(mx, x);
    }
  if (std::isfinite(bound) && bound > 0) {
    mn = std::min(mn, bound);
    mx = std::max(mx, bound);
  }
  return std::isfinite(mn) && mx / mn > 1e3;
}

bool any_finite(const std::vector<double>& v) {
  return std::any_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

double abs_extent(const std::vector<double>& t, const std::vector<double>& y, double t_from) {
  double m = 0;
  for (std::size_t i = 0; i < t.size() && i < y.size(); ++i)
    if (t[i] >= t_from && std::isfinite(y[i])) m = std::max(m, std::fabs(y[i]));
  return m;
}

// The tracking-error plots: the whole run, and (when the transient dominates the scale) a zoom on t ≥ T_settle.
// The certified ±bound is drawn on the error's own scale (annotated when off it); no band without a certificate.
void error_plots(std::ostringstream& o, const ScoredRun& r, const std::string& ang, const std::string& src) {
  const PlotData& d = r.plot;
  const bool fin = std::isfinite(r.gear_ratio);
  const bool cert = r.certificate.kind == CertificateKind::kSampledEllipsoid;
  const double b = fin ? r.certificate.bound_fin_deg : r.certificate.bound_motor_deg;
  const std::string declared = r.certificate.declared() ? " (declared, not derived)" : "";
  auto spec = [&](const std::string& title) {
    PlotSpec p;
    p.title = title;
    p.xlabel = "t [s]";
    p.ylabel = ang + " error [deg]";
    p.traces = {{"error", "#cf222e", &d.t_s, &d.err_fin_deg, false}};
    if (cert && std::isfinite(b) && b > 0) {
      p.band = true;
      p.band_lo = -b;
      p.band_hi = b;
      p.band_label = "certified bound ±" + f4(b) + " deg" + declared;
      p.band_extends_range = false;
    }
    p.vline = r.settle_time_s;
    p.vline_label = "T_settle";
    return p;
  };
  const std::string base = cert ? "Tracking error with certified band ±" + f4(b) + " deg" + declared : "Tracking error (no certificate)";
  o << svg_plot(spec(base + src));
  const double whole = abs_extent(d.t_s, d.err_fin_deg, -INFINITY), after = abs_extent(d.t_s, d.err_fin_deg, r.settle_time_s);
  if (after > 0 && after < 0.25 * whole) {
    std::vector<double> tz, ez;
    for (std::size_t i = 0; i < d.t_s.size() && i < d.err_fin_deg.size(); ++i)
      if (d.t_s[i] >= r.settle_time_s) {
        tz.push_back(d.t_s[i]);
        ez.push_back(d.err_fin_deg[i]);
      }
    PlotSpec z = spec("Tracking error, zoom after T_settle" + (cert ? ", certified band ±" + f4(b) + " deg" : std::string()) + src);
    z.traces = {{"error", "#cf222e", &tz, &ez, false}};
    z.vline = std::nan("");
    o << svg_plot(z);
  }
}

void run_plots(std::ostringstream& o, const ScoredRun& r) {
  const PlotData& d = r.plot;
  if (d.t_s.empty()) {
    o << "<p class=\"small\">No time series to plot.</p>\n";
    return;
  }
  const bool fin = std::isfinite(r.gear_ratio);
  const std::string ang = fin ? "fin angle" : "motor angle";
  const std::string src = r.state_source == StateSource::measured ? " (measured, not true state)" : "";
  o << "<div class=\"plots\">\n";
  {
    PlotSpec p;
    p.title = "Fin angle: reference vs actual" + src;
    p.xlabel = "t [s]";
    p.ylabel = ang + " [deg]";
    p.traces = {{"reference", "#57606a", &d.t_s, &d.ref_fin_deg, true}, {"actual", "#0969da", &d.t_s, &d.fin_deg, false}};
    o << svg_plot(p);
  }
  error_plots(o, r, ang, src);
  {
    PlotSpec p;
    p.title = "Control input u_c";
    p.xlabel = "t [s]";
    p.ylabel = "u_c [V]";
    p.traces = {{"u_c", "#1a7f37", &d.t_s, &d.u_c_V, false}};
    o << svg_plot(p);
  }
  if (any_finite(d.V_over_c)) {
    PlotSpec p;
    p.title = "Lyapunov function V(t) vs bound: V/c, limit 1" + src;
    p.xlabel = "t [s]";
    p.ylabel = "V/c = x~' M x~ / c";
    p.traces = {{"V/c", "#8250df", &d.t_s, &d.V_over_c, false}};
    p.hlines.push_back({1.0, "V/c = 1 (boundary of E)", "#bf8700"});
    p.logy = uses_log(d.V_over_c, 1.0);
    p.vline = r.settle_time_s;
    p.vline_label = "T_settle";
    o << svg_plot(p);
  }
  if (any_finite(d.e_over_rho) || any_finite(d.e_over_rho_tel)) {
    PlotSpec p;
    p.title = "Uncertainty |e|/rho, limit 1";
    p.xlabel = "t [s]";
    p.ylabel = "|e| / rho";
    if (any_finite(d.e_over_rho)) p.traces.push_back({"|e|/rho(true state)", "#953800", &d.t_s, &d.e_over_rho, false});
    if (any_finite(d.e_over_rho_tel)) p.traces.push_back({"|e|/(rho + delta_rho) telemetry", "#1b7c83", &d.t_s, &d.e_over_rho_tel, true});
    p.hlines.push_back({1.0, "limit 1", "#bf8700"});
    o << svg_plot(p);
  }
  o << "</div>\n";
}

void kv(std::ostringstream& o, const std::string& k, const std::string& v) {
  o << "<tr><th>" << esc(k) << "</th><td>" << esc(v) << "</td></tr>\n";
}

std::string yes_no(const std::optional<bool>& b) { return b ? (*b ? "yes" : "no") : "n/a"; }

std::string mat_text(const double M[2][2]) {
  return "[[" + f4(M[0][0], 6) + ", " + f4(M[0][1], 6) + "], [" + f4(M[1][0], 6) + ", " + f4(M[1][1], 6) + "]]";
}

// "held", "violated: a, b", "unavailable: c" — the summary of a run's certificate assumptions.
std::string assumptions_summary(const ScoredRun& r) {
  std::string bad, na;
  for (const auto& a : r.assumptions) {
    if (a.held == false) bad += (bad.empty() ? "" : ", ") + a.name;
    if (!a.held) na += (na.empty() ? "" : ", ") + a.name;
  }
  std::string s = to_string(r.assumptions_status);
  if (!bad.empty()) s += ": " + bad;
  else if (!na.empty()) s += " (" + na + ")";
  return s;
}

void certificate_rows(std::ostringstream& o, const ScoredRun& r) {
  const Certificate& c = r.certificate;
  if (c.kind == CertificateKind::kNone) {
    kv(o, "certificate", "none — no certified set (margin and entry time not applicable)" + (c.note.empty() ? "" : ": " + c.note));
    return;
  }
  kv(o, "certificate", std::string(to_string(c.kind)) + (c.method.empty() ? "" : " (" + c.method + ")") + ", origin " +
                           (c.origin.empty() ? "not stated" : c.origin) + (c.declared() ? " — declared, not derived" : ""));
  kv(o, "certified set E", "x~' M x~ <= c, M = " + mat_text(c.M) + ", c = " + f4(c.c, 6) + " (x~ = [theta_m err rad, omega_m err rad/s])");
  kv(o, "certified bound", "fin ±" + f4(c.bound_fin_deg) + " deg, motor ±" + f4(c.bound_motor_deg) + " deg (" + c.bound_source +
                               "); intersample peak fin " + f4(c.intersample_peak_fin_deg) + " deg" +
                               (c.declared() ? " — declared, not derived" : ""));
  if (std::isfinite(c.entry_time_s))
    kv(o, "certificate entry time", f4(c.entry_time_s) + " s (inside E after it: " + yes_no(r.stability.entry_claim_held) + ")");
  if (c.inductance.given)
    kv(o, "with armature inductance (informative)", "exists " + yes_no(c.inductance.exists) + ", fin ±" + f4(c.inductance.bound_fin_deg) +
                                                        " deg, motor ±" + f4(c.inductance.bound_motor_deg) + " deg" +
                                                        (c.inductance.note.empty() ? "" : " — " + c.inductance.note));
  if (c.full.is_object())
    kv(o, "augmented certificate (informative)", "state " + c.full.value("state", nlohmann::json::array()).dump() +
                                                     ", c = " + (c.full.contains("c") ? c.full["c"].dump() : std::string("n/a")));
  if (!c.note.empty()) kv(o, "certificate note", c.note);
  const Stability& st = r.stability;
  kv(o, "certificate result", r.certificate_result + " (max V/c after settle " + f4(st.V_over_c_max) + " at t = " +
                                  f4(st.t_V_over_c_max) + " s" +
                                  (std::isfinite(st.first_exit_t_s) ? "; first outside E at t = " + f4(st.first_exit_t_s) +
                                                                          " s with V/c = " + f4(st.first_exit_V_over_c) : "") + ")");
  kv(o, "margin 1 − sup √(V/c), t ≥ " + f4(r.settle_time_s) + " s", f4(st.margin, 6));
  kv(o, "entry time (stays in for good)", f4(st.entry_time_s) + " s; first entry " + f4(st.first_entry_time_s) +
                                              " s; stays after settle: " + (st.stays_after_settle ? "yes" : "no"));
}

void assumption_table(std::ostringstream& o, const ScoredRun& r) {
  if (r.assumptions.empty()) {
    o << "<p class=\"small\">Certificate assumptions: not applicable (no certificate).</p>\n";
    return;
  }
  o << "<table class=\"assumptions\"><tr><th>certificate assumption</th><th>held</th><th>value</th><th>limit</th><th>detail</th></tr>\n";
  for (const auto& a : r.assumptions)
    o << "<tr><td>" << esc(a.name) << "</td><td>" << (a.held ? (*a.held ? "yes" : "<b>NO</b>") : "n/a") << "</td><td class=\"num\">"
      << f4(a.value) << "</td><td class=\"num\">" << f4(a.limit) << "</td><td class=\"small\">" << esc(a.detail) << "</td></tr>\n";
  o << "</table>\n";
}

void metric_rows(std::ostringstream& o, const ScoredRun& r) {
  const Metrics& m = r.metrics;
  kv(o, "tracking error after settle", "fin rms " + f4(m.rms_fin_error_deg) + " / peak " + f4(m.peak_fin_error_deg) +
                                           " deg; motor rms " + f4(m.rms_motor_error_deg) + " / peak " + f4(m.peak_motor_error_deg) + " deg");
  kv(o, "control effort", "u_rms " + f4(m.u_rms_V) + " V, peak " + f4(m.u_peak_V) + " V, saturation fraction " +
                              f4(m.saturation_fraction) + (m.saturation_source.empty() ? "" : " (" + m.saturation_source + ")"));
  kv(o, "timing", "deadline misses " + f4(m.deadline_misses) + ", lateness p99 " + f4(m.lateness_p99_us) + " µs, max " +
                      f4(m.lateness_max_us) + " µs, compute max " + f4(m.compute_ns_max) + " ns");
  kv(o, "CAN", "bus load " + f4(m.bus_load_percent) + " % (max " + f4(m.bus_load_percent_max) + " %), CAN errors " +
                   f4(m.can_errors) + ", E2E errors " + f4(m.e2e_errors) + ", watchdog trips " + f4(m.watchdog_trips));
  if (std::isfinite(m.observer_rms_error_deg))
    kv(o, "observer estimation error", "rms " + f4(m.observer_rms_error_deg) + " / peak " + f4(m.observer_peak_error_deg) +
                                           " deg (motor), speed rms " + f4(m.observer_rms_speed_error_radps) + " rad/s");
  if (const std::string l = loop_latency_text(r); !l.empty()) kv(o, "loop latency", l);
  for (const auto& t : fault_reset_texts(r)) kv(o, "fault reset", t);
  if (!r.stop_reasons.empty()) kv(o, "stop reasons", r.stop_reasons.dump());
}

void criteria_table(std::ostringstream& o, const ScoredRun& r) {
  if (r.criteria.empty()) return;
  o << "<table><tr><th>criterion</th><th>limit</th><th>value</th><th>margin</th><th>normalized</th><th>result</th><th>detail</th></tr>\n";
  for (const auto& c : r.criteria)
    o << "<tr><td>" << esc(c.name) << (c.implicit ? " (implicit)" : "") << "</td><td class=\"num\">" << f4(c.limit)
      << "</td><td class=\"num\">" << f4(c.value) << "</td><td class=\"num\">" << f4(c.margin) << "</td><td class=\"num\">"
      << f4(c.margin_normalized) << "</td><td>" << (!c.applicable ? "n/a" : (c.passed ? "pass" : "<b>FAIL</b>"))
      << "</td><td class=\"small\">" << esc(c.detail) << "</td></tr>\n";
  o << "</table>\n";
}

void run_section(std::ostringstream& o, const ScoredRun& r, std::size_t i) {
  o << "<section class=\"run\" id=\"" << run_anchor(i) << "\"><h3>" << esc(r.suite + "/" + r.scenario + "/" + r.run_id) << " — "
    << esc(r.controller) << " " << badge(r.verdict) << " <span class=\"" << (r.met_expect ? "met-yes\">met expect " : "met-no\">did NOT meet expect ")
    << to_string(r.expect) << "</span></h3>\n";
  if (r.state_source == StateSource::measured && r.rows > 0)
    o << "<div class=\"banner measured\"><b>measured, not true state</b>: no ground truth (actuator " << esc(r.actuator)
      << "); velocity: " << esc(r.velocity_source) << ". The checks that need the true state are unavailable.</div>\n";
  if (r.certificate.declared())
    o << "<div class=\"banner declared\"><b>certificate declared, not derived</b>: the set E and its bound are stated by the "
         "controller's owner, not proved by the design code.</div>\n";
  for (const auto& x : r.reasons) o << "<div class=\"banner reason\">" << esc(x) << "</div>\n";
  for (const auto& x : r.notes) o << "<div class=\"banner note\">" << esc(x) << "</div>\n";
  o << "<table>\n";
  kv(o, "state", r.state_note + (r.velocity_source.empty() ? "" : " — velocity: " + r.velocity_source));
  kv(o, "outcome", r.outcome + (r.outcome_reason.empty() ? "" : ": " + r.outcome_reason));
  if (!r.content_id.empty()) kv(o, "content ID (plan + build)", r.content_id);
  certificate_rows(o, r);
  if (r.certificate.kind != CertificateKind::kNone) kv(o, "certificate assumptions", assumptions_summary(r));
  metric_rows(o, r);
  o << "</table>\n";
  assumption_table(o, r);
  criteria_table(o, r);
  run_plots(o, r);
  o << "</section>\n";
}

}  // namespace

std::string render_html(const SuiteReport& rep) {
  plot_counter() = 0;
  const detail::DygraphsAssets dyg = detail::load_dygraphs();
  interactive() = !dyg.js.empty();
  std::ostringstream o;
  const Summary& s = rep.summary;
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>finhil report</title>\n<style>\n"
    << kReportCss << "\n" << dyg.css << "\n</style></head>\n<body>\n";
  o << "<h1>finhil report</h1>\n<p>" << (rep.all_met_expect() ? "<span class=\"met-yes\">All runs met their expect.</span>"
                                                            : "<span class=\"met-no\">Some runs did not meet their expect.</span>")
    << " " << s.runs << " runs: " << s.pass << " PASS, " << s.fail << " FAIL, " << s.outside_certificate
    << " OUTSIDE_CERTIFICATE, " << s.error << " ERROR; " << s.met_expect << " met expect, " << s.not_met_expect << " not.</p>\n";
  {
    const Metadata& m = rep.meta;
    std::string can;
    for (const auto& u : m.can) can += (can.empty() ? "" : ", ") + u;
    o << "<p class=\"meta\">finhil " << esc(m.finhil_version) << " (" << esc(m.git_revision) << ") on " << esc(m.host)
      << ", " << esc(m.date_utc) << "<br><code>" << esc(m.command_line) << "</code>"
      << (m.dds.empty() ? std::string() : "<br>DDS " + esc(m.dds.dump())) << (can.empty() ? std::string() : "<br>CAN " + esc(can))
      << "</p>\n";
  }
  if (interactive())
    o << "<p class=\"small noprint\">Plots: drag to zoom (double-click resets), hover for values, a checkbox per "
         "series; printed, the static plots.</p>\n";
  else
    o << "<p class=\"small\">Static plots only: the interactive plots need Debian's libjs-dygraphs (" << esc(dyg.missing)
      << " not found when this report was written).</p>\n";
  o << "<h2 id=\"summary\">Suite summary</h2>\n<table class=\"summary\"><tr><th>run</th><th>controller</th><th>verdict</th><th>expect</th>"
       "<th>met</th><th>margin</th><th>entry time [s]</th><th>fin bound [deg]</th><th>rms fin err [deg]</th><th>peak fin err [deg]</th>"
       "<th>u_rms [V]</th><th>sat.</th><th>assumptions</th><th>state</th><th>reason</th></tr>\n";
  for (std::size_t i = 0; i < rep.runs.size(); ++i) {
    const auto& r = rep.runs[i];
    std::string reason;
    for (const auto& x : r.reasons) reason += (reason.empty() ? "" : "; ") + x;
    o << "<tr><td class=\"run\"><a href=\"#" << run_anchor(i) << "\" title=\"" << esc(r.suite + "/" + r.scenario + "/" + r.run_id)
      << "\">" << esc(test_name(r)) << "</a> <span class=\"small\">" << esc(r.suite) << "</span></td><td>"
      << esc(r.controller) << "</td><td>" << badge(r.verdict) << "</td><td>" << to_string(r.expect) << "</td><td class=\""
      << (r.met_expect ? "met-yes\">yes" : "met-no\">NO") << "</td><td class=\"num\">" << f4(r.stability.margin)
      << "</td><td class=\"num\">" << f4(r.stability.entry_time_s) << "</td><td class=\"num\">"
      << f4(r.certificate.bound_fin_deg) << (r.certificate.declared() ? " <span title=\"declared, not derived\">(declared)</span>" : "")
      << "</td><td class=\"num\">" << f4(r.metrics.rms_fin_error_deg)
      << "</td><td class=\"num\">" << f4(r.metrics.peak_fin_error_deg) << "</td><td class=\"num\">" << f4(r.metrics.u_rms_V)
      << "</td><td class=\"num\">" << f4(r.metrics.saturation_fraction, 3) << "</td><td>" << fold(assumptions_summary(r))
      << "</td><td>" << esc(r.state_note) << "</td><td class=\"small reason\">" << fold(reason) << "</td></tr>\n";
  }
  o << "</table>\n";

  if (!rep.comparisons.empty()) {
    o << "<h2 id=\"comparison\">Controller comparison on the same scenario</h2>\n";
    for (const auto& g : rep.comparisons) {
      o << "<h3>" << esc(g.title) << "</h3>\n<table><tr><th>controller</th><th>run</th><th>verdict</th><th>margin</th>"
           "<th>rms fin err [deg]</th><th>peak fin err [deg]</th><th>u_rms [V]</th><th>sat.</th></tr>\n";
      for (auto i : g.runs) {
        const auto& r = rep.runs[i];
        o << "<tr><td>" << esc(r.controller) << "</td><td><a href=\"#" << run_anchor(i) << "\">" << esc(r.run_id) << "</a></td><td>"
          << badge(r.verdict) << "</td><td class=\"num\">" << f4(r.stability.margin) << "</td><td class=\"num\">"
          << f4(r.metrics.rms_fin_error_deg) << "</td><td class=\"num\">" << f4(r.metrics.peak_fin_error_deg)
          << "</td><td class=\"num\">" << f4(r.metrics.u_rms_V) << "</td><td class=\"num\">" << f4(r.metrics.saturation_fraction, 3)
          << "</td></tr>\n";
      }
      o << "</table>\n<div class=\"plots\">\n";
      PlotSpec pa, pe, pu;
      pa.title = "Comparison: fin angle, reference vs controllers";
      pe.title = "Comparison: tracking error";
      pu.title = "Comparison: control input u_c";
      pa.xlabel = pe.xlabel = pu.xlabel = "t [s]";
      pa.ylabel = "fin angle [deg]";
      pe.ylabel = "fin angle error [deg]";
      pu.ylabel = "u_c [V]";
      const auto& r0 = rep.runs[g.runs.front()];
      pa.traces.push_back({"reference", "#57606a", &r0.plot.t_s, &r0.plot.ref_fin_deg, true});
      std::size_t c = 0;
      for (auto i : g.runs) {
        const auto& r = rep.runs[i];
        const std::string col = kPalette[c++ % (sizeof(kPalette) / sizeof(kPalette[0]))];
        const auto same = std::count_if(g.runs.begin(), g.runs.end(), [&](std::size_t j) { return rep.runs[j].controller == r.controller; });
        const std::string lab = r.controller + (same > 1 ? " " + r.run_id : "");
        pa.traces.push_back({lab, col, &r.plot.t_s, &r.plot.fin_deg, false});
        pe.traces.push_back({lab, col, &r.plot.t_s, &r.plot.err_fin_deg, false});
        pu.traces.push_back({lab, col, &r.plot.t_s, &r.plot.u_c_V, false});
      }
      pe.vline = r0.settle_time_s;
      pe.vline_label = "T_settle";
      o << svg_plot(pa) << svg_plot(pe) << svg_plot(pu) << "</div>\n";
    }
  }

  o << "<h2 id=\"runs\">Runs</h2>\n";
  for (std::size_t i = 0; i < rep.runs.size(); ++i) run_section(o, rep.runs[i], i);
  o << "<p class=\"small\">Generated by finhil report from run records alone (docs/reports.md).</p>\n";
  if (interactive()) o << "<script>\n" << dyg.js << "\n</script>\n";  // dygraphs (MIT), inlined: works offline
  o << "<script>\n" << kReportJs << "\n</script>\n</body></html>\n";
  interactive() = false;
  return o.str();
}

}  // namespace finhil::reports
