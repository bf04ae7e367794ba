#pragma once
// finhil::falsify — external controllers through the bench (docs/falsify.md "Controllers the bench did
// not design"): the in-process loop cannot run a controller that is whatever answers on the bus, so every
// evaluation becomes a real bench run. The point is written as a concrete one-run suite (the code that writes
// worst.yaml), run with the bench machinery `--confirm` uses (finhil::bench::run_bench: lockstep, real processes,
// the external controller on the bus), and scored from its records by the reporter (report.json). Sequential:
// one bus, one run at a time. This is the one part of finhil::falsify that does I/O (files, processes).
#include <cstddef>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

#include "finhil/bench/scenario.hpp"
#include "finhil/falsify/evaluate.hpp"

namespace finhil::falsify {

/// One concrete run as a replayable one-run suite: worst_yaml()'s text, with the plugin library as an absolute
/// path and, for an external controller, `controller: {profile: ABSOLUTE_PATH}` (how the bench reaches it).
[[nodiscard]] std::string concrete_suite_yaml(const bench::RunSpec& run, const std::string& name, bool falsified,
                                              const std::string& note, const std::string& csv_name,
                                              std::string* csv_out);

/// An Evaluation from one run of the reporter's report.json (`runs[i]`): the certificate margin
/// (stability.margin), every applicable criterion's normalised margin, the metrics, outside the certificate's
/// assumptions (certificate_result outside_assumptions), ok = false for an ERROR run (its reasons).
[[nodiscard]] Evaluation evaluation_from_report(const nlohmann::json& run);

class BenchEvaluator {
 public:
  explicit BenchEvaluator(BenchEvalOptions o) : o_(std::move(o)) {}
  /// One bench run of `run` (serialised: one bus). Never throws: a run that cannot be made is ok = false.
  [[nodiscard]] Evaluation evaluate(const bench::RunSpec& run) const;

 private:
  BenchEvalOptions o_;
  mutable std::mutex mu_;
  mutable std::size_t n_ = 0;
};

}  // namespace finhil::falsify
