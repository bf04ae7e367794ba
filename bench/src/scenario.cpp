// finhil::bench — scenario suite loader: parse, validate (collecting every error), inherit defaults, expand
// sweeps. No DDS. Plant cards are read and validated through finhil::plant's declared API.
#include "finhil/bench/scenario.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/bench/controller_profile.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>

#include "finhil/controller/design.hpp"  // the controller names and which of them read the tachometer
#include "finhil/controller/plugin.hpp"  // controller name plugin (the library is checked at validation)
#include "finhil/plant/plant_card.hpp"

namespace finhil::bench {

namespace {
namespace fs = std::filesystem;

constexpr double kDeg = std::numbers::pi / 180.0;

// ------------------------------------------------------------------------------------------------ helpers
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0u : 1u);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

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

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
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

std::uint64_t splitmix64(std::uint64_t& x) noexcept {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Deterministic uniform in [0, 1) from a 64-bit stream (same numbers on every platform).
struct Rng {
  std::uint64_t s;
  double uniform() noexcept { return static_cast<double>(splitmix64(s) >> 11) * 0x1.0p-53; }
};

// ------------------------------------------------------------------------------------------------ loader
struct Field {
  YAML::Node key;
  YAML::Node value;
  const std::string* file = nullptr;
  std::string path;
};
using FieldMap = std::map<std::string, Field>;

const std::vector<std::string> kSuiteKeys{"suite", "description", "defaults", "include", "scenarios"};
const std::vector<std::string> kScenarioKeys{
    "name",     "description", "plant",        "controller",    "reference",   "disturbance",
    "sensor_faults", "can_faults", "duration_s", "time_mode",   "control_period_s", "settle_time_s",
    "start_delay_s", "watchdog_s", "can_uri",   "seed",        "criteria",    "expect",
    "requires", "sweep", "compare_group", "search"};
// "plugin": a controller plugin (params library=PATH + its own; docs/controller-plugins.md)
// The controller names a scenario may give: the controller library's built-ins and `plugin` (issue 15).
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

struct PlantInfo {
  bool ok = false;
  std::string path;
  std::string text;
  plant::PlantParams card;    // as on file
  plant::PlantParams params;  // with the scenario's overrides
  std::map<std::string, std::string> overrides;
};

enum class SweepKind { kNone, kGrid, kMonteCarlo };
struct SweepAxis {
  std::string key;
  Field where;
  std::vector<double> values;          // grid
  std::vector<std::string> tokens;     // grid: per value "" or box_min/box_max
  double lo = 0.0, hi = 0.0;           // monte carlo uniform
  bool box = false;                    // monte carlo: sample the plant card's box
};
struct SweepSpec {
  SweepKind kind = SweepKind::kNone;
  std::vector<SweepAxis> axes;
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  bool seed_given = false;
};

struct Template {
  RunSpec base;
  PlantInfo plant;
  SweepSpec sweep;
  std::uint64_t base_seed = 0;
  Field reference_field;  // for per-run limit errors
  bool valid = true;
};

class Loader {
 public:
  std::vector<Diagnostic> diags;

  void error(const Field& f, const std::string& expected, const std::string& value_override = {},
             bool use_key_mark = false) {
    const YAML::Node& n = (use_key_mark && f.key.IsDefined()) ? f.key : f.value;
    error_node(n, f.file, f.path, value_override.empty() ? node_text(f.value) : value_override, expected);
  }
  void error_node(const YAML::Node& n, const std::string* file, const std::string& path, const std::string& value,
                  const std::string& expected) {
    Diagnostic d;
    d.file = file ? *file : std::string("?");
    if (n.IsDefined()) {
      const YAML::Mark m = n.Mark();
      if (!m.is_null()) {
        d.line = m.line + 1;
        d.column = m.column + 1;
      }
    }
    d.key = path;
    d.value = value;
    d.expected = expected;
    diags.push_back(std::move(d));
  }
  void error_at(const std::string& file, int line, int col, const std::string& path, const std::string& value,
                const std::string& expected) {
    diags.push_back(Diagnostic{file, line, col, path, value, expected});
  }

  const std::string* intern(const std::string& s) {
    files_.push_back(s);
    return &files_.back();
  }

  // Collect a mapping's entries; rejects non-maps, duplicate and unknown keys.
  bool collect(const Field& parent, const std::vector<std::string>& allowed, FieldMap& out) {
    if (!parent.value.IsMap()) {
      error(parent, "a mapping");
      return false;
    }
    for (auto it = parent.value.begin(); it != parent.value.end(); ++it) {
      Field f{it->first, it->second, parent.file, {}};
      const std::string k = it->first.IsScalar() ? it->first.Scalar() : node_text(it->first);
      f.path = parent.path.empty() ? k : parent.path + "." + k;
      if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        error_node(it->first, parent.file, f.path, k, "a known key: " + join(allowed) + suggestion(k, allowed));
        continue;
      }
      if (out.count(k)) {
        error_node(it->first, parent.file, f.path, k, "each key once (duplicate key)");
        continue;
      }
      out.emplace(k, std::move(f));
    }
    return true;
  }

  // ---- scalars
  std::optional<double> number(const Field& f) {
    if (!f.value.IsScalar() || f.value.Tag() == "!") {
      error(f, "a number");
      return std::nullopt;
    }
    const std::string& s = f.value.Scalar();
    double v = 0.0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc{} || r.ptr != s.data() + s.size()) {
      error(f, "a number");
      return std::nullopt;
    }
    if (!std::isfinite(v)) {
      error(f, "a finite number");
      return std::nullopt;
    }
    return v;
  }
  std::optional<double> number_in(const Field& f, double lo, bool lo_open, double hi, bool hi_open,
                                  const std::string& expected) {
    auto v = number(f);
    if (!v) return v;
    const bool bad = (lo_open ? !(*v > lo) : !(*v >= lo)) || (hi_open ? !(*v < hi) : !(*v <= hi));
    if (bad) {
      error(f, expected);
      return std::nullopt;
    }
    return v;
  }
  std::optional<double> positive(const Field& f) {
    return number_in(f, 0.0, true, HUGE_VAL, false, "a number > 0");
  }
  std::optional<double> non_negative(const Field& f) {
    return number_in(f, 0.0, false, HUGE_VAL, false, "a number >= 0");
  }
  std::optional<std::uint64_t> unsigned_int(const Field& f, std::uint64_t max = UINT64_MAX) {
    if (!f.value.IsScalar() || f.value.Tag() == "!") {
      error(f, "a non-negative integer");
      return std::nullopt;
    }
    std::string s = f.value.Scalar();
    int base = 10;
    if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
      base = 16;
      s = s.substr(2);
    }
    std::uint64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v, base);
    if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || s.empty()) {
      error(f, "a non-negative integer");
      return std::nullopt;
    }
    if (v > max) {
      error(f, "an integer <= " + std::to_string(max));
      return std::nullopt;
    }
    return v;
  }
  std::optional<bool> boolean(const Field& f) {
    if (f.value.IsScalar() && f.value.Tag() != "!") {
      const std::string& s = f.value.Scalar();
      if (s == "true" || s == "True" || s == "TRUE") return true;
      if (s == "false" || s == "False" || s == "FALSE") return false;
    }
    error(f, "true or false");
    return std::nullopt;
  }
  std::optional<std::string> string(const Field& f) {
    if (!f.value.IsScalar() || f.value.IsNull()) {
      error(f, "a string");
      return std::nullopt;
    }
    return f.value.Scalar();
  }
  std::optional<std::size_t> enumeration(const Field& f, const std::vector<std::string>& names) {
    auto s = string(f);
    if (!s) return std::nullopt;
    const auto it = std::find(names.begin(), names.end(), *s);
    if (it == names.end()) {
      error(f, one_of(names) + suggestion(*s, names));
      return std::nullopt;
    }
    return static_cast<std::size_t>(it - names.begin());
  }

  // ---- files and suites
  void load_file(const std::string& path, const std::vector<FieldMap>& defaults, std::vector<std::string>& chain,
                 const Field* from, Suite& suite, bool top);

 private:
  std::deque<std::string> files_;
  std::map<std::string, std::pair<std::string, int>> names_;  // scenario name → where first defined
  std::vector<Template> templates_;

 public:
  std::vector<Template>& templates() { return templates_; }
  void scenario(const Field& entry, const std::vector<FieldMap>& defaults, const std::string& suite_name);
  void expand(Template& t, Suite& suite);

 private:
  // parsing parts of a scenario
  void parse_plant(const std::vector<FieldMap>& layers, Template& t, const Field& entry);
  void parse_reference(const Field& f, Template& t);
  void parse_disturbance(const Field& f, Template& t);
  void parse_sensor_faults(const Field& f, Template& t);
  void parse_can_faults(const Field& f, Template& t);
  void parse_criteria(const std::vector<Field>& layers, Template& t);
  void parse_sweep(const Field& f, Template& t);
  void check_time(const Field& f, double t, double duration, bool allow_end);
  bool check_reference_limit(const RunSpec& r, const PlantInfo& p, const Field& where);
  std::optional<std::vector<std::pair<double, double>>> read_csv(const Field& f, const std::string& path);
};

fs::path dir_of(const std::string& file) {
  fs::path d = fs::path(file).parent_path();
  return d.empty() ? fs::path(".") : d;
}

std::string resolve(const std::string& file, const std::string& rel) {
  fs::path p(rel);
  if (p.is_absolute()) return p.lexically_normal().string();
  return (dir_of(file) / p).lexically_normal().string();
}

void Loader::load_file(const std::string& path, const std::vector<FieldMap>& defaults,
                       std::vector<std::string>& chain, const Field* from, Suite& suite, bool top) {
  std::error_code ec;
  const fs::path canon = fs::weakly_canonical(path, ec);
  const std::string key = ec ? path : canon.string();
  if (!fs::is_regular_file(path, ec)) {
    if (from)
      error(*from, "an existing, readable file (resolved to '" + path + "')");
    else
      error_at(path, 0, 0, "(file)", path, "an existing, readable suite file");
    return;
  }
  if (std::find(chain.begin(), chain.end(), key) != chain.end()) {
    error(*from, "a file that does not include itself (include cycle: " + join(chain, " -> ") + " -> " + key + ")");
    return;
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    error_at(path, e.mark.line + 1, e.mark.column + 1, "(syntax)", "", "valid YAML: " + e.msg);
    return;
  } catch (const YAML::Exception& e) {
    error_at(path, 0, 0, "(file)", path, std::string("a readable YAML file: ") + e.what());
    return;
  }
  const std::string* file = intern(path);
  chain.push_back(key);
  Field rootf{YAML::Node(), root, file, ""};
  FieldMap top_fields;
  if (!root.IsDefined() || root.IsNull()) {
    error_at(path, 1, 1, "(document)", "", "a mapping with 'scenarios:' (the file is empty)");
    chain.pop_back();
    return;
  }
  if (!collect(rootf, kSuiteKeys, top_fields)) {
    chain.pop_back();
    return;
  }
  if (top) {
    suite.path = path;
    suite.name = fs::path(path).stem().string();
    if (auto it = top_fields.find("suite"); it != top_fields.end()) {
      if (auto s = string(it->second)) suite.name = *s;
    }
    if (auto it = top_fields.find("description"); it != top_fields.end()) {
      if (auto s = string(it->second)) suite.description = *s;
    }
  } else {
    if (auto it = top_fields.find("suite"); it != top_fields.end()) (void)string(it->second);
  }
  std::vector<FieldMap> layers = defaults;
  if (auto it = top_fields.find("defaults"); it != top_fields.end()) {
    std::vector<std::string> allowed;
    for (const auto& k : kScenarioKeys)
      if (k != "name" && k != "sweep" && k != "search") allowed.push_back(k);
    FieldMap dm;
    if (it->second.value.IsMap()) {
      collect(it->second, allowed, dm);
    } else {
      error(it->second, "a mapping of scenario keys (" + join(allowed) + ")");
    }
    layers.push_back(std::move(dm));
  }
  auto include_one = [&](const Field& f) {
    auto s = string(f);
    if (!s) return;
    load_file(resolve(*file, *s), layers, chain, &f, suite, false);
  };
  if (auto it = top_fields.find("include"); it != top_fields.end()) {
    const Field& inc = it->second;
    if (inc.value.IsSequence()) {
      for (std::size_t i = 0; i < inc.value.size(); ++i)
        include_one(Field{YAML::Node(), inc.value[i], file, inc.path + "[" + std::to_string(i) + "]"});
    } else {
      include_one(inc);
    }
  }
  if (auto it = top_fields.find("scenarios"); it != top_fields.end()) {
    const Field& sc = it->second;
    if (!sc.value.IsSequence()) {
      error(sc, "a list of scenarios (each a mapping, or {include: FILE})");
    } else {
      for (std::size_t i = 0; i < sc.value.size(); ++i) {
        Field e{YAML::Node(), sc.value[i], file, "scenarios[" + std::to_string(i) + "]"};
        if (e.value.IsMap() && e.value["include"]) {
          FieldMap im;
          if (collect(e, {"include"}, im)) include_one(im.at("include"));
          continue;
        }
        scenario(e, layers, suite.name);
      }
    }
  } else if (top && !top_fields.count("include")) {
    error_node(root, file, "scenarios", "", "a 'scenarios:' list (or 'include:') in the suite file");
  }
  chain.pop_back();
}

// Merge layers (outermost defaults first, scenario last): a later layer replaces a key, except for the
// mapping keys `criteria` and `plant.overrides`, which merge key by key (handled by their parsers).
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
  if (plugin_no_certificate) {  // issue 15: certificate criteria need a certificate the plugin can declare
    if (const auto crit = certificate_criteria_of(r.criteria, r.expect); !crit.empty())
      error(*plugin_no_certificate, "a plugin that can declare a certificate (the scenario uses certificate criteria: " +
                                        join(crit) + "; this library's table has no certificate function)");
  }
  if (ctl_profile) {
    if (const std::string why = apply_controller_profile(*ctl_profile, r); !why.empty())
      error(*ctl_profile_field, "a profile the scenario does not contradict (" + why + ")");
  }
  if (auto f = own.find("sweep"); f != own.end()) parse_sweep(f->second, t);
  if (auto f = own.find("search"); f != own.end()) {  // issue 10: scenario_search.cpp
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

// ------------------------------------------------------------------------------------------------ reference
std::optional<std::vector<std::pair<double, double>>> Loader::read_csv(const Field& f, const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    error(f, "an existing, readable CSV file (resolved to '" + path + "')");
    return std::nullopt;
  }
  std::vector<std::pair<double, double>> rows;
  std::string line;
  int lineno = 0;
  bool header = false;
  double scale = kDeg;
  const std::size_t before = diags.size();
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      const auto a = c.find_first_not_of(" \t");
      const auto b = c.find_last_not_of(" \t");
      cells.push_back(a == std::string::npos ? std::string() : c.substr(a, b - a + 1));
    }
    if (!header) {
      header = true;
      if (cells.size() != 2 || cells[0] != "t_s" || (cells[1] != "value_deg" && cells[1] != "value_rad")) {
        error_at(path, lineno, 1, "header", line, "the header 't_s,value_deg' or 't_s,value_rad'");
        return std::nullopt;
      }
      scale = cells[1] == "value_deg" ? kDeg : 1.0;
      continue;
    }
    if (cells.size() != 2) {
      error_at(path, lineno, 1, "row", line, "two cells: t_s, value");
      continue;
    }
    double v[2];
    bool ok = true;
    int col = 1;
    for (int k = 0; k < 2; ++k) {
      const std::string& s = cells[static_cast<std::size_t>(k)];
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v[k]);
      if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || s.empty() || !std::isfinite(v[k])) {
        error_at(path, lineno, col, k == 0 ? "t_s" : "value", s, "a finite number");
        ok = false;
      }
      col += static_cast<int>(cells[static_cast<std::size_t>(k)].size()) + 1;
    }
    if (!ok) continue;
    if (v[0] < 0.0) {
      error_at(path, lineno, 1, "t_s", cells[0], "a time >= 0");
      continue;
    }
    if (!rows.empty() && !(v[0] > rows.back().first)) {
      error_at(path, lineno, 1, "t_s", cells[0], "strictly increasing times (previous " + fmt_double(rows.back().first) + ")");
      continue;
    }
    rows.emplace_back(v[0], v[1] * scale);
  }
  if (!header) {
    error_at(path, 1, 1, "header", "", "the header 't_s,value_deg' or 't_s,value_rad' (the file is empty)");
    return std::nullopt;
  }
  if (diags.size() != before) return std::nullopt;
  if (rows.size() < 2) {
    error_at(path, lineno, 1, "rows", std::to_string(rows.size()), "at least 2 data rows");
    return std::nullopt;
  }
  return rows;
}

void Loader::parse_reference(const Field& f, Template& t) {
  Reference& ref = t.base.plan.reference;
  FieldMap m;
  const std::vector<std::string> all{"kind",   "axis",  "amplitude_deg", "offset_deg", "frequency_hz",
                                     "frequency_end_hz", "phase_deg", "t_start_s", "ramp_s", "hold_s",
                                     "sweep_s", "file"};
  if (!collect(f, all, m)) return;
  auto kind_it = m.find("kind");
  if (kind_it == m.end()) {
    error(f, "a 'kind:' (" + one_of(kRefKinds) + ")", {}, true);
    return;
  }
  auto k = enumeration(kind_it->second, kRefKinds);
  if (!k) return;
  const std::string kind = kRefKinds[*k];
  static const std::map<std::string, std::pair<std::vector<std::string>, std::vector<std::string>>> spec{
      // kind: {required, optional}
      {"constant", {{}, {"offset_deg"}}},
      {"sine", {{"amplitude_deg", "frequency_hz"}, {"offset_deg", "phase_deg"}}},
      {"step", {{"amplitude_deg"}, {"offset_deg", "t_start_s"}}},
      {"chirp", {{"amplitude_deg", "frequency_hz", "frequency_end_hz", "sweep_s"}, {"offset_deg", "phase_deg", "t_start_s"}}},
      {"square", {{"amplitude_deg", "frequency_hz"}, {"offset_deg", "ramp_s"}}},
      {"trapezoid", {{"amplitude_deg", "ramp_s", "hold_s"}, {"offset_deg", "t_start_s"}}},
      {"piecewise", {{"file"}, {"offset_deg"}}},
  };
  const auto& [req, opt] = spec.at(kind);
  for (const auto& [key, fld] : m) {
    if (key == "kind" || key == "axis") continue;
    if (std::find(req.begin(), req.end(), key) == req.end() && std::find(opt.begin(), opt.end(), key) == opt.end()) {
      std::vector<std::string> ok = req;
      ok.insert(ok.end(), opt.begin(), opt.end());
      error_node(fld.key, fld.file, fld.path, key,
                 "a key of reference kind '" + kind + "': kind, axis" + (ok.empty() ? "" : ", " + join(ok)));
    }
  }
  for (const auto& key : req)
    if (!m.count(key)) error(f, "'" + key + "' (required for reference kind '" + kind + "')", "(missing " + key + ")", true);
  static const std::map<std::string, RefKind> kinds{
      {"constant", RefKind::kConstant}, {"sine", RefKind::kSine},       {"step", RefKind::kStep},
      {"chirp", RefKind::kChirp},       {"square", RefKind::kSquare},   {"trapezoid", RefKind::kTrapezoid},
      {"piecewise", RefKind::kTable}};
  ref.kind = kinds.at(kind);
  if (auto a = m.find("axis"); a != m.end()) {
    if (auto e = enumeration(a->second, {"fin", "motor"})) ref.axis = static_cast<RefAxis>(*e);
  }
  const double duration = t.base.plan.duration_s;
  auto num = [&](const char* key) -> const Field* {
    auto it = m.find(key);
    return it == m.end() ? nullptr : &it->second;
  };
  if (auto* x = num("amplitude_deg")) {
    if (auto v = number(*x)) ref.amplitude_rad = *v * kDeg;
  }
  if (auto* x = num("offset_deg")) {
    if (auto v = number(*x)) ref.offset_rad = *v * kDeg;
  }
  if (auto* x = num("phase_deg")) {
    if (auto v = number(*x)) ref.phase_rad = *v * kDeg;
  }
  if (auto* x = num("frequency_hz")) {
    if (auto v = positive(*x)) ref.frequency_hz = *v;
  }
  if (auto* x = num("frequency_end_hz")) {
    if (auto v = positive(*x)) ref.frequency_end_hz = *v;
  }
  if (auto* x = num("t_start_s")) {
    if (auto v = non_negative(*x)) {
      ref.t_start_s = *v;
      if (duration > 0.0) check_time(*x, *v, duration, false);
    }
  }
  if (auto* x = num("ramp_s")) {
    if (auto v = (kind == "square" ? non_negative(*x) : positive(*x))) ref.ramp_s = *v;
  }
  if (auto* x = num("hold_s")) {
    if (auto v = non_negative(*x)) ref.hold_s = *v;
  }
  if (auto* x = num("sweep_s")) {
    if (auto v = positive(*x)) ref.sweep_s = *v;
  }
  if (kind == "square" && ref.frequency_hz > 0.0 && ref.ramp_s > 0.25 / ref.frequency_hz)
    error(*num("ramp_s"), "an edge time <= a quarter period = " + fmt_double(0.25 / ref.frequency_hz) + " s");
  if (kind == "sine" || kind == "square" || kind == "chirp") {
    const double fmax = std::max(ref.frequency_hz, ref.frequency_end_hz);
    const double nyq = 0.5 / t.base.plan.control_period_s;
    if (fmax >= nyq) {
      const Field* x = num(ref.frequency_end_hz > ref.frequency_hz ? "frequency_end_hz" : "frequency_hz");
      if (x) error(*x, "a frequency below the control rate's Nyquist frequency " + fmt_double(nyq) + " Hz");
    }
  }
  if (auto* x = num("file")) {
    if (auto s = string(*x)) {
      const std::string path = resolve(*x->file, *s);
      if (auto rows = read_csv(*x, path)) {
        for (const auto& [tt, v] : *rows) {
          ref.table_t_s.push_back(tt);
          ref.table_value_rad.push_back(v);
        }
      }
    }
  }
}

bool Loader::check_reference_limit(const RunSpec& r, const PlantInfo& p, const Field& where) {
  if (!p.ok) return true;
  const double gear = p.params.gear();
  const double peak = controller::peak_abs_fin(r.plan.reference, gear);
  if (peak > p.params.theta_L_max * (1.0 + 1e-12)) {
    error(where,
          "a reference whose peak fin angle (" + fmt_double(peak / kDeg) + " deg) stays within the plant's theta_L_max = " +
              fmt_double(p.params.theta_L_max / kDeg) + " deg" +
              (r.plan.reference.axis == RefAxis::kMotor ? " (motor axis: fin = K1*K2*motor = " + fmt_double(gear) + "*motor)"
                                                        : ""),
          {}, false);
    return false;
  }
  return true;
}

// ------------------------------------------------------------------------------------------------ disturbance
void Loader::parse_disturbance(const Field& f, Template& t) {
  Plan& plan = t.base.plan;
  const PlantInfo& p = t.plant;
  const double duration = plan.duration_s;
  FieldMap m;
  if (!collect(f, {"load", "flow"}, m)) return;
  // load
  LoadSegment prev;
  if (p.ok) {
    prev.model = p.params.load.model == plant::LoadModel::kEq14 ? LoadModelKind::kEq14 : LoadModelKind::kEq15;
    prev.d = p.params.load.d;
  }
  prev.t_start_s = 0.0;
  std::vector<LoadSegment> segs;
  if (auto it = m.find("load"); it != m.end()) {
    const Field& lf = it->second;
    if (!lf.value.IsSequence()) {
      error(lf, "a list of load segments {t_start_s, model, d1..d5, extra_torque_nm}");
    } else {
      for (std::size_t i = 0; i < lf.value.size(); ++i) {
        Field sf{YAML::Node(), lf.value[i], lf.file, lf.path + "[" + std::to_string(i) + "]"};
        FieldMap sm;
        if (!collect(sf, {"t_start_s", "model", "d1", "d2", "d3", "d4", "d5", "extra_torque_nm"}, sm)) continue;
        LoadSegment s = prev;  // unspecified fields carry over from the previous segment
        if (auto x = sm.find("t_start_s"); x != sm.end()) {
          if (auto v = number(x->second)) {
            s.t_start_s = *v;
            if (duration > 0.0) check_time(x->second, *v, duration, false);
            if (!segs.empty() && !(*v > segs.back().t_start_s))
              error(x->second, "a start time after the previous segment's (" + fmt_double(segs.back().t_start_s) + " s)");
          }
        } else if (!segs.empty()) {
          error(sf, "a 't_start_s:' (required for every segment but the first)", "(missing t_start_s)");
        }
        if (auto x = sm.find("model"); x != sm.end()) {
          if (auto e = enumeration(x->second, {"eq14", "eq15"})) s.model = static_cast<LoadModelKind>(*e);
        }
        for (int d = 0; d < 5; ++d) {
          const std::string key = "d" + std::to_string(d + 1);
          if (auto x = sm.find(key); x != sm.end()) {
            if (auto v = number(x->second)) s.d[static_cast<std::size_t>(d)] = *v;
            if (d >= 2 && s.model == LoadModelKind::kEq14)
              error_node(x->second.key, x->second.file, x->second.path, key,
                         "only d1, d2 with load model eq14 (C_Q = d1 θ + d2 θ³); use model: eq15 for d3..d5");
          }
        }
        if (auto x = sm.find("extra_torque_nm"); x != sm.end()) {
          if (auto v = number(x->second)) s.extra_torque_nm = *v;
        }
        if (segs.empty() && s.t_start_s > 0.0) {
          LoadSegment nominal = prev;
          nominal.t_start_s = 0.0;
          segs.push_back(nominal);
        }
        segs.push_back(s);
        prev = s;
      }
    }
  }
  if (segs.empty()) segs.push_back(prev);
  plan.load = segs;
  // flow
  std::vector<FlowSegment> flows;
  const double U0 = p.ok ? p.params.load.U : 0.0;
  if (auto it = m.find("flow"); it != m.end()) {
    const Field& ff = it->second;
    if (!ff.value.IsSequence()) {
      error(ff, "a list of flow segments {t_start_s, u_mps, ramp_s}");
    } else {
      for (std::size_t i = 0; i < ff.value.size(); ++i) {
        Field sf{YAML::Node(), ff.value[i], ff.file, ff.path + "[" + std::to_string(i) + "]"};
        FieldMap sm;
        if (!collect(sf, {"t_start_s", "u_mps", "ramp_s"}, sm)) continue;
        FlowSegment s;
        if (auto x = sm.find("t_start_s"); x != sm.end()) {
          if (auto v = number(x->second)) {
            s.t_start_s = *v;
            if (duration > 0.0) check_time(x->second, *v, duration, false);
            if (!flows.empty() && !(*v > flows.back().t_start_s))
              error(x->second, "a start time after the previous segment's (" + fmt_double(flows.back().t_start_s) + " s)");
          }
        } else if (!flows.empty()) {
          error(sf, "a 't_start_s:' (required for every segment but the first)", "(missing t_start_s)");
        }
        if (auto x = sm.find("u_mps"); x != sm.end()) {
          if (auto v = non_negative(x->second)) s.u_mps = *v;
        } else {
          error(sf, "a 'u_mps:' (flow speed the segment ramps to)", "(missing u_mps)");
        }
        if (auto x = sm.find("ramp_s"); x != sm.end()) {
          if (auto v = non_negative(x->second)) {
            s.ramp_s = *v;
            if (duration > 0.0 && s.t_start_s + *v > duration + 1e-12)
              error(x->second, "a ramp that ends within the run (t_start_s + ramp_s <= " + fmt_double(duration) + " s)");
          }
        }
        if (flows.empty() && s.t_start_s > 0.0) flows.push_back(FlowSegment{0.0, U0, 0.0});
        flows.push_back(s);
      }
    }
  }
  if (flows.empty()) flows.push_back(FlowSegment{0.0, U0, 0.0});
  plan.flow = flows;
}

// ------------------------------------------------------------------------------------------------ faults
void Loader::parse_sensor_faults(const Field& f, Template& t) {
  if (!f.value.IsSequence()) {
    error(f, "a list of sensor faults {kind, t_start_s, t_end_s, ...}");
    return;
  }
  const std::vector<std::string> kinds{"tach_loss", "tach_stuck", "tach_noise_burst", "pot_stuck", "pot_noise_burst"};
  const std::map<std::string, std::string> value_key{{"tach_stuck", "value_radps"},
                                                     {"tach_noise_burst", "sigma_radps"},
                                                     {"pot_stuck", "value_deg"},
                                                     {"pot_noise_burst", "sigma_deg"}};
  const double duration = t.base.plan.duration_s;
  for (std::size_t i = 0; i < f.value.size(); ++i) {
    Field sf{YAML::Node(), f.value[i], f.file, f.path + "[" + std::to_string(i) + "]"};
    FieldMap m;
    if (!collect(sf, {"kind", "t_start_s", "t_end_s", "value_radps", "sigma_radps", "value_deg", "sigma_deg"}, m))
      continue;
    SensorFault s;
    auto k = m.find("kind");
    if (k == m.end()) {
      error(sf, "a 'kind:' (" + one_of(kinds) + ")", "(missing kind)");
      continue;
    }
    auto e = enumeration(k->second, kinds);
    if (!e) continue;
    const std::string kind = kinds[*e];
    s.kind = static_cast<SensorFaultKind>(*e);
    if (auto x = m.find("t_start_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        s.t_start_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, false);
      }
    } else {
      error(sf, "a 't_start_s:'", "(missing t_start_s)");
    }
    if (auto x = m.find("t_end_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        s.t_end_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, true);
        if (*v <= s.t_start_s) error(x->second, "an end time after t_start_s = " + fmt_double(s.t_start_s) + " s");
      }
    }
    const auto vk = value_key.find(kind);
    for (const auto& [key, fld] : m) {
      if (key == "kind" || key == "t_start_s" || key == "t_end_s") continue;
      if (vk == value_key.end() || key != vk->second)
        error_node(fld.key, fld.file, fld.path, key,
                   "a key of sensor fault '" + kind + "': kind, t_start_s, t_end_s" +
                       (vk == value_key.end() ? std::string() : ", " + vk->second));
    }
    if (vk != value_key.end()) {
      if (auto x = m.find(vk->second); x != m.end()) {
        const bool sigma = vk->second.rfind("sigma", 0) == 0;
        auto v = sigma ? non_negative(x->second) : number(x->second);
        if (v) s.value = vk->second.size() > 4 && vk->second.substr(vk->second.size() - 4) == "_deg" ? *v * kDeg : *v;
      } else {
        error(sf, "a '" + vk->second + ":' for sensor fault '" + kind + "'", "(missing " + vk->second + ")");
      }
    }
    t.base.plan.sensor_faults.push_back(s);
  }
}

void Loader::parse_can_faults(const Field& f, Template& t) {
  if (!f.value.IsSequence()) {
    error(f, "a list of CAN faults {kind, id, node, probability, delay_s, jitter_s, t_start_s, t_end_s}");
    return;
  }
  const std::vector<std::string> kinds{"drop", "delay", "corrupt", "repeat", "stuck", "babble", "bus_off"};
  const double duration = t.base.plan.duration_s;
  for (std::size_t i = 0; i < f.value.size(); ++i) {
    Field cf{YAML::Node(), f.value[i], f.file, f.path + "[" + std::to_string(i) + "]"};
    FieldMap m;
    if (!collect(cf, {"kind", "id", "node", "probability", "delay_s", "jitter_s", "t_start_s", "t_end_s"}, m)) continue;
    CanFault c;
    auto k = m.find("kind");
    if (k == m.end()) {
      error(cf, "a 'kind:' (" + one_of(kinds) + ")", "(missing kind)");
      continue;
    }
    auto e = enumeration(k->second, kinds);
    if (!e) continue;
    c.kind = static_cast<CanFaultKind>(*e);
    const std::string kind = kinds[*e];
    if (auto x = m.find("id"); x != m.end()) {
      if (x->second.value.IsScalar() && (x->second.value.Scalar() == "any" || x->second.value.Scalar() == "all")) {
        c.can_id = kAnyCanId;
      } else if (auto v = unsigned_int(x->second, 0x1FFFFFFFu)) {
        c.can_id = static_cast<std::uint32_t>(*v);
      }
    }
    if (auto x = m.find("node"); x != m.end()) {
      if (auto v = unsigned_int(x->second, 255)) c.node_id = static_cast<std::uint8_t>(*v);
    }
    const bool needs_p = kind == "drop" || kind == "corrupt" || kind == "repeat";
    if (auto x = m.find("probability"); x != m.end()) {
      if (!needs_p)
        error_node(x->second.key, x->second.file, x->second.path, "probability",
                   "no 'probability' for CAN fault '" + kind + "' (only drop, corrupt, repeat)");
      else if (auto v = number_in(x->second, 0.0, true, 1.0, false, "a probability in (0, 1]"))
        c.probability = *v;
    } else if (needs_p) {
      error(cf, "a 'probability:' in (0, 1] for CAN fault '" + kind + "'", "(missing probability)");
    }
    if (auto x = m.find("delay_s"); x != m.end()) {
      if (kind != "delay")
        error_node(x->second.key, x->second.file, x->second.path, "delay_s", "no 'delay_s' except for CAN fault 'delay'");
      else if (auto v = positive(x->second))
        c.delay_s = *v;
    } else if (kind == "delay") {
      error(cf, "a 'delay_s:' > 0 for CAN fault 'delay'", "(missing delay_s)");
    }
    if (auto x = m.find("jitter_s"); x != m.end()) {
      if (kind != "delay")
        error_node(x->second.key, x->second.file, x->second.path, "jitter_s", "no 'jitter_s' except for CAN fault 'delay'");
      else if (auto v = non_negative(x->second)) {
        c.jitter_s = *v;
        if (*v > c.delay_s) error(x->second, "a jitter <= delay_s = " + fmt_double(c.delay_s) + " s");
      }
    }
    if ((kind == "bus_off" || kind == "babble") && c.node_id == 0)
      error(cf, "a 'node:' in 1..255 for CAN fault '" + kind + "' (the node that " +
                    (kind == "bus_off" ? "goes bus-off" : "babbles") + ")",
            m.count("node") ? node_text(m.at("node").value) : "(missing node)");
    if (kind == "stuck" && c.can_id == kAnyCanId)
      error(cf, "an 'id:' for CAN fault 'stuck' (the frame whose payload freezes)", "(missing id)");
    if (auto x = m.find("t_start_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        c.t_start_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, false);
      }
    }
    if (auto x = m.find("t_end_s"); x != m.end()) {
      if (auto v = number(x->second)) {
        c.t_end_s = *v;
        if (duration > 0.0) check_time(x->second, *v, duration, true);
        if (*v <= c.t_start_s) error(x->second, "an end time after t_start_s = " + fmt_double(c.t_start_s) + " s");
      }
    }
    t.base.plan.can_faults.push_back(c);
  }
}

// ------------------------------------------------------------------------------------------------ criteria
namespace {
void drop_criterion(Criteria& c, const std::string& k) {
  if (k == "rms_fin_error_deg_max") c.rms_fin_error_deg_max.reset();
  else if (k == "peak_fin_error_deg_max") c.peak_fin_error_deg_max.reset();
  else if (k == "saturation_fraction_max") c.saturation_fraction_max.reset();
  else if (k == "deadline_misses_max") c.deadline_misses_max.reset();
  else if (k == "e2e_errors_max") c.e2e_errors_max.reset();
  else if (k == "entered_certificate") c.entered_certificate.reset();
  else c.more.erase(k);
}
}  // namespace

void Loader::parse_criteria(const std::vector<Field>& layers, Template& t) {
  Criteria& c = t.base.criteria;
  for (const Field& layer : layers) {  // outermost first; later layers override key by key
    FieldMap m;
    if (!collect(layer, kCriteriaKeys, m)) continue;
    for (const auto& [k, f] : m) {
      if (f.value.IsNull() && k != "margin_min") {  // `KEY: null` drops a criterion inherited from the defaults
        drop_criterion(c, k);
      } else if (k == "rms_fin_error_deg_max") {
        if (auto v = positive(f)) c.rms_fin_error_deg_max = *v;
      } else if (k == "peak_fin_error_deg_max") {
        if (auto v = positive(f)) c.peak_fin_error_deg_max = *v;
      } else if (k == "margin_min" && f.value.IsNull()) {
        c.margin_min.reset();
        c.margin_disabled = true;
      } else if (k == "margin_min") {
        c.margin_disabled = false;
        if (auto v = number_in(f, -HUGE_VAL, false, 1.0, true, "a margin < 1 (margin = 1 - sup sqrt(V/c))"))
          c.margin_min = *v;
      } else if (k == "saturation_fraction_max") {
        if (auto v = number_in(f, 0.0, false, 1.0, false, "a fraction in [0, 1]")) c.saturation_fraction_max = *v;
      } else if (k == "deadline_misses_max") {
        if (auto v = unsigned_int(f)) c.deadline_misses_max = *v;
      } else if (k == "e2e_errors_max") {
        if (auto v = unsigned_int(f)) c.e2e_errors_max = *v;
      } else if (k == "entered_certificate") {
        if (auto v = boolean(f)) c.entered_certificate = *v;
      } else if (k == "certified_bound_deg_max") {  // the fin-angle bound the design's certificate must prove
        if (auto v = positive(f)) c.more[k] = *v;
      } else if (k == "can_errors_max" || k == "watchdog_trips_max") {
        if (auto v = unsigned_int(f)) c.more[k] = static_cast<double>(*v);
      } else {
        if (auto v = non_negative(f)) c.more[k] = *v;
      }
    }
  }
}

// ------------------------------------------------------------------------------------------------ sweeps
void Loader::parse_sweep(const Field& f, Template& t) {
  FieldMap m;
  if (!collect(f, {"grid", "monte_carlo"}, m)) return;
  SweepSpec& s = t.sweep;
  if (m.size() != 1) {
    error(f, "exactly one of 'grid' or 'monte_carlo'");
    return;
  }
  auto valid_key = [&](const Field& kf, const std::string& key) -> bool {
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
    std::vector<std::string> opts = kSweepFixedKeys;
    opts.push_back("controller.<param>");
    opts.push_back("plant.<card key>");
    error_node(kf.key, kf.file, kf.path, key, "a sweep key: " + join(opts) + suggestion(key, kSweepFixedKeys));
    return false;
  };
  auto is_box_key = [](const std::string& key) { return key == "U" || (key.size() == 2 && key[0] == 'd'); };
  if (auto g = m.find("grid"); g != m.end()) {
    s.kind = SweepKind::kGrid;
    if (!g->second.value.IsMap() || g->second.value.size() == 0) {
      error(g->second, "a non-empty mapping {key: [values...]}");
      return;
    }
    std::size_t total = 1;
    for (auto it = g->second.value.begin(); it != g->second.value.end(); ++it) {
      const std::string key = it->first.Scalar();
      Field kf{it->first, it->second, g->second.file, g->second.path + "." + key};
      if (!valid_key(kf, key)) continue;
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
          if ((key == "pot_noise" || key == "tach_noise" || key == "U") && *v < 0.0) {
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
      total *= std::max<std::size_t>(1, ax.values.size());
      s.axes.push_back(std::move(ax));
    }
    if (total > 10000) error(g->second, "a grid of at most 10000 runs", std::to_string(total) + " runs");
  }
  if (auto mc = m.find("monte_carlo"); mc != m.end()) {
    s.kind = SweepKind::kMonteCarlo;
    FieldMap mm;
    if (!collect(mc->second, {"samples", "seed", "vary"}, mm)) return;
    if (auto x = mm.find("samples"); x != mm.end()) {
      if (auto v = unsigned_int(x->second, 10000)) {
        if (*v == 0)
          error(x->second, "a sample count >= 1");
        else
          s.samples = static_cast<std::size_t>(*v);
      }
    } else {
      error(mc->second, "a 'samples:' count (1..10000)", "(missing samples)", true);
    }
    if (auto x = mm.find("seed"); x != mm.end()) {
      if (auto v = unsigned_int(x->second)) {
        s.seed = *v;
        s.seed_given = true;
      }
    }
    auto vary = mm.find("vary");
    if (vary == mm.end()) {
      error(mc->second, "a 'vary:' mapping {key: {uniform: [lo, hi]} | box}", "(missing vary)", true);
      return;
    }
    if (!vary->second.value.IsMap() || vary->second.value.size() == 0) {
      error(vary->second, "a non-empty mapping {key: {uniform: [lo, hi]} | box}");
      return;
    }
    for (auto it = vary->second.value.begin(); it != vary->second.value.end(); ++it) {
      const std::string key = it->first.Scalar();
      Field kf{it->first, it->second, vary->second.file, vary->second.path + "." + key};
      if (!valid_key(kf, key)) continue;
      SweepAxis ax;
      ax.key = key;
      ax.where = kf;
      if (it->second.IsScalar() && it->second.Scalar() == "box") {
        if (!is_box_key(key)) {
          error(kf, "{uniform: [lo, hi]} ('box' only for d1..d5 and U)");
          continue;
        }
        ax.box = true;
        s.axes.push_back(std::move(ax));
        continue;
      }
      FieldMap dm;
      if (!it->second.IsMap()) {
        error(kf, "a distribution {uniform: [lo, hi]} or 'box'");
        continue;
      }
      if (!collect(kf, {"uniform"}, dm)) continue;
      auto u = dm.find("uniform");
      if (u == dm.end()) {
        error(kf, "a distribution {uniform: [lo, hi]}");
        continue;
      }
      if (!u->second.value.IsSequence() || u->second.value.size() != 2) {
        error(u->second, "[lo, hi]: two numbers");
        continue;
      }
      Field lo{YAML::Node(), u->second.value[0], kf.file, u->second.path + "[0]"};
      Field hi{YAML::Node(), u->second.value[1], kf.file, u->second.path + "[1]"};
      auto a = number(lo);
      auto b = number(hi);
      if (!a || !b) continue;
      if (!(*a <= *b)) {
        error(u->second, "lo <= hi");
        continue;
      }
      if ((key == "pot_noise" || key == "tach_noise" || key == "U") && *a < 0.0) {
        error(lo, "a lower bound >= 0 for '" + key + "'");
        continue;
      }
      if (key == "frequency_hz" && *a <= 0.0) {
        error(lo, "a lower bound > 0 for 'frequency_hz'");
        continue;
      }
      ax.lo = *a;
      ax.hi = *b;
      s.axes.push_back(std::move(ax));
    }
  }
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

}  // namespace

// ------------------------------------------------------------------------------------------------ public
double Suite::total_simulated_s() const noexcept {
  double s = 0.0;
  for (const auto& r : runs) s += r.plan.duration_s;
  return s;
}

std::string Diagnostic::message() const {
  std::string s = file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + key + ": ";
  if (!value.empty()) s += "got '" + value + "', ";
  s += "expected " + expected;
  return s;
}

namespace {
std::string all_messages(const std::vector<Diagnostic>& d) {
  std::string s = std::to_string(d.size()) + (d.size() == 1 ? " error" : " errors") + " in scenario suite:";
  for (const auto& x : d) s += "\n  " + x.message();
  return s;
}
}  // namespace

ScenarioError::ScenarioError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(all_messages(diagnostics)), diags_(std::move(diagnostics)) {}

const std::vector<std::string>& known_controllers() { return kControllers; }
const std::vector<std::string>& known_capabilities() { return kCapabilities; }
const std::vector<std::string>& known_criteria() { return kCriteriaKeys; }

std::uint64_t fnv1a64(const std::string& s) noexcept {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

namespace {
Suite load_one(Loader& L, const std::string& path) {
  Suite suite;
  std::vector<std::string> chain;
  L.templates().clear();
  L.load_file(path, {}, chain, nullptr, suite, true);
  for (auto& t : L.templates()) {
    if (!t.valid) continue;
    L.expand(t, suite);
  }
  for (const auto& t : L.templates()) suite.scenarios.push_back(t.base.plan.scenario);
  if (L.diags.empty() && suite.runs.empty() && !L.templates().empty())
    L.error_at(path, 1, 1, "scenarios", "", "at least one run");
  // Report in reading order: files in order of first appearance, then line and column.
  std::vector<std::string> order;
  for (const auto& d : L.diags)
    if (std::find(order.begin(), order.end(), d.file) == order.end()) order.push_back(d.file);
  auto rank = [&](const Diagnostic& d) {
    return std::make_tuple(std::find(order.begin(), order.end(), d.file) - order.begin(), d.line, d.column);
  };
  std::stable_sort(L.diags.begin(), L.diags.end(),
                   [&](const Diagnostic& a, const Diagnostic& b) { return rank(a) < rank(b); });
  return suite;
}
}  // namespace

Suite load_suite(const std::string& path) {
  Loader L;
  Suite s = load_one(L, path);
  if (!L.diags.empty()) throw ScenarioError(std::move(L.diags));
  return s;
}

std::vector<Suite> load_suites(const std::vector<std::string>& paths) {
  std::vector<Suite> out;
  std::vector<Diagnostic> all;
  for (const auto& p : paths) {
    Loader L;
    Suite s = load_one(L, p);
    all.insert(all.end(), L.diags.begin(), L.diags.end());
    out.push_back(std::move(s));
  }
  if (!all.empty()) throw ScenarioError(std::move(all));
  return out;
}

}  // namespace finhil::bench
