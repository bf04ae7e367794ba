// `finhil bench falsify SUITE --scenario NAME …` — search the scenario's `search:` space for the run that breaks
// the controller's certificate (default) or criteria, in process on -j threads; write DIR/falsify.json,
// DIR/worst.yaml, DIR/falsify.html; --confirm re-runs worst.yaml on the bench (real processes, lockstep).
// Exit 0: no violation within the budget, 1: falsified, 2: bad input (nothing run) or infrastructure error.
#include "cmd_falsify.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "finhil/bench/orchestrator.hpp"
#include "finhil/bench/scenario.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/falsify/evaluate_bench.hpp"
#include "finhil/falsify/falsify.hpp"
#include "finhil/falsify/search.hpp"

namespace finhil::cli {

namespace {
// An algorithm name as part of a file name: nlopt:GN_DIRECT_L -> nlopt-GN_DIRECT_L (no ':' in file names).
std::string file_part(std::string n) {
  for (char& ch : n)
    if (ch == ':') ch = '-';
  return n;
}
namespace fb = finhil::bench;
namespace ff = finhil::falsify;
namespace fs = std::filesystem;

/// --confirm: agreement tolerance between the in-process and the bench robustness (absolute, robustness units). The
/// in-process loop applies the command as the bench carries it (1 mV AMP_CMD signal), so in lockstep the two agree
/// bit for bit (test finhil_falsify_confirm); the tolerance only absorbs last-digit differences of other paths.
constexpr double kConfirmTol = 1e-9;

struct Opt {
  std::string suite, scenario, search = "cmaes", out, objective = "certificate";
  std::size_t budget = 0;
  std::uint64_t seed = 1;
  unsigned jobs = 1;
  bool confirm = false, quiet = false;
  int domain = -1, can_port = 0;
};

void write_file(const fs::path& p, const std::string& s) {
  std::ofstream o(p, std::ios::binary);
  o << s;
  if (!o) throw std::runtime_error("cannot write " + p.string());
}

std::string fmt(double v, int prec = 6) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream os;
  os << std::setprecision(prec) << v;
  return os.str();
}

/// How the controller was run and whose certificate it is (console, falsify.html title).
std::string controller_title(const fb::RunSpec& base, const ff::Evaluator& ev) {
  std::string s;
  if (ev.on_bench() && base.controller_profile.kind == "external")
    s = " — external controller (profile " + base.controller_profile.name + "): every evaluation a bench run";
  else if (ev.on_bench())
    s = " — CAN loss in the search: every evaluation a bench run (the bench's fault injection)";
  else if (base.plan.controller.name == "plugin")
    s = " — controller plugin (in process)";
  if (ev.certificate_declared()) s += ", certificate declared, not derived";
  return s;
}

/// falsify.json, with what ran the controller and where the certificate came from: a declared
/// certificate is marked "declared, not derived"; a bench evaluation names its bench run.
std::string result_json_of(const ff::Result& r, const std::string& suite, const std::string& scenario,
                           const fb::RunSpec& base, const ff::Evaluator& ev) {
  const std::string text = ff::result_json(r, suite, scenario);
  if (!ev.on_bench() && !ev.certificate_declared() && base.plan.controller.name != "plugin") return text;
  nlohmann::json j = nlohmann::json::parse(text);
  const std::string kind = base.controller_profile.kind == "external" ? "external"
                           : base.plan.controller.name == "plugin"     ? "plugin"
                                                                       : "builtin";
  j["controller"] = {{"kind", kind},
                     {"profile", base.controller_profile.name},
                     {"evaluated", ev.on_bench() ? "bench (lockstep, real processes; one run per evaluation, sequential)"
                                                 : "in process (pooled plugin instances)"},
                     {"certificate", ev.has_certificate() ? (ev.certificate_declared() ? "declared, not derived" : "derived")
                                                          : "none"}};
  if (ev.on_bench() && j.contains("evaluations_list"))
    for (std::size_t i = 0; i < r.records.size() && i < j["evaluations_list"].size(); ++i)
      j["evaluations_list"][i]["bench_run_dir"] = r.records[i].ev.bench_run_dir;
  return j.dump(1) + "\n";
}

/// The robustness the reporter gives a bench run (report.json), for the objective.
double bench_robustness(const nlohmann::json& run, ff::Objective obj) {
  if (obj == ff::Objective::kCertificate) {
    const auto& s = run.at("stability");
    return s.value("margin", nlohmann::json()).is_number() ? s["margin"].get<double>() : NAN;
  }
  double m = INFINITY;
  for (const auto& c : run.value("criteria", nlohmann::json::array()))
    if (c.value("applicable", true) && c.value("margin_normalized", nlohmann::json()).is_number())
      m = std::min(m, c["margin_normalized"].get<double>());
  return m;
}

// One `finhil bench falsify` invocation in phases: load the scenario, set the search up, run the searches,
// write the outputs, print the summary, confirm on the bench. A phase that ends the command returns its exit
// code; std::nullopt goes on.
class FalsifyCommand {
 public:
  explicit FalsifyCommand(const Opt& o) : o_(o) {}

  int run() {
    if (auto rc = load()) return *rc;
    if (auto rc = configure()) return *rc;
    if (auto rc = search()) return *rc;
    if (auto rc = write_outputs()) return *rc;
    print_summary();
    if (o_.confirm && res_.best >= 0)
      if (auto rc = confirm()) return *rc;
    return res_.falsified ? 1 : 0;
  }

 private:
  const Opt& o_;
  fb::Suite suite_;
  const fb::RunSpec* base_ = nullptr;
  ff::Options opt_;
  bool external_ = false, on_bench_ = false, tty_ = false;
  fs::path out_, worst_path_;
  std::vector<std::string> algos_;
  std::unique_ptr<ff::Evaluator> ev_;
  std::vector<ff::Result> all_;
  ff::Result res_;
  double inproc_ = NAN;

  std::optional<int> load() {
    try {
      suite_ = fb::load_suite(o_.suite);
    } catch (const fb::ScenarioError& e) {
      for (const auto& d : e.diagnostics()) std::cerr << d.message() << "\n";
      std::cerr << "finhil bench falsify: " << e.diagnostics().size() << " error(s) in " << o_.suite
                << "; nothing run\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "finhil bench falsify: " << e.what() << "\n";
      return 2;
    }
    for (const auto& r : suite_.runs)
      if (r.plan.scenario == o_.scenario) {
        base_ = &r;
        break;
      }
    if (!base_) {
      std::cerr << "finhil bench falsify: --scenario: got '" << o_.scenario << "', expected a scenario of "
                << o_.suite << ":";
      for (const auto& n : suite_.scenarios) std::cerr << " " << n;
      std::cerr << "\n";
      return 2;
    }
    if (!base_->search) {
      std::cerr << base_->source_file << ":" << base_->source_line << ": scenarios(" << o_.scenario
                << "): got no 'search:' block, expected one (docs/falsify.md)\n";
      return 2;
    }
    return std::nullopt;
  }

  std::optional<int> configure() {
    const fb::SearchSpace& space = *base_->search;
    opt_.search = o_.search;
    opt_.budget = o_.budget ? o_.budget : (space.budget ? space.budget : 100);
    opt_.seed = o_.seed;
    opt_.jobs = o_.jobs ? o_.jobs : 1;
    // An external controller (profile kind external), or CAN loss in the search space (the in-process loop has
    // no bus; the bench's fault injection drops the frames): every evaluation is a bench run on one bus, one at
    // a time.
    external_ = base_->controller_profile.kind == "external";
    on_bench_ = external_ || space.can_loss_max.has_value();
    if (on_bench_ && opt_.jobs > 1) {
      std::cerr << "finhil bench falsify: -j " << opt_.jobs << " ignored: "
                << (external_ ? "controller profile '" + base_->controller_profile.name + "' is external"
                              : std::string("the search has CAN loss"))
                << ", each evaluation is a bench run on one bus (sequential)\n";
      opt_.jobs = 1;
    }
    out_ = o_.out.empty() ? fs::path("out") / "falsify" / o_.scenario : fs::path(o_.out);
    worst_path_ = out_ / "worst.yaml";
    opt_.objective = o_.objective == "criteria" ? ff::Objective::kCriteria : ff::Objective::kCertificate;
    tty_ = !o_.quiet && ::isatty(2);
    if (tty_)
      opt_.progress = [t0 = std::chrono::steady_clock::now()](std::size_t done, std::size_t budget, double best) {
        const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double eta = done ? el * static_cast<double>(budget - done) / static_cast<double>(done) : 0.0;
        std::cerr << "\r[falsify] " << done << "/" << budget << " evaluations, best " << fmt(best, 4) << ", ETA "
                  << fmt(eta, 3) << " s   " << std::flush;
      };
    // --search a,b,c: one search per algorithm (same seed and budget), one convergence curve each; the worst
    // case over all of them is the one written to worst.yaml / falsify.json.
    for (std::size_t p0 = 0; p0 <= o_.search.size();) {
      const std::size_t p1 = std::min(o_.search.find(',', p0), o_.search.size());
      algos_.push_back(o_.search.substr(p0, p1 - p0));
      p0 = p1 + 1;
    }
    const auto& known = ff::search_names();
    for (const auto& a : algos_)
      if (std::find(known.begin(), known.end(), a) == known.end()) {
        std::cerr << "finhil bench falsify: --search: got '" << a << "', expected " << ff::search_names_text()
                  << " (a comma list runs several); nothing run\n";
        return 2;
      }
    return std::nullopt;
  }

  void make_evaluator() {
    if (on_bench_) {
      ff::BenchEvalOptions be;
      be.dir = (out_ / "bench_evals").string();
      be.domain = o_.domain;
      be.can_port = o_.can_port;
      ev_ = std::make_unique<ff::Evaluator>(*base_, be);
    } else {
      ev_ = std::make_unique<ff::Evaluator>(*base_);
    }
    if (opt_.objective == ff::Objective::kCertificate && !ev_->has_certificate() &&
        (external_ || base_->plan.controller.name == "plugin"))
      throw std::invalid_argument(
          "--objective certificate: " +
          (external_ ? "external controller profile '" + base_->controller_profile.name +
                           "' declares no certificate (no 'certificate:' block)"
                     : "the controller plugin of scenario '" + base_->plan.scenario +
                           "' declares no certificate (its certificate export gives none)") +
          "; the bench did not design it, so only a declared certificate can be attacked: use --objective criteria");
  }

  std::optional<int> search() {
    try {
      make_evaluator();
      for (const auto& a : algos_) {
        opt_.search = a;
        all_.push_back(ff::falsify(*base_, *base_->search, *ev_, opt_));
        if (tty_) std::cerr << "\n";
      }
      std::size_t pick = 0;
      auto rob = [&](std::size_t i) { return all_[i].records[static_cast<std::size_t>(all_[i].best)].robustness; };
      for (std::size_t i = 1; i < all_.size(); ++i)
        if (all_[i].best >= 0 && (all_[pick].best < 0 || rob(i) < rob(pick))) pick = i;
      res_ = all_[pick];
    } catch (const std::exception& e) {
      if (tty_) std::cerr << "\n";
      std::cerr << "finhil bench falsify: " << e.what() << "; nothing run\n";
      return 2;
    }
    if (ev_->on_bench() && !res_.records.empty() &&
        std::none_of(res_.records.begin(), res_.records.end(), [](const ff::Record& r) { return r.ev.ok; })) {
      std::cerr << "finhil bench falsify: no bench run of the search could be made (infrastructure error): "
                << res_.records.front().ev.error << "\n";
      return 2;
    }
    return std::nullopt;
  }

  std::optional<int> write_outputs() {
    try {
      fs::create_directories(out_);
      write_file(out_ / "falsify.json", result_json_of(res_, suite_.name, o_.scenario, *base_, *ev_));
      write_file(out_ / "falsify.html", ff::report_html(all_, "finhil bench falsify: " + suite_.name + " / " +
                                                                  o_.scenario + controller_title(*base_, *ev_)));
      if (all_.size() > 1)
        for (const auto& r : all_)
          write_file(out_ / ("falsify-" + file_part(r.search) + ".json"),
                     result_json_of(r, suite_.name, o_.scenario, *base_, *ev_));
      if (res_.best >= 0) write_worst();
    } catch (const std::exception& e) {
      std::cerr << "finhil bench falsify: " << e.what() << "\n";
      return 2;
    }
    return std::nullopt;
  }

  void write_worst() {
    const ff::Record& b = res_.records[static_cast<std::size_t>(res_.best)];
    inproc_ = b.robustness;
    fb::RunSpec w = fb::apply_search_point(*base_, *base_->search, b.x);
    w.plant_card_path = fs::absolute(base_->plant_card_path).lexically_normal().string();
    std::string csv;
    std::ostringstream note;
    note << "search " << res_.search << ", objective " << ff::to_string(res_.objective) << ", seed " << res_.seed
         << ", evaluation " << b.index << " of " << res_.records.size() << ": robustness " << fmt(b.robustness, 17);
    const std::string text =
        ff::concrete_suite_yaml(w, o_.scenario + "_worst", res_.falsified, note.str(), "worst_reference.csv", &csv);
    write_file(worst_path_, text);
    if (!csv.empty()) write_file(out_ / "worst_reference.csv", csv);
  }

  void print_summary() const {
    std::cout << "falsify " << suite_.name << "/" << o_.scenario << ": " << res_.search << ", objective "
              << ff::to_string(res_.objective) << ", " << res_.records.size() << " evaluations in "
              << fmt(res_.wall_s, 3) << " s (-j " << res_.jobs << ", "
              << fmt(res_.wall_s > 0 ? res_.simulated_s / res_.wall_s : 0.0, 4) << " sim s per wall s)\n";
    if (ev_->on_bench() || ev_->certificate_declared() || base_->plan.controller.name == "plugin")
      std::cout << "  controller" << controller_title(*base_, *ev_) << "\n";
    if (all_.size() > 1)
      for (const auto& r : all_)
        std::cout << "  " << r.search << ": worst robustness "
                  << (r.best >= 0 ? fmt(r.records[static_cast<std::size_t>(r.best)].robustness, 6) : std::string("n/a"))
                  << (r.best >= 0 ? " at evaluation " + std::to_string(r.best) : std::string()) << "\n";
    if (res_.best >= 0) {
      print_worst();
    } else {
      std::cout << "  no evaluation counted (every run outside the certificate's assumptions or failed)\n";
    }
    if (std::isfinite(res_.certified_bound_fin_deg) && res_.worst_peak_fin_error_deg > 0)
      std::cout << "  " << (ev_->certificate_declared() ? "declared (not derived)" : "certified") << " bound "
                << fmt(res_.certified_bound_fin_deg, 4) << " deg / worst peak fin error "
                << fmt(res_.worst_peak_fin_error_deg, 4)
                << " deg = " << fmt(res_.certified_bound_fin_deg / res_.worst_peak_fin_error_deg, 4) << "\n";
    if (res_.outside > 0)
      std::cout << "  " << res_.outside << " evaluation(s) outside the certificate's assumptions"
                << (res_.objective == ff::Objective::kCertificate
                        ? " (recorded; they count only for --objective criteria)"
                        : " (counted for the criteria)")
                << "\n";
    std::cout << "  " << (res_.falsified ? "FALSIFIED" : "not falsified within the budget") << "; wrote "
              << (out_ / "falsify.json").string() << ", " << (out_ / "falsify.html").string()
              << (res_.best >= 0 ? ", " + worst_path_.string() : std::string()) << "\n";
  }

  void print_worst() const {
    const ff::Record& b = res_.records[static_cast<std::size_t>(res_.best)];
    std::cout << "  worst robustness " << fmt(b.robustness, 6) << " at evaluation " << b.index << ":";
    for (std::size_t i = 0; i < res_.dims.size(); ++i) std::cout << " " << res_.dims[i].name << "=" << fmt(b.x[i], 6);
    std::cout << "\n  peak fin error " << fmt(b.ev.peak_fin_error_deg, 4) << " deg, RMS "
              << fmt(b.ev.rms_fin_error_deg, 4) << " deg";
    if (res_.objective == ff::Objective::kCriteria) std::cout << ", worst criterion " << b.ev.worst_criterion;
    std::cout << "\n";
    if (!b.ev.not_evaluated.empty()) {
      std::cout << "  not evaluated in process (bus/timing):";
      for (const auto& k : b.ev.not_evaluated) std::cout << " " << k;
      std::cout << "\n";
    }
  }

  // In-process replay of worst.yaml (through the loader) and the bench run of the same file. (A bench search —
  // an external controller, CAN loss — has no in-process replay: its evaluations already were bench runs.)
  std::optional<int> confirm() const {
    double replay = NAN;
    try {
      const fb::Suite ws = fb::load_suite(worst_path_.string());
      if (!on_bench_) {
        const ff::Evaluation e = ff::Evaluator(ws.runs.at(0)).evaluate(ws.runs.at(0));
        replay = opt_.objective == ff::Objective::kCertificate ? e.cert_margin : e.criteria_margin;
      }
    } catch (const std::exception& e) {
      std::cerr << "finhil bench falsify --confirm: replaying worst.yaml: " << e.what() << "\n";
      return 2;
    }
    fb::BenchOptions bo;
    bo.suites = {worst_path_.string()};
    bo.out = out_ / "confirm";
    bo.progress = fb::ProgressMode::kQuiet;
    if (o_.domain >= 0) bo.domain = o_.domain;
    if (o_.can_port > 0) bo.can_port = o_.can_port;
    std::ostringstream bout, berr;
    const int brc = fb::run_bench(bo, bout, berr);
    double bench_r = NAN;
    try {
      std::ifstream in(bo.out / "report.json");
      const nlohmann::json rep = nlohmann::json::parse(in);
      bench_r = bench_robustness(rep.at("runs").at(0), opt_.objective);
      if (!std::isfinite(bench_r) || rep.at("runs").at(0).value("verdict", "") == "ERROR")  // say why
        for (const auto& why : rep.at("runs").at(0).value("reasons", nlohmann::json::array()))
          std::cerr << "finhil bench falsify --confirm: bench run: " << why.get<std::string>() << "\n";
    } catch (const std::exception& e) {
      std::cerr << berr.str() << "finhil bench falsify --confirm: no bench result (" << e.what() << "), bench exit "
                << brc << "\n";
      return 2;
    }
    const bool agree = std::isfinite(bench_r) && std::abs(bench_r - inproc_) <= kConfirmTol;
    std::cout << (external_ ? "  confirm: search evaluation (a bench run) " : "  confirm: in-process ")
              << fmt(inproc_, 17) << ", replay of worst.yaml " << fmt(replay, 17) << ", bench (lockstep) "
              << fmt(bench_r, 17) << ": |bench - in-process| = " << fmt(std::abs(bench_r - inproc_), 3)
              << (agree ? " <= " : " > ") << kConfirmTol
              << (agree ? (bench_r == inproc_ ? " (agree, bit for bit)" : " (agree)") : " (DISAGREE)")
              << "; bench records under " << bo.out.string() << "\n";
    return std::nullopt;
  }
};

}  // namespace

RunFn add_bench_falsify(CLI::App& bench, CLI::App*& sub) {
  auto o = std::make_shared<Opt>();
  sub = bench.add_subcommand("falsify", "Worst-case search over a scenario's search: block (in process; docs/falsify.md)");
  sub->add_option("suite", o->suite, "Suite file (YAML)")->required();
  sub->add_option("--scenario", o->scenario, "Scenario with a search: block")->required();
  sub->add_option("--search", o->search, "vertices | random | cmaes, or a comma list (one convergence curve each)")->capture_default_str();
  sub->add_option("--objective", o->objective, "certificate (margin 1 - sup sqrt(V/c)) | criteria (smallest normalised margin)")
      ->check(CLI::IsMember({"certificate", "criteria"}))
      ->capture_default_str();
  sub->add_option("--budget", o->budget, "Evaluations (default: the search block's budget, else 100)");
  sub->add_option("--seed", o->seed, "Search seed")->capture_default_str();
  sub->add_option("-j,--jobs", o->jobs, "Threads evaluating in parallel (results do not depend on it)")->capture_default_str();
  sub->add_option("--out,-o", o->out, "Output directory (default out/falsify/<scenario>)");
  sub->add_flag("--confirm", o->confirm, "Re-run worst.yaml on the bench (real processes, lockstep) and compare");
  sub->add_option("--domain", o->domain, "--confirm: base DDS domain of the bench run");
  sub->add_option("--can-port", o->can_port, "--confirm: UDP port of the bench's CAN bus");
  sub->add_flag("-q,--quiet", o->quiet, "No progress line");
  CLI::App* me = sub;
  return [o, me]() -> int {
    if (me->count("--budget") > 0 && o->budget == 0) {
      std::cerr << "finhil bench falsify: --budget: got '0', expected an integer >= 1 (a budget of 0 runs nothing); "
                   "nothing run\n";
      return 2;
    }
    return FalsifyCommand(*o).run();
  };
}

}  // namespace finhil::cli
