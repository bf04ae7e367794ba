#pragma once
// Scoring one run against the controller's own certificate (a sampled-data invariant ellipsoid, design.json
// `certificate`) and the scenario's pass criteria. A pure function of the run directory (docs/records.md,
// docs/reports.md). Every double that is NaN means "not available / not applicable" (JSON null).
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/controller/certificate_kind.hpp"
#include "finhil/controller/certificate_record.hpp"
#include "finhil/reports/records.hpp"

namespace finhil::reports {

enum class Verdict { pass, fail, error, outside_certificate };
enum class Expect { pass, fail, outside_certificate, error };
using CertificateKind = controller::CertificateKind;  // one definition (controller/certificate_kind.hpp)
enum class StateSource { truth, measured };
enum class AssumptionStatus { held, violated, unavailable, not_applicable };

const char* to_string(Verdict v);            // "PASS" "FAIL" "ERROR" "OUTSIDE_CERTIFICATE"
const char* to_string(Expect e);             // "pass" "fail" "outside_certificate" "error"
const char* to_string(StateSource s);        // "truth" "measured"
const char* to_string(AssumptionStatus s);   // "held" "violated" "unavailable" "not_applicable"

// design.json `certificate` as read by its one reader, beside its writer in the controller library
// (finhil/controller/certificate_record.hpp): E = { x~ᵀ M x~ ≤ c }, x~ = [θ_m − θ_mᵈ, ω_m − ω_mᵈ] (true tracking
// error, motor side), the assumptions its proof makes about the run, and the informative 3-state bound.
using CertificateAssumptions = controller::CertificateAssumptions;
using Inductance = controller::CertificateInductance;
using Certificate = controller::CertificateRecord;

// Containment score against E (docs/reports.md §Score).
struct Stability {
  bool applicable = false;             // a sampled_ellipsoid certificate
  double margin = kNaN;                // 1 − sup_{t ≥ T_settle} sqrt(V / c)
  double sup_ratio = kNaN;             // sup_{t ≥ T_settle} sqrt(V / c)
  double V_over_c_max = kNaN;          // sup_{t ≥ T_settle} V / c
  double t_V_over_c_max = kNaN;        // where it is reached
  double first_exit_t_s = kNaN;        // first sample t ≥ T_settle with V > c (NaN: none)
  double first_exit_V_over_c = kNaN;   // V / c there
  double entry_time_s = kNaN;          // first sample of the final in-set stretch (NaN: ends outside)
  double first_entry_time_s = kNaN;    // first sample with V ≤ c
  bool stays_after_settle = false;     // V ≤ c for every sample with t ≥ T_settle
  std::optional<bool> entry_claim_held;  // certificate.entry_time_s given: V ≤ c for every t ≥ that time
  std::size_t samples = 0;             // samples with an available x~ (whole run)
  std::size_t samples_after_settle = 0;
};

// Assumption 2 (the uncertainty inside the box at the TRUE state): ρ(x,t) ≥ max over the box |e(x,σ)|,
// checked with the design's own bounding function (plant card + overrides from plan.json, lumping/margin/extra
// from design.json rho) at the true θ_m, ω_m and the reference; e(t) the true lumped uncertainty of the same
// lumping. Kept as its own record (the `uncertainty_in_box` entry of ScoredRun::assumptions summarises it).
struct Assumption {
  AssumptionStatus status = AssumptionStatus::unavailable;
  std::string method;                // "bounding function at the true state (...)" | "telemetry rho (...)" | ""
  double max_ratio = kNaN;           // max |e| / rho_true
  double violation_fraction = kNaN;  // fraction of checked samples with |e| > rho_true (rel. tol 1e-9)
  double first_violation_t_s = kNaN;
  std::size_t samples = 0;
  std::string detail;
  // |e| against the controller's telemetry column rho + the certificate's delta_rho (the `e_within_rho` assumption).
  double telemetry_max_ratio = kNaN;
  std::size_t telemetry_exceed = 0;
  std::size_t telemetry_samples = 0;
};

// One certificate assumption checked on the run's records (docs/reports.md §Assumption scope).
struct AssumptionCheck {
  std::string name;                  // sample_period, uncertainty_in_box, e_within_rho, noise_theta_m,
                                     // noise_omega_m, no_can_loss, no_stale_samples, saturation_free
  std::optional<bool> held;          // nullopt: unavailable (never counted as held)
  double value = kNaN;               // the worst value seen (unit in detail)
  double limit = kNaN;
  std::string detail;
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
  double e2e_errors = kNaN;          // sum over nodes: E2E check failures (status.json)
  double e2e_timeouts = kNaN;        // sum over nodes: E2E timeouts, stale episodes (status.json)
  double watchdog_trips = kNaN;
  double bus_load_percent = kNaN;     // status.json bus.load_percent (mean)
  double bus_load_percent_max = kNaN;
  double observer_rms_error_deg = kNaN;   // xhat1 − θ_m (motor, deg), t ≥ T_settle, truth only
  double observer_peak_error_deg = kNaN;
  double observer_rms_speed_error_radps = kNaN;
  double compute_ns_max = kNaN;
  // AMP_CMD on the bus → the application the actuator echoes in ACT_APPLIED (status.json loop_latency)
  double loop_latency_p50_ms = kNaN;
  double loop_latency_p99_ms = kNaN;
  double loop_latency_max_ms = kNaN;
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
  std::vector<double> t_s, ref_fin_deg, fin_deg, err_fin_deg, u_c_V;
  std::vector<double> V_over_c;         // x~ᵀ M x~ / c (empty/NaN without a certificate)
  std::vector<double> e_over_rho;       // |e| / ρ(true state) (Assumption 2), NaN where unavailable
  std::vector<double> e_over_rho_tel;   // |e| / telemetry rho
};

struct ScoredRun {
  std::filesystem::path run_dir;
  std::string run_id, suite, scenario, controller;
  std::string content_id;                // the bench's content address (plan + build); "" when not known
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
  std::optional<bool> uses_tachometer;   // design.json uses_tachometer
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
  // "contained" | "left_set" | "outside_assumptions" | "unavailable" | "not_applicable"
  std::string certificate_result = "not_applicable";
  Assumption assumption;                          // Assumption 2 details
  std::vector<AssumptionCheck> assumptions;       // every certificate assumption (empty without a certificate)
  AssumptionStatus assumptions_status = AssumptionStatus::not_applicable;  // violated if any held == false
  Metrics metrics;
  std::vector<CriterionResult> criteria;
  std::string compare_key;               // runs with equal keys ran the same conditions (comparison view)
  std::string compare_title;
  nlohmann::json stop_reasons = nlohmann::json::array();
  nlohmann::json fault_resets = nlohmann::json::array();  // status.json: Amp_FaultReset in pre-run (bus_timing.hpp)
  PlotData plot;
};

struct ScoreOptions {
  std::size_t plot_buckets = 500;          // decimation buckets per plot signal
  double derivative_half_window_s = 0.005; // measured velocity: central difference over ±this (≥ 1 sample)
};

// Criteria names the reporter understands (docs/reports.md); the bench's known_criteria() and
// docs/scenario-schema.json list the same names (test: finhil_criteria_lists_test).
const std::vector<std::string>& supported_criteria();

// The loop-latency line and one line per fault reset of a run, as the HTML and Markdown reports show them
// ("" / empty: nothing measured, no reset).
std::string loop_latency_text(const ScoredRun& r);
std::vector<std::string> fault_reset_texts(const ScoredRun& r);

// Score one run directory. Never throws for a bad or incomplete run: the result is then an ERROR with the
// reason (file:line:col for malformed records, bad_records = true).
ScoredRun score_run(const std::filesystem::path& run_dir, const ScoreOptions& options = {});

// Lossless JSON round trip of a scored run (used by report.json and `finhil report merge`).
nlohmann::json to_json(const ScoredRun& run);
ScoredRun scored_run_from_json(const nlohmann::json& j);  // throws RecordError on a malformed document

}  // namespace finhil::reports
