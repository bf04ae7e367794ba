#pragma once
// finhil::falsify — one run of a scenario in process: the plant (finhil::plant, the run's disturbance schedule),
// the sensors (seeded with the run's seed) and the controller (the same design code the controller node runs),
// scored like the reporter scores records: the certificate margin 1 − sup √(V/c) for t ≥ settle time with the
// design's sampled certificate (M, c), and the normalised criterion margins. Pure: no I/O; evaluate() is
// thread-safe (designs are computed once per distinct design input and shared).
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "finhil/bench/scenario.hpp"
#include "finhil/controller/design.hpp"

namespace finhil::falsify {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Evaluation {
  bool ok = true;                ///< false: the run could not be made (design refused, bad plant) — see error
  std::string error;
  double cert_margin = kNaN;     ///< 1 − sup √(V/c) over t ≥ settle time (NaN: no certificate)
  double criteria_margin = std::numeric_limits<double>::infinity();  ///< smallest normalised criterion margin
  std::string worst_criterion;   ///< the criterion that gives criteria_margin
  std::map<std::string, double> criteria;  ///< every evaluated criterion's normalised margin
  std::vector<std::string> not_evaluated;  ///< criteria the in-process loop cannot evaluate (bus, timing)
  bool outside_assumptions = false;  ///< a certificate assumption does not hold on this run
  std::string outside_why;
  double peak_fin_error_deg = 0.0, rms_fin_error_deg = 0.0;
  double peak_motor_error_deg = 0.0, rms_motor_error_deg = 0.0;
  double u_peak_V = 0.0, u_rms_V = 0.0, saturation_fraction = 0.0;
  double sup_ratio = kNaN;       ///< sup √(V/c) after the settle time
  double simulated_s = 0.0;
  std::string bench_run_dir;     ///< an external controller's evaluation: the bench run's records ("" in process)
};

class PluginPool;
class BenchEvaluator;

/// External controllers (docs/falsify.md "Controllers the bench did not design"): every evaluation is a real
/// bench run (lockstep, real processes, the reporter's scoring), one after the other on one bus.
struct BenchEvalOptions {
  std::string dir;                  ///< evaluation k goes to DIR/eval_<k>/ (suite.yaml + the bench's records)
  int domain = -1;                  ///< base DDS domain (< 0: the bench's default)
  int can_port = 0;                 ///< UDP port of the bench's CAN bus (0: the bench's default)
  double startup_timeout_s = 20.0;
};

class Evaluator {
 public:
  /// `base`: the scenario's run (its plant card text, overrides, controller and criteria). Built-in controllers and
  /// plugins (`plugin`, profile kind plugin: pooled instances, one per running evaluation, created serialised at
  /// setup) run in process. Throws std::runtime_error naming the problem (bad card, a design the controller
  /// refuses, a plugin that does not load, an external controller: use the BenchEvalOptions constructor).
  explicit Evaluator(const bench::RunSpec& base);
  /// An external controller (profile kind external): evaluate() runs each point on the bench (evaluate_bench.cpp).
  Evaluator(const bench::RunSpec& base, const BenchEvalOptions& bench);

  /// Run `run` (a point of the search applied to base) and score it. Thread-safe.
  [[nodiscard]] Evaluation evaluate(const bench::RunSpec& run) const;

  [[nodiscard]] const controller::Design& nominal_design() const noexcept { return *nominal_; }
  [[nodiscard]] bool has_certificate() const noexcept;
  /// The certified fin-error bound of the nominal design [deg] (NaN without certificate).
  [[nodiscard]] double certified_bound_fin_deg() const noexcept;
  /// The certificate is the controller owner's claim (a plugin's export, a profile's block): declared, not derived.
  [[nodiscard]] bool certificate_declared() const noexcept { return declared_; }
  /// Every evaluation is a bench run (an external controller).
  [[nodiscard]] bool on_bench() const noexcept { return static_cast<bool>(bench_); }

 private:
  struct Prepared;  ///< one distinct design input: the parsed plant card, the plant model and the design
  [[nodiscard]] std::shared_ptr<const Prepared> prepare(const bench::RunSpec& run) const;
  [[nodiscard]] std::shared_ptr<const controller::Design> design_for(const bench::RunSpec& run) const;
  std::shared_ptr<const controller::Design> nominal_;
  std::shared_ptr<PluginPool> plugins_;          ///< plugin controllers' instances (null: a built-in controller)
  std::shared_ptr<const BenchEvaluator> bench_;  ///< external controllers (null: in process)
  bool declared_ = false;
  mutable std::mutex mu_;
  mutable std::map<std::string, std::shared_ptr<const Prepared>> cache_;
};

}  // namespace finhil::falsify
