#pragma once
// Scoring one run against the controller's own certificate (practical stability, paper §4–5) and the
// scenario's pass criteria. A pure function of the run directory (docs/records.md, docs/reports.md).
// Every double that is NaN means "not available / not applicable" (JSON null).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/reports/records.hpp"

namespace finhil::reports {

enum class Verdict { pass, fail, error, outside_certificate };
enum class Expect { pass, fail, outside_certificate };
enum class CertificateKind { lyapunov_ball, output_ball, none };
enum class StateSource { truth, measured };
enum class AssumptionStatus { held, violated, unavailable, not_applicable };

const char* to_string(Verdict v);            // "PASS" "FAIL" "ERROR" "OUTSIDE_CERTIFICATE"
const char* to_string(Expect e);             // "pass" "fail" "outside_certificate"
const char* to_string(CertificateKind k);    // "lyapunov_ball" "output_ball" "none"
const char* to_string(StateSource s);        // "truth" "measured"
const char* to_string(AssumptionStatus s);   // "held" "violated" "unavailable" "not_applicable"

// The certified region the run is scored against, as read from design.json `certificate`.
struct Certificate {
  CertificateKind kind = CertificateKind::none;
  double V_bound = kNaN;            // region V = x~ᵀ P x~ ≤ V_bound (output_ball: see V_bound_source)
  double R = kNaN;                  // output_ball radius ||x~|| ≤ R, eq. (42)
  std::string V_bound_source;          // "certificate.V_bound" | "lambda_max(P)*R^2" | ""
  double P[2][2] = {{kNaN, kNaN}, {kNaN, kNaN}};
  double theta_m_bound_deg = kNaN;  // certified bound projected on the motor-angle error
  double theta_L_bound_deg = kNaN;  // … on the fin-angle error (= gear ratio × motor)
  std::string theta_bound_source;      // "design.json" | "computed sqrt(V_bound (P^-1)_11)" | "R"
};

// Practical stability score (docs/reports.md §Score).
struct Stability {
  bool applicable = false;             // a certificate and P exist
  double margin = kNaN;          // 1 − sup_{t ≥ T_settle} sqrt(V / V_bound)
  double sup_ratio = kNaN;       // sup_{t ≥ T_settle} sqrt(V / V_bound)
  double entry_time_s = kNaN;    // first sample of the final in-region stretch (NaN: ends outside)
  double first_entry_time_s = kNaN;  // first sample with V ≤ V_bound
  bool stays_after_settle = false;     // V ≤ V_bound for every sample with t ≥ T_settle
  double ball_ratio_max = kNaN;  // output_ball: sup_{t ≥ T_settle} ||x~|| / R
  double V_max_after_settle = kNaN;
  std::size_t samples = 0;             // samples with an available x~ (whole run)
  std::size_t samples_after_settle = 0;
};

// Assumption 2: ρ(x,t) ≥ max over the box |e(x,σ)|, checked at the TRUE state (docs/reports.md §Assumption 2):
// ρ_true(t) = the design's bounding function (plant card + overrides from plan.json, lumping/margin/extra from
// design.json rho) evaluated at the true θ_m, ω_m and the reference; e(t) the true lumped uncertainty of the
// same lumping. The controller's telemetry rho (evaluated at ITS state, e.g. x̂) is kept as a statistic only.
struct Assumption {
  AssumptionStatus status = AssumptionStatus::unavailable;
  std::string method;                // "bounding function at the true state (...)" | "telemetry rho (...)" | ""
  double max_ratio = kNaN;           // max |e| / rho_true
  double violation_fraction = kNaN;  // fraction of checked samples with |e| > rho_true (rel. tol 1e-9)
  double first_violation_t_s = kNaN;
  std::size_t samples = 0;
  std::string detail;
  // Statistic (not a verdict): |e_true| against the controller's telemetry column rho.
  double telemetry_max_ratio = kNaN;
  std::size_t telemetry_exceed = 0;
  std::size_t telemetry_samples = 0;
};

struct Metrics {
  double rms_fin_error_deg = kNaN;    // t ≥ T_settle
  double peak_fin_error_deg = kNaN;
  double rms_motor_error_deg = kNaN;
  double peak_motor_error_deg = kNaN;
  double u_rms_V = kNaN;              // whole run
  double u_peak_V = kNaN;
  double saturation_fraction = kNaN;  // whole run
  std::string saturation_source;                      // "saturated column" | "|u_c_V| >= u_c_max_V" | ""
  double deadline_misses = kNaN;      // sum over nodes (status.json)
  double lateness_p99_us = kNaN;      // max over nodes
  double lateness_max_us = kNaN;
  double can_errors = kNaN;
  double e2e_errors = kNaN;
  double watchdog_trips = kNaN;
  double bus_load_percent = kNaN;     // status.json bus.load_percent (mean)
  double bus_load_percent_max = kNaN;
  double observer_rms_error_deg = kNaN;   // xhat1 − θ_m (motor, deg), t ≥ T_settle, truth only
  double observer_peak_error_deg = kNaN;
  double observer_rms_speed_error_radps = kNaN;
  double compute_ns_max = kNaN;
};

struct CriterionResult {
  std::string name;              // e.g. "rms_fin_error_deg_max"
  std::string metric;            // e.g. "rms_fin_error_deg"
  std::string unit;
  bool is_min = false;           // *_min: value must exceed (margin_min: strictly) the limit
  double limit = kNaN;
  double value = kNaN;
  bool applicable = true;        // false: skipped (margin_min without a certificate)
  bool implicit = false;         // added by the reporter (margin_min 0 when a certificate exists)
  bool passed = false;
  double margin = kNaN;             // limit − value (max) / value − limit (min), metric unit
  double margin_normalized = kNaN;  // margin / |limit| (margin itself when limit = 0)
  std::string detail;
};

// Decimated signals for the plots (min/max per bucket, so peaks survive).
struct PlotData {
  std::vector<double> t_s, ref_fin_deg, fin_deg, err_fin_deg, u_c_V, V;
};

struct ScoredRun {
  std::filesystem::path run_dir;
  std::string run_id, suite, scenario, controller;
  std::string outcome, outcome_reason;   // run.json
  std::string actuator;                  // emulator | external
  bool truth = false;
  StateSource state_source = StateSource::measured;
  std::string state_note;                // "true state (emulator ground truth)" | "measured, not true state"
  std::string velocity_source;           // how ω̃ was obtained
  double settle_time_s = kNaN;
  double duration_s = kNaN;
  double wall_s = kNaN;
  double gear_ratio = kNaN;  // θ_L / θ_m = K1 K2
  std::size_t rows = 0;
  Expect expect = Expect::pass;
  Verdict verdict = Verdict::error;
  bool criteria_passed = false;
  bool met_expect = false;
  bool bad_records = false;              // a record file was malformed (file:line:col in reasons)
  std::vector<std::string> reasons;      // why not PASS (or why ERROR)
  std::vector<std::string> notes;        // informational
  Certificate certificate;
  Stability stability;
  Assumption assumption;
  Metrics metrics;
  std::vector<CriterionResult> criteria;
  std::string compare_key;               // runs with equal keys ran the same conditions (comparison view)
  std::string compare_title;
  nlohmann::json stop_reasons = nlohmann::json::array();
  PlotData plot;
};

struct ScoreOptions {
  std::size_t plot_buckets = 500;          // decimation buckets per plot signal
  double derivative_half_window_s = 0.005; // measured velocity: central difference over ±this (≥ 1 sample)
};

// Criteria names the reporter understands (docs/reports.md).
const std::vector<std::string>& supported_criteria();

// Score one run directory. Never throws for a bad or incomplete run: the result is then an ERROR with the
// reason (file:line:col for malformed records, bad_records = true).
ScoredRun score_run(const std::filesystem::path& run_dir, const ScoreOptions& options = {});

// Lossless JSON round trip of a scored run (used by report.json and `finhil report merge`).
nlohmann::json to_json(const ScoredRun& run);
ScoredRun scored_run_from_json(const nlohmann::json& j);  // throws RecordError on a malformed document

}  // namespace finhil::reports
