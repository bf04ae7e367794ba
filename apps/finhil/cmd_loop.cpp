// finhil loop — the in-process closed loop (plant + sensors + controller in one process).
//   finhil loop paper --plant CARD --out DIR [--check]   the paper scenario, all four controllers, both axes
//   finhil loop run --plant CARD --controller NAME [--param k=v …] [--ref-…] [--out FILE.csv]
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "finhil/sim/closed_loop.hpp"
#include "finhil/controller/plugin.hpp"
#include "finhil/plant/plant_card.hpp"
#include "finhil/plant/plant_card.hpp"
#include "subcommand.hpp"

namespace {
namespace c = finhil::controller;
namespace sim = finhil::sim;

std::map<std::string, std::string> kv(const std::vector<std::string>& items, const char* what) {
  std::map<std::string, std::string> m;
  for (const auto& s : items) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw c::DesignError(std::string(what) + " '" + s + "': expected key=value");
    m[s.substr(0, eq)] = s.substr(eq + 1);
  }
  return m;
}

void write_file(const std::filesystem::path& p, const std::string& text) {
  const auto tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw std::runtime_error("cannot write " + tmp);
    f << text;
    if (!f) throw std::runtime_error("write failed: " + tmp);
  }
  std::filesystem::rename(tmp, p);
}

std::string metrics_json(const std::vector<sim::ScenarioRow>& rows) {
  std::ostringstream os;
  os.precision(10);
  os << "[\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    const auto& m = r.metrics;
    os << "  {\"axis\": \"" << c::to_string(r.axis) << "\", \"controller\": \"" << r.controller
       << "\", \"rms_err_fin_deg\": " << m.rms_err_fin_deg << ", \"peak_err_fin_deg\": " << m.peak_err_fin_deg
       << ", \"rms_err_motor_deg\": " << m.rms_err_motor_deg << ", \"peak_u_c_V\": " << m.peak_u_c
       << ", \"saturation_fraction\": " << m.saturation_fraction << ", \"certificate\": \""
       << c::to_string(r.design.certificate) << "\", \"entered\": " << (m.entered ? "true" : "false")
       << ", \"stayed\": " << (m.stayed ? "true" : "false") << ", \"entry_time_s\": " << m.entry_time
       << ", \"bound\": " << m.bound << ", \"final_value\": " << m.V_final << "}" << (i + 1 < rows.size() ? "," : "")
       << "\n";
  }
  os << "]\n";
  return os.str();
}

struct PaperOpts {
  std::string plant = "config/plant/reference_fin.yaml", out = "out/paper";
  std::vector<std::string> sets, params;
  double duration = 2.0, period = 1e-3;
  std::uint64_t seed = 1;
  bool check = false;
};
struct RunOpts {
  std::string plant = "config/plant/reference_fin.yaml", controller, out;
  std::vector<std::string> sets, params;
  double duration = 2.0, period = 1e-3;
  std::uint64_t seed = 1;
  bool tach_absent = false;
  std::string ref_kind = "sine", ref_axis = "fin";
  double amp_deg = 5.0, freq = 3.0, offset_deg = 0.0;
};

const finhil::cli::Registrar reg{
    "loop", "In-process closed loop (plant + sensors + controller), incl. the paper scenario", [](CLI::App& app) {
      app.require_subcommand(1);
      auto po = std::make_shared<PaperOpts>();
      auto ro = std::make_shared<RunOpts>();
      CLI::App* paper = app.add_subcommand("paper", "5 sin(2π·3t) deg on motor and fin axis, all four controllers");
      paper->add_option("--plant", po->plant, "plant card YAML")->capture_default_str();
      paper->add_option("--out", po->out, "output directory (CSV per run, metrics.json, table.txt)")
          ->capture_default_str();
      paper->add_option("--set", po->sets, "plant card override key=value");
      paper->add_option("--param", po->params, "controller:key=value design parameter (repeatable)");
      paper->add_option("--duration", po->duration, "[s] per run")->capture_default_str();
      paper->add_option("--period", po->period, "control period [s]")->capture_default_str();
      paper->add_option("--seed", po->seed, "sensor noise seed")->capture_default_str();
      paper->add_flag("--check", po->check,
                      "exit 1 unless every robust controller beats the PID on RMS fin error and the full-state "
                      "controller enters and stays in its certified region");
      CLI::App* run = app.add_subcommand("run", "one controller on one reference");
      run->add_option("--plant", ro->plant, "plant card YAML")->capture_default_str();
      run->add_option("--controller", ro->controller, "controller name")->required();
      run->add_option("--param", ro->params, "design parameter key=value");
      run->add_option("--set", ro->sets, "plant card override key=value");
      run->add_option("--out", ro->out, "CSV file to write");
      run->add_option("--duration", ro->duration, "[s]")->capture_default_str();
      run->add_option("--period", ro->period, "control period [s]")->capture_default_str();
      run->add_option("--seed", ro->seed, "sensor noise seed")->capture_default_str();
      run->add_flag("--tach-absent", ro->tach_absent, "make the tachometer channel absent");
      run->add_option("--ref-kind", ro->ref_kind, "constant|sine|step|chirp|square|trapezoid")->capture_default_str();
      run->add_option("--ref-axis", ro->ref_axis, "fin|motor")->capture_default_str();
      run->add_option("--ref-amplitude-deg", ro->amp_deg, "[deg]")->capture_default_str();
      run->add_option("--ref-frequency-hz", ro->freq, "[Hz]")->capture_default_str();
      run->add_option("--ref-offset-deg", ro->offset_deg, "[deg]")->capture_default_str();
      return [po, ro, paper, run]() -> int {
        try {
          if (paper->parsed()) {
            auto pp = finhil::plant::load_plant_card(po->plant);
            if (!po->sets.empty()) finhil::plant::apply_overrides(pp, kv(po->sets, "--set"), po->plant);
            std::map<std::string, c::ParamMap> params;
            for (const auto& s : po->params) {
              const auto colon = s.find(':');
              if (colon == std::string::npos) throw c::DesignError("--param '" + s + "': expected controller:key=value");
              const auto one = kv({s.substr(colon + 1)}, "--param");
              params[s.substr(0, colon)].insert(one.begin(), one.end());
            }
            sim::LoopConfig cfg;
            cfg.duration = po->duration;
            cfg.seed = po->seed;
            const auto rows = sim::run_paper_scenario(pp, cfg, po->period, params);
            std::filesystem::create_directories(po->out);
            for (const auto& r : rows) {
              const std::string stem = std::string(c::to_string(r.axis)) + "_" + r.controller;
              write_file(std::filesystem::path(po->out) / (stem + ".csv"), sim::loop_csv(r.result));
              write_file(std::filesystem::path(po->out) / (stem + ".design.json"), c::design_to_json(r.design) + "\n");
            }
            const std::string table = sim::scenario_table(rows);
            write_file(std::filesystem::path(po->out) / "table.txt", table);
            write_file(std::filesystem::path(po->out) / "metrics.json", metrics_json(rows));
            std::cout << "paper scenario: 5 sin(2*pi*3 t) deg, " << po->duration << " s per run, metrics after 1 s, "
                      << "control " << po->period * 1e3 << " ms, plant dt " << pp.dt * 1e6 << " us\n"
                      << table << "CSV and designs written to " << po->out << "/\n";
            if (po->check) {
              bool ok = true;
              for (const auto axis : {c::RefAxis::kMotor, c::RefAxis::kFin}) {
                double pid = 0.0;
                for (const auto& r : rows)
                  if (r.axis == axis && r.controller == "pid") pid = r.metrics.rms_err_fin_deg;
                for (const auto& r : rows) {
                  if (r.axis != axis || r.controller == "pid") continue;
                  if (!(r.metrics.rms_err_fin_deg < pid)) {
                    std::cout << "CHECK FAILED: " << r.controller << " (" << c::to_string(axis) << ") does not beat pid\n";
                    ok = false;
                  }
                  if (r.controller == "robust_full_state" && !(r.metrics.entered && r.metrics.stayed)) {
                    std::cout << "CHECK FAILED: robust_full_state (" << c::to_string(axis)
                              << ") did not enter and stay in its certified region\n";
                    ok = false;
                  }
                }
              }
              std::cout << (ok ? "check: passed\n" : "check: FAILED\n");
              return ok ? 0 : 1;
            }
            return 0;
          }
          auto pp = finhil::plant::load_plant_card(ro->plant);
          if (!ro->sets.empty()) finhil::plant::apply_overrides(pp, kv(ro->sets, "--set"), ro->plant);
          c::Reference ref;
          ref.kind = c::parse_ref_kind(ro->ref_kind);
          ref.axis = c::parse_ref_axis(ro->ref_axis);
          ref.amplitude_rad = ro->amp_deg * std::numbers::pi / 180.0;
          ref.offset_rad = ro->offset_deg * std::numbers::pi / 180.0;
          ref.frequency_hz = ro->freq;
          ref.ramp_s = ref.kind == c::RefKind::kTrapezoid ? 0.1 : 0.0;
          ref.hold_s = 0.5;
          // --controller plugin --param library=PATH (docs/controller-plugins.md)
          std::unique_ptr<c::Controller> ctl;
          if (ro->controller == c::kPluginControllerName)
            ctl = c::load_plugin(kv(ro->params, "--param"), pp, finhil::plant::to_yaml(pp), ro->period, ref);
          else
            ctl = c::make_controller(c::make_design(ro->controller, pp, kv(ro->params, "--param"), ro->period, ref));
          const c::Design& d = ctl->design();
          sim::LoopConfig cfg;
          cfg.duration = ro->duration;
          cfg.seed = ro->seed;
          cfg.tach_absent = ro->tach_absent;
          cfg.metrics_after = std::min(1.0, 0.5 * ro->duration);
          const sim::LoopResult r = sim::run_closed_loop(pp, *ctl, c::ReferenceGenerator(ref, pp.gear()), cfg);
          if (!ro->out.empty()) write_file(ro->out, sim::loop_csv(r));
          sim::ScenarioRow row;
          row.controller = ro->controller;
          row.axis = ref.axis;
          row.metrics = r.metrics;
          row.design = d;
          std::cout << sim::scenario_table({row});
          return 0;
        } catch (const std::exception& e) {
          std::cerr << "finhil loop: error: " << e.what() << "\n";
          return 2;
        }
      };
    }};

}  // namespace
