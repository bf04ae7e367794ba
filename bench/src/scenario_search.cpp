// finhil::bench — the scenario `search:` block: parse/validate with file:line:col, apply a point.
#include "finhil/bench/scenario_search.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

namespace finhil::bench {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

std::string text(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "";
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

struct P {
  const std::string& file;
  std::vector<Diagnostic>& diags;
  bool ok = true;
  void err(const YAML::Node& n, const std::string& path, const std::string& expected, const std::string& value = {}) {
    Diagnostic d;
    d.file = file;
    if (n.IsDefined() && !n.Mark().is_null()) {
      d.line = n.Mark().line + 1;
      d.column = n.Mark().column + 1;
    }
    d.key = path;
    d.value = value.empty() ? text(n) : value;
    d.expected = expected;
    diags.push_back(std::move(d));
    ok = false;
  }
  std::optional<double> num(const YAML::Node& n, const std::string& path) {
    if (!n.IsScalar() || n.Tag() == "!") {
      err(n, path, "a number");
      return std::nullopt;
    }
    const std::string& s = n.Scalar();
    double v = 0.0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || !std::isfinite(v)) {
      err(n, path, "a finite number");
      return std::nullopt;
    }
    return v;
  }
  std::optional<long long> integer(const YAML::Node& n, const std::string& path, const std::string& expected) {
    if (!n.IsScalar() || n.Tag() == "!") {
      err(n, path, expected);
      return std::nullopt;
    }
    const std::string& s = n.Scalar();
    long long v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc{} || r.ptr != s.data() + s.size()) {
      err(n, path, expected);
      return std::nullopt;
    }
    return v;
  }
  /// [lo, hi] with lo <= hi, optionally inside [blo, bhi] ("box" allowed when a box is given).
  std::optional<SearchSpace::Range> range(const YAML::Node& n, const std::string& path,
                                          std::optional<SearchSpace::Range> box, const std::string& box_what) {
    if (box && n.IsScalar() && n.Scalar() == "box") return box;
    if (!n.IsSequence() || n.size() != 2) {
      err(n, path, box ? "'box' or a range [lo, hi] inside " + box_what : "a range [lo, hi]");
      return std::nullopt;
    }
    const auto lo = num(n[0], path + "[0]"), hi = num(n[1], path + "[1]");
    if (!lo || !hi) return std::nullopt;
    if (*lo > *hi) {
      err(n, path, "lo <= hi");
      return std::nullopt;
    }
    if (box) {
      const double tl = 1e-12 * std::max(1.0, std::abs(box->first)), th = 1e-12 * std::max(1.0, std::abs(box->second));
      if (*lo < box->first - tl || *hi > box->second + th) {
        err(n, path, "bounds inside " + box_what + " [" + fmt(box->first) + ", " + fmt(box->second) + "]");
        return std::nullopt;
      }
    }
    return SearchSpace::Range{*lo, *hi};
  }
  bool keys(const YAML::Node& n, const std::string& path, const std::vector<std::string>& allowed,
            const std::vector<std::string>& required = {}) {
    if (!n.IsMap()) {
      err(n, path, "a mapping");
      return false;
    }
    bool good = true;
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.IsScalar() ? it->first.Scalar() : text(it->first);
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        err(it->first, path + "." + k, "a known search key: " + list, k);
        good = false;
      }
    }
    for (const auto& r : required)
      if (!n[r]) {
        err(n, path, "a '" + r + ":' key", "(missing " + r + ")");
        good = false;
      }
    return good;
  }
};

const std::vector<std::string> kTopKeys{"budget", "d1", "d2", "d3", "d4", "d5", "U", "flow", "load_steps",
                                        "reference", "noise", "can_loss"};
}  // namespace

std::vector<SearchDim> SearchSpace::dims() const {
  std::vector<SearchDim> v;
  for (std::size_t i = 0; i < 5; ++i)
    if (d[i]) v.push_back({"d" + std::to_string(i + 1), d[i]->first, d[i]->second});
  if (U) v.push_back({"U", U->first, U->second});
  for (int i = 0; i < flow_points; ++i) v.push_back({"U(t)[" + std::to_string(i) + "]", flow_range.first, flow_range.second});
  for (int i = 0; i < load_steps; ++i) {
    v.push_back({"load[" + std::to_string(i) + "].amplitude_nm", load_amplitude_nm.first, load_amplitude_nm.second});
    v.push_back({"load[" + std::to_string(i) + "].time_s", load_time_s.first, load_time_s.second});
  }
  if (amplitude_deg) v.push_back({"amplitude_deg", amplitude_deg->first, amplitude_deg->second});
  if (frequency_hz) v.push_back({"frequency_hz", frequency_hz->first, frequency_hz->second});
  if (pot_sigma_max) v.push_back({"pot_sigma", 0.0, *pot_sigma_max});
  if (tach_sigma_max) v.push_back({"tach_sigma", 0.0, *tach_sigma_max});
  if (can_loss_max) v.push_back({"can_loss", 0.0, *can_loss_max});
  return v;
}

std::shared_ptr<const SearchSpace> parse_search_block(const YAML::Node& node, const std::string& file,
                                                      const std::string& path, const plant::PlantParams& pp,
                                                      double duration_s, std::vector<Diagnostic>& diags) {
  P p{file, diags};
  auto s = std::make_shared<SearchSpace>();
  s->file = file;
  s->duration_s = duration_s;
  if (node.IsDefined() && !node.Mark().is_null()) {
    s->line = node.Mark().line + 1;
    s->column = node.Mark().column + 1;
  }
  if (!p.keys(node, path, kTopKeys)) {
    if (!node.IsMap()) return nullptr;
  }
  const SearchSpace::Range Ubox{pp.box.U_min, pp.box.U_max};
  const std::string box_what = "the plant card's box";
  for (std::size_t i = 0; i < 5; ++i) {
    const std::string k = "d" + std::to_string(i + 1);
    if (const YAML::Node n = node[k]) {
      if (i >= 2 && pp.load.model == plant::LoadModel::kEq14) {
        p.err(n, path + "." + k, "d1 or d2 (the card's load model eq14 uses d1, d2 only)");
        continue;
      }
      s->d[i] = p.range(n, path + "." + k, SearchSpace::Range{pp.box.d_min[i], pp.box.d_max[i]}, box_what + " " + k);
    }
  }
  if (const YAML::Node n = node["U"]) s->U = p.range(n, path + ".U", Ubox, box_what + " U");
  if (const YAML::Node n = node["budget"]) {
    if (auto b = p.integer(n, path + ".budget", "an integer >= 1")) {
      if (*b < 1) p.err(n, path + ".budget", "an integer >= 1 (a budget of 0 runs nothing)");
      else s->budget = static_cast<std::size_t>(*b);
    }
  }
  if (const YAML::Node n = node["flow"]) {
    const std::string fp = path + ".flow";
    if (p.keys(n, fp, {"points", "range"}, {"points"})) {
      if (auto k = p.integer(n["points"], fp + ".points", "an integer k >= 1")) {
        if (*k < 1 || *k > 64) p.err(n["points"], fp + ".points", "an integer k with 1 <= k <= 64");
        else s->flow_points = static_cast<int>(*k);
      }
      s->flow_range = Ubox;
      if (const YAML::Node r = n["range"])
        if (auto v = p.range(r, fp + ".range", Ubox, box_what + " U")) s->flow_range = *v;
    }
    if (s->U) p.err(n, fp, "either 'U' (constant) or 'flow' (U(t)), not both");
  }
  if (const YAML::Node n = node["load_steps"]) {
    const std::string lp = path + ".load_steps";
    if (p.keys(n, lp, {"count", "amplitude_nm", "time_s"}, {"count", "amplitude_nm"})) {
      if (auto k = p.integer(n["count"], lp + ".count", "an integer k >= 1")) {
        if (*k < 1 || *k > 16) p.err(n["count"], lp + ".count", "an integer k with 1 <= k <= 16");
        else s->load_steps = static_cast<int>(*k);
      }
      if (auto a = p.range(n["amplitude_nm"], lp + ".amplitude_nm", std::nullopt, "")) s->load_amplitude_nm = *a;
      s->load_time_s = {0.0, duration_s};
      if (const YAML::Node t = n["time_s"]) {
        if (auto v = p.range(t, lp + ".time_s", std::nullopt, "")) {
          if (v->first < 0.0 || v->second >= duration_s) p.err(t, lp + ".time_s", "times within the run: 0 <= t < " + fmt(duration_s));
          else s->load_time_s = *v;
        }
      }
    }
  }
  if (const YAML::Node n = node["reference"]) {
    const std::string rp = path + ".reference";
    if (p.keys(n, rp, {"amplitude_deg", "frequency_hz"})) {
      if (const YAML::Node a = n["amplitude_deg"]) {
        s->amplitude_deg = p.range(a, rp + ".amplitude_deg", std::nullopt, "");
        if (s->amplitude_deg && s->amplitude_deg->first < 0.0) p.err(a, rp + ".amplitude_deg", "amplitudes >= 0");
        const double lim = pp.theta_L_max / kDeg;
        if (s->amplitude_deg && s->amplitude_deg->second > lim)
          p.err(a, rp + ".amplitude_deg", "amplitudes within the card's theta_L_max (" + fmt(lim) + " deg)");
      }
      if (const YAML::Node f = n["frequency_hz"]) {
        s->frequency_hz = p.range(f, rp + ".frequency_hz", std::nullopt, "");
        if (s->frequency_hz && !(s->frequency_hz->first > 0.0)) p.err(f, rp + ".frequency_hz", "frequencies > 0");
      }
    }
  }
  if (const YAML::Node n = node["noise"]) {
    const std::string np = path + ".noise";
    if (p.keys(n, np, {"pot_sigma_max", "tach_sigma_max"})) {
      if (const YAML::Node a = n["pot_sigma_max"])
        if (auto v = p.num(a, np + ".pot_sigma_max")) {
          if (*v <= 0.0) p.err(a, np + ".pot_sigma_max", "a bound > 0 [rad]");
          else s->pot_sigma_max = *v;
        }
      if (const YAML::Node a = n["tach_sigma_max"])
        if (auto v = p.num(a, np + ".tach_sigma_max")) {
          if (*v <= 0.0) p.err(a, np + ".tach_sigma_max", "a bound > 0 [V]");
          else s->tach_sigma_max = *v;
        }
    }
  }
  if (const YAML::Node n = node["can_loss"]) {
    const std::string cp = path + ".can_loss";
    if (p.keys(n, cp, {"rate_max"}, {"rate_max"}))
      if (auto v = p.num(n["rate_max"], cp + ".rate_max")) {
        if (!(*v > 0.0 && *v <= 1.0)) p.err(n["rate_max"], cp + ".rate_max", "a rate in (0, 1]");
        else s->can_loss_max = *v;
      }
  }
  if (p.ok && s->dims().empty()) p.err(node, path, "at least one search dimension (d1..d5, U, flow, load_steps, reference, noise, can_loss)");
  if (!p.ok) return nullptr;
  return s;
}

RunSpec apply_search_point(const RunSpec& base, const SearchSpace& s, const std::vector<double>& x) {
  const auto dims = s.dims();
  if (x.size() != dims.size())
    throw std::invalid_argument("apply_search_point: got " + std::to_string(x.size()) + " values, expected " +
                                std::to_string(dims.size()));
  RunSpec r = base;
  Plan& p = r.plan;
  std::size_t j = 0;
  for (std::size_t i = 0; i < 5; ++i)
    if (s.d[i]) {
      for (auto& seg : p.load) seg.d[i] = x[j];
      ++j;
    }
  if (s.U) {
    for (auto& f : p.flow) f.u_mps = x[j];
    ++j;
  }
  if (s.flow_points > 0) {
    // U(t) through k points at t_i = i T/(k-1), piecewise linear (k = 1: constant): a step to U_0 at t = 0,
    // then ramp i runs to U_i over [t_(i-1), t_i] (the first starts 1 us late: start times must increase).
    const auto k = static_cast<std::size_t>(s.flow_points);
    const double seg = k > 1 ? s.duration_s / static_cast<double>(k - 1) : 0.0;
    constexpr double kEps = 1e-6;
    p.flow.clear();
    p.flow.push_back({0.0, x[j], 0.0});
    for (std::size_t i = 1; i < k; ++i) {
      const double t0 = static_cast<double>(i - 1) * seg + (i == 1 ? kEps : 0.0);
      p.flow.push_back({t0, x[j + i], static_cast<double>(i) * seg - t0});
    }
    j += k;
  }
  if (s.load_steps > 0) {
    std::vector<std::pair<double, double>> steps;  // (time, amplitude)
    for (int i = 0; i < s.load_steps; ++i) {
      steps.emplace_back(x[j + 1], x[j]);
      j += 2;
    }
    std::stable_sort(steps.begin(), steps.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    // Each step adds its amplitude from its time on (cumulative extra torque); the base schedule's segments keep
    // their d_i and model.
    std::vector<LoadSegment> out;
    const std::vector<LoadSegment> in = p.load;
    auto seg_at = [&](double t) {
      LoadSegment cur = in.front();
      for (const auto& l : in)
        if (l.t_start_s <= t) cur = l;
      return cur;
    };
    std::vector<double> times;
    for (const auto& l : in) times.push_back(l.t_start_s);
    for (const auto& st : steps) times.push_back(st.first);
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end()), times.end());
    for (const double t : times) {
      LoadSegment l = seg_at(t);
      l.t_start_s = t;
      for (const auto& st : steps)
        if (st.first <= t) l.extra_torque_nm += st.second;
      out.push_back(l);
    }
    p.load = std::move(out);
  }
  if (s.amplitude_deg) p.reference.amplitude_rad = x[j++] * kDeg;
  if (s.frequency_hz) p.reference.frequency_hz = x[j++];
  auto set_kv = [&](const std::string& key, double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    bool found = false;
    for (auto& kv : p.plant_overrides)
      if (kv.key == key) {
        kv.value = b;
        found = true;
      }
    if (!found) p.plant_overrides.push_back({key, b});
    std::sort(p.plant_overrides.begin(), p.plant_overrides.end(),
              [](const KeyValue& a, const KeyValue& b2) { return a.key < b2.key; });
  };
  if (s.pot_sigma_max) set_kv("pot.noise_sigma", x[j++]);
  if (s.tach_sigma_max) set_kv("tach.noise_sigma", x[j++]);
  if (s.can_loss_max) {
    const double rate = x[j++];
    if (rate > 0.0) {
      CanFault f;
      f.kind = CanFaultKind::kDrop;
      f.probability = rate;
      // during the run, from its second tick: the pre-run handshake (heartbeats, enable) is the interlocks' own
      // business, tested by their own faults; a heartbeat lost at t = 0 would only abort the run
      f.t_start_s = p.control_period_s;
      p.can_faults.push_back(f);
    }
  }
  r.search = nullptr;
  return r;
}

}  // namespace finhil::bench
