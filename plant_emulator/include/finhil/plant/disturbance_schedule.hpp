#pragma once
// finhil::plant — a pure, time-indexed disturbance schedule: load segments (model, d1..d5, extra torque)
// and flow segments (U ramps linearly to a target). Construction may allocate and validates the segments;
// at(t) is real-time safe (no allocation, no exceptions; binary search over the segment times).
#include <array>
#include <vector>

#include "finhil/plant/fin_actuator.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::plant {

/// From t_start on (until the next segment) the load follows `model` with coefficients `d`, plus
/// `extra_torque` [N·m] at the fin (a sudden load change). Mirrors finhil::msg::LoadSegment.
struct LoadSegment {
  double t_start = 0.0;  ///< [s]
  LoadModel model = LoadModel::kEq14;
  std::array<double, 5> d{0.0756, -0.6710, 0.0, 0.0, 0.0};
  double extra_torque = 0.0;  ///< [N·m]
};

/// From t_start on, the flow speed ramps linearly from its value at t_start to U_target over ramp_time
/// (0 = a step), then holds. Mirrors finhil::msg::FlowSegment.
struct FlowSegment {
  double t_start = 0.0;   ///< [s]
  double U_target = 15.0; ///< [m/s]
  double ramp_time = 0.0; ///< [s]
};

class DisturbanceSchedule {
 public:
  /// Before the first load segment the nominal load applies (model, d from `nominal`, no extra torque);
  /// before the first flow segment U = nominal.U. Segments must have finite, non-decreasing t_start
  /// (each list separately), ramp_time ≥ 0, U_target ≥ 0, finite d; otherwise std::invalid_argument
  /// naming the segment and the field.
  explicit DisturbanceSchedule(const LoadParams& nominal, std::vector<LoadSegment> load = {},
                               std::vector<FlowSegment> flow = {});

  /// The disturbance in force at time t [s]. Real-time safe.
  [[nodiscard]] Disturbance at(double t) const noexcept;  // real-time
  /// Flow speed at time t [s]. Real-time safe.
  [[nodiscard]] double flow_speed(double t) const noexcept;  // real-time

  [[nodiscard]] const std::vector<LoadSegment>& load_segments() const noexcept { return load_; }
  [[nodiscard]] const std::vector<FlowSegment>& flow_segments() const noexcept { return flow_; }

 private:
  LoadParams nominal_;
  std::vector<LoadSegment> load_;
  std::vector<FlowSegment> flow_;
  std::vector<double> flow_U_start_;  ///< U at each flow segment's t_start (where its ramp begins)
};

}  // namespace finhil::plant
