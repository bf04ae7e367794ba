// The report's interactive plots: dygraphs (Debian's libjs-dygraphs) inlined at report time, one JSON data
// block per plot; reports/assets/report.js builds the charts (zoom, hover values, a checkbox per series).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "html_plot.hpp"

namespace finhil::reports::detail {

namespace {

nlohmann::json num(double v) {
  if (!std::isfinite(v)) return nullptr;
  // 6 significant digits: the plots' resolution, a third of the bytes of the full precision
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return nlohmann::json::parse(b);
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The library's licence line names its licence by URL: kept as text without the scheme (the report references
// nothing outside itself); the source-map comment (a file next to the original) dropped; no "</script" inside
// the inlined script element.
std::string inline_ready(std::string text) {
  for (const char* lic : {"@license https://", "@license http://"})
    if (const auto p = text.find(lic); p != std::string::npos) text.replace(p, std::string(lic).size(), "@license ");
  for (const char* map : {"//# sourceMappingURL=", "/*# sourceMappingURL="})
    if (const auto p = text.find(map); p != std::string::npos) {
      const auto end = text.find('\n', p);
      text.erase(p, end == std::string::npos ? std::string::npos : end - p);
    }
  for (auto p = text.find("</script"); p != std::string::npos; p = text.find("</script", p + 2)) text.replace(p, 2, "<\\/");
  return text;
}

}  // namespace

std::string plot_data_json(const PlotSpec& p) {
  // The x column: the union of every trace's x values (the traces of one run share theirs).
  std::map<double, std::vector<double>> rows;
  const std::size_t n = p.traces.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Trace& tr = p.traces[k];
    for (std::size_t i = 0; i < tr.x->size() && i < tr.y->size(); ++i) {
      const double x = (*tr.x)[i];
      if (!std::isfinite(x)) continue;
      auto [it, fresh] = rows.try_emplace(x, std::vector<double>(n, std::nan("")));
      (void)fresh;
      const double y = (*tr.y)[i];
      it->second[k] = p.logy && !(y > 0) ? std::nan("") : y;
    }
  }
  nlohmann::json data = nlohmann::json::array();
  for (const auto& [x, ys] : rows) {
    nlohmann::json row = nlohmann::json::array({num(x)});
    for (double y : ys) row.push_back(num(y));
    data.push_back(std::move(row));
  }
  nlohmann::json labels = nlohmann::json::array({p.xlabel});
  nlohmann::json colors = nlohmann::json::array(), dashed = nlohmann::json::array();
  for (const auto& tr : p.traces) {
    labels.push_back(tr.label);
    colors.push_back(tr.color);
    dashed.push_back(tr.dashed);
  }
  nlohmann::json hlines = nlohmann::json::array();
  for (const auto& h : p.hlines) hlines.push_back({{"y", num(h.y)}, {"label", h.label}, {"color", h.color}});
  nlohmann::json j{{"title", p.title}, {"xlabel", p.xlabel}, {"ylabel", p.ylabel}, {"labels", labels},
                   {"colors", colors}, {"dashed", dashed}, {"logy", p.logy}, {"hlines", hlines}, {"data", data}};
  if (p.band && std::isfinite(p.band_lo) && std::isfinite(p.band_hi))
    j["band"] = {{"lo", num(p.band_lo)}, {"hi", num(p.band_hi)}, {"label", p.band_label},
                 {"sets_range", p.band_extends_range}};
  if (std::isfinite(p.vline)) j["vline"] = {{"x", num(p.vline)}, {"label", p.vline_label}};
  std::string s = j.dump();
  for (auto pos = s.find("</"); pos != std::string::npos; pos = s.find("</", pos + 2)) s.replace(pos, 2, "<\\/");
  return s;
}

DygraphsAssets load_dygraphs() {
  const char* env = std::getenv("FINHIL_DYGRAPHS_DIR");
  const std::string dir = env && *env ? env : "/usr/share/javascript/dygraphs";
  DygraphsAssets a;
  const std::string js = read_all(dir + "/dygraph.min.js");
  if (js.empty()) {
    a.missing = dir + "/dygraph.min.js";
    return a;
  }
  a.js = inline_ready(js);
  a.css = inline_ready(read_all(dir + "/dygraph.min.css"));
  return a;
}

}  // namespace finhil::reports::detail
