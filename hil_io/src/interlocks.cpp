// finhil::hil_io — actuator safety interlocks (see interlocks.hpp).
#include "finhil/hil_io/interlocks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace finhil::hil_io {

namespace {

constexpr double kRadToDeg = 57.29577951308232;
/// Sensor values within this distance outside the calibrated range still count as plausible (rounding of
/// the calibration; the wire resolution is 5e-5 rad).
constexpr double kPotRangeToleranceRad = 1e-3;
constexpr double kTachRangeToleranceFraction = 0.01;

struct ReasonInfo {
  StopReason reason;
  const char* name;
  const char* text;
};
constexpr std::array<ReasonInfo, kStopReasonCount> kReasons{{
    {StopReason::kNone, "none", "no stop"},
    {StopReason::kPreRunBusSilent, "prerun_bus_silent", "pre-run: no frame on the bus"},
    {StopReason::kPreRunNoHeartbeat, "prerun_no_heartbeat", "pre-run: no operational actuator heartbeat"},
    {StopReason::kPreRunNoStatus, "prerun_no_status", "pre-run: no usable actuator status frame"},
    {StopReason::kPreRunNoSensor, "prerun_no_sensor", "pre-run: too few usable sensor frames"},
    {StopReason::kPreRunSensorFault, "prerun_sensor_fault", "pre-run: a sensor reports a fault or clipping"},
    {StopReason::kPreRunImplausible, "prerun_implausible", "pre-run: a sensor value outside its calibrated range"},
    {StopReason::kPreRunOutOfRange, "prerun_out_of_range", "pre-run: fin outside the soft angle limits"},
    {StopReason::kPreRunAmplifierEnabled, "prerun_amplifier_enabled",
     "pre-run: the actuator reports the amplifier enabled before the start"},
    {StopReason::kPreRunActuatorFault, "prerun_actuator_fault", "pre-run: the actuator is not ready (Boot or Fault)"},
    {StopReason::kPreRunE2eErrors, "prerun_e2e_errors", "pre-run: E2E errors on the actuator's frames"},
    {StopReason::kSoftLimitAngle, "soft_limit_angle", "fin angle beyond the soft limit"},
    {StopReason::kSoftLimitRate, "soft_limit_rate", "fin rate beyond the soft limit"},
    {StopReason::kSensorOutOfRange, "sensor_out_of_range", "sensor value outside its calibrated range (implausible)"},
    {StopReason::kSensorFault, "sensor_fault", "a sensor reports a fault or clipping"},
    {StopReason::kE2eBurst, "e2e_burst", "burst of E2E errors on the actuator's frames"},
    {StopReason::kActuatorHeartbeatLost, "actuator_heartbeat_lost", "actuator heartbeat lost (node loss)"},
    {StopReason::kSensorStale, "sensor_stale", "sensor frames stopped (node loss)"},
    {StopReason::kStatusStale, "status_stale", "actuator status frames stopped (node loss)"},
    {StopReason::kActuatorFault, "actuator_fault", "the actuator entered its safe state (Fault)"},
    {StopReason::kSensorStuck, "sensor_stuck", "the potentiometer is stuck while the fin moves"},
    {StopReason::kSensorDisagreement, "sensor_disagreement", "potentiometer and tachometer disagree"},
    {StopReason::kEndStop, "end_stop", "the fin is at a mechanical end stop"},
    {StopReason::kOperatorAbort, "operator_abort", "operator abort (Ctrl-C / SIGTERM)"},
    {StopReason::kBenchAbort, "bench_abort", "the bench stopped the run"},
    {StopReason::kNodeLost, "node_lost", "a node of the run was lost"},
    {StopReason::kLockstepTimeout, "lockstep_timeout", "lockstep: no frame for the tick within the watchdog time"},
    {StopReason::kInternalError, "internal_error", "internal error (non-finite command)"},
}};
static_assert(kReasons.size() == kStopReasonCount);
constexpr bool reasons_in_order() noexcept {
  for (std::size_t i = 0; i < kReasons.size(); ++i) {
    if (static_cast<std::size_t>(kReasons[i].reason) != i) return false;
  }
  return true;
}
static_assert(reasons_in_order(), "kReasons must list StopReason in enum order");

constexpr std::array<const char*, kPreRunCheckCount> kCheckNames{
    "bus_alive", "heartbeat", "status", "sensors", "sensor_flags", "plausible", "in_soft_limits",
    "amplifier_disabled", "e2e_clean"};

std::int64_t to_ns(double s) noexcept {
  if (!(s > 0.0)) return 0;
  return static_cast<std::int64_t>(std::llround(s * 1e9));
}

bool any_flag(const SensorStatus& s) noexcept { return s.fault || s.clip_low || s.clip_high; }
double flag_bits(const SensorStatus& s) noexcept {
  return (s.fault ? 1.0 : 0.0) + (s.clip_low ? 2.0 : 0.0) + (s.clip_high ? 4.0 : 0.0);
}
bool is_e2e_error(E2eStatus s) noexcept {
  return s == E2eStatus::kRepeated || s == E2eStatus::kWrongSequence || s == E2eStatus::kWrongCrc ||
         s == E2eStatus::kMalformed;
}

}  // namespace

const char* to_string(StopReason r) noexcept {
  const auto i = static_cast<std::size_t>(r);
  return i < kReasons.size() ? kReasons[i].name : "unknown";
}

const char* describe(StopReason r) noexcept {
  const auto i = static_cast<std::size_t>(r);
  return i < kReasons.size() ? kReasons[i].text : "unknown stop reason";
}

bool stop_reason_from_string(const char* name, StopReason& out) noexcept {
  if (name == nullptr) return false;
  for (const auto& r : kReasons) {
    if (std::strcmp(r.name, name) == 0) {
      out = r.reason;
      return true;
    }
  }
  return false;
}

const char* to_string(PreRunCheck c) noexcept {
  const auto i = static_cast<std::size_t>(c);
  return i < kCheckNames.size() ? kCheckNames[i] : "unknown";
}

const char* to_string(SafetySupervisor::Phase p) noexcept {
  switch (p) {
    case SafetySupervisor::Phase::kPreRun: return "pre_run";
    case SafetySupervisor::Phase::kRunning: return "running";
    case SafetySupervisor::Phase::kStopped: return "stopped";
  }
  return "unknown";
}

std::string format_stop(const StopEvent& e) {
  char buf[320];
  const char* msg = message_spec(e.message).name.data();
  switch (e.reason) {
    case StopReason::kSoftLimitAngle:
    case StopReason::kPreRunOutOfRange:
      std::snprintf(buf, sizeof buf, "fin angle %.4f rad (%.2f deg), soft limit %.4f rad (%.2f deg)", e.value,
                    e.value * kRadToDeg, e.limit, e.limit * kRadToDeg);
      break;
    case StopReason::kSoftLimitRate:
      std::snprintf(buf, sizeof buf, "fin rate %.4f rad/s (%.1f deg/s), soft limit %.4f rad/s (%.1f deg/s)",
                    e.value, e.value * kRadToDeg, e.limit, e.limit * kRadToDeg);
      break;
    case StopReason::kSensorOutOfRange:
    case StopReason::kPreRunImplausible:
      std::snprintf(buf, sizeof buf, "%s value %.5g outside the calibrated range (bound %.5g)", msg, e.value,
                    e.limit);
      break;
    case StopReason::kSensorFault:
    case StopReason::kPreRunSensorFault:
      std::snprintf(buf, sizeof buf, "%s flags 0x%X (1 fault, 2 clip low, 4 clip high, 8 St_SensorFault)", msg,
                    static_cast<unsigned>(e.value));
      break;
    case StopReason::kE2eBurst:
      std::snprintf(buf, sizeof buf, "%.0f E2E errors within %.3f s (limit %.0f), last on %s", e.value,
                    e.limit > 0 ? e.limit : 0.0, e.value, msg);
      break;
    case StopReason::kActuatorHeartbeatLost:
    case StopReason::kSensorStale:
    case StopReason::kStatusStale:
      if (e.limit > 0.0)
        std::snprintf(buf, sizeof buf, "no usable %s for %.3f s (timeout %.3f s)", msg, e.value, e.limit);
      else
        std::snprintf(buf, sizeof buf, "%s reports NMT state 0x%02X (not operational)", msg,
                      static_cast<unsigned>(e.value));
      break;
    case StopReason::kActuatorFault:
    case StopReason::kPreRunActuatorFault:
    case StopReason::kPreRunAmplifierEnabled:
      std::snprintf(buf, sizeof buf, "ACT_STATUS St_State %.0f (0 Boot, 1 Disabled, 2 Enabled, 3 Fault)", e.value);
      break;
    case StopReason::kPreRunNoSensor:
      std::snprintf(buf, sizeof buf, "%.0f usable %s frames, need %.0f", e.value, msg, e.limit);
      break;
    case StopReason::kSensorStuck:
      if (e.message == MessageId::kAmplifierCommand)
        std::snprintf(buf, sizeof buf, "POT within 1 LSB for %.3f s under a command |u_c| >= the stuck limit (%.3f s)",
                      e.value, e.limit);
      else
        std::snprintf(buf, sizeof buf, "POT within 1 LSB while TACH x gear integrates to %.4f rad (%.2f deg), bound %.4f rad",
                      e.value, e.value * kRadToDeg, e.limit);
      break;
    case StopReason::kSensorDisagreement:
      std::snprintf(buf, sizeof buf, "POT angle change minus TACH x gear integral %.4f rad (%.2f deg), bound %.4f rad",
                    e.value, e.value * kRadToDeg, e.limit);
      break;
    case StopReason::kEndStop:
      std::snprintf(buf, sizeof buf, "ACT_STATUS %s", e.value < 0.0 ? "St_EndStopNeg" : "St_EndStopPos");
      break;
    case StopReason::kPreRunE2eErrors:
      std::snprintf(buf, sizeof buf, "%.0f E2E errors during the pre-run window, allowed %.0f", e.value, e.limit);
      break;
    default:
      buf[0] = '\0';
      break;
  }
  std::string s = to_string(e.reason);
  s += ": ";
  s += describe(e.reason);
  if (buf[0] != '\0') {
    s += " (";
    s += buf;
    s += ")";
  }
  char t[48];
  std::snprintf(t, sizeof t, " at t=%.6f s", static_cast<double>(e.t_ns) * 1e-9);
  s += t;
  return s;
}

// ---------------------------------------------------------------------------------------------- BurstDetector
BurstDetector::BurstDetector(std::uint32_t errors, std::int64_t window_ns) noexcept
    : errors_(std::clamp<std::uint32_t>(errors, 1U, kMaxBurstErrors)), window_ns_(std::max<std::int64_t>(window_ns, 0)) {}

bool BurstDetector::on_error(std::int64_t now_ns) noexcept {
  ++total_;
  ring_[head_] = now_ns;
  head_ = (head_ + 1U) % errors_;
  if (count_ < errors_) ++count_;
  if (count_ < errors_) return false;
  const std::int64_t oldest = ring_[head_];  // the oldest of the last errors_ events
  return now_ns - oldest <= window_ns_;
}

std::uint32_t BurstDetector::in_window(std::int64_t now_ns) const noexcept {
  std::uint32_t n = 0;
  for (std::uint32_t i = 0; i < count_; ++i) {
    if (now_ns - ring_[i] <= window_ns_) ++n;
  }
  return n;
}

// ---------------------------------------------------------------------------------------------- RampDown
RampDown::RampDown(double ramp_time_s) noexcept : ramp_ns_(to_ns(ramp_time_s)) {}

void RampDown::start(std::int64_t now_ns, double last_u_c_V, int block_sign) noexcept {
  if (started_) return;
  started_ = true;
  t0_ns_ = now_ns;
  u0_ = std::isfinite(last_u_c_V) ? last_u_c_V : 0.0;
  if ((block_sign > 0 && u0_ > 0.0) || (block_sign < 0 && u0_ < 0.0)) u0_ = 0.0;
  t_disable_ns_ = (u0_ == 0.0) ? now_ns : now_ns + ramp_ns_;
}

RampDown::Output RampDown::command(std::int64_t now_ns) const noexcept {
  if (!started_ || now_ns >= t_disable_ns_) return {false, 0.0};
  if (now_ns <= t0_ns_ || ramp_ns_ <= 0) return {true, u0_};
  const double frac = 1.0 - static_cast<double>(now_ns - t0_ns_) / static_cast<double>(ramp_ns_);
  return {true, u0_ * std::clamp(frac, 0.0, 1.0)};
}

// ---------------------------------------------------------------------------------------------- supervisor
SafetySupervisor::SafetySupervisor(const SafetyConfig& cfg, std::int64_t now_ns) noexcept
    : cfg_(cfg),
      ramp_(cfg.ramp_time_s),
      burst_(cfg.e2e_burst_errors, to_ns(cfg.e2e_burst_window_s)),
      hb_timeout_ns_(to_ns(cfg.heartbeat_timeout_s)),
      sensor_timeout_ns_(to_ns(cfg.sensor_timeout_s)),
      status_timeout_ns_(to_ns(cfg.status_timeout_s)) {
  cfg_.limit_debounce_samples = std::max(cfg_.limit_debounce_samples, 1);
  if (!(cfg_.pot_rate_hz > 0.0)) cfg_.pot_rate_hz = 1000.0;
  restart_pre_run(now_ns);
}

void SafetySupervisor::restart_pre_run(std::int64_t now_ns) noexcept {
  window_start_ns_ = now_ns;
  frames_ = pot_frames_ = tach_frames_ = hb_frames_ = status_frames_ = 0;
  window_e2e_errors_ = 0;
  have_hb_ = have_pot_ = have_tach_ = have_status_ = false;
  last_hb_ns_ = last_pot_ns_ = last_tach_ns_ = last_status_ns_ = now_ns;
  hist_count_ = hist_head_ = 0;
  angle_violations_ = rate_violations_ = 0;
  tach_int_ok_ = stuck_ref_ok_ = false;
  stuck_cmd_since_ns_ = -1;
}

void SafetySupervisor::arm(std::int64_t now_ns) noexcept {
  if (phase_ != Phase::kPreRun) return;
  phase_ = Phase::kRunning;
  window_start_ns_ = now_ns;  // baseline of the freshness checks when a message was never received
  burst_.clear();
  angle_violations_ = rate_violations_ = 0;
}

void SafetySupervisor::trip(StopReason r, std::int64_t now_ns, double value, double limit, MessageId m) noexcept {
  if (event_.reason != StopReason::kNone) return;
  event_ = StopEvent{r, now_ns, value, limit, m};
  int block = 0;
  if (r == StopReason::kSoftLimitAngle || r == StopReason::kSoftLimitRate) block = value > 0.0 ? 1 : -1;
  ramp_.start(now_ns, phase_ == Phase::kRunning ? last_u_c_ : 0.0, block);
  phase_ = Phase::kStopped;
}

void SafetySupervisor::refuse(const PreRunReport& report, std::int64_t now_ns) noexcept {
  const StopEvent& f = report.first_failure;
  trip(f.reason == StopReason::kNone ? StopReason::kPreRunBusSilent : f.reason, now_ns, f.value, f.limit, f.message);
}

void SafetySupervisor::request_stop(StopReason r, std::int64_t now_ns, double value) noexcept {
  trip(r == StopReason::kNone ? StopReason::kOperatorAbort : r, now_ns, value, 0.0, MessageId::kAmplifierCommand);
}

void SafetySupervisor::on_frame(const FrameCheck& check, const ContractReceiver& rx, std::int64_t now_ns) noexcept {
  ++frames_;
  const MessageSpec* spec = check.message;
  if (spec == nullptr || spec->sender != NodeId::kActuator) return;
  if (!is_usable(check.status)) {
    if (!is_e2e_error(check.status)) return;
    ++window_e2e_errors_;
    const bool burst = burst_.on_error(now_ns);
    if (phase_ == Phase::kRunning && burst) {
      trip(StopReason::kE2eBurst, now_ns, static_cast<double>(cfg_.e2e_burst_errors), cfg_.e2e_burst_window_s,
           spec->message);
    }
    return;
  }
  switch (spec->message) {
    case MessageId::kHeartbeatActuator: {
      ++hb_frames_;
      have_hb_ = true;
      last_hb_ns_ = now_ns;
      hb_state_ = rx.heartbeat(NodeId::kActuator).state;
      if (phase_ == Phase::kRunning && hb_state_ != NmtState::kOperational)
        trip(StopReason::kActuatorHeartbeatLost, now_ns, static_cast<double>(hb_state_), 0.0, spec->message);
      break;
    }
    case MessageId::kPotentiometer: on_pot(rx.potentiometer(), now_ns); break;
    case MessageId::kTachometer: on_tach(rx.tachometer(), now_ns); break;
    case MessageId::kActuatorStatus: on_status(rx.actuator_status(), now_ns); break;
    default: break;
  }
}

void SafetySupervisor::on_pot(const PotentiometerFrame& p, std::int64_t now_ns) noexcept {
  ++pot_frames_;
  have_pot_ = true;
  last_pot_ns_ = now_ns;
  pot_ = p;
  // difference-quotient history (by sample tick: jitter-free)
  hist_tick_[hist_head_] = p.tick;
  hist_angle_[hist_head_] = p.angle_rad;
  hist_tach_[hist_head_] = tach_int_ok_ ? tach_angle_ : std::nan("");
  hist_head_ = (hist_head_ + 1U) % kPotHistory;
  if (hist_count_ < kPotHistory) ++hist_count_;
  if (phase_ != Phase::kRunning) return;
  if (any_flag(p.status)) {
    trip(StopReason::kSensorFault, now_ns, flag_bits(p.status), 0.0, MessageId::kPotentiometer);
    return;
  }
  if (p.angle_rad > cfg_.pot_range_max_rad + kPotRangeToleranceRad) {
    trip(StopReason::kSensorOutOfRange, now_ns, p.angle_rad, cfg_.pot_range_max_rad, MessageId::kPotentiometer);
    return;
  }
  if (p.angle_rad < cfg_.pot_range_min_rad - kPotRangeToleranceRad) {
    trip(StopReason::kSensorOutOfRange, now_ns, p.angle_rad, cfg_.pot_range_min_rad, MessageId::kPotentiometer);
    return;
  }
  if (p.angle_rad > cfg_.angle_max_rad || p.angle_rad < cfg_.angle_min_rad) {
    if (++angle_violations_ >= cfg_.limit_debounce_samples) {
      trip(StopReason::kSoftLimitAngle, now_ns, p.angle_rad,
           p.angle_rad > 0.0 ? cfg_.angle_max_rad : cfg_.angle_min_rad, MessageId::kPotentiometer);
      return;
    }
  } else {
    angle_violations_ = 0;
  }
  check_plausibility(p, now_ns);
  if (tripped()) return;
  const bool tach_rate = cfg_.use_tachometer && tach_valid_ && have_tach_ && now_ns - last_tach_ns_ <= sensor_timeout_ns_;
  if (!tach_rate && hist_count_ >= 2) {
    // newest sample vs. the most recent one at least rate_estimate_window_s older
    const std::size_t newest = (hist_head_ + kPotHistory - 1U) % kPotHistory;
    const double min_ticks = std::max(1.0, cfg_.rate_estimate_window_s * cfg_.pot_rate_hz);
    for (std::size_t k = 1; k < hist_count_; ++k) {
      const std::size_t i = (newest + kPotHistory - k) % kPotHistory;
      const auto dticks = static_cast<std::uint16_t>(hist_tick_[newest] - hist_tick_[i]);
      if (static_cast<double>(dticks) >= min_ticks) {
        rate_ = (hist_angle_[newest] - hist_angle_[i]) * cfg_.pot_rate_hz / static_cast<double>(dticks);
        rate_from_tach_ = false;
        check_rate(now_ns);
        break;
      }
    }
  }
}

void SafetySupervisor::on_tach(const TachometerFrame& t, std::int64_t now_ns) noexcept {
  ++tach_frames_;
  have_tach_ = true;
  last_tach_ns_ = now_ns;
  integrate_tach(t);
  tach_ = t;
  if (!cfg_.use_tachometer || phase_ != Phase::kRunning) return;
  if (any_flag(t.status)) {
    tach_valid_ = false;  // the rate limit falls back to the potentiometer
    tach_int_ok_ = false;
    if (cfg_.tach_loss_stops) trip(StopReason::kSensorFault, now_ns, flag_bits(t.status), 0.0, MessageId::kTachometer);
    return;
  }
  tach_valid_ = true;
  if (cfg_.tach_range_radps > 0.0 &&
      std::fabs(t.speed_radps) > cfg_.tach_range_radps * (1.0 + kTachRangeToleranceFraction)) {
    trip(StopReason::kSensorOutOfRange, now_ns, t.speed_radps, cfg_.tach_range_radps, MessageId::kTachometer);
    return;
  }
  rate_ = t.speed_radps * cfg_.gear_ratio;
  rate_from_tach_ = true;
  check_rate(now_ns);
}

void SafetySupervisor::check_rate(std::int64_t now_ns) noexcept {
  if (!(cfg_.rate_max_radps > 0.0)) return;
  if (std::fabs(rate_) > cfg_.rate_max_radps) {
    if (++rate_violations_ >= cfg_.limit_debounce_samples)
      trip(StopReason::kSoftLimitRate, now_ns, rate_, rate_ > 0.0 ? cfg_.rate_max_radps : -cfg_.rate_max_radps,
           rate_from_tach_ ? MessageId::kTachometer : MessageId::kPotentiometer);
  } else {
    rate_violations_ = 0;
  }
}

void SafetySupervisor::integrate_tach(const TachometerFrame& t) noexcept {
  // Fin angle change from TACH × gear, summed over sample ticks (gaps of more than 20 ticks restart it).
  const bool usable = !any_flag(t.status);
  const auto dticks = static_cast<std::uint16_t>(t.tick - tach_int_tick_);
  if (usable && tach_int_ok_ && dticks >= 1U && dticks <= 20U) {
    tach_angle_ += t.speed_radps * cfg_.gear_ratio * static_cast<double>(dticks) / cfg_.pot_rate_hz;
  } else {
    tach_int_ok_ = usable;
    stuck_ref_ok_ = false;  // the stuck check restarts from the next POT
  }
  tach_int_tick_ = t.tick;
}

void SafetySupervisor::check_plausibility(const PotentiometerFrame& p, std::int64_t now_ns) noexcept {
  const bool tach_fresh = cfg_.use_tachometer && tach_valid_ && tach_int_ok_ && have_tach_ &&
                          now_ns - last_tach_ns_ <= sensor_timeout_ns_;
  // stuck potentiometer: no change beyond 1 LSB while TACH (or a saturated command) says the fin moves
  if (!stuck_ref_ok_ || std::fabs(p.angle_rad - stuck_ref_angle_) > pot_lsb_rad(cfg_) * 1.001) {
    stuck_ref_ok_ = true;
    stuck_ref_angle_ = p.angle_rad;
    stuck_ref_tach_ = tach_angle_;
    stuck_cmd_since_ns_ = -1;
  } else if (tach_fresh) {
    const double moved = std::fabs(tach_angle_ - stuck_ref_tach_);
    if (cfg_.stuck_pot_motion_rad > 0.0 && moved > cfg_.stuck_pot_motion_rad) {
      trip(StopReason::kSensorStuck, now_ns, moved, cfg_.stuck_pot_motion_rad, MessageId::kPotentiometer);
      return;
    }
  } else if (cfg_.stuck_pot_command_s > 0.0 && cfg_.stuck_pot_command_V > 0.0 &&
             std::fabs(last_u_c_) >= cfg_.stuck_pot_command_V) {
    if (stuck_cmd_since_ns_ < 0) stuck_cmd_since_ns_ = now_ns;
    const double held = static_cast<double>(now_ns - stuck_cmd_since_ns_) * 1e-9;
    if (held >= cfg_.stuck_pot_command_s) {
      trip(StopReason::kSensorStuck, now_ns, held, cfg_.stuck_pot_command_s, MessageId::kAmplifierCommand);
      return;
    }
  } else {
    stuck_cmd_since_ns_ = -1;
  }
  // disagreement: POT's change over the window vs. the TACH integral over the same POT samples
  if (!(cfg_.pot_tach_disagree_rad > 0.0) || !tach_fresh || hist_count_ < 2) return;
  const std::size_t newest = (hist_head_ + kPotHistory - 1U) % kPotHistory;
  const double window_ticks = std::max(1.0, cfg_.pot_tach_window_s * cfg_.pot_rate_hz);
  for (std::size_t k = 1; k < hist_count_; ++k) {
    const std::size_t i = (newest + kPotHistory - k) % kPotHistory;
    const auto dticks = static_cast<std::uint16_t>(hist_tick_[newest] - hist_tick_[i]);
    if (static_cast<double>(dticks) < window_ticks) continue;
    if (std::isnan(hist_tach_[i]) || std::isnan(hist_tach_[newest])) return;
    const double diff = (hist_angle_[newest] - hist_angle_[i]) - (hist_tach_[newest] - hist_tach_[i]);
    if (std::fabs(diff) > cfg_.pot_tach_disagree_rad)
      trip(StopReason::kSensorDisagreement, now_ns, diff, cfg_.pot_tach_disagree_rad, MessageId::kTachometer);
    return;
  }
}

void SafetySupervisor::on_status(const ActuatorStatusFrame& s, std::int64_t now_ns) noexcept {
  ++status_frames_;
  have_status_ = true;
  last_status_ns_ = now_ns;
  state_ = s.state;
  if (fault_seen_ && s.state == ActuatorState::kDisabled) fault_reset_done_ = true;
  status_sensor_fault_ = s.faults.sensor_fault;
  status_safe_state_ = s.faults.safe_state;
  if (phase_ != Phase::kRunning) return;
  if (s.state == ActuatorState::kFault || s.state == ActuatorState::kBoot || s.faults.safe_state) {
    trip(StopReason::kActuatorFault, now_ns, static_cast<double>(s.state), 0.0, MessageId::kActuatorStatus);
  } else if (s.faults.sensor_fault) {
    trip(StopReason::kSensorFault, now_ns, 8.0, 0.0, MessageId::kActuatorStatus);
  } else if (cfg_.end_stop_stops && (s.faults.end_stop_neg || s.faults.end_stop_pos)) {
    trip(StopReason::kEndStop, now_ns, s.faults.end_stop_neg ? -1.0 : 1.0, 0.0, MessageId::kActuatorStatus);
  }
}

StopReason SafetySupervisor::poll(std::int64_t now_ns) noexcept {
  if (phase_ != Phase::kRunning) return event_.reason;
  const auto age = [&](bool have, std::int64_t last) { return now_ns - (have ? last : window_start_ns_); };
  const auto sec = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-9; };
  if (const std::int64_t a = age(have_hb_, last_hb_ns_); a > hb_timeout_ns_) {
    trip(StopReason::kActuatorHeartbeatLost, now_ns, sec(a), cfg_.heartbeat_timeout_s, MessageId::kHeartbeatActuator);
  } else if (const std::int64_t b = age(have_pot_, last_pot_ns_); b > sensor_timeout_ns_) {
    trip(StopReason::kSensorStale, now_ns, sec(b), cfg_.sensor_timeout_s, MessageId::kPotentiometer);
  } else if (const std::int64_t c = age(have_tach_, last_tach_ns_);
             cfg_.use_tachometer && cfg_.tach_loss_stops && c > sensor_timeout_ns_) {
    trip(StopReason::kSensorStale, now_ns, sec(c), cfg_.sensor_timeout_s, MessageId::kTachometer);
  } else if (const std::int64_t d = age(have_status_, last_status_ns_);
             status_timeout_ns_ > 0 && d > status_timeout_ns_) {
    trip(StopReason::kStatusStale, now_ns, sec(d), cfg_.status_timeout_s, MessageId::kActuatorStatus);
  }
  return event_.reason;
}

PreRunReport SafetySupervisor::pre_run(std::int64_t now_ns) const noexcept {
  PreRunReport r;
  r.frames = frames_;
  r.pot_frames = pot_frames_;
  r.tach_frames = tach_frames_;
  r.heartbeats = hb_frames_;
  r.state = state_;
  r.angle_rad = pot_.angle_rad;
  auto set = [&](PreRunCheck c, bool ok, StopReason why, double value, double limit,
                 MessageId m = MessageId::kPotentiometer) {
    r.checks[static_cast<std::size_t>(c)] = PreRunCheckResult{ok, ok ? StopReason::kNone : why, value, limit, m};
  };
  const auto sec = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-9; };
  set(PreRunCheck::kBusAlive, frames_ > 0, StopReason::kPreRunBusSilent, static_cast<double>(frames_), 1.0,
      MessageId::kHeartbeatActuator);
  {
    const std::int64_t age = now_ns - last_hb_ns_;
    const bool ok = have_hb_ && age <= hb_timeout_ns_ && hb_state_ == NmtState::kOperational;
    set(PreRunCheck::kHeartbeat, ok, StopReason::kPreRunNoHeartbeat,
        have_hb_ ? (hb_state_ != NmtState::kOperational ? static_cast<double>(hb_state_) : sec(age)) : 0.0,
        have_hb_ && hb_state_ != NmtState::kOperational ? 0.0 : cfg_.heartbeat_timeout_s,
        MessageId::kHeartbeatActuator);
  }
  {
    const std::int64_t age = now_ns - last_status_ns_;
    const bool ok = have_status_ && (status_timeout_ns_ <= 0 || age <= status_timeout_ns_);
    set(PreRunCheck::kStatus, ok, StopReason::kPreRunNoStatus, static_cast<double>(status_frames_), 1.0,
        MessageId::kActuatorStatus);
  }
  {
    bool ok = true;
    double value = static_cast<double>(pot_frames_);
    MessageId m = MessageId::kPotentiometer;
    if (cfg_.prerun_require_sensors) {
      const bool pot_ok = pot_frames_ >= cfg_.prerun_min_sensor_frames && now_ns - last_pot_ns_ <= sensor_timeout_ns_;
      const bool tach_ok = !cfg_.use_tachometer || (tach_frames_ >= cfg_.prerun_min_sensor_frames &&
                                                    now_ns - last_tach_ns_ <= sensor_timeout_ns_);
      ok = pot_ok && tach_ok;
      if (pot_ok && !tach_ok) {
        value = static_cast<double>(tach_frames_);
        m = MessageId::kTachometer;
      }
    }
    set(PreRunCheck::kSensors, ok, StopReason::kPreRunNoSensor, value,
        static_cast<double>(cfg_.prerun_min_sensor_frames), m);
  }
  {
    // the first frame that carries a flag is named: POT, then TACH, then ACT_STATUS (St_SensorFault = 8)
    double bits = 0.0;
    MessageId m = MessageId::kPotentiometer;
    if (have_pot_) bits = flag_bits(pot_.status);
    if (bits == 0.0 && have_tach_ && cfg_.use_tachometer && any_flag(tach_.status)) {
      bits = flag_bits(tach_.status);
      m = MessageId::kTachometer;
    }
    if (bits == 0.0 && have_status_ && status_sensor_fault_) {
      bits = 8.0;
      m = MessageId::kActuatorStatus;
    }
    set(PreRunCheck::kSensorFlags, bits == 0.0, StopReason::kPreRunSensorFault, bits, 0.0, m);
  }
  {
    bool ok = true;
    double value = 0.0, limit = 0.0;
    MessageId m = MessageId::kPotentiometer;
    if (have_pot_) {
      value = pot_.angle_rad;
      if (pot_.angle_rad > cfg_.pot_range_max_rad + kPotRangeToleranceRad) {
        ok = false;
        limit = cfg_.pot_range_max_rad;
      } else if (pot_.angle_rad < cfg_.pot_range_min_rad - kPotRangeToleranceRad) {
        ok = false;
        limit = cfg_.pot_range_min_rad;
      }
    }
    if (ok && have_tach_ && cfg_.use_tachometer && cfg_.tach_range_radps > 0.0 &&
        std::fabs(tach_.speed_radps) > cfg_.tach_range_radps * (1.0 + kTachRangeToleranceFraction)) {
      ok = false;
      value = tach_.speed_radps;
      limit = cfg_.tach_range_radps;
      m = MessageId::kTachometer;
    }
    set(PreRunCheck::kPlausible, ok, StopReason::kPreRunImplausible, value, limit, m);
  }
  {
    const bool out = have_pot_ && (pot_.angle_rad > cfg_.angle_max_rad || pot_.angle_rad < cfg_.angle_min_rad);
    set(PreRunCheck::kInSoftLimits, !out, StopReason::kPreRunOutOfRange, have_pot_ ? pot_.angle_rad : 0.0,
        have_pot_ && pot_.angle_rad < 0.0 ? cfg_.angle_min_rad : cfg_.angle_max_rad);
  }
  {
    StopReason why = StopReason::kPreRunNoStatus;
    bool ok = false;
    if (have_status_) {
      if (state_ == ActuatorState::kDisabled && !status_safe_state_) {
        ok = true;
      } else if (state_ == ActuatorState::kEnabled) {
        why = StopReason::kPreRunAmplifierEnabled;
      } else {
        why = StopReason::kPreRunActuatorFault;
      }
    }
    set(PreRunCheck::kAmplifierDisabled, ok, why, static_cast<double>(state_),
        static_cast<double>(ActuatorState::kDisabled), MessageId::kActuatorStatus);
    r.fault_reset_pending = cfg_.fault_reset && have_status_ && state_ == ActuatorState::kFault;
  }
  set(PreRunCheck::kE2eClean, window_e2e_errors_ == 0, StopReason::kPreRunE2eErrors,
      static_cast<double>(window_e2e_errors_), 0.0, MessageId::kPotentiometer);

  r.ok = true;
  for (std::size_t i = 0; i < kPreRunCheckCount; ++i) {
    const auto& c = r.checks[i];
    if (!c.passed) {
      r.ok = false;
      r.first_failure = StopEvent{c.failure, now_ns, c.value, c.limit, c.message};
      break;
    }
  }
  return r;
}

AmpOutput SafetySupervisor::command(std::int64_t now_ns, double u_c_request) noexcept {
  if (phase_ == Phase::kPreRun) {
    // a Fault latched from an earlier run: Amp_Enable = 0 + Amp_FaultReset = 1 until it reports Disabled
    AmpOutput o{};
    o.fault_reset = cfg_.fault_reset && have_status_ && state_ == ActuatorState::kFault;
    if (o.fault_reset) {
      ++fault_resets_;
      fault_seen_ = true;
    }
    return o;
  }
  if (phase_ == Phase::kRunning) {
    if (!std::isfinite(u_c_request)) {
      trip(StopReason::kInternalError, now_ns, 0.0, 0.0, MessageId::kAmplifierCommand);
    } else {
      last_u_c_ = u_c_request;
      return {true, u_c_request, false};
    }
  }
  const RampDown::Output o = ramp_.command(now_ns);
  if (!o.enable && disabled_at_ns_ == 0) disabled_at_ns_ = now_ns;
  return {o.enable, o.u_c_V, true};
}

}  // namespace finhil::hil_io
