// finhil::bench — sweeps: grid and Monte Carlo axes, and the expansion of a scenario template into runs
// (scenario_loader.hpp).
#include "scenario_loader.hpp"

#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "finhil/plant/plan_limits.hpp"
#include "finhil/plant/plant_card.hpp"

namespace finhil::bench::detail {

// ------------------------------------------------------------------------------------------------ sweeps
bool Loader::valid_sweep_key(const Field& kf, const std::string& key, const Template& t) {
  if (std::find(kSweepFixedKeys.begin(), kSweepFixedKeys.end(), key) != kSweepFixedKeys.end()) {
    if (key.size() == 2 && key[0] == 'd' && key[1] >= '3') {
      bool any15 = false;
      for (const auto& seg : t.base.plan.load) any15 = any15 || seg.model == LoadModelKind::kEq15;
      if (!any15) {
        error_node(kf.key, kf.file, kf.path, key, "d1 or d2 (load model eq14 has no " + key + ")");
        return false;
      }
    }
    return true;
  }
  if ((key.rfind("controller.", 0) == 0 && key.size() > 11) || (key.rfind("plant.", 0) == 0 && key.size() > 6))
    return true;
  std::vector<std::string> keys = kSweepFixedKeys;
  keys.push_back("controller.<param>");
  keys.push_back("plant.<card key>");
  error_node(kf.key, kf.file, kf.path, key, "a sweep key: " + join(keys) + suggestion(key, kSweepFixedKeys));
  return false;
}

namespace {
bool is_box_key(const std::string& key) { return key == "U" || (key.size() == 2 && key[0] == 'd'); }
bool non_negative_key(const std::string& key) { return key == "pot_noise" || key == "tach_noise" || key == "U"; }
std::string key_text(const YAML::Node& k) { return k.IsScalar() ? k.Scalar() : node_text(k); }
}  // namespace

// grid: {key: [values...]}, the product of every axis (at most 10000 runs).
void Loader::parse_grid(const Field& g, Template& t) {
  SweepSpec& s = t.sweep;
  s.kind = SweepKind::kGrid;
  if (!g.value.IsMap() || g.value.size() == 0) {
    error(g, "a non-empty mapping {key: [values...]}");
    return;
  }
  std::size_t total = 1;
  for (auto it = g.value.begin(); it != g.value.end(); ++it) {
    const std::string key = key_text(it->first);
    Field kf{it->first, it->second, g.file, g.path + "." + key};
    if (!valid_sweep_key(kf, key, t)) continue;
    for (const auto& a : s.axes)
      if (a.key == key) error_node(it->first, kf.file, kf.path, key, "each sweep key once");
    if (!it->second.IsSequence() || it->second.size() == 0) {
      error(kf, "a non-empty list of values");
      continue;
    }
    SweepAxis ax;
    ax.key = key;
    ax.where = kf;
    for (std::size_t i = 0; i < it->second.size(); ++i) {
      Field vf{YAML::Node(), it->second[i], kf.file, kf.path + "[" + std::to_string(i) + "]"};
      if (vf.value.IsScalar() && (vf.value.Scalar() == "box_min" || vf.value.Scalar() == "box_max")) {
        if (!is_box_key(key)) {
          error(vf, "a number (box_min/box_max only for d1..d5 and U)");
          continue;
        }
        ax.values.push_back(0.0);
        ax.tokens.push_back(vf.value.Scalar());
        continue;
      }
      if (auto v = number(vf)) {
        if (non_negative_key(key) && *v < 0.0) {
          error(vf, "a value >= 0 for sweep key '" + key + "'");
          continue;
        }
        if (key == "frequency_hz" && *v <= 0.0) {
          error(vf, "a frequency > 0");
          continue;
        }
        ax.values.push_back(*v);
        ax.tokens.emplace_back();
      }
    }
    const std::size_t k = std::max<std::size_t>(1, ax.values.size());
    total = total > SIZE_MAX / k ? SIZE_MAX : total * k;
    s.axes.push_back(std::move(ax));
  }
  if (total > 10000) error(g, "a grid of at most 10000 runs", std::to_string(total) + " runs");
}

// One Monte Carlo axis: 'box' or {uniform: [lo, hi]}.
void Loader::parse_mc_axis(const Field& kf, const std::string& key, SweepSpec& s) {
  SweepAxis ax;
  ax.key = key;
  ax.where = kf;
  if (kf.value.IsScalar() && kf.value.Scalar() == "box") {
    if (!is_box_key(key)) {
      error(kf, "{uniform: [lo, hi]} ('box' only for d1..d5 and U)");
      return;
    }
    ax.box = true;
    s.axes.push_back(std::move(ax));
    return;
  }
  FieldMap dm;
  if (!kf.value.IsMap()) {
    error(kf, "a distribution {uniform: [lo, hi]} or 'box'");
    return;
  }
  if (!collect(kf, {"uniform"}, dm)) return;
  auto u = dm.find("uniform");
  if (u == dm.end()) {
    error(kf, "a distribution {uniform: [lo, hi]}");
    return;
  }
  if (!u->second.value.IsSequence() || u->second.value.size() != 2) {
    error(u->second, "[lo, hi]: two numbers");
    return;
  }
  Field lo{YAML::Node(), u->second.value[0], kf.file, u->second.path + "[0]"};
  Field hi{YAML::Node(), u->second.value[1], kf.file, u->second.path + "[1]"};
  auto a = number(lo);
  auto b = number(hi);
  if (!a || !b) return;
  if (!(*a <= *b)) {
    error(u->second, "lo <= hi");
    return;
  }
  if (non_negative_key(key) && *a < 0.0) {
    error(lo, "a lower bound >= 0 for '" + key + "'");
    return;
  }
  if (key == "frequency_hz" && *a <= 0.0) {
    error(lo, "a lower bound > 0 for 'frequency_hz'");
    return;
  }
  ax.lo = *a;
  ax.hi = *b;
  s.axes.push_back(std::move(ax));
}

// monte_carlo: {samples: 1..10000, seed, vary: {key: distribution}}.
void Loader::parse_monte_carlo(const Field& mc, Template& t) {
  SweepSpec& s = t.sweep;
  s.kind = SweepKind::kMonteCarlo;
  FieldMap mm;
  if (!collect(mc, {"samples", "seed", "vary"}, mm)) return;
  if (auto x = mm.find("samples"); x != mm.end()) {
    if (auto v = unsigned_int(x->second, 10000)) {
      if (*v == 0)
        error(x->second, "a sample count >= 1");
      else
        s.samples = static_cast<std::size_t>(*v);
    }
  } else {
    error(mc, "a 'samples:' count (1..10000)", "(missing samples)", true);
  }
  if (auto x = mm.find("seed"); x != mm.end()) {
    if (auto v = unsigned_int(x->second)) {
      s.seed = *v;
      s.seed_given = true;
    }
  }
  auto vary = mm.find("vary");
  if (vary == mm.end()) {
    error(mc, "a 'vary:' mapping {key: {uniform: [lo, hi]} | box}", "(missing vary)", true);
    return;
  }
  if (!vary->second.value.IsMap() || vary->second.value.size() == 0) {
    error(vary->second, "a non-empty mapping {key: {uniform: [lo, hi]} | box}");
    return;
  }
  for (auto it = vary->second.value.begin(); it != vary->second.value.end(); ++it) {
    const std::string key = key_text(it->first);
    Field kf{it->first, it->second, vary->second.file, vary->second.path + "." + key};
    if (valid_sweep_key(kf, key, t)) parse_mc_axis(kf, key, s);
  }
}

void Loader::parse_sweep(const Field& f, Template& t) {
  FieldMap m;
  if (!collect(f, {"grid", "monte_carlo"}, m)) return;
  if (m.size() != 1) {
    error(f, "exactly one of 'grid' or 'monte_carlo'");
    return;
  }
  if (auto g = m.find("grid"); g != m.end()) parse_grid(g->second, t);
  if (auto mc = m.find("monte_carlo"); mc != m.end()) parse_monte_carlo(mc->second, t);
}

double box_bound(const PlantInfo& p, const std::string& key, bool max) {
  if (key == "U") return max ? p.params.box.U_max : p.params.box.U_min;
  const auto i = static_cast<std::size_t>(key[1] - '1');
  return max ? p.params.box.d_max[i] : p.params.box.d_min[i];
}

void apply_sweep_value(RunSpec& r, const std::string& key, double v) {
  Plan& p = r.plan;
  if (key.size() == 2 && key[0] == 'd') {
    const auto i = static_cast<std::size_t>(key[1] - '1');
    for (auto& s : p.load) s.d[i] = v;
  } else if (key == "U") {
    for (auto& s : p.flow) s.u_mps = v;
  } else if (key == "pot_noise") {
    set_kv(p.plant_overrides, "pot.noise_sigma", fmt_double(v));
  } else if (key == "tach_noise") {
    set_kv(p.plant_overrides, "tach.noise_sigma", fmt_double(v));
  } else if (key == "amplitude_deg") {
    p.reference.amplitude_rad = v * kDeg;
  } else if (key == "offset_deg") {
    p.reference.offset_rad = v * kDeg;
  } else if (key == "frequency_hz") {
    p.reference.frequency_hz = v;
  } else if (key.rfind("controller.", 0) == 0) {
    set_kv(p.controller.params, key.substr(11), fmt_double(v));
  } else if (key.rfind("plant.", 0) == 0) {
    set_kv(p.plant_overrides, key.substr(6), fmt_double(v));
  }
}

std::vector<std::string> box_violations(const Plan& plan, const plant::PlantParams& pp) {
  std::vector<std::string> out;
  auto tol = [](double b) { return 1e-12 * std::max(1.0, std::abs(b)); };
  for (std::size_t s = 0; s < plan.load.size(); ++s) {
    const auto& seg = plan.load[s];
    const std::size_t n = seg.model == LoadModelKind::kEq14 ? 2 : 5;
    for (std::size_t i = 0; i < n; ++i) {
      const double v = seg.d[i];
      const std::string where = "d" + std::to_string(i + 1) + "=" + fmt_double(v) + " (t >= " + fmt_double(seg.t_start_s) + " s)";
      if (v < pp.box.d_min[i] - tol(pp.box.d_min[i])) out.push_back(where + " < box min " + fmt_double(pp.box.d_min[i]));
      if (v > pp.box.d_max[i] + tol(pp.box.d_max[i])) out.push_back(where + " > box max " + fmt_double(pp.box.d_max[i]));
    }
  }
  for (const auto& f : plan.flow) {
    const std::string where = "U=" + fmt_double(f.u_mps) + " m/s (t >= " + fmt_double(f.t_start_s) + " s)";
    if (f.u_mps < pp.box.U_min - tol(pp.box.U_min)) out.push_back(where + " < box min " + fmt_double(pp.box.U_min));
    if (f.u_mps > pp.box.U_max + tol(pp.box.U_max)) out.push_back(where + " > box max " + fmt_double(pp.box.U_max));
  }
  return out;
}

void Loader::expand(Template& t, Suite& suite) {
  std::vector<std::vector<std::pair<std::string, double>>> points;
  const SweepSpec& s = t.sweep;
  if (s.kind == SweepKind::kNone) {
    points.emplace_back();
  } else if (s.kind == SweepKind::kGrid) {
    points.emplace_back();
    for (const auto& ax : s.axes) {
      std::vector<std::vector<std::pair<std::string, double>>> next;
      for (const auto& pt : points)
        for (std::size_t i = 0; i < ax.values.size(); ++i) {
          double v = ax.values[i];
          if (!ax.tokens[i].empty()) v = t.plant.ok ? box_bound(t.plant, ax.key, ax.tokens[i] == "box_max") : 0.0;
          auto q = pt;
          q.emplace_back(ax.key, v);
          next.push_back(std::move(q));
        }
      points = std::move(next);
    }
  } else {
    std::uint64_t st = s.seed_given ? s.seed : t.base_seed;
    Rng rng{splitmix64(st)};
    for (std::size_t n = 0; n < s.samples; ++n) {
      std::vector<std::pair<std::string, double>> pt;
      for (const auto& ax : s.axes) {
        double lo = ax.lo, hi = ax.hi;
        if (ax.box) {
          lo = t.plant.ok ? box_bound(t.plant, ax.key, false) : 0.0;
          hi = t.plant.ok ? box_bound(t.plant, ax.key, true) : 0.0;
        }
        pt.emplace_back(ax.key, lo + (hi - lo) * rng.uniform());
      }
      points.push_back(std::move(pt));
    }
  }
  std::uint64_t mc_mix = s.kind == SweepKind::kMonteCarlo && s.seed_given ? s.seed : 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    RunSpec r = t.base;
    r.index = i;
    r.runs_in_scenario = points.size();
    r.sweep_values = points[i];
    for (const auto& [k, v] : points[i]) apply_sweep_value(r, k, v);
    std::uint64_t st = t.base_seed ^ (mc_mix * 0x9E3779B97F4A7C15ull) ^ (static_cast<std::uint64_t>(i) << 32);
    r.plan.seed = splitmix64(st);
    // per-run plant validation (overrides may have been swept) and limits
    if (t.plant.ok) {
      plant::PlantParams pp = t.plant.card;
      std::map<std::string, std::string> ov;
      for (const auto& kv : r.plan.plant_overrides) ov[kv.key] = kv.value;
      bool ok = true;
      try {
        plant::apply_overrides(pp, ov, t.plant.path);
      } catch (const std::exception& e) {
        ok = false;
        const Field& where = s.axes.empty() ? t.reference_field : s.axes.front().where;
        error(where, std::string("plant overrides the plant card accepts: ") + e.what(),
              "run " + std::to_string(i));
      }
      if (ok) {
        PlantInfo pi = t.plant;
        pi.params = pp;
        Field where = t.reference_field;
        for (const auto& ax : s.axes)
          if (ax.key == "amplitude_deg" || ax.key == "offset_deg") where = ax.where;
        if (where.value.IsDefined()) check_reference_limit(r, pi, where);
        if (!s.axes.empty())  // a swept plant step or sensor rate: the plant node's period rules per run
          for (const auto& pr : plant::limits::card_problems(pp, r.plan.control_period_s))
            error(s.axes.front().where, "a plan the plant node accepts: " + pr.field + ": " + pr.why,
                  "run " + std::to_string(i));
        r.outside_box = box_violations(r.plan, pp);
        r.u_c_max_V = pp.u_c_max;
      }
      // A schedule that differs from the card's constant nominal load needs a commanded load (a load rig
      // on a real actuator; the emulator always has one).
      const auto card_model = pp.load.model == plant::LoadModel::kEq14 ? LoadModelKind::kEq14
                                                                                 : LoadModelKind::kEq15;
      bool commanded = r.plan.load.size() > 1 || r.plan.flow.size() > 1;
      for (const auto& seg : r.plan.load)
        commanded = commanded || seg.model != card_model || seg.d != pp.load.d || seg.extra_torque_nm != 0.0;
      for (const auto& fl : r.plan.flow) commanded = commanded || fl.u_mps != pp.load.U;
      if (commanded && std::find(r.requires_caps.begin(), r.requires_caps.end(), "load_rig") == r.requires_caps.end()) {
        r.requires_caps.push_back("load_rig");
        std::sort(r.requires_caps.begin(), r.requires_caps.end());
      }
    }
    r.plan.run_id.clear();
    nlohmann::json j = to_json(r);
    for (const char* k : {"run_id", "source", "plant_card", "description"}) j.erase(k);
    char hex[17];
    std::snprintf(hex, sizeof hex, "%08llx",
                  static_cast<unsigned long long>(fnv1a64(j.dump()) & 0xFFFFFFFFull));
    char idx[32];
    std::snprintf(idx, sizeof idx, "%03zu", i);
    r.plan.run_id = r.plan.scenario + "-" + idx + "-" + hex;
    suite.runs.push_back(std::move(r));
  }
}

}  // namespace finhil::bench::detail
