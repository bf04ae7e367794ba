#pragma once
// finhil::hil_io — actuator safety interlocks. Pure and real-time safe: no allocation, no
// exceptions, no locking, no I/O, no clock reads. The caller passes the time in (CLOCK_MONOTONIC ns in real
// time; in lockstep the virtual time t_k = k·T of the tick being handled: heartbeats and status come every N
// ticks there, and a silent plant is caught by the lockstep timeout). The same component
// runs in the controller node (it owns the amplifier command) and can run in the bench's passive listener.
//
//   SafetySupervisor sup(cfg, now);              // phase kPreRun: observes, never enables the amplifier
//   for each received frame f:  FrameCheck c = rx.on_frame(f, now); sup.on_frame(c, rx, now);
//   PreRunReport pr = sup.pre_run(now);          // bus alive, heartbeat, status, sensors, ranges, amp off
//   if (pr.ok) sup.arm(now);                     // phase kRunning
//   every control cycle:  AmpOutput o = sup.command(now, u_c_from_controller);   // enable + u_c to send
//   on Ctrl-C / bench STOP / node loss:          sup.request_stop(StopReason::kOperatorAbort, now);
//
// Any trip (soft limit, implausible or faulty sensor, E2E error burst, heartbeat/sensor/status loss,
// actuator fault, external stop) is latched with its StopEvent (the first one wins). From then on command()
// ramps |u_c| linearly to 0 over ramp_time_s (a command that drives further into a violated soft limit is
// zeroed at once) and then sends Amp_Enable = 0 for ever. Time bound, for every interlock:
//   first Amp_Enable = 0 frame ≤ t_detect + ramp_time_s + one control period,
// where t_detect is the time the supervisor saw the condition (docs/actuator-contract.md lists t_detect per
// interlock: the offending frame's arrival, or the last good frame + the timeout, or the N-th error).
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "finhil/hil_io/e2e.hpp"
#include "finhil/hil_io/frames.hpp"

namespace finhil::hil_io {

/// Why a run was refused or stopped. Stable snake_case names via to_string() (they appear in run.json,
/// status.json and the report).
enum class StopReason : std::uint8_t {
  kNone = 0,
  // ---- pre-run checks (the amplifier was never enabled)
  kPreRunBusSilent,         ///< no frame at all on the bus during the pre-run window
  kPreRunNoHeartbeat,       ///< no (or a stale / non-operational) actuator heartbeat
  kPreRunNoStatus,          ///< no usable ACT_STATUS from the actuator
  kPreRunNoSensor,          ///< too few usable POT (or TACH, when required) frames
  kPreRunSensorFault,       ///< a sensor frame carries Fault/ClipLow/ClipHigh, or St_SensorFault
  kPreRunImplausible,       ///< a sensor value outside the sensor's calibrated range
  kPreRunOutOfRange,        ///< the fin is outside the soft angle limits before the start
  kPreRunAmplifierEnabled,  ///< the actuator reports St_State = Enabled before the bench enabled it
  kPreRunActuatorFault,     ///< the actuator reports St_State = Fault (or Boot: not ready)
  kPreRunE2eErrors,         ///< E2E errors from the actuator during the pre-run window
  // ---- during the run
  kSoftLimitAngle,          ///< |fin angle| beyond the soft limit
  kSoftLimitRate,           ///< |fin rate| beyond the soft limit
  kSensorOutOfRange,        ///< a sensor value outside its calibrated range (implausible)
  kSensorFault,             ///< Fault/Clip flag on POT/TACH, or St_SensorFault
  kE2eBurst,                ///< N E2E errors (CRC, sequence, repetition, malformed) within the window
  kActuatorHeartbeatLost,   ///< no usable HB_ACTUATOR for heartbeat_timeout_s, or NMT state not operational
  kSensorStale,             ///< no usable POT (or TACH, when used) for sensor_timeout_s
  kStatusStale,             ///< no usable ACT_STATUS for status_timeout_s
  kActuatorFault,           ///< the actuator reports St_State = Fault / St_SafeState (its own protection)
  kSensorStuck,             ///< POT within 1 LSB while TACH (or a saturated command) says the fin moves
  kSensorDisagreement,      ///< POT's angle change and the integrated TACH × gear differ beyond the bound
  kEndStop,                 ///< ACT_STATUS reports St_EndStopNeg/Pos (the fin is at a mechanical end stop)
  // ---- external requests
  kOperatorAbort,           ///< Ctrl-C / SIGTERM of the controller or the bench
  kBenchAbort,              ///< the bench sent STOP/ABORT
  kNodeLost,                ///< the bench lost a node (DDS liveliness or process exit)
  kLockstepTimeout,         ///< lockstep: no frame for the tick within the watchdog time
  kInternalError,           ///< the controller produced a non-finite command or another internal error
};
inline constexpr std::size_t kStopReasonCount = 28;

/// "soft_limit_angle", "e2e_burst", … ("none" for kNone).
[[nodiscard]] const char* to_string(StopReason r) noexcept;
/// One human sentence per reason ("fin angle beyond the soft limit", …).
[[nodiscard]] const char* describe(StopReason r) noexcept;
/// True for the kPreRun* reasons.
[[nodiscard]] constexpr bool is_pre_run(StopReason r) noexcept {
  return r >= StopReason::kPreRunBusSilent && r <= StopReason::kPreRunE2eErrors;
}
/// Inverse of to_string(); false if the name is unknown.
[[nodiscard]] bool stop_reason_from_string(const char* name, StopReason& out) noexcept;

/// One latched decision. value/limit are SI (rad, rad/s, s, counts) and say what was measured against what.
struct StopEvent {
  StopReason reason = StopReason::kNone;
  std::int64_t t_ns = 0;                          ///< when the supervisor decided
  double value = 0.0;                             ///< measured quantity (angle, rate, age, error count …)
  double limit = 0.0;                             ///< the bound it violated
  MessageId message = MessageId::kPotentiometer;  ///< the message concerned (where meaningful)
};

/// "soft_limit_angle: fin angle beyond the soft limit (0.5061 rad = 29.0 deg, limit 0.4887 rad = 28.0 deg)".
/// Not real-time (allocates); call it from the reporting side.
[[nodiscard]] std::string format_stop(const StopEvent& e);

struct SafetyConfig {
  // soft limits (fin side, SI)
  double angle_min_rad = -0.4886921905584123;  ///< −28°
  double angle_max_rad = 0.4886921905584123;   ///< +28°
  double rate_max_radps = 5.235987755982989;   ///< |dθ_L/dt| limit, 300°/s; ≤ 0 disables the rate limit
  int limit_debounce_samples = 1;              ///< consecutive violating samples before a soft-limit trip
  // sensors
  double pot_range_min_rad = -0.6108652381980153;  ///< calibrated pot range (−35°): outside = implausible
  double pot_range_max_rad = 0.6108652381980153;
  double tach_range_radps = 349.0;      ///< |ω_m| beyond = implausible (≤ 0: no check)
  double gear_ratio = 0.01;             ///< θ_L/θ_m = K1 K2 (fin rate from the tachometer)
  bool use_tachometer = true;           ///< fin rate from TACH while it is valid and fresh; else from POT
  /// A TACH fault flag or a stale TACH stops the run. Off by default: losing the tachometer is a sensor fault
  /// the controllers are tested against (they fall back to the potentiometer); the rate limit then uses POT.
  bool tach_loss_stops = false;
  double pot_rate_hz = 1000.0;          ///< POT sample rate: Pot_Tick steps → time for the POT rate estimate
  double rate_estimate_window_s = 0.005;  ///< baseline of the POT difference quotient
  // node loss and E2E
  double heartbeat_timeout_s = 0.5;     ///< 5 heartbeat periods (two lost heartbeats never trip)
  double sensor_timeout_s = 0.05;       ///< POT/TACH freshness
  double status_timeout_s = 0.1;        ///< ACT_STATUS freshness (10 periods); ≤ 0 disables
  std::uint32_t e2e_burst_errors = 5;   ///< N errors …
  double e2e_burst_window_s = 0.1;      ///< … within this window trip kE2eBurst (N ≤ kMaxBurstErrors)
  // abort sequence
  double ramp_time_s = 0.05;            ///< |u_c| → 0 linearly over this time, then Amp_Enable = 0
  // pre-run
  double prerun_window_s = 0.5;         ///< how long the bench/node observes the bus before deciding
  std::uint32_t prerun_min_sensor_frames = 1;   ///< usable POT (and TACH) frames needed in the window (profiles raise it)
  bool prerun_require_sensors = true;   ///< false: an actuator that streams only after START (lockstep)
  /// Pre-run: an actuator that reports Fault (latched from an earlier run) is sent Amp_Enable = 0 +
  /// Amp_FaultReset = 1 until it reports Disabled (within prerun_window_s); the report says so.
  bool fault_reset = false;
  // sensor calibration (counts → SI) of a declared actuator (docs/actuator-contract.md §10). The controller
  // reads Pot_Angle/Tach_Speed unless pot_source_counts; the stuck-pot check uses the POT LSB.
  bool pot_source_counts = false;       ///< true: the controller converts Pot_Counts/Tach_Counts itself
  std::uint32_t pot_adc_bits = 12;      ///< unsigned, 0 … 2^bits − 1 over [pot_range_min_rad, pot_range_max_rad]
  double pot_offset_rad = 0.0;          ///< θ_L = pot_gain · (range_min + counts/(2^bits − 1) · span) + offset
  double pot_gain = 1.0;
  std::uint32_t tach_adc_bits = 12;     ///< signed: ±(2^(bits−1) − 1) counts = ±tach_range_radps
  double tach_offset_radps = 0.0;       ///< ω_m = tach_gain · counts/(2^(bits−1) − 1) · range + offset
  double tach_gain = 1.0;
  // sensor plausibility (running phase; ≤ 0 disables a check)
  double stuck_pot_motion_rad = 0.0175;   ///< TACH × gear integrates to this fin motion, POT within 1 LSB → stuck
  double stuck_pot_command_V = 9.5;       ///< without TACH: |u_c| ≥ this …
  double stuck_pot_command_s = 0.2;       ///< … for this long with POT within 1 LSB → stuck
  double pot_tach_disagree_rad = 0.035;   ///< |ΔPOT − ∫TACH × gear| over pot_tach_window_s beyond → disagreement
  double pot_tach_window_s = 0.05;
  bool end_stop_stops = true;             ///< St_EndStopNeg/Pos in ACT_STATUS stops the run (kEndStop)
};
/// θ_L [rad] of raw Pot_Counts under cfg's calibration (pot_adc_bits, range, gain, offset). Real-time.
[[nodiscard]] double pot_counts_to_angle(const SafetyConfig& cfg, std::uint16_t counts) noexcept;
/// ω_m [rad/s] of raw Tach_Counts under cfg's calibration. Real-time.
[[nodiscard]] double tach_counts_to_speed(const SafetyConfig& cfg, std::int16_t counts) noexcept;
/// One POT LSB at the fin [rad] (span · |gain| / (2^bits − 1)). Real-time.
[[nodiscard]] double pot_lsb_rad(const SafetyConfig& cfg) noexcept;
inline constexpr std::uint32_t kMaxBurstErrors = 64;

/// Empty string if cfg is usable, else the first problem ("angle_min_rad (…) must be < angle_max_rad (…)").
/// Not real-time.
[[nodiscard]] std::string validate(const SafetyConfig& cfg);
/// "angle_min_rad=-0.48869219055841229,angle_max_rad=…,…": every field, %.17g (round-trip exact). This is
/// how the bench hands a profile's limits to the controller node (`--safety TEXT`). Not real-time.
[[nodiscard]] std::string to_kv(const SafetyConfig& cfg);
/// Parse to_kv() text (any subset of the keys, comma separated) over `cfg`; then validate(). Returns "" on
/// success, else the problem naming the key/value. Not real-time.
[[nodiscard]] std::string parse_kv(const std::string& text, SafetyConfig& cfg);

/// What a run adds to an actuator's limits (one code path for the bench's negotiation and the controller node).
struct RunSafetyInputs {
  double gear_ratio = 0.01;          ///< θ_L/θ_m of the run's plant card (after overrides)
  bool lockstep = false;
  double control_period_s = 1e-3;
  bool controller_uses_tachometer = true;  ///< the node filters TACH out for controllers that do not use it
  bool sensors_from_card = false;    ///< emulator: the card's sensors replace the profile's
  double card_pot_min_rad = -0.6108652381980153, card_pot_max_rad = 0.6108652381980153;  ///< at the fin
  double card_pot_rate_hz = 1000.0;
  bool card_tach_present = true;
  double card_tach_range_radps = 349.0;
  std::uint32_t card_pot_bits = 12, card_tach_bits = 12;  ///< the card's ADC resolutions (stuck-pot LSB)
};
/// base (an actuator profile's limits) resolved for one run: gear ratio; the card's sensors when
/// sensors_from_card; lockstep (Pot_Tick = control ticks, no frames before START: one frame of each suffices);
/// tachometer use; soft limits clamped into the potentiometer range. Not real-time.
[[nodiscard]] SafetyConfig resolve_for_run(SafetyConfig base, const RunSafetyInputs& in);

/// Sliding-window burst detector: trips when `errors` events fall within `window_ns` (inclusive).
class BurstDetector {
 public:
  BurstDetector() noexcept = default;
  BurstDetector(std::uint32_t errors, std::int64_t window_ns) noexcept;
  /// Record one error at now_ns (non-decreasing times). Returns true when this event completes a burst.
  bool on_error(std::int64_t now_ns) noexcept;  // real-time
  /// Errors within the window ending at now_ns.
  [[nodiscard]] std::uint32_t in_window(std::int64_t now_ns) const noexcept;
  [[nodiscard]] std::uint64_t total() const noexcept { return total_; }
  void clear() noexcept { count_ = 0; head_ = 0; }

 private:
  std::array<std::int64_t, kMaxBurstErrors> ring_{};
  std::uint32_t errors_ = 5;
  std::int64_t window_ns_ = 100'000'000;
  std::uint32_t count_ = 0;  ///< valid entries (≤ errors_)
  std::uint32_t head_ = 0;   ///< next write position
  std::uint64_t total_ = 0;
};

/// The abort sequence: ramp |u_c| linearly from its last value to 0 over ramp_time, then disable.
class RampDown {
 public:
  struct Output {
    bool enable = false;
    double u_c_V = 0.0;
  };
  RampDown() noexcept = default;
  explicit RampDown(double ramp_time_s) noexcept;
  /// Start at now_ns from the last commanded u_c. block_sign = +1/−1: a u_c of that sign is zeroed at once
  /// (it would drive further into a violated soft limit); 0: plain ramp.
  void start(std::int64_t now_ns, double last_u_c_V, int block_sign = 0) noexcept;  // real-time
  /// The command to send at now_ns (enable = true while ramping, false from disable_at_ns() on).
  [[nodiscard]] Output command(std::int64_t now_ns) const noexcept;  // real-time
  [[nodiscard]] bool started() const noexcept { return started_; }
  /// Time from which Amp_Enable = 0 is sent.
  [[nodiscard]] std::int64_t disable_at_ns() const noexcept { return t_disable_ns_; }
  [[nodiscard]] double ramp_time_s() const noexcept { return static_cast<double>(ramp_ns_) * 1e-9; }

 private:
  std::int64_t ramp_ns_ = 50'000'000;
  bool started_ = false;
  std::int64_t t0_ns_ = 0;
  std::int64_t t_disable_ns_ = 0;
  double u0_ = 0.0;
};

/// Pre-run checks in evaluation order.
enum class PreRunCheck : std::uint8_t {
  kBusAlive = 0,
  kHeartbeat,
  kStatus,
  kSensors,
  kSensorFlags,
  kPlausible,
  kInSoftLimits,
  kAmplifierDisabled,
  kE2eClean,
};
inline constexpr std::size_t kPreRunCheckCount = 9;
[[nodiscard]] const char* to_string(PreRunCheck c) noexcept;  ///< "bus_alive", "heartbeat", …

struct PreRunCheckResult {
  bool passed = false;
  StopReason failure = StopReason::kNone;  ///< the reason if !passed
  double value = 0.0;                       ///< what was seen (frames, angle, state …)
  double limit = 0.0;
  MessageId message = MessageId::kPotentiometer;  ///< the frame the check is about (POT, TACH, ACT_STATUS …)
};

struct PreRunReport {
  bool ok = false;
  std::array<PreRunCheckResult, kPreRunCheckCount> checks{};
  StopEvent first_failure{};  ///< reason kNone when ok
  std::uint64_t frames = 0;   ///< every frame seen (any id) since construction / restart_pre_run()
  std::uint64_t pot_frames = 0;
  std::uint64_t tach_frames = 0;
  std::uint64_t heartbeats = 0;
  ActuatorState state = ActuatorState::kBoot;
  double angle_rad = 0.0;     ///< last usable fin angle
  bool fault_reset_pending = false;  ///< fault_reset: the actuator reports Fault and is being reset
};

/// What to put into the next AMP_CMD.
struct AmpOutput {
  bool enable = false;
  double u_c_V = 0.0;
  bool stopping = false;  ///< a stop is latched (ramping or disabled)
  bool fault_reset = false;  ///< Amp_FaultReset (pre-run only, with enable = false)
};

class SafetySupervisor {
 public:
  enum class Phase : std::uint8_t { kPreRun, kRunning, kStopped };

  /// cfg must pass validate() (checked by the caller during setup; bad values are clamped here).
  SafetySupervisor(const SafetyConfig& cfg, std::int64_t now_ns) noexcept;

  /// Feed every frame the node received, after its ContractReceiver classified (and stored) it.
  void on_frame(const FrameCheck& check, const ContractReceiver& rx, std::int64_t now_ns) noexcept;  // real-time
  /// Timeouts (heartbeat, sensors, status). Call every control cycle. Returns the latched reason.
  StopReason poll(std::int64_t now_ns) noexcept;  // real-time

  /// Start a fresh pre-run window at now_ns (forgets what was observed).
  void restart_pre_run(std::int64_t now_ns) noexcept;  // real-time
  /// Evaluate the pre-run checks on what was observed since construction / restart_pre_run().
  [[nodiscard]] PreRunReport pre_run(std::int64_t now_ns) const noexcept;  // real-time
  /// Pre-run passed: supervise the run from now on (timeouts restart at now_ns).
  void arm(std::int64_t now_ns) noexcept;  // real-time

  /// The pre-run checks failed: latch report.first_failure as the stop (the amplifier was never enabled).
  void refuse(const PreRunReport& report, std::int64_t now_ns) noexcept;  // real-time
  /// External stop (Ctrl-C, bench STOP/ABORT, node loss, lockstep timeout, internal error). First wins.
  void request_stop(StopReason r, std::int64_t now_ns, double value = 0.0) noexcept;  // real-time

  /// The amplifier command for this cycle. kPreRun: disabled. kRunning: enable with u_c_request (a
  /// non-finite request trips kInternalError). kStopped: the ramp, then disabled.
  AmpOutput command(std::int64_t now_ns, double u_c_request) noexcept;  // real-time

  [[nodiscard]] Phase phase() const noexcept { return phase_; }
  [[nodiscard]] bool tripped() const noexcept { return event_.reason != StopReason::kNone; }
  [[nodiscard]] const StopEvent& event() const noexcept { return event_; }
  [[nodiscard]] const RampDown& ramp() const noexcept { return ramp_; }
  /// Time of the first command() call that returned enable = false after a stop (0 = not yet).
  [[nodiscard]] std::int64_t disabled_at_ns() const noexcept { return disabled_at_ns_; }
  [[nodiscard]] const BurstDetector& e2e_burst() const noexcept { return burst_; }
  [[nodiscard]] std::uint64_t e2e_errors() const noexcept { return burst_.total(); }
  [[nodiscard]] const SafetyConfig& config() const noexcept { return cfg_; }
  /// Last fin rate estimate [rad/s] (tachometer × gear, or POT difference quotient).
  [[nodiscard]] double fin_rate_radps() const noexcept { return rate_; }
  /// AMP_CMD frames sent with Amp_FaultReset in the pre-run, and whether the actuator then reported Disabled.
  [[nodiscard]] std::uint32_t fault_resets_sent() const noexcept { return fault_resets_; }
  [[nodiscard]] bool fault_reset_done() const noexcept { return fault_reset_done_; }

 private:
  void trip(StopReason r, std::int64_t now_ns, double value, double limit, MessageId m) noexcept;
  void on_pot(const PotentiometerFrame& p, std::int64_t now_ns) noexcept;
  void on_tach(const TachometerFrame& t, std::int64_t now_ns) noexcept;
  void on_status(const ActuatorStatusFrame& s, std::int64_t now_ns) noexcept;
  void check_rate(std::int64_t now_ns) noexcept;
  void check_plausibility(const PotentiometerFrame& p, std::int64_t now_ns) noexcept;
  void integrate_tach(const TachometerFrame& t) noexcept;

  SafetyConfig cfg_;
  Phase phase_ = Phase::kPreRun;
  StopEvent event_{};
  RampDown ramp_;
  BurstDetector burst_;
  double last_u_c_ = 0.0;
  std::int64_t disabled_at_ns_ = 0;
  std::int64_t hb_timeout_ns_ = 0, sensor_timeout_ns_ = 0, status_timeout_ns_ = 0;
  // observation (pre-run statistics and run supervision)
  std::int64_t window_start_ns_ = 0;
  std::uint64_t frames_ = 0, pot_frames_ = 0, tach_frames_ = 0, hb_frames_ = 0, status_frames_ = 0;
  std::uint64_t window_e2e_errors_ = 0;
  std::int64_t last_hb_ns_ = 0, last_pot_ns_ = 0, last_tach_ns_ = 0, last_status_ns_ = 0;
  bool have_hb_ = false, have_pot_ = false, have_tach_ = false, have_status_ = false;
  NmtState hb_state_ = NmtState::kBootUp;
  ActuatorState state_ = ActuatorState::kBoot;
  bool status_sensor_fault_ = false, status_safe_state_ = false;
  PotentiometerFrame pot_{};
  TachometerFrame tach_{};
  int angle_violations_ = 0, rate_violations_ = 0;
  double rate_ = 0.0;
  bool rate_from_tach_ = false;
  bool tach_valid_ = true;
  // plausibility: TACH × gear integrated over ticks; the POT reference of the stuck check
  double tach_angle_ = 0.0;
  bool tach_int_ok_ = false;
  std::uint16_t tach_int_tick_ = 0;
  double stuck_ref_angle_ = 0.0, stuck_ref_tach_ = 0.0;
  bool stuck_ref_ok_ = false;
  std::int64_t stuck_cmd_since_ns_ = -1;
  // pre-run fault reset
  std::uint32_t fault_resets_ = 0;
  bool fault_seen_ = false, fault_reset_done_ = false;
  // POT difference quotient history (tick, angle)
  static constexpr std::size_t kPotHistory = 64;
  std::array<std::uint16_t, kPotHistory> hist_tick_{};
  std::array<double, kPotHistory> hist_angle_{};
  std::array<double, kPotHistory> hist_tach_{};  ///< tach_angle_ at that POT (NaN: no valid TACH integral)
  std::size_t hist_count_ = 0, hist_head_ = 0;
};

[[nodiscard]] const char* to_string(SafetySupervisor::Phase p) noexcept;

}  // namespace finhil::hil_io
