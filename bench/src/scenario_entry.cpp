// finhil::bench — one scenario entry of a suite: timing, seed, controller (name, params or profile), expect,
// capabilities, and its plant card with overrides (scenario_loader.hpp).
#include "scenario_loader.hpp"

#include <set>

#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/controller/design.hpp"  // which controllers read the tachometer
#include "finhil/controller/plugin.hpp"  // controller name plugin (the library is checked at validation)
#include "finhil/hil_io/bus_uri.hpp"
#include "finhil/plant/plan_limits.hpp"
#include "finhil/plant/plant_card.hpp"

namespace finhil::bench::detail {

void Loader::check_time(const Field& f, double t, double duration, bool allow_end) {
  const bool ok = allow_end ? (t >= 0.0 && t <= duration) : (t >= 0.0 && t < duration);
  if (!ok)
    error(f, std::string("a time within the run: 0 <= t ") + (allow_end ? "<= " : "< ") + fmt_double(duration) +
                 " s (duration_s)");
}

// The scenario's name: a valid directory name under --out (name_problem), unique in the suite.
std::string Loader::parse_name(const FieldMap& own, const Field& entry_l, const Field& entry, RunSpec& r) {
  auto it = own.find("name");
  if (it == own.end()) {
    error(entry_l, "a 'name:' key in every scenario", "(missing name)");
    return entry.path;
  }
  auto s = string(it->second);
  if (!s) return entry.path;
  const std::string& n = *s;
  if (const std::string why = name_problem(n); !why.empty()) {
    error(it->second, "a scenario name: " + why, n.size() > 120 ? n.substr(0, 100) + "…" : std::string());
  } else if (auto prev = names_.find(n); prev != names_.end()) {
    error(it->second, "a unique scenario name (already defined at " + prev->second.first + ":" +
                          std::to_string(prev->second.second) + ")");
  } else {
    names_[n] = {*entry.file, r.source_line};
  }
  r.plan.scenario = n;
  return entry.path + "(" + n + ")";
}

// duration, time mode, control period, settle time, start delay, watchdog: each within the nodes' limits
// (finhil/plant/plan_limits.hpp).
void Loader::parse_timing(const std::vector<FieldMap>& layers, const Field& entry_l, RunSpec& r) {
  namespace lim = plant::limits;
  auto get = [&](const std::string& k) { return pick(layers, k); };
  double duration = 0.0;
  bool have_duration = false;
  if (auto f = get("duration_s")) {
    if (auto v = number_in(*f, 0.0, true, lim::kMaxDuration_s, false,
                           "a duration in (0, " + fmt_double(lim::kMaxDuration_s) + "] s")) {
      duration = *v;
      have_duration = true;
    }
  } else {
    error(entry_l, "a 'duration_s:' (in the scenario or the suite's defaults)", "(missing duration_s)");
  }
  r.plan.duration_s = duration;
  if (auto f = get("time_mode")) {
    if (auto e = enumeration(*f, {"lockstep", "realtime"})) r.plan.time_mode = static_cast<TimeMode>(*e);
    r.time_mode_pinned = true;
  }
  if (auto f = get("control_period_s")) {
    if (auto v = number_in(*f, 0.0, true, lim::kMaxControlPeriod_s, false,
                           "a control period in (0, " + fmt_double(lim::kMaxControlPeriod_s) + "] s (SYNC carries it in µs)")) {
      r.plan.control_period_s = *v;
      if (have_duration && *v > duration) error(*f, "a control period <= duration_s = " + fmt_double(duration));
    }
  }
  r.plan.settle_time_s = 0.5 * duration;
  if (auto f = get("settle_time_s")) {
    if (auto v = non_negative(*f)) {
      r.plan.settle_time_s = *v;
      if (have_duration && *v >= duration)
        error(*f, "a settle time < duration_s = " + fmt_double(duration) + " (criteria are evaluated after it)");
    }
  }
  if (auto f = get("start_delay_s")) {
    if (auto v = number_in(*f, 0.0, false, lim::kMaxStartDelay_s, false,
                           "a start delay in [0, " + fmt_double(lim::kMaxStartDelay_s) + "] s"))
      r.plan.start_delay_s = *v;
  }
  if (auto f = get("watchdog_s")) {
    if (auto v = number_in(*f, 0.0, true, lim::kMaxWatchdog_s, false,
                           "a watchdog in (0, " + fmt_double(lim::kMaxWatchdog_s) + "] s"))
      r.plan.watchdog_s = *v;
  }
  if (auto f = get("can_uri")) {
    if (auto s = string(*f)) {
      r.plan.can_uri = *s;
      check_can_uri(*f, *s);
    }
  }
}

// A suite's own bus: a URI the bus factory parses, and on loopback unless --allow-network.
void Loader::check_can_uri(const Field& f, const std::string& uri) {
  hil_io::BusUri u;
  try {
    u = hil_io::parse_bus_uri(uri);
  } catch (const std::exception& e) {
    error(f, std::string("a bus URI udp://GROUP:PORT?iface=127.0.0.1, socketcan:IF or inproc:NAME (") + e.what() + ")");
    return;
  }
  if (u.kind != hil_io::BusKind::kUdp || opts.allow_network) return;
  if (u.ipv6 || u.iface.rfind("127.", 0) != 0 || u.ttl > 1)
    error(f, "a udp bus on loopback (iface in 127.0.0.0/8, ttl 1); a bus on a network needs --allow-network");
}

// The controller: a profile file, or a name with design parameters (a plugin's library is checked here).
void Loader::parse_controller(const Field& f, RunSpec& r, ControllerParts& out) {
  FieldMap cm;
  if (!collect(f, {"name", "params", "profile"}, cm)) return;
  if (auto pf = cm.find("profile"); pf != cm.end()) {
    out.profile_field = pf->second;
    if (cm.count("name") != 0U || cm.count("params") != 0U) {
      error(pf->second, "either 'profile:' or 'name:'/'params:' in a controller, not both");
    } else if (auto path = string(pf->second)) {
      const std::string resolved = resolve(*pf->second.file, *path);
      if (check_reference(pf->second, resolved, "a controller profile")) {
        if (const ReadResult rr = read_regular_file(resolved, kMaxInputFileBytes); !rr.ok) {
          error(pf->second, "an existing, readable controller profile (resolved to '" + resolved + "': " + rr.problem + ")");
        } else {
          try {
            out.profile = load_controller_profile(resolved);
          } catch (const std::exception& e) {
            error(pf->second, std::string("a valid controller profile: ") + e.what());
          }
        }
      }
    }
  } else if (auto n = cm.find("name"); n != cm.end()) {
    if (auto e = enumeration(n->second, kControllers)) r.plan.controller.name = kControllers[*e];
  } else {
    error(f, "a 'name:' (" + one_of(kControllers) + ")", {}, true);
  }
  bool library_given = false;  // controller name plugin: params.library
  if (auto p = cm.find("params"); p != cm.end()) {
    FieldMap pm;
    if (!collect(p->second, {}, pm)) return;
    for (const auto& [k, pf] : pm) {
      if (!pf.value.IsScalar() || pf.value.IsNull()) {
        error(pf, "a scalar design parameter value (number, string or bool)");
        continue;
      }
      std::string v = pf.value.Scalar();
      if (r.plan.controller.name == "plugin" && k == "library") {  // relative to the file that says it
        if (pf.file != nullptr) v = resolve(*pf.file, v);
        library_given = true;
        if (!check_plugin(pf, v, out)) continue;
      }
      r.plan.controller.params.push_back({k, v});
    }
  }
  if (r.plan.controller.name == "plugin" && !library_given && cm.count("name") != 0U)
    error(cm.find("name")->second, "params.library: the plugin's shared library (controller name plugin)", {}, true);
}

bool Loader::check_plugin(const Field& pf, const std::string& v, ControllerParts& out) {
  if (!check_reference(pf, v, "a controller plugin library")) return false;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(v, ec)) {
    error(pf, "an existing controller plugin shared library (resolved to " + v + ")");
    return false;
  }
#ifdef FINHIL_BENCH_CHECKS_PLUGINS
  try {  // entry symbol, ABI version, function table (no create: its params are checked at arm)
    if (!::finhil::controller::check_plugin_library(v).exports_certificate) out.plugin_no_certificate = pf;
  } catch (const std::exception& e) {
    error(pf, std::string("a finhil controller plugin: ") + e.what());
    return false;
  }
#else
  (void)out;
#endif
  return true;
}

// `requires:` and the capabilities the scenario implies (docs/scenarios.md).
void Loader::parse_capabilities(const std::vector<FieldMap>& layers, RunSpec& r) {
  auto get = [&](const std::string& k) { return pick(layers, k); };
  std::set<std::string> caps;
  if (auto f = get("requires")) {
    if (!f->value.IsSequence()) {
      error(*f, "a list of capabilities (" + join(kCapabilities) + ")");
    } else {
      for (std::size_t i = 0; i < f->value.size(); ++i) {
        Field c{YAML::Node(), f->value[i], f->file, f->path + "[" + std::to_string(i) + "]"};
        if (auto e = enumeration(c, kCapabilities)) caps.insert(kCapabilities[*e]);
      }
    }
  }
  controller::ParamMap pm;
  for (const auto& kv : r.plan.controller.params) pm[kv.key] = kv.value;
  try {
    if (controller::needs_tachometer(r.plan.controller.name, pm)) caps.insert("tachometer");
  } catch (const std::exception& e) {
    if (auto f = get("controller")) error(*f, std::string("controller params its design accepts: ") + e.what());
  }
  if (r.time_mode_pinned && r.plan.time_mode == TimeMode::kLockstep) caps.insert("lockstep");
  if (!r.plan.sensor_faults.empty()) caps.insert("sensor_faults");
  for (const auto& sf : r.plan.sensor_faults)
    if (sf.kind == SensorFaultKind::kTachLoss || sf.kind == SensorFaultKind::kTachStuck ||
        sf.kind == SensorFaultKind::kTachNoiseBurst)
      caps.insert("tachometer");
  if (r.expect == Expect::kOutsideCertificate) caps.insert("ground_truth");
  r.requires_caps.assign(caps.begin(), caps.end());
}

void Loader::scenario(const Field& entry, const std::vector<FieldMap>& defaults, const std::string& suite_name) {
  const std::size_t errors_before = diags.size();
  Template t;
  RunSpec& r = t.base;
  FieldMap own;
  // Label messages with the scenario's name as early as possible: "scenarios[2](name).key".
  Field entry_l = entry;
  if (entry.value.IsMap()) {
    const YAML::Node n = entry.value["name"];
    if (n && n.IsScalar() && n.Scalar().size() <= kMaxNameBytes) entry_l.path = entry.path + "(" + n.Scalar() + ")";
  }
  if (!collect(entry_l, kScenarioKeys, own)) return;
  r.source_file = *entry.file;
  r.source_line = entry.value.Mark().is_null() ? 0 : entry.value.Mark().line + 1;
  r.plan.suite = suite_name;
  const std::string label = parse_name(own, entry_l, entry, r);
  // re-label own fields' paths with the scenario name for readable messages
  for (auto& [k, f] : own) f.path = label + "." + k;
  std::vector<FieldMap> layers = defaults;
  layers.push_back(own);
  auto get = [&](const std::string& k) { return pick(layers, k); };

  if (auto f = get("description")) {
    if (auto s = string(*f)) r.description = *s;
  }
  parse_timing(layers, entry_l, r);
  if (auto f = get("compare_group")) {
    if (auto s = string(*f)) r.compare_group = *s;
  }
  if (auto f = get("seed")) {
    if (auto v = unsigned_int(*f)) t.base_seed = *v;
  } else {
    t.base_seed = fnv1a64(r.plan.scenario);
  }
  parse_plant(layers, t, entry_l);
  if (t.plant.ok) {  // the plant node's period rules, here first (plan_limits.hpp)
    const std::optional<Field> where = get("control_period_s");
    for (const auto& pr : plant::limits::card_problems(t.plant.params, r.plan.control_period_s))
      error(where ? *where : entry_l, "a plan the plant node accepts: " + pr.field + ": " + pr.why);
  }
  ControllerParts ctl;
  if (auto f = get("controller")) parse_controller(*f, r, ctl);
  else error(entry_l, "a 'controller:' (in the scenario or the suite's defaults)", "(missing controller)");
  if (auto f = get("reference")) {
    t.reference_field = *f;
    parse_reference(*f, t);
  } else {
    error(entry_l, "a 'reference:' (in the scenario or the suite's defaults)", "(missing reference)");
  }
  // nominal load and flow from the plant card, then the disturbance schedule
  if (auto f = get("disturbance")) {
    parse_disturbance(*f, t);
  } else {
    parse_disturbance(Field{YAML::Node(), YAML::Node(YAML::NodeType::Map), entry.file, label + ".disturbance"}, t);
  }
  if (auto f = get("sensor_faults")) parse_sensor_faults(*f, t);
  if (auto f = get("can_faults")) parse_can_faults(*f, t);
  parse_criteria(all_layers(layers, "criteria"), t);
  parse_target_criteria(all_layers(layers, "criteria_by_target"), t);
  // The E2E check of contract frames stays on (e2e_errors_max, default 0) unless the scenario injects CAN faults
  // itself: a suite that drops it (`e2e_errors_max: null`) without can_faults is rejected.
  if (t.base.plan.can_faults.empty()) {
    for (const Field& layer : all_layers(layers, "criteria")) {
      if (!layer.value.IsMap()) continue;
      for (auto it = layer.value.begin(); it != layer.value.end(); ++it)
        if (it->first.IsScalar() && it->first.Scalar() == "e2e_errors_max" && it->second.IsNull())
          error(Field{it->first, it->second, layer.file, layer.path + ".e2e_errors_max"},
                "a count (the E2E check of contract frames can be relaxed, not switched off, unless the scenario "
                "injects CAN faults itself with can_faults)");
    }
    if (!t.base.criteria.e2e_errors_max) t.base.criteria.e2e_errors_max = 0;
    for (auto& [target, tc] : t.base.criteria_by_target)
      if (!tc.e2e_errors_max) tc.e2e_errors_max = 0;
  }
  if (auto f = get("expect")) {
    if (auto e = enumeration(*f, {"pass", "fail", "outside_certificate", "error"})) r.expect = static_cast<Expect>(*e);
  }
  parse_capabilities(layers, r);
  if (ctl.plugin_no_certificate) {  // certificate criteria need a certificate the plugin can declare
    std::set<std::string> crit;
    for (const auto& c : certificate_criteria_of(r.criteria, r.expect)) crit.insert(c);
    for (const auto& [target, tc] : r.criteria_by_target)
      for (const auto& c : certificate_criteria_of(tc, r.expect)) crit.insert(c);
    if (!crit.empty())
      error(*ctl.plugin_no_certificate, "a plugin that can declare a certificate (the scenario uses certificate criteria: " +
                                            join({crit.begin(), crit.end()}) + "; this library's table has no certificate function)");
  }
  if (ctl.profile) {  // with the criteria of every target the suite states
    std::string why = apply_controller_profile(*ctl.profile, r);
    for (auto it = r.criteria_by_target.begin(); why.empty() && it != r.criteria_by_target.end(); ++it) {
      RunSpec on_target = r;
      on_target.criteria = it->second;
      why = apply_controller_profile(*ctl.profile, on_target);
      if (!why.empty()) why += " (criteria_by_target." + it->first + ")";
    }
    if (!why.empty()) error(*ctl.profile_field, "a profile the scenario does not contradict (" + why + ")");
  }
  if (auto f = own.find("sweep"); f != own.end()) parse_sweep(f->second, t);
  if (auto f = own.find("search"); f != own.end()) {  // scenario_search.cpp
    if (t.sweep.kind != SweepKind::kNone) error(f->second, "either 'sweep:' or 'search:', not both", {}, true);
    else if (t.plant.ok) r.search = parse_search_block(f->second.value, *f->second.file, f->second.path, t.plant.params, r.plan.duration_s, diags);
  }
  t.valid = diags.size() == errors_before;
  templates_.push_back(std::move(t));
}

void Loader::parse_plant(const std::vector<FieldMap>& layers, Template& t, const Field& entry) {
  std::optional<Field> card;
  std::map<std::string, Field> overrides;  // merged key by key, innermost wins
  bool any = false;
  for (const auto& layer : layers) {
    auto it = layer.find("plant");
    if (it == layer.end()) continue;
    any = true;
    FieldMap m;
    if (!collect(it->second, {"card", "overrides"}, m)) continue;
    if (auto c = m.find("card"); c != m.end()) card = c->second;
    if (auto o = m.find("overrides"); o != m.end()) {
      FieldMap om;
      if (collect(o->second, {}, om))
        for (auto& [k, f] : om) overrides[k] = f;
    }
  }
  if (!any || !card) {
    error(entry, "a 'plant: {card: FILE}' (in the scenario or the suite's defaults)", "(missing plant card)");
    return;
  }
  auto rel = string(*card);
  if (!rel) return;
  PlantInfo& p = t.plant;
  p.path = resolve(*card->file, *rel);
  auto text = read_reference(*card, p.path, "plant card file");
  if (!text) return;
  p.text = std::move(*text);
  try {
    p.card = plant::parse_plant_card(p.text, p.path);
  } catch (const std::exception& e) {
    error(*card, std::string("a valid plant card: ") + e.what());
    return;
  }
  bool ok = true;
  for (const auto& [k, f] : overrides) {
    if (!f.value.IsScalar() || f.value.IsNull()) {
      error(f, "a scalar override value");
      ok = false;
      continue;
    }
    plant::PlantParams probe = p.card;
    try {
      plant::apply_overrides(probe, {{k, f.value.Scalar()}}, p.path);
    } catch (const std::exception& e) {
      error(f, std::string("an override the plant card accepts: ") + e.what());
      ok = false;
      continue;
    }
    p.overrides[k] = f.value.Scalar();
  }
  if (!ok) return;
  p.params = p.card;
  try {
    plant::apply_overrides(p.params, p.overrides, p.path);
  } catch (const std::exception& e) {
    error(overrides.begin()->second, std::string("overrides that together give a valid plant: ") + e.what());
    return;
  }
  for (const auto& [k, v] : p.overrides) t.base.plan.plant_overrides.push_back({k, v});
  t.base.plan.plant_card_yaml = p.text;
  t.base.plant_card_path = p.path;
  p.ok = true;
}

}  // namespace finhil::bench::detail
