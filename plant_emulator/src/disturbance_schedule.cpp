// finhil::plant — DisturbanceSchedule: load and flow segments evaluated at time t without allocation.
#include "finhil/plant/disturbance_schedule.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace finhil::plant {

namespace {

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("DisturbanceSchedule: " + what); }

// U of the profile defined by segments [0, k) at time t ≥ t_start of segment k−1 (or the nominal).
double flow_value(double nominal, const std::vector<FlowSegment>& f, const std::vector<double>& U0, std::size_t k,
                  double t) {
  if (k == 0) return nominal;
  const FlowSegment& s = f[k - 1];
  const double U_start = U0[k - 1];
  if (s.ramp_time <= 0.0 || t >= s.t_start + s.ramp_time) return s.U_target;
  const double a = (t - s.t_start) / s.ramp_time;
  return U_start + a * (s.U_target - U_start);
}

}  // namespace

DisturbanceSchedule::DisturbanceSchedule(const LoadParams& nominal, std::vector<LoadSegment> load,
                                         std::vector<FlowSegment> flow)
    : nominal_(nominal), load_(std::move(load)), flow_(std::move(flow)) {
  for (std::size_t i = 0; i < load_.size(); ++i) {
    const auto& s = load_[i];
    const std::string id = "load segment " + std::to_string(i);
    if (!std::isfinite(s.t_start)) bad(id + ": t_start is not finite");
    if (i > 0 && s.t_start < load_[i - 1].t_start) bad(id + ": t_start decreases");
    for (double d : s.d)
      if (!std::isfinite(d)) bad(id + ": a coefficient d is not finite");
    if (!std::isfinite(s.extra_torque)) bad(id + ": extra_torque is not finite");
  }
  flow_U_start_.resize(flow_.size());
  for (std::size_t i = 0; i < flow_.size(); ++i) {
    const auto& s = flow_[i];
    const std::string id = "flow segment " + std::to_string(i);
    if (!std::isfinite(s.t_start)) bad(id + ": t_start is not finite");
    if (i > 0 && s.t_start < flow_[i - 1].t_start) bad(id + ": t_start decreases");
    if (!(s.ramp_time >= 0.0) || !std::isfinite(s.ramp_time)) bad(id + ": ramp_time must be >= 0");
    if (!(s.U_target >= 0.0) || !std::isfinite(s.U_target)) bad(id + ": U_target must be >= 0");
    flow_U_start_[i] = flow_value(nominal_.U, flow_, flow_U_start_, i, s.t_start);
  }
}

double DisturbanceSchedule::flow_speed(double t) const noexcept {
  // k = number of flow segments with t_start <= t
  const auto it = std::upper_bound(flow_.begin(), flow_.end(), t,
                                   [](double tt, const FlowSegment& s) { return tt < s.t_start; });
  const auto k = static_cast<std::size_t>(it - flow_.begin());
  return flow_value(nominal_.U, flow_, flow_U_start_, k, t);
}

Disturbance DisturbanceSchedule::at(double t) const noexcept {
  Disturbance d;
  const auto it = std::upper_bound(load_.begin(), load_.end(), t,
                                   [](double tt, const LoadSegment& s) { return tt < s.t_start; });
  if (it == load_.begin()) {
    d.model = nominal_.model;
    d.d = nominal_.d;
    d.extra_torque = 0.0;
  } else {
    const LoadSegment& s = *(it - 1);
    d.model = s.model;
    d.d = s.d;
    d.extra_torque = s.extra_torque;
  }
  d.U = flow_speed(t);
  return d;
}

}  // namespace finhil::plant
