// finhil::bench — the scenario loader's fields: helpers, key tables, file paths and layering (scenario_loader.hpp).
#include "scenario_loader.hpp"

#include "finhil/controller/design.hpp"  // the controller names
#include "finhil/controller/plugin.hpp"  // controller name plugin

namespace finhil::bench::detail {


std::string suggestion(const std::string& bad, const std::vector<std::string>& options) {
  std::string best;
  std::size_t best_d = 1000;
  for (const auto& o : options) {
    const std::size_t d = edit_distance(bad, o);
    if (d < best_d) {
      best_d = d;
      best = o;
    }
  }
  if (!best.empty() && best_d <= std::max<std::size_t>(2, bad.size() / 3)) return " (did you mean '" + best + "'?)";
  return {};
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) s += sep;
    s += v[i];
  }
  return s;
}

std::string one_of(const std::vector<std::string>& v) { return "one of: " + join(v, " | "); }

std::string fmt_double(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string node_text(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "";
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e.SetMapFormat(YAML::Flow);
  e.SetSeqFormat(YAML::Flow);
  e << n;
  std::string s = e.c_str();
  std::replace(s.begin(), s.end(), '\n', ' ');
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}


// ------------------------------------------------------------------------------------------------ key tables
const std::vector<std::string> kSuiteKeys{"suite", "description", "defaults", "include", "scenarios"};
const std::vector<std::string> kScenarioKeys{
    "name",     "description", "plant",        "controller",    "reference",   "disturbance",
    "sensor_faults", "can_faults", "duration_s", "time_mode",   "control_period_s", "settle_time_s",
    "start_delay_s", "watchdog_s", "can_uri",   "seed",        "criteria",    "expect",
    "requires", "sweep", "compare_group", "search"};
// "plugin": a controller plugin (params library=PATH + its own; docs/controller-plugins.md)
// The controller names a scenario may give: the controller library's built-ins and `plugin`.
const std::vector<std::string> kControllers = [] {
  std::vector<std::string> v = controller::controller_names();
  v.emplace_back(controller::kPluginControllerName);
  return v;
}();
const std::vector<std::string> kCapabilities{"tachometer", "load_rig", "lockstep", "sensor_faults", "ground_truth"};
const std::vector<std::string> kMoreCriteria{"certified_bound_deg_max",   "entry_time_s_max",
                                             "rms_motor_error_deg_max",
                                             "peak_motor_error_deg_max",  "u_rms_V_max",
                                             "u_peak_V_max",              "can_errors_max",
                                             "watchdog_trips_max",        "lateness_p99_us_max",
                                             "lateness_max_us_max",       "bus_load_percent_max",
                                             "observer_rms_error_deg_max", "observer_peak_error_deg_max"};
const std::vector<std::string> kCriteriaKeys = [] {
  std::vector<std::string> v{"rms_fin_error_deg_max", "peak_fin_error_deg_max", "margin_min",
                             "saturation_fraction_max", "deadline_misses_max", "e2e_errors_max",
                             "entered_certificate"};
  v.insert(v.end(), kMoreCriteria.begin(), kMoreCriteria.end());
  return v;
}();
const std::vector<std::string> kRefKinds{"constant", "sine", "step", "chirp", "square", "trapezoid", "piecewise"};
const std::vector<std::string> kSweepFixedKeys{"d1", "d2", "d3", "d4", "d5", "U", "pot_noise", "tach_noise",
                                               "amplitude_deg", "offset_deg", "frequency_hz"};

fs::path dir_of(const std::string& file) {
  fs::path d = fs::path(file).parent_path();
  return d.empty() ? fs::path(".") : d;
}

std::string resolve(const std::string& file, const std::string& rel) {
  fs::path p(rel);
  if (p.is_absolute()) return p.lexically_normal().string();
  return (dir_of(file) / p).lexically_normal().string();
}

std::optional<Field> pick(const std::vector<FieldMap>& layers, const std::string& key) {
  for (auto it = layers.rbegin(); it != layers.rend(); ++it) {
    if (auto f = it->find(key); f != it->end()) return f->second;
  }
  return std::nullopt;
}
std::vector<Field> all_layers(const std::vector<FieldMap>& layers, const std::string& key) {
  std::vector<Field> v;
  for (const auto& l : layers)
    if (auto f = l.find(key); f != l.end()) v.push_back(f->second);
  return v;
}

void set_kv(std::vector<KeyValue>& kvs, const std::string& key, const std::string& value) {
  for (auto& kv : kvs)
    if (kv.key == key) {
      kv.value = value;
      return;
    }
  kvs.push_back({key, value});
  std::sort(kvs.begin(), kvs.end(), [](const KeyValue& a, const KeyValue& b) { return a.key < b.key; });
}

}  // namespace finhil::bench::detail
