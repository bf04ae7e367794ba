#pragma once
// Private to finhil::bench: the YAML field checker the profile loaders share (actuator and controller profiles).
// It collects every problem as "FILE:LINE:COL: KEY: got 'VALUE', expected WHAT" and throws them all at the end.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace finhil::bench::detail {

inline std::string fmt_g6(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

/// Collects every problem; throws Error (constructed from the joined messages) at the end.
template <class Error>
class YamlChecker {
 public:
  explicit YamlChecker(std::string origin) : origin_(std::move(origin)) {}
  void error(const YAML::Node& at, const std::string& key, const std::string& got, const std::string& expected) {
    int line = 0, col = 0;
    if (at.IsDefined() && at.Mark().line >= 0) {
      line = at.Mark().line + 1;
      col = at.Mark().column + 1;
    }
    std::ostringstream m;
    m << origin_ << ':' << line << ':' << col << ": " << key << ": got '" << got << "', expected " << expected;
    errors_.push_back(m.str());
  }
  void error(const std::string& key, const std::string& got, const std::string& expected) {
    errors_.push_back(origin_ + ": " + key + ": got '" + got + "', expected " + expected);
  }
  void finish() const {
    if (errors_.empty()) return;
    std::string all;
    for (const auto& e : errors_) {
      if (!all.empty()) all += '\n';
      all += e;
    }
    throw Error(all);
  }
  [[nodiscard]] bool ok() const { return errors_.empty(); }

  /// Reject keys of map `n` that are not in `allowed`.
  void keys(const YAML::Node& n, const std::string& path, const std::vector<std::string>& allowed) {
    if (!n.IsMap()) return;
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) {  // a mapping or list as a key ({[a]: 1}): never a known key
        error(kv.first, path.empty() ? "(key)" : path + ".(key)", "(not a scalar)", "a key name");
        continue;
      }
      const std::string& k = kv.first.Scalar();
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        error(kv.first, path.empty() ? k : path + "." + k, k, "one of: " + list);
      }
    }
  }
  bool number(const YAML::Node& n, const std::string& key, double& out, double lo, double hi, bool lo_open = false) {
    if (!n.IsDefined() || n.IsNull()) return false;
    double v = 0.0;
    bool parsed = n.IsScalar();
    if (parsed) {
      try {
        v = n.as<double>();
      } catch (const YAML::Exception&) {
        parsed = false;
      }
    }
    const std::string got = n.IsScalar() ? n.Scalar() : "(not a scalar)";
    const std::string range = std::string(lo_open ? "(" : "[") + fmt_g6(lo) + ", " + fmt_g6(hi) + "]";
    if (!parsed || !std::isfinite(v)) {
      error(n, key, got, "a number in " + range);
      return false;
    }
    if (v > hi || v < lo || (lo_open && v == lo)) {
      error(n, key, got, "a number in " + range);
      return false;
    }
    out = v;
    return true;
  }
  bool boolean(const YAML::Node& n, const std::string& key, bool& out) {
    if (!n.IsDefined() || n.IsNull()) return false;
    try {
      out = n.as<bool>();
      return true;
    } catch (const YAML::Exception&) {
      error(n, key, n.IsScalar() ? n.Scalar() : "(not a scalar)", "true or false");
      return false;
    }
  }
  bool text(const YAML::Node& n, const std::string& key, std::string& out) {
    if (!n.IsDefined() || n.IsNull()) return false;
    if (!n.IsScalar()) {
      error(n, key, "(not a scalar)", "a string");
      return false;
    }
    if (n.Scalar().find('\0') != std::string::npos) {
      error(n, key, "\\0", "a string without NUL bytes");
      return false;
    }
    out = n.Scalar();
    return true;
  }
  bool map(const YAML::Node& n, const std::string& key) {
    if (!n.IsDefined() || n.IsNull()) return false;
    if (!n.IsMap()) {
      error(n, key, n.IsScalar() ? n.Scalar() : "(a list)", "a map");
      return false;
    }
    return true;
  }

 private:
  std::string origin_;
  std::vector<std::string> errors_;
};

}  // namespace finhil::bench::detail
