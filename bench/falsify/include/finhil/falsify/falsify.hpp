#pragma once
// finhil::falsify — the worst-case search driver (docs/falsify.md): ask a batch from the algorithm,
// evaluate it in process on `jobs` threads, tell the values back in order, until the budget is spent. The batch
// size is the algorithm's own (never -j), every evaluation uses the scenario's seed, so a seeded search gives the
// same evaluations at any -j. Output builders (falsify.json, worst.yaml, the HTML page) are pure string builders.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "finhil/bench/scenario.hpp"
#include "finhil/bench/scenario_search.hpp"
#include "finhil/falsify/evaluate.hpp"

namespace finhil::falsify {

enum class Objective : std::uint8_t { kCertificate, kCriteria };
[[nodiscard]] const char* to_string(Objective o) noexcept;

struct Options {
  std::string search = "cmaes";
  std::size_t budget = 100;
  std::uint64_t seed = 1;
  unsigned jobs = 1;
  Objective objective = Objective::kCertificate;
  /// Called after every batch (evaluations done, budget, best so far); may be empty.
  std::function<void(std::size_t done, std::size_t budget, double best)> progress;
};

struct Record {
  std::size_t index = 0;
  std::vector<double> unit;    ///< the point in [0, 1]^n
  std::vector<double> x;       ///< physical values (SearchSpace::dims order)
  double robustness = kNaN;    ///< the objective's value (NaN: run not possible)
  bool counted = true;         ///< false: outside the certificate's assumptions (certificate objective only) or error
  Evaluation ev;
  double wall_s = 0.0;         ///< wall time of this evaluation [s] (not deterministic)
};

struct Result {
  std::string search;
  Objective objective = Objective::kCertificate;
  std::uint64_t seed = 0;
  std::size_t budget = 0;
  unsigned jobs = 1;
  std::vector<bench::SearchDim> dims;
  std::vector<Record> records;
  std::vector<double> best_so_far;  ///< per evaluation: the smallest counted robustness so far (NaN before any)
  std::ptrdiff_t best = -1;         ///< index of the worst case (smallest counted robustness; -1: none)
  bool falsified = false;           ///< best robustness < 0
  std::size_t outside = 0;          ///< evaluations outside the certificate's assumptions
  double wall_s = 0.0, simulated_s = 0.0;
  double certified_bound_fin_deg = kNaN;  ///< the nominal design's certified fin-error bound
  double worst_peak_fin_error_deg = 0.0;  ///< the largest peak fin error over every counted evaluation
};

/// Map a unit point onto the search box.
[[nodiscard]] std::vector<double> to_physical(const std::vector<bench::SearchDim>& dims, const std::vector<double>& u);

/// Run the search. Throws std::invalid_argument (bad search name, budget 0, nothing to falsify: the certificate
/// objective without a certificate, the criteria objective without criteria, CAN loss in the space).
[[nodiscard]] Result falsify(const bench::RunSpec& base, const bench::SearchSpace& space, const Evaluator& ev,
                             const Options& opt);

/// falsify.json: options, dimensions, every evaluation (parameters, robustness, margins, time), the worst case.
[[nodiscard]] std::string result_json(const Result& r, const std::string& suite, const std::string& scenario);

/// A replayable suite of one concrete scenario (the run `r` as YAML, `expect: fail` when `falsified`). Absolute
/// plant card path. A piecewise reference is written to `csv_out` (t_s,value_rad) named `csv_name`.
[[nodiscard]] std::string worst_yaml(const bench::RunSpec& r, const std::string& name, bool falsified,
                                     const std::string& note, const std::string& csv_name, std::string* csv_out);

/// The HTML page: summary table, the convergence plot (best robustness vs evaluations, inline SVG) per result.
[[nodiscard]] std::string report_html(const std::vector<Result>& results, const std::string& title);

}  // namespace finhil::falsify
