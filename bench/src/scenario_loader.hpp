#pragma once
// Private to finhil::bench: the scenario loader's shared parts — fields (a YAML node with its file and key path),
// the key tables, the per-scenario template and the Loader class. Its methods live in the scenario_*.cpp files,
// one concern each: scenario_fields.cpp (scalars, key tables, layering), scenario.cpp (files, includes, the public
// API), scenario_entry.cpp (one scenario: timing, controller, plant), scenario_parts.cpp (reference and CSV
// tables, disturbance, faults, criteria), scenario_sweep.cpp (grid / Monte Carlo expansion).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "finhil/bench/controller_profile.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::bench::detail {
namespace fs = std::filesystem;

inline constexpr double kDeg = std::numbers::pi / 180.0;

// ------------------------------------------------------------------------------------------------ helpers
/// ", "-joined list, and "one of: a | b | c".
std::string join(const std::vector<std::string>& v, const char* sep = ", ");
std::string one_of(const std::vector<std::string>& v);
/// " (did you mean 'x'?)" for the nearest option, or "".
std::string suggestion(const std::string& bad, const std::vector<std::string>& options);
/// Shortest round-trip text of a double.
std::string fmt_double(double v);
/// A node as one line of flow YAML (≤ 60 characters), for messages.
std::string node_text(const YAML::Node& n);

inline std::uint64_t splitmix64(std::uint64_t& x) noexcept {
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

// ------------------------------------------------------------------------------------------------ key tables
extern const std::vector<std::string> kSuiteKeys;
extern const std::vector<std::string> kScenarioKeys;
extern const std::vector<std::string> kControllers;
extern const std::vector<std::string> kCapabilities;
extern const std::vector<std::string> kMoreCriteria;
extern const std::vector<std::string> kCriteriaKeys;
extern const std::vector<std::string> kCriteriaTargets;  // the keys of `criteria_by_target:`
extern const std::vector<std::string> kRefKinds;
extern const std::vector<std::string> kSweepFixedKeys;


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
  LoadOptions opts;
  std::vector<fs::path> roots;  ///< canonical trees file references may resolve into (reference_roots)
  /// `path` lies in one of the roots; else an error at `f` naming `what` and the resolved path.
  bool check_reference(const Field& f, const std::string& path, const std::string& what);
  /// The text of a referenced file: inside the roots, a regular file, at most kMaxInputFileBytes.
  std::optional<std::string> read_reference(const Field& f, const std::string& path, const std::string& what);
  /// A loaded document has no NUL byte in any scalar and at most kMaxYamlNodes nodes.
  bool check_document(const YAML::Node& root, const std::string* file, const std::string& path);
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
  struct ControllerParts {
    std::optional<ControllerProfile> profile;  // `controller: {profile: FILE}` (docs/controller-contract.md)
    std::optional<Field> profile_field;
    std::optional<Field> plugin_no_certificate;  // controller name plugin whose library cannot declare one
  };
  std::string parse_name(const FieldMap& own, const Field& entry_l, const Field& entry, RunSpec& r);
  void parse_timing(const std::vector<FieldMap>& layers, const Field& entry_l, RunSpec& r);
  void check_can_uri(const Field& f, const std::string& uri);
  void parse_controller(const Field& f, RunSpec& r, ControllerParts& out);
  bool check_plugin(const Field& pf, const std::string& path, ControllerParts& out);
  void parse_capabilities(const std::vector<FieldMap>& layers, RunSpec& r);
  void parse_plant(const std::vector<FieldMap>& layers, Template& t, const Field& entry);
  void parse_reference(const Field& f, Template& t);
  void parse_disturbance(const Field& f, Template& t);
  void parse_sensor_faults(const Field& f, Template& t);
  void parse_can_faults(const Field& f, Template& t);
  void parse_criteria(const std::vector<Field>& layers, Template& t);
  void parse_criteria_layer(const Field& layer, Criteria& c);
  void parse_target_criteria(const std::vector<Field>& layers, Template& t);
  void parse_sweep(const Field& f, Template& t);
  bool valid_sweep_key(const Field& kf, const std::string& key, const Template& t);
  void parse_grid(const Field& g, Template& t);
  void parse_monte_carlo(const Field& mc, Template& t);
  void parse_mc_axis(const Field& kf, const std::string& key, SweepSpec& s);
  void check_time(const Field& f, double t, double duration, bool allow_end);
  bool check_reference_limit(const RunSpec& r, const PlantInfo& p, const Field& where);
  std::optional<std::vector<std::pair<double, double>>> read_csv(const Field& f, const std::string& path);
};

/// A file's text, read only when it is a regular file of at most `cap` bytes (a FIFO or device is refused
/// without blocking). `problem` says why not.
struct ReadResult {
  bool ok = false;
  std::string text;
  std::string problem;
};
ReadResult read_regular_file(const std::string& path, std::uintmax_t cap);
/// The canonical trees a suite's file references may resolve into: the top suite file's directory, finhil's
/// config directory ($FINHIL_CONFIG_DIR or ./config), finhil's own tree (the source tree or install prefix of the
/// running executable) and `allow_outside`.
std::vector<fs::path> reference_roots(const std::string& top_file, const std::vector<std::string>& allow_outside);
/// The canonical form of `path` (symlinks resolved) lies in one of `roots`.
bool inside_roots(const std::vector<fs::path>& roots, const std::string& path);

fs::path dir_of(const std::string& file);
/// `rel` relative to the directory of `file` (absolute paths unchanged), normalised.
std::string resolve(const std::string& file, const std::string& rel);
/// The last layer (defaults → scenario) that has `key`, and every layer's `key` in order.
std::optional<Field> pick(const std::vector<FieldMap>& layers, const std::string& key);
std::vector<Field> all_layers(const std::vector<FieldMap>& layers, const std::string& key);
/// Set (or add, keeping the list sorted by key) one key=value.
void set_kv(std::vector<KeyValue>& kvs, const std::string& key, const std::string& value);

}  // namespace finhil::bench::detail
