// finhil — the umbrella CLI. Subcommands register themselves (subcommand.hpp).
#include <algorithm>
#include <exception>
#include <iostream>
#include <map>

#include "subcommand.hpp"

int main(int argc, char** argv) {
  CLI::App app{"finhil — hardware-in-the-loop test bench for an underwater-vehicle fin actuator"};
  app.set_version_flag("--version", std::string("finhil ") + FINHIL_VERSION);
  app.require_subcommand(1);
  auto& entries = finhil::cli::registry();
  std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<CLI::App*, finhil::cli::RunFn> runs;
  for (auto& e : entries) {
    CLI::App* sub = app.add_subcommand(e.name, e.description);
    runs[sub] = e.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    for (auto& [sub, fn] : runs) {
      if (sub->parsed() && fn) return fn();
    }
  } catch (const std::exception& e) {
    std::cerr << "finhil: error: " << e.what() << "\n";
    return 2;
  }
  return 2;
}
