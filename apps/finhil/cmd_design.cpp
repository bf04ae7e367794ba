// finhil design — print every derived quantity of a controller design (human table or design.json).
// Same code path as the controller node: finhil::controller::make_design + design_to_json.
#include <iostream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "finhil/certificate_cache/file_store.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/plant/plant_card.hpp"
#include "subcommand.hpp"

namespace {

std::map<std::string, std::string> parse_kv(const std::vector<std::string>& items, const char* what) {
  std::map<std::string, std::string> m;
  for (const auto& s : items) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw finhil::controller::DesignError(std::string(what) + " '" + s + "': expected key=value");
    m[s.substr(0, eq)] = s.substr(eq + 1);
  }
  return m;
}

struct Opts {
  std::string plant, controller;
  std::vector<std::string> params, sets;
  bool json = false, no_cache = false;
  double period = 1e-3;
  std::string ref_kind = "sine", ref_axis = "fin";
  double ref_amp_deg = 5.0, ref_freq = 3.0, ref_offset_deg = 0.0;
};

const finhil::cli::Registrar reg{
    "design", "Compute and print a controller design (gains, P, certificate, SPR check)", [](CLI::App& app) {
      auto o = std::make_shared<Opts>();
      app.add_option("--plant", o->plant, "plant card YAML")->required();
      app.add_option("--controller", o->controller, "pid | robust_full_state | robust_output | robust_observer")
          ->required();
      app.add_option("--param", o->params, "design parameter key=value (repeatable)");
      app.add_option("--set", o->sets, "plant card override key=value (repeatable)");
      app.add_flag("--json", o->json, "print design.json (docs/records.md)");
      app.add_flag("--no-cache", o->no_cache,
                   "prove the certificate afresh, without the certificate cache (also FINHIL_NO_CACHE=1)");
      app.add_option("--period", o->period, "control period [s]")->capture_default_str();
      app.add_option("--ref-kind", o->ref_kind, "reference kind the ranges are computed on (sine, constant, …)")
          ->capture_default_str();
      app.add_option("--ref-axis", o->ref_axis, "fin | motor")->capture_default_str();
      app.add_option("--ref-amplitude-deg", o->ref_amp_deg, "reference amplitude [deg]")->capture_default_str();
      app.add_option("--ref-frequency-hz", o->ref_freq, "reference frequency [Hz]")->capture_default_str();
      app.add_option("--ref-offset-deg", o->ref_offset_deg, "reference offset [deg]")->capture_default_str();
      return [o]() {
        namespace c = finhil::controller;
        try {
          auto pp = finhil::plant::load_plant_card(o->plant);
          if (!o->sets.empty()) finhil::plant::apply_overrides(pp, parse_kv(o->sets, "--set"), o->plant);
          c::Reference ref;
          ref.kind = c::parse_ref_kind(o->ref_kind);
          ref.axis = c::parse_ref_axis(o->ref_axis);
          ref.amplitude_rad = o->ref_amp_deg * std::numbers::pi / 180.0;
          ref.offset_rad = o->ref_offset_deg * std::numbers::pi / 180.0;
          ref.frequency_hz = o->ref_freq;
          c::ParamMap params = parse_kv(o->params, "--param");
          // The 3-state (armature inductance) bound is informative and costs about a second: `finhil design`
          // reports it unless told otherwise (the nodes skip it).
          if (o->controller == "robust_full_state" && !params.count("inductance_bound")) params["inductance_bound"] = "1";
          // Proofs from earlier processes ($FINHIL_CACHE_DIR, $XDG_CACHE_HOME/finhil or ~/.cache/finhil), re-checked.
          const auto store = finhil::certificate_cache::open_default(o->no_cache);
          const c::Design d = c::make_design(o->controller, pp, params, o->period, ref, store.get());
          std::cout << (o->json ? c::design_to_json(d) + "\n" : c::design_to_text(d));
          return 0;
        } catch (const std::exception& e) {
          std::cerr << "finhil design: error: " << e.what() << "\n";
          return 2;
        }
      };
    }};

}  // namespace
