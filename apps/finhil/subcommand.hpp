#pragma once
// Self-registering subcommands of the umbrella CLI. A cmd_*.cpp file defines
//   static const finhil::cli::Registrar reg{"design", [](CLI::App& app) { ... return run_fn; }};
// The setup function adds options to `sub` and returns the function to run when the subcommand is chosen;
// that function returns the process exit code (0 ok, 1 failed verdict, 2 bad input / infrastructure).
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace finhil::cli {

using RunFn = std::function<int()>;
using SetupFn = std::function<RunFn(CLI::App& sub)>;

struct Entry {
  std::string name;
  std::string description;
  SetupFn setup;
};

inline std::vector<Entry>& registry() {
  static std::vector<Entry> r;
  return r;
}

struct Registrar {
  Registrar(std::string name, std::string description, SetupFn setup) {
    registry().push_back({std::move(name), std::move(description), std::move(setup)});
  }
};

}  // namespace finhil::cli
