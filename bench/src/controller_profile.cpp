// finhil::bench — controller profiles: load, validate, apply to a run (see controller_profile.hpp).
#include "finhil/bench/controller_profile.hpp"

#include "yaml_checker.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>


namespace finhil::bench {

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kBuiltins{"pid", "robust_full_state", "robust_output", "robust_observer"};

std::string fmt(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

using Checker = detail::YamlChecker<ControllerProfileError>;

/// YAML → JSON (numbers stay numbers, true/false/null stay themselves).
json to_json_value(const YAML::Node& n) {
  if (n.IsMap()) {
    json o = json::object();
    for (const auto& kv : n) o[kv.first.as<std::string>()] = to_json_value(kv.second);
    return o;
  }
  if (n.IsSequence()) {
    json a = json::array();
    for (const auto& e : n) a.push_back(to_json_value(e));
    return a;
  }
  if (!n.IsDefined() || n.IsNull()) return nullptr;
  const std::string& s = n.Scalar();
  if (n.Tag() != "!") {  // unquoted: number / bool
    char* end = nullptr;
    const double d = std::strtod(s.c_str(), &end);
    if (!s.empty() && end == s.c_str() + s.size()) return d;
    if (s == "true") return true;
    if (s == "false") return false;
  }
  return s;
}

/// The declared certificate: the form of design.json's certificate block (docs/records.md), which the reporter
/// scores exactly as a derived one. Checks the parts the reporter needs; everything else passes through.
void check_certificate(Checker& C, const YAML::Node& n, json& cert) {
  cert = to_json_value(n);
  C.keys(n, "certificate",
         {"kind", "method", "origin", "state", "M", "c", "bound_motor_deg", "bound_fin_deg", "intersample_peak_fin_deg",
          "entry_time_s", "assumptions", "note"});
  std::string kind;
  if (!C.text(n["kind"], "certificate.kind", kind) || kind != "sampled_ellipsoid")
    C.error(n["kind"].IsDefined() ? n["kind"] : n, "certificate.kind", kind, "sampled_ellipsoid");
  std::string origin = "declared";
  if (C.text(n["origin"], "certificate.origin", origin) && origin != "declared")
    C.error(n["origin"], "certificate.origin", origin, "declared (a profile states a claim; only finhil derives)");
  cert["origin"] = "declared";
  const YAML::Node M = n["M"];
  bool m_ok = M.IsSequence() && M.size() == 2 && M[0].IsSequence() && M[1].IsSequence() && M[0].size() == 2 &&
              M[1].size() == 2;
  double m[2][2] = {{0, 0}, {0, 0}};
  if (m_ok) {
    for (std::size_t i = 0; i < 2 && m_ok; ++i)
      for (std::size_t j = 0; j < 2 && m_ok; ++j) {
        try {
          m[i][j] = M[i][j].as<double>();
        } catch (const YAML::Exception&) {
          m_ok = false;
        }
      }
  }
  if (!m_ok) {
    C.error(M.IsDefined() ? M : n, "certificate.M", M.IsScalar() ? M.Scalar() : "", "a 2x2 matrix [[m11, m12], [m21, m22]]");
  } else if (std::abs(m[0][1] - m[1][0]) > 1e-9 * std::max(std::abs(m[0][1]), 1e-300) + 1e-300 || m[0][0] <= 0.0 ||
             m[0][0] * m[1][1] - m[0][1] * m[1][0] <= 0.0) {
    C.error(M, "certificate.M", "[[" + fmt(m[0][0]) + ", " + fmt(m[0][1]) + "], [" + fmt(m[1][0]) + ", " +
                                    fmt(m[1][1]) + "]]",
            "a symmetric positive definite matrix");
  }
  double c = 0.0;
  if (!n["c"].IsDefined()) C.error(n, "certificate.c", "", "the level c > 0 of the set x~'Mx~ <= c");
  else (void)C.number(n["c"], "certificate.c", c, 0.0, 1e300, true);
  if (n["state"].IsDefined()) {
    const json st = cert["state"];
    if (st != json::array({"theta_m_err_rad", "omega_m_err_radps"}))
      C.error(n["state"], "certificate.state", st.dump(), "[theta_m_err_rad, omega_m_err_radps]");
  } else {
    cert["state"] = json::array({"theta_m_err_rad", "omega_m_err_radps"});
  }
  if (!cert.contains("method")) cert["method"] = "declared";
  if (!cert.contains("note")) cert["note"] = "declared by the controller's owner in its profile: declared, not derived";
}

std::string stem_of(const std::string& origin) {
  const fs::path p(origin);
  return p.has_stem() ? p.stem().string() : origin;
}

}  // namespace

const char* to_string(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::kBuiltin: return "builtin";
    case ControllerKind::kPlugin: return "plugin";
    case ControllerKind::kExternal: return "external";
  }
  return "unknown";
}

ControllerProfile parse_controller_profile(const std::string& yaml_text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ControllerProfileError(origin + ":" + std::to_string(e.mark.line + 1) + ":" +
                                 std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
  Checker C(origin);
  ControllerProfile p;
  if (!root.IsMap()) {
    C.error(root, "(document)", root.IsScalar() ? root.Scalar() : "", "a map of controller profile keys");
    C.finish();
  }
  C.keys(root, "", {"schema", "name", "description", "kind", "controller", "params", "library", "bus",
                    "uses_tachometer", "time_modes", "lockstep", "prerun", "certificate"});
  std::string schema;
  if (C.text(root["schema"], "schema", schema) && schema != "finhil.controller/1")
    C.error(root["schema"], "schema", schema, "finhil.controller/1");
  p.name = stem_of(origin);
  (void)C.text(root["name"], "name", p.name);
  (void)C.text(root["description"], "description", p.description);
  std::string kind;
  if (!C.text(root["kind"], "kind", kind)) {
    C.error(root, "kind", "", "builtin, plugin or external (required)");
  } else if (kind == "builtin") {
    p.kind = ControllerKind::kBuiltin;
  } else if (kind == "plugin") {
    p.kind = ControllerKind::kPlugin;
  } else if (kind == "external") {
    p.kind = ControllerKind::kExternal;
  } else {
    C.error(root["kind"], "kind", kind, "builtin, plugin or external");
  }
  const auto only_for = [&](const char* key, ControllerKind k, const char* why) {
    if (root[key].IsDefined() && p.kind != k)
      C.error(root[key], key, root[key].IsScalar() ? root[key].Scalar() : "(a map)",
              std::string("no entry for kind ") + to_string(p.kind) + " (" + why + ")");
  };
  only_for("controller", ControllerKind::kBuiltin, "the builtin controller's name");
  only_for("library", ControllerKind::kPlugin, "the plugin's shared library");
  for (const char* k : {"bus", "uses_tachometer", "time_modes", "lockstep", "prerun", "certificate"})
    only_for(k, ControllerKind::kExternal, "an external controller's bus behaviour");
  if (root["params"].IsDefined() && p.kind == ControllerKind::kExternal)
    C.error(root["params"], "params", "(a map)", "no entry for kind external (the bench does not configure it)");

  // builtin / plugin
  if (p.kind == ControllerKind::kBuiltin) {
    if (!C.text(root["controller"], "controller", p.controller)) {
      C.error(root, "controller", "", "the builtin controller's name (" + join(kBuiltins) + ")");
    } else if (std::find(kBuiltins.begin(), kBuiltins.end(), p.controller) == kBuiltins.end()) {
      C.error(root["controller"], "controller", p.controller, "one of: " + join(kBuiltins));
    }
  }
  if (p.kind == ControllerKind::kPlugin) {
    std::string lib;
    if (!C.text(root["library"], "library", lib)) {
      C.error(root, "library", "", "the plugin's shared library (a path, relative to the profile)");
    } else {
      const fs::path lp(lib);
      p.library = lp.is_absolute() || origin.empty() ? lib : (fs::path(origin).parent_path() / lp).lexically_normal().string();
      if (p.library.empty()) p.library = lib;
    }
  }
  if (C.map(root["params"], "params")) {
    for (const auto& kv : root["params"]) {
      const auto k = kv.first.as<std::string>();
      if (!kv.second.IsScalar() || kv.second.IsNull()) {
        C.error(kv.second, "params." + k, "(not a scalar)", "a scalar parameter value (number, string or bool)");
        continue;
      }
      if (p.kind == ControllerKind::kPlugin && k == "library") {
        C.error(kv.first, "params.library", k, "the top-level key 'library:'");
        continue;
      }
      p.params.push_back({k, kv.second.Scalar()});
    }
    std::sort(p.params.begin(), p.params.end(), [](const KeyValue& a, const KeyValue& b) { return a.key < b.key; });
  }

  // external
  if (p.kind == ControllerKind::kExternal) {
    std::string bus;
    if (C.text(root["bus"], "bus", bus) && bus != "slot") {
      // the grammar is hil_io's (bus_uri.hpp); the bench opens it and names it on failure
      if (bus.rfind("udp://", 0) == 0 || (bus.rfind("socketcan:", 0) == 0 && bus.size() > 10)) p.bus = bus;
      else C.error(root["bus"], "bus", bus, "slot, socketcan:IFACE or udp://GROUP:PORT?iface=ADDR");
    }
    (void)C.boolean(root["uses_tachometer"], "uses_tachometer", p.uses_tachometer);
    const YAML::Node tm = root["time_modes"];
    if (tm.IsDefined()) {
      if (!tm.IsSequence() || tm.size() == 0) {
        C.error(tm, "time_modes", tm.IsScalar() ? tm.Scalar() : "", "a non-empty list of lockstep, realtime");
      } else {
        p.lockstep = p.realtime = false;
        for (const auto& e : tm) {
          const std::string v = e.IsScalar() ? e.Scalar() : "";
          if (v == "lockstep") p.lockstep = true;
          else if (v == "realtime") p.realtime = true;
          else C.error(e, "time_modes[]", v, "lockstep or realtime");
        }
      }
    }
    const YAML::Node ls = root["lockstep"];
    if (C.map(ls, "lockstep")) {
      C.keys(ls, "lockstep", {"answer_deadline_s"});
      (void)C.number(ls["answer_deadline_s"], "lockstep.answer_deadline_s", p.answer_deadline_s, 0.0, 60.0, true);
    }
    const YAML::Node pr = root["prerun"];
    if (C.map(pr, "prerun")) {
      C.keys(pr, "prerun", {"window_s"});
      if (C.number(pr["window_s"], "prerun.window_s", p.prerun_window_s, 0.0, 60.0, true) && p.prerun_window_s < 0.25)
        C.error(pr["window_s"], "prerun.window_s", pr["window_s"].Scalar(),
                ">= 0.25 s (at least two periods of the 10 Hz HB_CONTROLLER heartbeat)");
    }
    if (C.map(root["certificate"], "certificate")) {
      json cert;
      check_certificate(C, root["certificate"], cert);
      p.certificate = cert;
    }
  }
  C.finish();
  return p;
}

ControllerProfile load_controller_profile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ControllerProfileError(path + ": cannot open the controller profile");
  std::stringstream ss;
  ss << in.rdbuf();
  ControllerProfile p = parse_controller_profile(ss.str(), path);
  p.path = path;
  return p;
}

ControllerProfile resolve_controller_profile(const std::string& name_or_path, const std::string& config_dir) {
  std::error_code ec;
  if (fs::is_regular_file(name_or_path, ec)) return load_controller_profile(name_or_path);
  std::string dir = config_dir;
  if (dir.empty()) {
    const char* env = std::getenv("FINHIL_CONFIG_DIR");
    dir = env != nullptr && *env != '\0' ? env : "config";
  }
  const fs::path candidate = fs::path(dir) / "controllers" / (name_or_path + ".yaml");
  if (fs::is_regular_file(candidate, ec)) return load_controller_profile(candidate.string());
  throw ControllerProfileError(name_or_path + ": no such controller profile (neither a file nor " +
                               candidate.string() + ")");
}

std::vector<std::string> certificate_criteria_of(const Criteria& c, Expect expect) {
  std::vector<std::string> v;
  if (c.entered_certificate) v.push_back("entered_certificate");
  if (c.margin_min) v.push_back("margin_min");
  for (const char* k : {"certified_bound_deg_max", "entry_time_s_max"})
    if (c.more.count(k) != 0U) v.push_back(k);
  if (expect == Expect::kOutsideCertificate) v.push_back("expect: outside_certificate");
  return v;
}

std::string apply_controller_profile(const ControllerProfile& p, RunSpec& run) {
  RunControllerProfile& cp = run.controller_profile;
  cp = {};
  cp.name = p.name;
  cp.path = p.path;
  cp.kind = to_string(p.kind);
  const std::string who = "controller profile '" + p.name + "'" + (p.path.empty() ? "" : " (" + p.path + ")");
  switch (p.kind) {
    case ControllerKind::kBuiltin:
      run.plan.controller.name = p.controller;
      run.plan.controller.params = p.params;
      if (p.controller == "robust_full_state") {
        auto& caps = run.requires_caps;
        if (std::find(caps.begin(), caps.end(), "tachometer") == caps.end()) caps.push_back("tachometer");
        std::sort(caps.begin(), caps.end());
      }
      return "";
    case ControllerKind::kPlugin: {
      run.plan.controller.name = "plugin";
      std::vector<KeyValue> params = p.params;
      params.push_back({"library", p.library});
      std::sort(params.begin(), params.end(), [](const KeyValue& a, const KeyValue& b) { return a.key < b.key; });
      run.plan.controller.params = params;
      return "";
    }
    case ControllerKind::kExternal: break;
  }
  cp.bus = p.bus;
  cp.answer_deadline_s = p.answer_deadline_s;
  cp.prerun_window_s = p.prerun_window_s;
  cp.uses_tachometer = p.uses_tachometer;
  if (p.certificate) cp.certificate_json = p.certificate->dump();
  run.plan.controller.name = "external";
  run.plan.controller.params = {{"answer_deadline_s", fmt(p.answer_deadline_s)}, {"profile", p.name}};
  if (p.uses_tachometer) {
    auto& caps = run.requires_caps;
    if (std::find(caps.begin(), caps.end(), "tachometer") == caps.end()) caps.push_back("tachometer");
    std::sort(caps.begin(), caps.end());
  }
  const bool lockstep = run.plan.time_mode == TimeMode::kLockstep;
  if (lockstep && !p.lockstep)
    return "scenario '" + run.plan.scenario + "' runs lockstep, but " + who + " does not follow SYNC (time_modes)";
  if (!lockstep && !p.realtime)
    return "scenario '" + run.plan.scenario + "' runs in real time, but " + who + " declares lockstep only (time_modes)";
  if (!p.certificate) {
    const auto crit = certificate_criteria_of(run.criteria, run.expect);
    if (!crit.empty())
      return "scenario '" + run.plan.scenario + "' uses certificate criteria (" + join(crit) + ") but " + who +
             " declares no certificate (an external controller has no derived one; add a 'certificate:' block or "
             "drop the criteria)";
  }
  return "";
}

json external_design_json(const RunSpec& run, double gear, double u_c_max_V) {
  const RunControllerProfile& cp = run.controller_profile;
  json d;
  d["controller"] = "external";
  d["kind"] = "external";
  d["profile"] = cp.name;
  d["control_period_s"] = run.plan.control_period_s;
  d["plant"] = {{"gear", gear}, {"u_c_max", u_c_max_V}};
  d["uses_tachometer"] = cp.uses_tachometer;
  if (!cp.certificate_json.empty()) {
    d["certificate"] = json::parse(cp.certificate_json);
  } else {
    d["certificate"] = {{"kind", "none"},
                        {"note", "external controller: no derived certificate, none declared in its profile"}};
  }
  d["note"] = "an external controller under test (docs/controller-contract.md): finhil did not design it";
  return d;
}

}  // namespace finhil::bench
