// `finhil scenario check SUITE…` and `finhil scenario expand SUITE… [--json]` — validate scenario suites and
// list the runs they expand into (docs/scenarios.md). Exit 0 ok, 2 invalid suite (every error printed).
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "subcommand.hpp"

namespace {

namespace fb = finhil::bench;

struct Options {
  std::vector<std::string> suites;
  fb::LoadOptions load;
  bool json = false;
  bool quiet = false;
};

std::string sweep_text(const fb::RunSpec& r) {
  std::ostringstream s;
  for (std::size_t i = 0; i < r.sweep_values.size(); ++i)
    s << (i ? " " : "") << r.sweep_values[i].first << "=" << r.sweep_values[i].second;
  return s.str();
}

int load(const Options& o, std::vector<fb::Suite>& out) {
  try {
    out = fb::load_suites(o.suites, o.load);
    return 0;
  } catch (const fb::ScenarioError& e) {
    for (const auto& d : e.diagnostics()) std::cerr << d.message() << "\n";
    std::cerr << "finhil scenario: " << e.diagnostics().size() << " error(s); nothing to run\n";
    return 2;
  }
}

}  // namespace

const finhil::cli::Registrar reg{
    "scenario", "Validate scenario suites and list the runs they expand into",
    [](CLI::App& app) -> finhil::cli::RunFn {
      app.require_subcommand(1);
      auto opts = std::make_shared<Options>();
      CLI::App* check = app.add_subcommand("check", "Validate suites: every error with file:line:col (exit 2 if any)");
      check->add_option("suites", opts->suites, "Suite files (YAML)")->required();
      check->add_flag("-q,--quiet", opts->quiet, "Print nothing when valid");

      CLI::App* expand = app.add_subcommand("expand", "Print every run of the suites (a table, or plan JSON)");
      expand->add_option("suites", opts->suites, "Suite files (YAML)")->required();
      expand->add_flag("--json", opts->json, "Print a JSON array of the resolved plans (plan.json of each run)");
      for (CLI::App* c : {check, expand}) {  // the loader's limits (docs/scenarios.md "Limits")
        c->add_option("--allow-outside", opts->load.allow_outside,
                      "A directory tree file references may resolve into besides the suite's own, finhil's tree "
                      "and config/ (repeatable)");
        c->add_option("--max-runs", opts->load.max_runs, "Cap on the total runs of all suites")->capture_default_str();
        c->add_flag("--allow-network", opts->load.allow_network, "Accept a can_uri off loopback");
      }
      return [opts, check, expand]() -> int {
        std::vector<fb::Suite> suites;
        if (const int rc = load(*opts, suites); rc != 0) return rc;
        if (check->parsed()) {
          if (opts->quiet) return 0;
          for (const auto& s : suites)
            std::cout << "ok  " << s.path << ": suite '" << s.name << "', " << s.scenarios.size() << " scenarios, "
                      << s.runs.size() << " runs, " << s.total_simulated_s() << " s simulated\n";
          return 0;
        }
        if (expand->parsed() && opts->json) {
          nlohmann::json a = nlohmann::json::array();
          for (const auto& s : suites)
            for (const auto& r : s.runs) a.push_back(fb::to_json(r));
          std::cout << a.dump(2) << "\n";
          return 0;
        }
        for (const auto& s : suites) {
          std::cout << "# suite " << s.name << " (" << s.path << "): " << s.runs.size() << " runs\n";
          std::cout << std::left << std::setw(36) << "run_id" << std::setw(19) << "controller" << std::setw(9)
                    << "mode" << std::setw(8) << "dur_s" << std::setw(20) << "expect" << "requires / sweep\n";
          for (const auto& r : s.runs) {
            std::string req;
            for (const auto& c : r.requires_caps) req += (req.empty() ? "" : ",") + c;
            std::cout << std::left << std::setw(36) << r.plan.run_id << std::setw(19) << r.plan.controller.name
                      << std::setw(9) << fb::to_string(r.plan.time_mode) << std::setw(8) << r.plan.duration_s
                      << std::setw(20) << fb::to_string(r.expect) << req
                      << (r.sweep_values.empty() ? "" : "  [" + sweep_text(r) + "]")
                      << (r.outside_box.empty() ? "" : "  (outside box)") << "\n";
          }
        }
        return 0;
      };
    }};
