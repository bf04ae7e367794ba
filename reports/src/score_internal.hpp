#pragma once
// Private to finhil::reports: the stages of score_run (score.cpp orchestrates them) and the helpers they share.
//   score_records.cpp      load the record files; run.json, plan.json, status.json; the time series → x~
//   score_certificate.cpp  design.json (the certificate reader) and the containment score against E
//   score_assumptions.cpp  every certificate assumption checked on the records
//   score_metrics.cpp      tracking error, effort, saturation, observer, plot series
//   score_criteria.cpp     criteria, the verdict and the expect
//   score_json.cpp         the lossless JSON round trip
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "finhil/reports/records.hpp"
#include "finhil/reports/score.hpp"

namespace finhil::reports::detail {

using nlohmann::json;

constexpr double kRad2Deg = 180.0 / std::numbers::pi;

inline bool finite(double v) { return std::isfinite(v); }

// ---- JSON field access with errors naming file and key (absent or null → NaN / "" / nullopt) ----
double get_num(const json& j, const char* key, const std::string& file, const std::string& path = "");
std::string get_str(const json& j, const char* key, const std::string& file, const std::string& path = "");
std::optional<bool> get_bool(const json& j, const char* key, const std::string& file, const std::string& path = "");
// 2x2 matrix as [[a,b],[c,d]] or [a,b,c,d]; false when absent.
bool get_mat2(const json& j, const char* key, const std::string& file, double out[2][2], const std::string& path = "");

std::string fmt(double v, int prec = 4);

// Everything the stages share besides the ScoredRun they fill.
struct Scoring {
  // Record files.
  json run, plan, design, status;
  Table ts;
  bool has_run = false, has_plan = false, has_design = false, has_status = false, has_ts = false;
  std::string f_run, f_plan, f_design, f_status, f_ts;  // file labels for errors
  bool incomplete = false;                               // a record missing or the run not completed
  std::vector<std::string> missing;                      // "missing record X" reasons (after the outcome's)
  // plan.json
  json criteria = json::object();
  double u_c_max = kNaN;            // plan u_c_max_V, else design plant.u_c_max(_V)
  double control_period_s = kNaN;
  std::string card_yaml;            // plan.json plant_card_yaml (the true plant's card)
  std::map<std::string, std::string> overrides;  // plan.json plant_overrides
  // design.json
  std::string rho_lumping;          // design.json rho.lumping ("" when absent)
  double rho_margin = kNaN, rho_extra = kNaN;
  // Time series (whole run, one entry per row).
  bool series_ok = false;
  std::vector<double> t, x1, x2, err_fin;   // x~ (motor, rad, rad/s), fin-angle error (rad)
  std::vector<double> V_over_c;             // x~ᵀ M x~ / c (NaN without a certificate)
  std::vector<double> e_over_rho, e_over_rho_tel;  // filled by the assumption stage (NaN when unavailable)

  void bad(ScoredRun& r, const std::string& msg) const {
    r.reasons.push_back(msg);
    r.bad_records = true;
  }
};

// score_records.cpp
void load_records(const std::filesystem::path& run_dir, ScoredRun& r, Scoring& s);
void read_run_json(ScoredRun& r, Scoring& s);
void read_plan_json(ScoredRun& r, Scoring& s);
void read_status_json(ScoredRun& r, Scoring& s);
void read_time_series(ScoredRun& r, Scoring& s, const ScoreOptions& opt);
// score_certificate.cpp
void read_design(ScoredRun& r, Scoring& s);
void score_containment(ScoredRun& r, Scoring& s);
// score_assumptions.cpp
void check_assumptions(ScoredRun& r, Scoring& s);
// score_metrics.cpp
void compute_metrics(ScoredRun& r, const Scoring& s);
void compute_plot(ScoredRun& r, const Scoring& s, const ScoreOptions& opt);
// score_criteria.cpp
void evaluate_criteria(ScoredRun& r, Scoring& s);
void decide_verdict(ScoredRun& r, const Scoring& s);

}  // namespace finhil::reports::detail
