#pragma once
// finhil::bench — controller profiles (config/controllers/*.yaml, docs/controller-contract.md §Profiles): which
// controller a suite tests. Pure: YAML text in, validated struct out (file:line:col messages, like actuator
// profiles); apply_controller_profile() maps a profile onto a run.
//
//   kind builtin   one of finhil's controllers by name + params (what `controller: {name, params}` does)
//   kind plugin    a shared library loaded by finhil-controller: controller name `plugin`, params
//                  `library=PATH` + the plugin's own params
//   kind external  the bench starts no controller: whatever answers on the bus as the Controller node (an ECU
//                  on SocketCAN, any process on the udp bus). In lockstep it must answer AMP_CMD(k) within
//                  `lockstep.answer_deadline_s` of SYNC(k); a declared certificate can come from the profile.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

enum class ControllerKind : std::uint8_t { kBuiltin, kPlugin, kExternal };
[[nodiscard]] const char* to_string(ControllerKind k) noexcept;  ///< "builtin" | "plugin" | "external"

struct ControllerProfile {
  std::string name;  ///< `name:` (defaults to the file stem)
  std::string path;  ///< file it came from ("" for parse_controller_profile of a string)
  std::string description;
  ControllerKind kind = ControllerKind::kBuiltin;
  std::string controller;          ///< builtin: pid | robust_full_state | robust_output | robust_observer
  std::vector<KeyValue> params;    ///< builtin / plugin parameters, sorted by key
  std::string library;             ///< plugin: the shared library (resolved against the profile's folder)
  // external
  std::string bus;                  ///< "" = the bench's per-slot bus; else a CAN URI (socketcan:… | udp://…)
  bool uses_tachometer = true;      ///< the controller needs TACH (capability negotiation)
  bool lockstep = true;             ///< it follows SYNC (lockstep runs); false: real-time runs only
  bool realtime = true;             ///< it runs on its own clock (real-time runs)
  double answer_deadline_s = 0.2;   ///< lockstep: AMP_CMD(k) within this wall time after SYNC(k)
  double prerun_window_s = 1.0;     ///< pre-run: a fresh HB_CONTROLLER within this, no AMP_CMD enable before
  std::optional<nlohmann::json> certificate;  ///< declared certificate (design.json form, origin declared)
};

/// A profile that does not parse or validate, or a run it contradicts. what(): "FILE:LINE:COL: KEY: got 'VALUE',
/// expected …" (one line per problem).
class ControllerProfileError : public std::runtime_error {
 public:
  explicit ControllerProfileError(const std::string& what) : std::runtime_error(what) {}
};

[[nodiscard]] ControllerProfile load_controller_profile(const std::string& path);
[[nodiscard]] ControllerProfile parse_controller_profile(const std::string& yaml_text, const std::string& origin);
/// `--controller-profile NAME_OR_PATH`: an existing file, else config/controllers/NAME.yaml under config_dir
/// (default FINHIL_CONFIG_DIR, else ./config).
[[nodiscard]] ControllerProfile resolve_controller_profile(const std::string& name_or_path,
                                                           const std::string& config_dir = "");

/// The certificate criteria (they need a certificate: derived, or declared by the profile).
[[nodiscard]] std::vector<std::string> certificate_criteria_of(const Criteria& c, Expect expect);

/// Maps the profile onto the run (controller name + params, the run's profile reference, implied
/// capabilities). Returns "" or why the run contradicts the profile (a certificate criterion without a
/// declared certificate for an external controller; a time mode it does not support).
[[nodiscard]] std::string apply_controller_profile(const ControllerProfile& p, RunSpec& run);

/// design.json of an external controller's run: kind external, the plant's gear / u_c_max from the card, the
/// declared certificate (origin declared) or {"kind": "none"}.
[[nodiscard]] nlohmann::json external_design_json(const RunSpec& run, double gear, double u_c_max_V);

}  // namespace finhil::bench
