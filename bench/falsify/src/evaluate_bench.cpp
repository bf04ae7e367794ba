// External controllers through the bench: every evaluation is a real bench run, scored by the
// reporter. See evaluate_bench.hpp.
#include "finhil/falsify/evaluate_bench.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "evaluate_plugin.hpp"
#include "finhil/controller/design.hpp"
#include "finhil/controller/plugin.hpp"
#include "finhil/plant/plant_card.hpp"
#include "finhil/bench/orchestrator.hpp"
#include "finhil/falsify/falsify.hpp"

namespace finhil::falsify {

namespace {
namespace fb = finhil::bench;
namespace fs = std::filesystem;
using nlohmann::json;

double num(const json& o, const char* key) {
  return o.is_object() && o.contains(key) && o[key].is_number() ? o[key].get<double>() : kNaN;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream o(p, std::ios::binary);
  o << s;
  if (!o) throw std::runtime_error("cannot write " + p.string());
}
}  // namespace

std::string concrete_suite_yaml(const fb::RunSpec& run, const std::string& name, bool falsified, const std::string& note,
                                const std::string& csv_name, std::string* csv_out) {
  fb::RunSpec r = run;
  r.plant_card_path = fs::absolute(run.plant_card_path).lexically_normal().string();
  for (auto& kv : r.plan.controller.params)
    if (r.plan.controller.name == controller::kPluginControllerName && kv.key == controller::kPluginLibraryParam)
      kv.value = fs::absolute(kv.value).lexically_normal().string();
  std::string y = worst_yaml(r, name, falsified, note, csv_name, csv_out);
  if (run.controller_profile.kind != "external") return y;
  // The external controller is reached through its profile: replace worst_yaml's controller block (name external
  // + the profile's bookkeeping params) by `profile: PATH`.
  const std::string head = "    controller:\n", next = "    reference:\n";
  const std::size_t a = y.find(head), b = y.find(next, a == std::string::npos ? 0 : a);
  if (a == std::string::npos || b == std::string::npos)
    throw std::logic_error("concrete_suite_yaml: no controller block in worst_yaml's text");
  const std::string path = fs::absolute(run.controller_profile.path).lexically_normal().string();
  return y.substr(0, a) + head + "      profile: " + json(path).dump() + "\n" + y.substr(b);
}

Evaluation evaluation_from_report(const json& run) {
  Evaluation E;
  const std::string verdict = run.value("verdict", std::string());
  E.bench_run_dir = run.value("run_dir", std::string());
  if (verdict == "ERROR") {
    E.ok = false;
    E.error = "bench run ERROR";
    for (const auto& r : run.value("reasons", json::array())) E.error += ": " + r.get<std::string>();
    return E;
  }
  const json st = run.value("stability", json::object());
  E.cert_margin = num(st, "margin");
  E.sup_ratio = num(st, "sup_ratio");
  for (const auto& c : run.value("criteria", json::array())) {
    if (!c.value("applicable", true) || !c.contains("margin_normalized") || !c["margin_normalized"].is_number()) continue;
    const std::string n = c.value("name", std::string());
    const double m = c["margin_normalized"].get<double>();
    E.criteria[n] = m;
    if (m < E.criteria_margin || E.worst_criterion.empty()) {
      E.criteria_margin = m;
      E.worst_criterion = n;
    }
  }
  const json m = run.value("metrics", json::object());
  E.peak_fin_error_deg = num(m, "peak_fin_error_deg");
  E.rms_fin_error_deg = num(m, "rms_fin_error_deg");
  E.peak_motor_error_deg = num(m, "peak_motor_error_deg");
  E.rms_motor_error_deg = num(m, "rms_motor_error_deg");
  E.u_peak_V = num(m, "u_peak_V");
  E.u_rms_V = num(m, "u_rms_V");
  E.saturation_fraction = num(m, "saturation_fraction");
  E.simulated_s = num(run, "duration_s");
  if (run.value("certificate_result", std::string()) == "outside_assumptions") {
    E.outside_assumptions = true;
    for (const auto& r : run.value("reasons", json::array()))
      if (r.get<std::string>().rfind("outside certificate", 0) == 0) E.outside_why += r.get<std::string>();
  }
  return E;
}

Evaluation BenchEvaluator::evaluate(const fb::RunSpec& run) const {
  std::lock_guard<std::mutex> lk(mu_);  // one bus: one bench run at a time
  const std::size_t k = n_++;
  std::ostringstream id;
  id << "eval_" << std::setw(3) << std::setfill('0') << k;
  const fs::path dir = fs::path(o_.dir) / id.str();
  Evaluation E;
  std::ostringstream bout, berr;
  int rc = -1;
  try {
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::string csv;
    const std::string text = concrete_suite_yaml(run, run.plan.scenario + "_" + id.str(), false,
                                                 "finhil bench falsify: evaluation " + std::to_string(k) +
                                                     " of an external controller (a bench run)",
                                                 "reference.csv", &csv);
    write_text(dir / "suite.yaml", text);
    if (!csv.empty()) write_text(dir / "reference.csv", csv);
    fb::BenchOptions bo;
    bo.suites = {(dir / "suite.yaml").string()};
    bo.out = dir / "bench";
    bo.progress = fb::ProgressMode::kQuiet;
    bo.formats = "json";
    bo.startup_timeout_s = o_.startup_timeout_s;
    if (o_.domain >= 0) bo.domain = o_.domain;
    if (o_.can_port > 0) bo.can_port = o_.can_port;
    rc = fb::run_bench(bo, bout, berr);
    std::ifstream in(bo.out / "report.json");
    if (!in) throw std::runtime_error("no report.json (bench exit " + std::to_string(rc) + ")");
    const json rep = json::parse(in);
    E = evaluation_from_report(rep.at("runs").at(0));
  } catch (const std::exception& e) {
    E = Evaluation{};
    E.ok = false;
    std::string tail = berr.str();
    if (tail.size() > 600) tail = "…" + tail.substr(tail.size() - 600);
    E.error = std::string("bench run of ") + dir.string() + ": " + e.what() + (tail.empty() ? "" : "; bench: " + tail);
  }
  if (E.bench_run_dir.empty()) E.bench_run_dir = (dir / "bench").string();
  return E;
}

Evaluator::Evaluator(const fb::RunSpec& base, const BenchEvalOptions& bench) {
  const bool external = base.controller_profile.kind == "external";
  if (!external && (base.plan.controller.name == controller::kPluginControllerName ||
                    base.controller_profile.kind == "plugin"))
    throw std::runtime_error("scenario '" + base.plan.scenario + "': the bench evaluator runs external controllers and "
                             "the built-in ones (a search with CAN loss); a plugin is searched in process");
  if (base.plan.time_mode != fb::TimeMode::kLockstep)
    throw std::runtime_error("scenario '" + base.plan.scenario + "': a search on the bench runs in lockstep only (each "
                             "evaluation must be reproducible: time_mode: lockstep)");
  if (external) {
    nominal_ = std::make_shared<const controller::Design>(external_design(base));
    declared_ = has_certificate();
  } else {  // a built-in controller: the design (and its certificate) the controller node computes
    nominal_ = std::make_shared<const controller::Design>(controller::make_design(
        base.plan.controller.name, plant::parse_plant_card(base.plan.plant_card_yaml, base.plant_card_path.empty() ? "plan" : base.plant_card_path),
        [&] {
          controller::ParamMap m;
          for (const auto& kv : base.plan.controller.params) m[kv.key] = kv.value;
          return m;
        }(),
        base.plan.control_period_s, base.plan.reference));
  }
  bench_ = std::make_shared<const BenchEvaluator>(bench);
}

}  // namespace finhil::falsify
