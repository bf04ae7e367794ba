// finhil::bench — scenario suite loader: parse, validate (collecting every error), inherit defaults, expand
// sweeps. No DDS. Plant cards are read and validated through finhil::plant's declared API. This file: suite files
// and includes, and the public API; the rest of the loader is in the scenario_*.cpp files (scenario_loader.hpp).
#include "finhil/bench/scenario.hpp"

#include <fstream>
#include <sstream>

#include "finhil/bench/scenario_search.hpp"
#include "scenario_loader.hpp"

namespace finhil::bench {
namespace detail {

void Loader::load_file(const std::string& path, const std::vector<FieldMap>& defaults,
                       std::vector<std::string>& chain, const Field* from, Suite& suite, bool top) {
  std::error_code ec;
  const fs::path canon = fs::weakly_canonical(path, ec);
  const std::string key = ec ? path : canon.string();
  if (from && !check_reference(*from, path, "an included suite file")) return;
  if (from && std::find(chain.begin(), chain.end(), key) != chain.end()) {
    error(*from, "a file that does not include itself (include cycle: " + join(chain, " -> ") + " -> " + key + ")");
    return;
  }
  ReadResult rr = read_regular_file(path, kMaxInputFileBytes);
  if (!rr.ok) {
    if (from)
      error(*from, "an existing, readable file (resolved to '" + path + "': " + rr.problem + ")");
    else
      error_at(path, 0, 0, "(file)", path, "an existing, readable suite file (" + rr.problem + ")");
    return;
  }
  YAML::Node root;
  try {
    root = YAML::Load(rr.text);
  } catch (const YAML::ParserException& e) {
    error_at(path, e.mark.line + 1, e.mark.column + 1, "(syntax)", "", "valid YAML: " + e.msg);
    return;
  } catch (const YAML::Exception& e) {
    error_at(path, 0, 0, "(file)", path, std::string("a readable YAML file: ") + e.what());
    return;
  }
  const std::string* file = intern(path);
  if (!check_document(root, file, path)) return;
  chain.push_back(key);
  Field rootf{YAML::Node(), root, file, ""};
  FieldMap top_fields;
  if (!root.IsDefined() || root.IsNull()) {
    error_at(path, 1, 1, "(document)", "", "a mapping with 'scenarios:' (the file is empty)");
    chain.pop_back();
    return;
  }
  if (!collect(rootf, kSuiteKeys, top_fields)) {
    chain.pop_back();
    return;
  }
  if (top) {
    suite.path = path;
    suite.name = fs::path(path).stem().string();
    if (auto it = top_fields.find("suite"); it != top_fields.end()) {
      if (auto s = string(it->second)) {
        suite.name = *s;
        if (const std::string why = name_problem(*s); !why.empty()) error(it->second, "a suite name: " + why);
      }
    } else if (const std::string why = name_problem(suite.name); !why.empty()) {
      error_at(path, 1, 1, "suite", suite.name, "a 'suite:' name (the file name is not one: " + why + ")");
    }
    if (auto it = top_fields.find("description"); it != top_fields.end()) {
      if (auto s = string(it->second)) suite.description = *s;
    }
  } else {
    if (auto it = top_fields.find("suite"); it != top_fields.end()) (void)string(it->second);
  }
  std::vector<FieldMap> layers = defaults;
  if (auto it = top_fields.find("defaults"); it != top_fields.end()) {
    std::vector<std::string> allowed;
    for (const auto& k : kScenarioKeys)
      if (k != "name" && k != "sweep" && k != "search") allowed.push_back(k);
    FieldMap dm;
    if (it->second.value.IsMap()) {
      collect(it->second, allowed, dm);
    } else {
      error(it->second, "a mapping of scenario keys (" + join(allowed) + ")");
    }
    layers.push_back(std::move(dm));
  }
  auto include_one = [&](const Field& f) {
    auto s = string(f);
    if (!s) return;
    load_file(resolve(*file, *s), layers, chain, &f, suite, false);
  };
  if (auto it = top_fields.find("include"); it != top_fields.end()) {
    const Field& inc = it->second;
    if (inc.value.IsSequence()) {
      for (std::size_t i = 0; i < inc.value.size(); ++i)
        include_one(Field{YAML::Node(), inc.value[i], file, inc.path + "[" + std::to_string(i) + "]"});
    } else {
      include_one(inc);
    }
  }
  if (auto it = top_fields.find("scenarios"); it != top_fields.end()) {
    const Field& sc = it->second;
    if (!sc.value.IsSequence()) {
      error(sc, "a list of scenarios (each a mapping, or {include: FILE})");
    } else {
      for (std::size_t i = 0; i < sc.value.size(); ++i) {
        Field e{YAML::Node(), sc.value[i], file, "scenarios[" + std::to_string(i) + "]"};
        if (e.value.IsMap() && e.value["include"]) {
          FieldMap im;
          if (collect(e, {"include"}, im)) include_one(im.at("include"));
          continue;
        }
        scenario(e, layers, suite.name);
      }
    }
  } else if (top && !top_fields.count("include")) {
    error_node(root, file, "scenarios", "", "a 'scenarios:' list (or 'include:') in the suite file");
  }
  chain.pop_back();
}

// Merge layers (outermost defaults first, scenario last): a later layer replaces a key, except for the
// mapping keys `criteria` and `plant.overrides`, which merge key by key (handled by their parsers).

}  // namespace detail

using namespace detail;

// ------------------------------------------------------------------------------------------------ public
double Suite::total_simulated_s() const noexcept {
  double s = 0.0;
  for (const auto& r : runs) s += r.plan.duration_s;
  return s;
}

std::string Diagnostic::message() const {
  std::string s = file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + key + ": ";
  if (!value.empty()) s += "got '" + value + "', ";
  s += "expected " + expected;
  return s;
}

namespace {
std::string all_messages(const std::vector<Diagnostic>& d) {
  std::string s = std::to_string(d.size()) + (d.size() == 1 ? " error" : " errors") + " in scenario suite:";
  for (const auto& x : d) s += "\n  " + x.message();
  return s;
}
}  // namespace

ScenarioError::ScenarioError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(all_messages(diagnostics)), diags_(std::move(diagnostics)) {}

const std::vector<std::string>& known_controllers() { return kControllers; }
const std::vector<std::string>& known_capabilities() { return kCapabilities; }
const std::vector<std::string>& known_criteria() { return kCriteriaKeys; }


std::uint64_t fnv1a64(const std::string& s) noexcept {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

namespace {
// The number of runs a template expands into (saturating: a product of axis sizes can overflow).
std::size_t runs_of(const Template& t) {
  if (t.sweep.kind == SweepKind::kMonteCarlo) return t.sweep.samples;
  if (t.sweep.kind == SweepKind::kNone) return 1;
  std::size_t n = 1;
  for (const auto& ax : t.sweep.axes) {
    const std::size_t k = std::max<std::size_t>(1, ax.values.size());
    n = n > SIZE_MAX / k ? SIZE_MAX : n * k;
  }
  return n;
}

Suite load_one(Loader& L, const std::string& path, std::size_t& runs_left) {
  Suite suite;
  std::vector<std::string> chain;
  L.templates().clear();
  L.load_file(path, {}, chain, nullptr, suite, true);
  std::size_t total = 0;
  for (const auto& t : L.templates())
    if (t.valid) total = total > SIZE_MAX - runs_of(t) ? SIZE_MAX : total + runs_of(t);
  if (total > runs_left) {  // checked before any run is expanded: no allocation for a million runs
    L.error_at(path, 1, 1, "scenarios", std::to_string(total) + " runs",
               "at most " + std::to_string(L.opts.max_runs) + " runs in total over the suites" +
                   (runs_left < L.opts.max_runs ? " (" + std::to_string(runs_left) + " left after the earlier suites)" : "") +
                   " (raise the cap with --max-runs N)");
    return suite;
  }
  runs_left -= total;
  for (auto& t : L.templates()) {
    if (!t.valid) continue;
    L.expand(t, suite);
  }
  for (const auto& t : L.templates()) suite.scenarios.push_back(t.base.plan.scenario);
  if (L.diags.empty() && suite.runs.empty() && !L.templates().empty())
    L.error_at(path, 1, 1, "scenarios", "", "at least one run");
  // Report in reading order: files in order of first appearance, then line and column.
  std::vector<std::string> order;
  for (const auto& d : L.diags)
    if (std::find(order.begin(), order.end(), d.file) == order.end()) order.push_back(d.file);
  auto rank = [&](const Diagnostic& d) {
    return std::make_tuple(std::find(order.begin(), order.end(), d.file) - order.begin(), d.line, d.column);
  };
  std::stable_sort(L.diags.begin(), L.diags.end(),
                   [&](const Diagnostic& a, const Diagnostic& b) { return rank(a) < rank(b); });
  return suite;
}
}  // namespace

Suite load_suite(const std::string& path, const LoadOptions& options) {
  std::vector<Suite> s = load_suites({path}, options);
  return std::move(s.front());
}

std::vector<Suite> load_suites(const std::vector<std::string>& paths, const LoadOptions& options) {
  std::vector<Suite> out;
  std::vector<Diagnostic> all;
  std::size_t runs_left = options.max_runs;  // the total-run cap spans every suite of this load
  for (const auto& p : paths) {
    Loader L;
    L.opts = options;
    L.roots = reference_roots(p, options.allow_outside);
    Suite s = load_one(L, p, runs_left);
    all.insert(all.end(), L.diags.begin(), L.diags.end());
    out.push_back(std::move(s));
  }
  if (!all.empty()) throw ScenarioError(std::move(all));
  return out;
}

std::string name_problem(const std::string& n) {
  if (n.empty()) return "empty";
  if (n.size() > kMaxNameBytes)
    return std::to_string(n.size()) + " bytes (at most " + std::to_string(kMaxNameBytes) + ")";
  for (const char c : n) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) return "a control character (only letters, digits, '_', '-', '.')";
    if (c == '/' || c == '\\') return "a path separator (only letters, digits, '_', '-', '.')";
    if (!std::isalnum(u) && c != '_' && c != '-' && c != '.') return "only letters, digits, '_', '-', '.'";
  }
  if (n.find("..") != std::string::npos) return "'..' in it";
  if (!std::isalnum(static_cast<unsigned char>(n[0]))) return "a first character that is a letter or digit";
  return {};
}

}  // namespace finhil::bench
