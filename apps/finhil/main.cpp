// finhil — the umbrella CLI. Subcommands register themselves (subcommand.hpp).
#include <algorithm>
#include <exception>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "finhil/bench/scenario.hpp"  // edit_distance
#include "subcommand.hpp"

namespace {

// After a parse error: the first word that is not a subcommand where one was expected, and the nearest name.
// "finhil bench runn" → "did you mean 'finhil bench run'?". Returns false when there is nothing to suggest.
bool suggest_subcommand(CLI::App& app, int argc, char** argv) {
  CLI::App* at = &app;
  std::string path = "finhil";
  for (int i = 1; i < argc; ++i) {
    const std::string w = argv[i];
    if (w.empty() || w[0] == '-') continue;
    const auto subs = at->get_subcommands([](CLI::App*) { return true; });
    if (subs.empty()) return false;
    CLI::App* next = nullptr;
    for (CLI::App* s : subs)
      if (s->get_name() == w) next = s;
    if (next) {
      at = next;
      path += " " + w;
      continue;
    }
    // a command that also takes positional arguments (finhil report RUN_DIR…): the word is one of them
    if (!at->get_options([](const CLI::Option* o) { return o->get_positional(); }).empty()) return false;
    if (at == &app && w == "help") {
      std::cerr << "finhil: 'help' is not a subcommand; did you mean 'finhil --help' (or 'finhil SUBCOMMAND --help')?\n\n"
                << app.help();
      return true;
    }
    std::string best;
    std::size_t best_d = std::string::npos;
    for (CLI::App* s : subs) {
      const std::size_t d = finhil::bench::edit_distance(w, s->get_name());
      if (d < best_d) {
        best_d = d;
        best = s->get_name();
      }
    }
    if (best.empty() || best_d > std::max<std::size_t>(2, best.size() / 3)) {
      std::cerr << "finhil: '" << path << " " << w << "': unknown subcommand; '" << path << " --help' lists them\n";
    } else {
      std::cerr << "finhil: '" << path << " " << w << "': unknown subcommand; did you mean '" << path << " " << best
                << "'?\n";
    }
    return true;
  }
  return false;
}

}  // namespace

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
    if (e.get_exit_code() != 0 && suggest_subcommand(app, argc, argv)) return 2;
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
