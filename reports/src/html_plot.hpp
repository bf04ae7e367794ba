#pragma once
// The report's plots: one specification drawn twice — as static SVG (html.cpp, the print fallback) and as an
// interactive dygraphs chart from a JSON data block (html_interactive.cpp).
#include <cmath>
#include <string>
#include <vector>

namespace finhil::reports::detail {

struct Trace {
  std::string label, color;
  const std::vector<double>* x;
  const std::vector<double>* y;
  bool dashed = false;
};
struct HLine {
  double y;
  std::string label, color;
};
struct PlotSpec {
  std::string title, xlabel, ylabel;
  std::vector<Trace> traces;
  std::vector<HLine> hlines;
  bool band = false;
  double band_lo = 0, band_hi = 0;
  std::string band_label;
  // false: the y range follows the traces; the band is included only when it is within kBandZoom× their extent,
  // else it is clipped and its off-scale edges are annotated (so a tiny error under a wide bound stays visible).
  bool band_extends_range = true;
  double vline = std::nan("");
  std::string vline_label;
  bool logy = false;
};

/// The JSON data block of one plot (<script type="application/json" class="plot-data">): the series on one
/// x column (the union of the traces' x values, null where a trace has none), labels, colours, dash patterns,
/// the band, the horizontal and vertical lines and the axis labels. "</" is escaped for the script element.
[[nodiscard]] std::string plot_data_json(const PlotSpec& p);

/// The dygraphs library of Debian's libjs-dygraphs (dygraph.min.js / dygraph.min.css in `dir`, default
/// /usr/share/javascript/dygraphs, env FINHIL_DYGRAPHS_DIR), read at report time so that the report is
/// self-contained. Empty js with `missing` naming the file when it is not installed.
struct DygraphsAssets {
  std::string js, css, missing;
};
[[nodiscard]] DygraphsAssets load_dygraphs();

}  // namespace finhil::reports::detail
