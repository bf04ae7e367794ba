// finhil::hil_io — the interlocks' configuration: validation, the key=value form the bench hands the controller
// node (--safety), a run's resolution of an actuator profile's limits, and the declared sensor calibration
// (see interlocks.hpp). Not real-time except the calibration functions.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "finhil/hil_io/interlocks.hpp"

namespace finhil::hil_io {

std::string validate(const SafetyConfig& c) {
  char buf[256];
  auto bad = [&](const char* what, double v) {
    std::snprintf(buf, sizeof buf, "safety: %s, got %.17g", what, v);
    return std::string(buf);
  };
  const auto finite = [](double v) { return std::isfinite(v); };
  if (!finite(c.angle_min_rad) || !finite(c.angle_max_rad) || !(c.angle_min_rad < c.angle_max_rad))
    return bad("angle_min_rad must be < angle_max_rad (finite)", c.angle_min_rad);
  if (!finite(c.pot_range_min_rad) || !finite(c.pot_range_max_rad) || !(c.pot_range_min_rad < c.pot_range_max_rad))
    return bad("pot_range_min_rad must be < pot_range_max_rad (finite)", c.pot_range_min_rad);
  if (c.angle_max_rad > c.pot_range_max_rad)
    return bad("angle_max_rad must lie within the potentiometer range (≤ pot_range_max_rad)", c.angle_max_rad);
  if (c.angle_min_rad < c.pot_range_min_rad)
    return bad("angle_min_rad must lie within the potentiometer range (≥ pot_range_min_rad)", c.angle_min_rad);
  if (!finite(c.rate_max_radps)) return bad("rate_max_radps must be finite (≤ 0 disables)", c.rate_max_radps);
  if (!finite(c.tach_range_radps)) return bad("tach_range_radps must be finite", c.tach_range_radps);
  if (!(c.gear_ratio > 0.0) || !finite(c.gear_ratio)) return bad("gear_ratio must be > 0", c.gear_ratio);
  if (!(c.pot_rate_hz > 0.0) || !finite(c.pot_rate_hz)) return bad("pot_rate_hz must be > 0", c.pot_rate_hz);
  if (!(c.rate_estimate_window_s > 0.0) || c.rate_estimate_window_s > 1.0)
    return bad("rate_estimate_window_s must be in (0, 1]", c.rate_estimate_window_s);
  if (c.limit_debounce_samples < 1 || c.limit_debounce_samples > 1000)
    return bad("limit_debounce_samples must be in [1, 1000]", c.limit_debounce_samples);
  if (!(c.heartbeat_timeout_s > 0.0) || c.heartbeat_timeout_s > 60.0)
    return bad("heartbeat_timeout_s must be in (0, 60]", c.heartbeat_timeout_s);
  if (!(c.sensor_timeout_s > 0.0) || c.sensor_timeout_s > 60.0)
    return bad("sensor_timeout_s must be in (0, 60]", c.sensor_timeout_s);
  if (!finite(c.status_timeout_s) || c.status_timeout_s > 60.0)
    return bad("status_timeout_s must be ≤ 60 (≤ 0 disables)", c.status_timeout_s);
  if (c.e2e_burst_errors < 1 || c.e2e_burst_errors > kMaxBurstErrors)
    return bad("e2e_burst_errors must be in [1, 64]", c.e2e_burst_errors);
  if (!(c.e2e_burst_window_s > 0.0) || c.e2e_burst_window_s > 60.0)
    return bad("e2e_burst_window_s must be in (0, 60]", c.e2e_burst_window_s);
  if (!(c.ramp_time_s >= 0.0) || c.ramp_time_s > 2.0) return bad("ramp_time_s must be in [0, 2]", c.ramp_time_s);
  if (!(c.prerun_window_s > 0.0) || c.prerun_window_s > 60.0)
    return bad("prerun_window_s must be in (0, 60]", c.prerun_window_s);
  if (c.prerun_min_sensor_frames > 100000)
    return bad("prerun_min_sensor_frames must be ≤ 100000", c.prerun_min_sensor_frames);
  if (c.pot_adc_bits < 2 || c.pot_adc_bits > 16) return bad("pot_adc_bits must be in [2, 16]", c.pot_adc_bits);
  if (c.tach_adc_bits < 2 || c.tach_adc_bits > 16) return bad("tach_adc_bits must be in [2, 16]", c.tach_adc_bits);
  if (!finite(c.pot_gain) || c.pot_gain == 0.0) return bad("pot_gain must be finite and non-zero", c.pot_gain);
  if (!finite(c.tach_gain) || c.tach_gain == 0.0) return bad("tach_gain must be finite and non-zero", c.tach_gain);
  if (!finite(c.pot_offset_rad) || !finite(c.tach_offset_radps))
    return bad("pot_offset_rad and tach_offset_radps must be finite", c.pot_offset_rad);
  if (!finite(c.stuck_pot_motion_rad) || !finite(c.stuck_pot_command_V) || !finite(c.stuck_pot_command_s) ||
      !finite(c.pot_tach_disagree_rad))
    return bad("stuck_pot_* and pot_tach_disagree_rad must be finite (≤ 0 disables)", c.stuck_pot_motion_rad);
  if (!(c.pot_tach_window_s > 0.0) || c.pot_tach_window_s * c.pot_rate_hz >= 60.0)
    return bad("pot_tach_window_s must be > 0 and span < 60 POT samples", c.pot_tach_window_s);
  return {};
}

namespace {
struct KvField {
  const char* key;
  double SafetyConfig::*d;
  int SafetyConfig::*i;
  std::uint32_t SafetyConfig::*u;
  bool SafetyConfig::*b;
};
constexpr std::array<KvField, 36> kKv{{
    {"angle_min_rad", &SafetyConfig::angle_min_rad, nullptr, nullptr, nullptr},
    {"angle_max_rad", &SafetyConfig::angle_max_rad, nullptr, nullptr, nullptr},
    {"rate_max_radps", &SafetyConfig::rate_max_radps, nullptr, nullptr, nullptr},
    {"limit_debounce_samples", nullptr, &SafetyConfig::limit_debounce_samples, nullptr, nullptr},
    {"pot_range_min_rad", &SafetyConfig::pot_range_min_rad, nullptr, nullptr, nullptr},
    {"pot_range_max_rad", &SafetyConfig::pot_range_max_rad, nullptr, nullptr, nullptr},
    {"tach_range_radps", &SafetyConfig::tach_range_radps, nullptr, nullptr, nullptr},
    {"gear_ratio", &SafetyConfig::gear_ratio, nullptr, nullptr, nullptr},
    {"use_tachometer", nullptr, nullptr, nullptr, &SafetyConfig::use_tachometer},
    {"tach_loss_stops", nullptr, nullptr, nullptr, &SafetyConfig::tach_loss_stops},
    {"pot_rate_hz", &SafetyConfig::pot_rate_hz, nullptr, nullptr, nullptr},
    {"rate_estimate_window_s", &SafetyConfig::rate_estimate_window_s, nullptr, nullptr, nullptr},
    {"heartbeat_timeout_s", &SafetyConfig::heartbeat_timeout_s, nullptr, nullptr, nullptr},
    {"sensor_timeout_s", &SafetyConfig::sensor_timeout_s, nullptr, nullptr, nullptr},
    {"status_timeout_s", &SafetyConfig::status_timeout_s, nullptr, nullptr, nullptr},
    {"e2e_burst_errors", nullptr, nullptr, &SafetyConfig::e2e_burst_errors, nullptr},
    {"e2e_burst_window_s", &SafetyConfig::e2e_burst_window_s, nullptr, nullptr, nullptr},
    {"ramp_time_s", &SafetyConfig::ramp_time_s, nullptr, nullptr, nullptr},
    {"prerun_window_s", &SafetyConfig::prerun_window_s, nullptr, nullptr, nullptr},
    {"prerun_min_sensor_frames", nullptr, nullptr, &SafetyConfig::prerun_min_sensor_frames, nullptr},
    {"prerun_require_sensors", nullptr, nullptr, nullptr, &SafetyConfig::prerun_require_sensors},
    {"fault_reset", nullptr, nullptr, nullptr, &SafetyConfig::fault_reset},
    {"pot_source_counts", nullptr, nullptr, nullptr, &SafetyConfig::pot_source_counts},
    {"pot_adc_bits", nullptr, nullptr, &SafetyConfig::pot_adc_bits, nullptr},
    {"pot_offset_rad", &SafetyConfig::pot_offset_rad, nullptr, nullptr, nullptr},
    {"pot_gain", &SafetyConfig::pot_gain, nullptr, nullptr, nullptr},
    {"tach_adc_bits", nullptr, nullptr, &SafetyConfig::tach_adc_bits, nullptr},
    {"tach_offset_radps", &SafetyConfig::tach_offset_radps, nullptr, nullptr, nullptr},
    {"tach_gain", &SafetyConfig::tach_gain, nullptr, nullptr, nullptr},
    {"stuck_pot_motion_rad", &SafetyConfig::stuck_pot_motion_rad, nullptr, nullptr, nullptr},
    {"stuck_pot_command_V", &SafetyConfig::stuck_pot_command_V, nullptr, nullptr, nullptr},
    {"stuck_pot_command_s", &SafetyConfig::stuck_pot_command_s, nullptr, nullptr, nullptr},
    {"pot_tach_disagree_rad", &SafetyConfig::pot_tach_disagree_rad, nullptr, nullptr, nullptr},
    {"pot_tach_window_s", &SafetyConfig::pot_tach_window_s, nullptr, nullptr, nullptr},
    {"end_stop_stops", nullptr, nullptr, nullptr, &SafetyConfig::end_stop_stops},
}};
}  // namespace

std::string to_kv(const SafetyConfig& c) {
  std::string s;
  char buf[96];
  for (const auto& f : kKv) {
    if (f.key == nullptr) break;
    if (f.d != nullptr) std::snprintf(buf, sizeof buf, "%s=%.17g", f.key, c.*(f.d));
    if (f.i != nullptr) std::snprintf(buf, sizeof buf, "%s=%d", f.key, c.*(f.i));
    if (f.u != nullptr) std::snprintf(buf, sizeof buf, "%s=%u", f.key, static_cast<unsigned>(c.*(f.u)));
    if (f.b != nullptr) std::snprintf(buf, sizeof buf, "%s=%d", f.key, c.*(f.b) ? 1 : 0);
    if (!s.empty()) s += ',';
    s += buf;
  }
  return s;
}

std::string parse_kv(const std::string& text, SafetyConfig& cfg) {
  SafetyConfig c = cfg;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find(',', pos);
    if (end == std::string::npos) end = text.size();
    const std::string item = text.substr(pos, end - pos);
    pos = end + 1;
    if (item.empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) return "safety: '" + item + "' is not key=value";
    const std::string key = item.substr(0, eq), val = item.substr(eq + 1);
    const KvField* field = nullptr;
    for (const auto& f : kKv) {
      if (f.key != nullptr && key == f.key) field = &f;
    }
    if (field == nullptr) return "safety: unknown key '" + key + "'";
    char* e = nullptr;
    const double v = std::strtod(val.c_str(), &e);
    if (val.empty() || e == nullptr || *e != '\0' || !std::isfinite(v))
      return "safety: " + key + ": got '" + val + "', expected a number";
    if (field->d != nullptr) c.*(field->d) = v;
    if (field->i != nullptr || field->u != nullptr || field->b != nullptr) {
      if (v != std::floor(v) || v < 0.0 || v > 4294967295.0)
        return "safety: " + key + ": got '" + val + "', expected a non-negative integer";
      if (field->i != nullptr) c.*(field->i) = static_cast<int>(std::min(v, 2147483647.0));
      if (field->u != nullptr) c.*(field->u) = static_cast<std::uint32_t>(v);
      if (field->b != nullptr) {
        if (v > 1.0) return "safety: " + key + ": got '" + val + "', expected 0 or 1";
        c.*(field->b) = v != 0.0;
      }
    }
  }
  if (std::string err = validate(c); !err.empty()) return err;
  cfg = c;
  return {};
}

SafetyConfig resolve_for_run(SafetyConfig s, const RunSafetyInputs& in) {
  s.gear_ratio = in.gear_ratio;
  if (in.sensors_from_card) {
    s.pot_range_min_rad = std::min(in.card_pot_min_rad, in.card_pot_max_rad);
    s.pot_range_max_rad = std::max(in.card_pot_min_rad, in.card_pot_max_rad);
    s.pot_rate_hz = in.card_pot_rate_hz;
    s.use_tachometer = in.card_tach_present;
    s.tach_range_radps = in.card_tach_range_radps;
    s.pot_adc_bits = in.card_pot_bits;
    s.tach_adc_bits = in.card_tach_bits;
    s.pot_offset_rad = s.tach_offset_radps = 0.0;  // the emulator's frames carry the card's own calibration
    s.pot_gain = s.tach_gain = 1.0;
    s.pot_source_counts = false;
  }
  s.use_tachometer = s.use_tachometer && in.controller_uses_tachometer;
  if (in.lockstep) {
    s.pot_rate_hz = 1.0 / in.control_period_s;  // Pot_Tick = k
    s.prerun_require_sensors = false;
    s.prerun_min_sensor_frames = 1;
  }
  s.angle_min_rad = std::max(s.angle_min_rad, s.pot_range_min_rad);
  s.angle_max_rad = std::min(s.angle_max_rad, s.pot_range_max_rad);
  return s;
}

double pot_counts_to_angle(const SafetyConfig& c, std::uint16_t counts) noexcept {
  const double full = static_cast<double>((1U << c.pot_adc_bits) - 1U);
  const double x = std::min(static_cast<double>(counts), full) / full;
  return c.pot_gain * (c.pot_range_min_rad + x * (c.pot_range_max_rad - c.pot_range_min_rad)) + c.pot_offset_rad;
}

double tach_counts_to_speed(const SafetyConfig& c, std::int16_t counts) noexcept {
  const double full = static_cast<double>((1U << (c.tach_adc_bits - 1U)) - 1U);
  return c.tach_gain * static_cast<double>(counts) / full * c.tach_range_radps + c.tach_offset_radps;
}

double pot_lsb_rad(const SafetyConfig& c) noexcept {
  return std::fabs(c.pot_gain) * (c.pot_range_max_rad - c.pot_range_min_rad) /
         static_cast<double>((1U << c.pot_adc_bits) - 1U);
}

}  // namespace finhil::hil_io
