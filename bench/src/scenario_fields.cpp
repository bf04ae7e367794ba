// finhil::bench — the scenario loader's fields: helpers, key tables, file paths and layering (scenario_loader.hpp).
#include "scenario_loader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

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
    "requires", "sweep", "compare_group", "search", "criteria_by_target"};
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
                                             "observer_rms_error_deg_max", "observer_peak_error_deg_max",
                                             "e2e_timeouts_max",          "loop_latency_ms_max"};
const std::vector<std::string> kCriteriaKeys = [] {
  std::vector<std::string> v{"rms_fin_error_deg_max", "peak_fin_error_deg_max", "margin_min",
                             "saturation_fraction_max", "deadline_misses_max", "e2e_errors_max",
                             "entered_certificate"};
  v.insert(v.end(), kMoreCriteria.begin(), kMoreCriteria.end());
  return v;
}();
// The actuator profile kinds (bench::ActuatorKind) a suite may state criteria for.
const std::vector<std::string> kCriteriaTargets{"emulator", "external"};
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

// ------------------------------------------------------------------------------------------------ file access
ReadResult read_regular_file(const std::string& path, std::uintmax_t cap) {
  ReadResult r;
  // O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused below as not a regular file).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    r.problem = std::string("cannot open: ") + std::strerror(errno);
    return r;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    r.problem = "not a regular file";
    return r;
  }
  if (static_cast<std::uintmax_t>(st.st_size) > cap) {
    ::close(fd);
    r.problem = "larger than the " + std::to_string(cap >> 20) + " MiB limit (" + std::to_string(st.st_size) + " bytes)";
    return r;
  }
  std::string text;
  text.resize(static_cast<std::size_t>(st.st_size));
  std::size_t have = 0;
  while (have < text.size()) {
    const ssize_t n = ::read(fd, text.data() + have, text.size() - have);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    have += static_cast<std::size_t>(n);
  }
  ::close(fd);
  text.resize(have);
  r.ok = true;
  r.text = std::move(text);
  return r;
}

std::vector<fs::path> reference_roots(const std::string& top_file, const std::vector<std::string>& allow_outside) {
  std::vector<fs::path> roots;
  auto add = [&](const fs::path& p) {
    std::error_code ec;
    if (p.empty() || !fs::is_directory(p, ec)) return;
    const fs::path c = fs::weakly_canonical(p, ec);
    if (!ec) roots.push_back(c);
  };
  add(dir_of(top_file));
  const char* env = std::getenv("FINHIL_CONFIG_DIR");
  add(env != nullptr && *env != '\0' ? fs::path(env) : fs::path("config"));
  // finhil's own tree: the nearest ancestor of the executable's directory (up to 3 levels) with config/plant/ and
  // scenarios/ — the source tree of a build (build/bin/finhil) or an install prefix.
  std::error_code ec, probe;
  fs::path d = fs::read_symlink("/proc/self/exe", ec).parent_path();
  for (int up = 0; !ec && up < 3 && !d.empty(); ++up, d = d.parent_path()) {
    if (fs::is_directory(d / "config" / "plant", probe) && fs::is_directory(d / "scenarios", probe)) {
      add(d);
      break;
    }
    if (fs::is_directory(d / "share" / "finhil" / "config" / "plant", probe)) {  // cmake --install's layout
      add(d / "share" / "finhil");
      break;
    }
  }
  for (const auto& a : allow_outside) add(a);
  return roots;
}

bool inside_roots(const std::vector<fs::path>& roots, const std::string& path) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(path, ec);
  if (ec) return false;
  for (const auto& r : roots) {
    auto a = r.begin(), b = c.begin();
    for (; a != r.end() && b != c.end() && *a == *b; ++a, ++b) {
    }
    if (a == r.end() || (std::next(a) == r.end() && a->empty())) return true;
  }
  return false;
}

bool Loader::check_reference(const Field& f, const std::string& path, const std::string& what) {
  if (!inside_roots(roots, path)) {
    error(f, what + " inside the suite's directory tree, finhil's own tree or its config directory (resolved to '" + path +
                 "'; --allow-outside DIR permits another tree)");
    return false;
  }
  return true;
}

std::optional<std::string> Loader::read_reference(const Field& f, const std::string& path, const std::string& what) {
  if (!check_reference(f, path, what)) return std::nullopt;
  ReadResult rr = read_regular_file(path, kMaxInputFileBytes);
  if (!rr.ok) {
    error(f, "an existing, readable " + what + " (resolved to '" + path + "': " + rr.problem + ")");
    return std::nullopt;
  }
  return std::move(rr.text);
}

bool Loader::check_document(const YAML::Node& root, const std::string* file, const std::string& path) {
  std::size_t nodes = 0;
  bool ok = true;
  // Iterative walk (no recursion depth to exhaust); aliases count once per use, so an alias bomb ends at the cap.
  std::vector<YAML::Node> todo{root};
  while (!todo.empty() && ok) {
    const YAML::Node n = todo.back();
    todo.pop_back();
    if (++nodes > kMaxYamlNodes) {
      error_at(path, 1, 1, "(document)", std::to_string(kMaxYamlNodes) + "+ nodes",
               "a document of at most " + std::to_string(kMaxYamlNodes) + " nodes (aliases expanded)");
      return false;
    }
    if (n.IsScalar()) {
      if (n.Scalar().find('\0') != std::string::npos) {
        error_node(n, file, "(scalar)", "\\0", "a scalar without NUL bytes");
        ok = false;
      }
    } else if (n.IsSequence()) {
      for (std::size_t i = n.size(); i-- > 0;) todo.push_back(n[i]);
    } else if (n.IsMap()) {
      for (auto it = n.begin(); it != n.end(); ++it) {
        todo.push_back(it->second);
        todo.push_back(it->first);
      }
    }
  }
  return ok;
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

namespace finhil::bench {
const std::vector<std::string>& known_criteria_targets() { return detail::kCriteriaTargets; }
}  // namespace finhil::bench
