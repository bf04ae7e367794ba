// finhil::bench — one scenario entry of a suite: timing, seed, controller (name, params or profile), expect,
// capabilities, and its plant card with overrides (scenario_loader.hpp).
#include "scenario_loader.hpp"

#include <fstream>
#include <set>
#include <sstream>

#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/controller/design.hpp"  // which controllers read the tachometer
#include "finhil/controller/plugin.hpp"  // controller name plugin (the library is checked at validation)
#include "finhil/plant/plant_card.hpp"

namespace finhil::bench::detail {

void Loader::check_time(const Field& f, double t, double duration, bool allow_end) {
  const bool ok = allow_end ? (t >= 0.0 && t <= duration) : (t >= 0.0 && t < duration);
  if (!ok)
    error(f, std::string("a time within the run: 0 <= t ") + (allow_end ? "<= " : "< ") + fmt_double(duration) +
                 " s (duration_s)");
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
    if (n && n.IsScalar()) entry_l.path = entry.path + "(" + n.Scalar() + ")";
  }
  if (!collect(entry_l, kScenarioKeys, own)) return;
  r.source_file = *entry.file;
  r.source_line = entry.value.Mark().is_null() ? 0 : entry.value.Mark().line + 1;
  r.plan.suite = suite_name;
  // name
  std::string label = entry.path;
  if (auto it = own.find("name"); it != own.end()) {
    if (auto s = string(it->second)) {
      const std::string& n = *s;
      const bool ok_chars = !n.empty() && std::isalnum(static_cast<unsigned char>(n[0])) &&
                            std::all_of(n.begin(), n.end(), [](char c) {
                              return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
                            });
      if (!ok_chars) {
        error(it->second, "a name of letters, digits, '_', '-', '.' starting with a letter or digit");
      } else if (auto prev = names_.find(n); prev != names_.end()) {
        error(it->second, "a unique scenario name (already defined at " + prev->second.first + ":" +
                              std::to_string(prev->second.second) + ")");
      } else {
        names_[n] = {*entry.file, r.source_line};
      }
      r.plan.scenario = n;
      label = entry.path + "(" + n + ")";
    }
  } else {
    error(entry_l, "a 'name:' key in every scenario", "(missing name)");
  }
  // re-label own fields' paths with the scenario name for readable messages
  for (auto& [k, f] : own) f.path = label + "." + k;
  std::vector<FieldMap> layers = defaults;
  layers.push_back(own);
  auto get = [&](const std::string& k) { return pick(layers, k); };

  if (auto f = get("description")) {
    if (auto s = string(*f)) r.description = *s;
  }
  // timing
  double duration = 0.0;
  bool have_duration = false;
  if (auto f = get("duration_s")) {
    if (auto v = positive(*f)) {
      duration = *v;
      have_duration = true;
    }
  } else {
    error(entry_l, "a 'duration_s:' (in the scenario or the suite's defaults)", "(missing duration_s)");
  }
  r.plan.duration_s = duration;
  if (auto f = get("time_mode")) {
    if (auto e = enumeration(*f, {"lockstep", "realtime"})) r.plan.time_mode = static_cast<TimeMode>(*e);
  }
  if (auto f = get("control_period_s")) {
    if (auto v = positive(*f)) {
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
    if (auto v = non_negative(*f)) r.plan.start_delay_s = *v;
  }
  if (auto f = get("watchdog_s")) {
    if (auto v = positive(*f)) r.plan.watchdog_s = *v;
  }
  if (auto f = get("can_uri")) {
    if (auto s = string(*f)) r.plan.can_uri = *s;
  }
  if (auto f = get("compare_group")) {
    if (auto s = string(*f)) r.compare_group = *s;
  }
  if (auto f = get("seed")) {
    if (auto v = unsigned_int(*f)) {
      t.base_seed = *v;
    }
  } else {
    t.base_seed = fnv1a64(r.plan.scenario);
  }
  // plant
  parse_plant(layers, t, entry_l);
  // controller
  std::optional<ControllerProfile> ctl_profile;  // `controller: {profile: FILE}` (docs/controller-contract.md)
  std::optional<Field> ctl_profile_field;
  std::optional<Field> plugin_no_certificate;  // controller name plugin whose library cannot declare one
  if (auto f = get("controller")) {
    FieldMap cm;
    if (collect(*f, {"name", "params", "profile"}, cm)) {
      if (auto pf = cm.find("profile"); pf != cm.end()) {
        ctl_profile_field = pf->second;
        if (cm.count("name") != 0U || cm.count("params") != 0U) {
          error(pf->second, "either 'profile:' or 'name:'/'params:' in a controller, not both");
        } else if (auto path = string(pf->second)) {
          const std::filesystem::path pp(*path);
          const std::string resolved =
              pp.is_absolute() ? *path : (std::filesystem::path(*pf->second.file).parent_path() / pp).string();
          try {
            ctl_profile = load_controller_profile(resolved);
          } catch (const std::exception& e) {
            error(pf->second, std::string("a valid controller profile: ") + e.what());
          }
        }
      } else if (auto n = cm.find("name"); n != cm.end()) {
        if (auto e = enumeration(n->second, kControllers)) r.plan.controller.name = kControllers[*e];
      } else {
        error(*f, "a 'name:' (" + one_of(kControllers) + ")", {}, true);
      }
      bool library_given = false;  // controller name plugin: params.library
      if (auto p = cm.find("params"); p != cm.end()) {
        FieldMap pm;
        if (collect(p->second, {}, pm)) {
          for (const auto& [k, pf] : pm) {
            if (!pf.value.IsScalar() || pf.value.IsNull()) {
              error(pf, "a scalar design parameter value (number, string or bool)");
              continue;
            }
            std::string v = pf.value.Scalar();
            if (r.plan.controller.name == "plugin" && k == "library") {  // relative to the file that says it
              const std::filesystem::path lp(v);
              if (!lp.is_absolute() && pf.file != nullptr)
                v = (std::filesystem::path(*pf.file).parent_path() / lp).lexically_normal().string();
              library_given = true;
              std::error_code ec;
              if (!std::filesystem::is_regular_file(v, ec)) {
                error(pf, "an existing controller plugin shared library (resolved to " + v + ")");
                continue;
              }
#ifdef FINHIL_BENCH_CHECKS_PLUGINS
              try {  // entry symbol, ABI version, function table (no create: its params are checked at arm)
                if (!::finhil::controller::check_plugin_library(v).exports_certificate) plugin_no_certificate = pf;
              } catch (const std::exception& e) {
                error(pf, std::string("a finhil controller plugin: ") + e.what());
                continue;
              }
#endif
            }
            r.plan.controller.params.push_back({k, v});
          }
        }
      }
      if (r.plan.controller.name == "plugin" &&
!library_given && cm.count("name") != 0U)
        error(cm.find("name")->second, "params.library: the plugin's shared library (controller name plugin)", {}, true);
    }
  } else {
    error(entry_l, "a 'controller:' (in the scenario or the suite's defaults)", "(missing controller)");
  }
  // reference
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
  if (auto f = get("expect")) {
    if (auto e = enumeration(*f, {"pass", "fail", "outside_certificate", "error"})) r.expect = static_cast<Expect>(*e);
  }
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
  // implied capabilities (docs/scenarios.md)
  {
    controller::ParamMap pm;
    for (const auto& kv : r.plan.controller.params) pm[kv.key] = kv.value;
    try {
      if (controller::needs_tachometer(r.plan.controller.name, pm)) caps.insert("tachometer");
    } catch (const std::exception& e) {
      if (auto f = get("controller")) error(*f, std::string("controller params its design accepts: ") + e.what());
    }
  }
  if (r.plan.time_mode == TimeMode::kLockstep) caps.insert("lockstep");
  if (!r.plan.sensor_faults.empty()) caps.insert("sensor_faults");
  for (const auto& sf : r.plan.sensor_faults)
    if (sf.kind == SensorFaultKind::kTachLoss || sf.kind == SensorFaultKind::kTachStuck ||
        sf.kind == SensorFaultKind::kTachNoiseBurst)
      caps.insert("tachometer");
  if (r.expect == Expect::kOutsideCertificate) caps.insert("ground_truth");
  r.requires_caps.assign(caps.begin(), caps.end());
  if (plugin_no_certificate) {  // certificate criteria need a certificate the plugin can declare
    if (const auto crit = certificate_criteria_of(r.criteria, r.expect); !crit.empty())
      error(*plugin_no_certificate, "a plugin that can declare a certificate (the scenario uses certificate criteria: " +
                                        join(crit) + "; this library's table has no certificate function)");
  }
  if (ctl_profile) {
    if (const std::string why = apply_controller_profile(*ctl_profile, r); !why.empty())
      error(*ctl_profile_field, "a profile the scenario does not contradict (" + why + ")");
  }
  if (auto f = own.find("sweep"); f != own.end()) parse_sweep(f->second, t);
  if (auto f = own.find("search"); f != own.end()) {  // scenario_search.cpp
    if (t.sweep.kind != SweepKind::kNone) error(f->second, "either 'sweep:' or 'search:', not both", {}, true);
    else if (t.plant.ok) r.search = parse_search_block(f->second.value, *f->second.file, f->second.path, t.plant.params, r.plan.duration_s, diags);
  }

  t.valid = diags.size() == errors_before;
  templates_.push_back(std::move(t));
  (void)defaults;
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
  std::ifstream in(p.path);
  std::error_code ec;
  if (!in || !fs::is_regular_file(p.path, ec)) {
    error(*card, "an existing, readable plant card file (resolved to '" + p.path + "')");
    return;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  p.text = ss.str();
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
