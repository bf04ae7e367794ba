#pragma once
// finhil::sim — the in-process closed loop: the plant emulator (at its dt), the sensors sampled at their own
// rates (quantised and noisy per the plant card, seeded), and a controller at its control period (ZOH
// command); and the paper's scenario table on top of it. Used by tests, benchmarks and `finhil loop`. It is
// the one library that links both the emulator (finhil::plant) and the controllers (finhil::controller).
// Pure: no I/O, no threads.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "finhil/controller/controller.hpp"
#include "finhil/controller/reference.hpp"
#include "finhil/plant/fin_actuator.hpp"

namespace finhil::sim {

using controller::Command;
using controller::Controller;
using controller::Design;
using controller::ParamMap;
using controller::RefAxis;
using controller::ReferenceGenerator;

struct LoopConfig {
  double duration = 2.0;          ///< [s]
  double metrics_after = 1.0;     ///< RMS / peak tracking error are taken for t ≥ metrics_after [s]
  std::uint64_t seed = 1;         ///< sensor noise seed
  bool record = true;             ///< keep one LoopSample per control period
  bool tach_absent = false;       ///< force the tachometer channel absent (omega_m_valid = false)
  double theta_L0 = 0.0;          ///< initial fin angle [rad]
  double estimate_offset = 0.0;   ///< controller reset to (measured θ_m + offset) [rad]: observer's initial error
  double estimate_omega_offset = 0.0;  ///< controller reset with θ̇_m estimate = this [rad/s] (plant at rest)
};

/// One row per control period (CSV of `finhil loop`).
struct LoopSample {
  double t = 0.0;
  double theta_m = 0.0, omega_m = 0.0, i_a = 0.0, theta_L = 0.0, T_L = 0.0;  ///< truth
  double theta_d_m = 0.0, omega_d_m = 0.0, alpha_d_m = 0.0;                  ///< reference (motor)
  double y_theta_m = 0.0, y_omega_m = 0.0;                                    ///< measurements
  bool y_omega_valid = false;
  Command cmd{};                                                              ///< controller output
  double V = 0.0;        ///< certificate function at the true x̃ (truth − reference): x̃ᵀPx̃
  bool saturated = false;
};

struct LoopMetrics {
  double rms_err_fin_deg = 0.0;   ///< RMS of θ_L − K1K2 θ_m^d for t ≥ metrics_after [deg]
  double peak_err_fin_deg = 0.0;  ///< max |·| for t ≥ metrics_after [deg]
  double rms_err_motor_deg = 0.0;
  double peak_u_c = 0.0;          ///< max |u_c| [V]
  double saturation_fraction = 0.0;  ///< fraction of control periods with |u_c| clipped
  bool has_certificate = false;
  bool entered = false;           ///< x̃ (true state − reference) entered the certified region
  bool stayed = false;            ///< … and never left it after the first entry
  double entry_time = -1.0;       ///< [s] first entry (−1: never)
  double final_entry_time = -1.0; ///< [s] start of the stay that lasts to the end (−1: outside at the end)
  double V_final = 0.0;
  double bound = 0.0;             ///< V_bound of the design (certified region V ≤ V_bound)
  double est_err_theta_first = 0.0;  ///< max |θ_m − x̂1| over the first 10 ms [rad]
  double est_err_theta_last = 0.0;   ///< RMS |θ_m − x̂1| over the second half [rad]
  double est_err_omega_first = 0.0;  ///< max |θ̇_m − x̂2| over the first 10 ms [rad/s]
  double est_err_omega_last = 0.0;   ///< RMS |θ̇_m − x̂2| over the second half [rad/s]
  std::uint64_t cycles = 0;
};

struct LoopResult {
  std::vector<LoopSample> samples;
  LoopMetrics metrics;
};

/// Run the loop from rest (controller reset to the initial angle). Throws DesignError if the controller's
/// period is not a multiple of the plant step (within 1e-9) or the sensors' rates do not divide the plant step.
[[nodiscard]] LoopResult run_closed_loop(const plant::PlantParams& plant, Controller& ctl,
                                         const ReferenceGenerator& ref, const LoopConfig& cfg);

/// CSV header + rows of a LoopResult (t_s, theta_m_rad, omega_m_radps, theta_d_m_rad, omega_d_m_radps,
/// u_c_V, xhat1_rad, xhat2_radps, T_L_Nm, …). Pure string building.
[[nodiscard]] std::string loop_csv(const LoopResult& r);

/// The paper scenario: 5 sin(2π·3t) deg on `axis`, for every controller, `duration` each.
struct ScenarioRow {
  std::string controller;
  RefAxis axis = RefAxis::kMotor;
  LoopMetrics metrics;
  Design design;
  LoopResult result;
};
/// `params` maps a controller name to its design parameters (missing: defaults).
[[nodiscard]] std::vector<ScenarioRow> run_paper_scenario(const plant::PlantParams& plant, const LoopConfig& cfg,
                                                          double control_period = 1e-3,
                                                          const std::map<std::string, ParamMap>& params = {});
/// The metrics table (plain text) for the rows.
[[nodiscard]] std::string scenario_table(const std::vector<ScenarioRow>& rows);

}  // namespace finhil::sim
