#pragma once
// finhil::hil_io — the actuator's CAN contract as constexpr tables. This file mirrors
// hil_io/fin_actuator.dbc signal by signal; the CTest `hil_io.codec.dbc_equivalence` proves the two agree
// (ids, DLCs, start bits, lengths, byte order, signedness, scale, offset, range, unit, cycle time, E2E data
// ID). Human-readable description: docs/can-contract.md.
#include <array>
#include <cstdint>
#include <span>
#include <string_view>

namespace finhil::hil_io {

// ---------------------------------------------------------------------------------------------------------
// Nodes and identifiers
// ---------------------------------------------------------------------------------------------------------

/// CANopen-style node ids of the bench's participants.
enum class NodeId : std::uint8_t {
  kActuator = 1,    ///< the fin actuator ECU, or the plant emulator standing in for it (lockstep time master)
  kController = 2,  ///< the controller under test
  kBench = 3,       ///< the bench (passive listener, supervision)
  kLoadRig = 4,     ///< an optional load-rig / dynamometer driver
};

/// Every message of the contract.
enum class MessageId : std::uint8_t {
  kSync = 0,              ///< 0x080 lockstep time (tick counter), sent by the actuator/plant
  kAmplifierCommand = 1,  ///< 0x101 u_c + enable, controller → actuator (wins arbitration over telemetry)
  kPotentiometer = 2,     ///< 0x181 fin angle (raw ADC counts + physical), actuator → all
  kTachometer = 3,        ///< 0x281 motor speed (raw counts + physical), actuator → all
  kActuatorStatus = 4,    ///< 0x381 state and fault flags, actuator → all
  kHeartbeatActuator = 5,    ///< 0x701 CANopen heartbeat, node 1
  kHeartbeatController = 6,  ///< 0x702 CANopen heartbeat, node 2
  kHeartbeatBench = 7,       ///< 0x703 CANopen heartbeat, node 3
  kHeartbeatLoadRig = 8,     ///< 0x704 CANopen heartbeat, node 4
  kFinCommand = 9,           ///< 0x102 the autopilot's fin command (reference angle + rate) → controller
  kAppliedCommand = 10,      ///< 0x481 echo of the AMP_CMD the amplifier output follows, actuator → all
};
inline constexpr std::size_t kMessageCount = 11;

/// 11-bit identifiers. Lower id = higher priority (wins arbitration).
namespace can_id {
inline constexpr std::uint32_t kSync = 0x080;              ///< CANopen SYNC
inline constexpr std::uint32_t kAmplifierCommand = 0x101;  ///< 0x100 + actuator node id (CANopen-Safety SRDO band)
inline constexpr std::uint32_t kFinCommand = 0x102;        ///< 0x100 + controller node id (SRDO band): fin command
inline constexpr std::uint32_t kPotentiometer = 0x181;     ///< TPDO1 of node 1
inline constexpr std::uint32_t kTachometer = 0x281;        ///< TPDO2 of node 1
inline constexpr std::uint32_t kActuatorStatus = 0x381;    ///< TPDO3 of node 1
inline constexpr std::uint32_t kAppliedCommand = 0x481;    ///< TPDO4 of node 1
inline constexpr std::uint32_t kHeartbeatBase = 0x700;     ///< heartbeat = 0x700 + node id
[[nodiscard]] constexpr std::uint32_t heartbeat(NodeId n) noexcept {
  return kHeartbeatBase + static_cast<std::uint32_t>(n);
}
}  // namespace can_id

/// AUTOSAR E2E profile 1 data IDs (16 bit, DataIDMode BOTH): 0xF000 | CAN id. The high nibble 0xF is the
/// contract generation; a future incompatible layout changes it so old receivers see WRONG_CRC.
namespace data_id {
inline constexpr std::uint16_t kSync = 0xF080;
inline constexpr std::uint16_t kAmplifierCommand = 0xF101;
inline constexpr std::uint16_t kFinCommand = 0xF102;
inline constexpr std::uint16_t kPotentiometer = 0xF181;
inline constexpr std::uint16_t kTachometer = 0xF281;
inline constexpr std::uint16_t kActuatorStatus = 0xF381;
inline constexpr std::uint16_t kAppliedCommand = 0xF481;
}  // namespace data_id

/// CANopen NMT states as carried by the heartbeat (CiA 301 values).
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};

/// Actuator state machine as reported in ACT_STATUS.St_State.
enum class ActuatorState : std::uint8_t {
  kBoot = 0,      ///< initialising, amplifier off
  kDisabled = 1,  ///< ready, amplifier off (Amp_Enable = 0)
  kEnabled = 2,   ///< amplifier follows Amp_Uc
  kFault = 3,     ///< safe state: amplifier off, latched until Amp_FaultReset with Amp_Enable = 0
};

// ---------------------------------------------------------------------------------------------------------
// Signal / message description (the constexpr mirror of the DBC)
// ---------------------------------------------------------------------------------------------------------

enum class ByteOrder : std::uint8_t {
  kLittleEndian,  ///< Intel, DBC "@1": start bit = least significant bit
  kBigEndian,     ///< Motorola, DBC "@0": start bit = most significant bit (DBC saw-tooth numbering)
};

struct SignalSpec {
  std::string_view name;
  std::uint16_t start_bit;  ///< DBC start bit
  std::uint8_t length;      ///< bits, 1..64
  ByteOrder order;
  bool is_signed;           ///< two's complement raw value
  double scale;             ///< physical = raw · scale + offset
  double offset;
  double minimum;           ///< physical range [minimum, maximum] (DBC [min|max]); encode clamps to it
  double maximum;
  std::string_view unit;
};

struct MessageSpec {
  MessageId message;
  std::string_view name;   ///< DBC message name
  std::uint32_t id;        ///< 11-bit identifier
  std::uint8_t dlc;        ///< exact payload length; any other length is MALFORMED
  NodeId sender;
  bool e2e;                ///< protected by E2E profile 1 (CRC byte 0, counter bits 8..11)
  std::uint16_t data_id;   ///< E2E data ID (0 when !e2e)
  std::uint32_t cycle_time_ms;       ///< nominal period (DBC GenMsgCycleTime)
  std::int64_t default_timeout_ns;   ///< receiver STALE timeout used unless configured otherwise
  std::span<const SignalSpec> signals;
};

namespace detail {
using BO = ByteOrder;
inline constexpr BO LE = BO::kLittleEndian;
// Range of a signed 16-bit raw value with a scale s: [-32768 s, 32767 s].
inline constexpr std::array<SignalSpec, 4> kSyncSignals{{
    {"Sync_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"Sync_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Sync_Tick", 16, 32, LE, false, 1.0, 0.0, 0.0, 4294967295.0, ""},
    {"Sync_Period", 48, 16, LE, false, 1e-6, 0.0, 0.0, 0.065535, "s"},
}};
inline constexpr std::array<SignalSpec, 6> kAmpSignals{{
    {"Amp_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"Amp_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Amp_Enable", 12, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Amp_FaultReset", 13, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Amp_Tick", 16, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"Amp_Uc", 32, 16, LE, true, 0.001, 0.0, -32.768, 32.767, "V"},
}};
inline constexpr std::array<SignalSpec, 9> kPotSignals{{
    {"Pot_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"Pot_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Pot_Fault", 12, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Pot_ClipLow", 13, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Pot_ClipHigh", 14, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Pot_Emulated", 15, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Pot_Tick", 16, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"Pot_Counts", 32, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, "counts"},
    {"Pot_Angle", 48, 16, LE, true, 5e-5, 0.0, -1.6384, 1.63835, "rad"},
}};
inline constexpr std::array<SignalSpec, 9> kTachSignals{{
    {"Tach_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"Tach_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Tach_Fault", 12, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Tach_ClipLow", 13, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Tach_ClipHigh", 14, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Tach_Emulated", 15, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Tach_Tick", 16, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"Tach_Counts", 32, 16, LE, true, 1.0, 0.0, -32768.0, 32767.0, "counts"},
    {"Tach_Speed", 48, 16, LE, true, 0.02, 0.0, -655.36, 655.34, "rad/s"},
}};
inline constexpr std::array<SignalSpec, 14> kStatusSignals{{
    {"St_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"St_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"St_State", 12, 4, LE, false, 1.0, 0.0, 0.0, 3.0, ""},
    {"St_Tick", 16, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"St_AmpSaturated", 32, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_OverCurrent", 33, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_WatchdogTripped", 34, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_EndStopNeg", 35, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_EndStopPos", 36, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_SafeState", 37, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_E2eErrorSeen", 38, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_SensorFault", 39, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"St_E2eErrorCount", 40, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"St_Current", 48, 16, LE, true, 0.01, 0.0, -327.68, 327.67, "A"},
}};
inline constexpr std::array<SignalSpec, 6> kFinCmdSignals{{
    {"Fc_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"Fc_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Fc_RateValid", 12, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Fc_Tick", 16, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"Fc_Angle", 32, 16, LE, true, 2.5e-5, 0.0, -0.8192, 0.819175, "rad"},
    {"Fc_Rate", 48, 16, LE, true, 5e-4, 0.0, -16.384, 16.3835, "rad/s"},
}};
inline constexpr std::array<SignalSpec, 8> kAppliedSignals{{
    {"Ap_Crc", 0, 8, LE, false, 1.0, 0.0, 0.0, 255.0, ""},
    {"Ap_Counter", 8, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Ap_Valid", 12, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Ap_Enable", 13, 1, LE, false, 1.0, 0.0, 0.0, 1.0, ""},
    {"Ap_Tick", 16, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"Ap_CmdTick", 32, 16, LE, false, 1.0, 0.0, 0.0, 65535.0, ""},
    {"Ap_CmdCounter", 48, 4, LE, false, 1.0, 0.0, 0.0, 14.0, ""},
    {"Ap_Age", 52, 12, LE, false, 1e-5, 0.0, 0.0, 0.04095, "s"},
}};
inline constexpr std::array<SignalSpec, 1> kHbActSignals{{{"HbAct_State", 0, 7, LE, false, 1.0, 0.0, 0.0, 127.0, ""}}};
inline constexpr std::array<SignalSpec, 1> kHbCtlSignals{{{"HbCtl_State", 0, 7, LE, false, 1.0, 0.0, 0.0, 127.0, ""}}};
inline constexpr std::array<SignalSpec, 1> kHbBenchSignals{{{"HbBench_State", 0, 7, LE, false, 1.0, 0.0, 0.0, 127.0, ""}}};
inline constexpr std::array<SignalSpec, 1> kHbRigSignals{{{"HbRig_State", 0, 7, LE, false, 1.0, 0.0, 0.0, 127.0, ""}}};
inline constexpr std::int64_t kMs = 1'000'000;
}  // namespace detail

/// The contract, indexed by MessageId.
inline constexpr std::array<MessageSpec, kMessageCount> kMessages{{
    {MessageId::kSync, "SYNC", can_id::kSync, 8, NodeId::kActuator, true, data_id::kSync, 1, 20 * detail::kMs,
     detail::kSyncSignals},
    {MessageId::kAmplifierCommand, "AMP_CMD", can_id::kAmplifierCommand, 6, NodeId::kController, true,
     data_id::kAmplifierCommand, 1, 20 * detail::kMs, detail::kAmpSignals},
    {MessageId::kPotentiometer, "POT", can_id::kPotentiometer, 8, NodeId::kActuator, true, data_id::kPotentiometer,
     1, 10 * detail::kMs, detail::kPotSignals},
    {MessageId::kTachometer, "TACH", can_id::kTachometer, 8, NodeId::kActuator, true, data_id::kTachometer, 1,
     10 * detail::kMs, detail::kTachSignals},
    {MessageId::kActuatorStatus, "ACT_STATUS", can_id::kActuatorStatus, 8, NodeId::kActuator, true,
     data_id::kActuatorStatus, 10, 50 * detail::kMs, detail::kStatusSignals},
    {MessageId::kHeartbeatActuator, "HB_ACTUATOR", 0x701, 1, NodeId::kActuator, false, 0, 100, 300 * detail::kMs,
     detail::kHbActSignals},
    {MessageId::kHeartbeatController, "HB_CONTROLLER", 0x702, 1, NodeId::kController, false, 0, 100,
     300 * detail::kMs, detail::kHbCtlSignals},
    {MessageId::kHeartbeatBench, "HB_BENCH", 0x703, 1, NodeId::kBench, false, 0, 100, 300 * detail::kMs,
     detail::kHbBenchSignals},
    {MessageId::kHeartbeatLoadRig, "HB_LOADRIG", 0x704, 1, NodeId::kLoadRig, false, 0, 100, 300 * detail::kMs,
     detail::kHbRigSignals},
    // Sent by the rig on behalf of the vehicle's autopilot (DBC sender Bench; in finhil the plant node, the
    // lockstep time master, sends it every control tick from the plan's reference definition).
    {MessageId::kFinCommand, "FIN_CMD", can_id::kFinCommand, 8, NodeId::kBench, true, data_id::kFinCommand, 1,
     20 * detail::kMs, detail::kFinCmdSignals},
    {MessageId::kAppliedCommand, "ACT_APPLIED", can_id::kAppliedCommand, 8, NodeId::kActuator, true,
     data_id::kAppliedCommand, 1, 20 * detail::kMs, detail::kAppliedSignals},
}};

[[nodiscard]] constexpr const MessageSpec& message_spec(MessageId m) noexcept {
  return kMessages[static_cast<std::size_t>(m)];
}

/// The contract message with this 11-bit id, or nullptr (unknown id, or an extended id).
[[nodiscard]] constexpr const MessageSpec* find_message(std::uint32_t id, bool extended = false) noexcept {
  if (extended) return nullptr;
  for (const auto& m : kMessages) {
    if (m.id == id) return &m;
  }
  return nullptr;
}

/// The signal of m called name, or nullptr.
[[nodiscard]] constexpr const SignalSpec* find_signal(const MessageSpec& m, std::string_view name) noexcept {
  for (const auto& s : m.signals) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

/// Heartbeat message of a node.
[[nodiscard]] constexpr MessageId heartbeat_message(NodeId n) noexcept {
  return static_cast<MessageId>(static_cast<std::uint8_t>(MessageId::kHeartbeatActuator) +
                                static_cast<std::uint8_t>(n) - 1U);
}

static_assert(message_spec(MessageId::kAmplifierCommand).id < message_spec(MessageId::kPotentiometer).id &&
                  message_spec(MessageId::kAmplifierCommand).id < message_spec(MessageId::kTachometer).id &&
                  message_spec(MessageId::kAmplifierCommand).id < message_spec(MessageId::kActuatorStatus).id,
              "the amplifier command must win arbitration over all telemetry");
static_assert(message_spec(MessageId::kAmplifierCommand).id < message_spec(MessageId::kFinCommand).id &&
                  message_spec(MessageId::kFinCommand).id < message_spec(MessageId::kPotentiometer).id,
              "the fin command ranks after the amplifier command and before all telemetry");
static_assert(message_spec(MessageId::kHeartbeatLoadRig).id == can_id::heartbeat(NodeId::kLoadRig));
static_assert(message_spec(heartbeat_message(NodeId::kBench)).id == 0x703);

// ---------------------------------------------------------------------------------------------------------
// Typed messages (SI physical fields + raw integer fields)
// ---------------------------------------------------------------------------------------------------------

/// E2E profile 1 alive counter: 0..14, wraps 14 → 0 (15 is invalid).
inline constexpr std::uint8_t kE2eCounterMax = 14;

/// Lockstep time: SYNC(k). t_k = tick · period_s.
struct SyncFrame {
  std::uint8_t counter = 0;  ///< E2E alive counter 0..14
  std::uint32_t tick = 0;    ///< k (full 32 bits)
  double period_s = 0.0;     ///< control period T [s], 1 µs resolution, 0..0.065535 s
};

/// Amplifier command, controller → actuator.
struct AmplifierCommand {
  std::uint8_t counter = 0;  ///< E2E alive counter 0..14
  bool enable = false;       ///< 1 = amplifier follows u_c_V; 0 = output off
  bool fault_reset = false;  ///< request to leave ActuatorState::kFault (honoured only with enable = 0)
  std::uint16_t tick = 0;    ///< tick (mod 2^16) of the sensor frames this command answers
  double u_c_V = 0.0;        ///< command voltage before the amplifier [V], 1 mV steps, ±32.767 V on the wire
};

/// Sensor status bits (potentiometer and tachometer).
struct SensorStatus {
  bool fault = false;      ///< sensor/ADC failure detected by the actuator: value not usable
  bool clip_low = false;   ///< ADC at its lower rail (value saturated)
  bool clip_high = false;  ///< ADC at its upper rail (value saturated)
  bool emulated = false;   ///< sent by the plant emulator (0 on real hardware)
  [[nodiscard]] bool operator==(const SensorStatus&) const = default;
};

/// Potentiometer: fin angle θ_L.
struct PotentiometerFrame {
  std::uint8_t counter = 0;
  SensorStatus status;
  std::uint16_t tick = 0;     ///< sample tick (mod 2^16); in lockstep = k of the SYNC that closes the tick
  std::uint16_t counts = 0;   ///< raw ADC counts as read (12-bit ADC: 0..4095)
  double angle_rad = 0.0;     ///< calibrated fin angle θ_L [rad], 5e-5 rad (0.00286°) steps, ±1.6384 rad
};

/// Tachometer: motor speed ω_m.
struct TachometerFrame {
  std::uint8_t counter = 0;
  SensorStatus status;
  std::uint16_t tick = 0;
  std::int16_t counts = 0;     ///< signed raw ADC counts
  double speed_radps = 0.0;    ///< calibrated motor speed ω_m [rad/s], 0.02 rad/s steps, ±655.36 rad/s
};

/// Fault/condition flags of ACT_STATUS.
struct ActuatorFaults {
  bool amp_saturated = false;     ///< u_c or supply limit active this period
  bool over_current = false;      ///< current limit tripped
  bool watchdog_tripped = false;  ///< no valid amplifier command within the watchdog time
  bool end_stop_neg = false;      ///< at the negative mechanical end stop
  bool end_stop_pos = false;      ///< at the positive mechanical end stop
  bool safe_state = false;        ///< output forced to zero by a protective function (state kFault)
  bool e2e_error_seen = false;    ///< an amplifier command failed the E2E check in this status period
  bool sensor_fault = false;      ///< a sensor reports a fault
  [[nodiscard]] bool operator==(const ActuatorFaults&) const = default;
};

struct ActuatorStatusFrame {
  std::uint8_t counter = 0;
  ActuatorState state = ActuatorState::kBoot;
  std::uint16_t tick = 0;
  ActuatorFaults faults;
  std::uint8_t e2e_error_count = 0;  ///< amplifier commands rejected since boot, saturating at 255
  double current_A = 0.0;            ///< armature current [A], 0.01 A steps, ±327.68 A
};

/// The autopilot's fin command (FIN_CMD 0x102): the reference fin angle the controller must track, and its
/// rate. In lockstep Fc_Tick = k of the SYNC that closes the tick; in real time the sender's tick.
struct FinCommandFrame {
  std::uint8_t counter = 0;   ///< E2E alive counter 0..14
  bool rate_valid = false;    ///< Fc_Rate carries dθ_L/dt (else the receiver differentiates the angle)
  std::uint16_t tick = 0;     ///< tick (mod 2^16) of the reference sample
  double angle_rad = 0.0;     ///< commanded fin angle θ_L^d [rad], 2.5e-5 rad (0.0014°) steps, ±0.8192 rad
  double rate_radps = 0.0;    ///< dθ_L^d/dt [rad/s], 5e-4 rad/s steps, ±16.384 rad/s
};

/// Applied-command echo (ACT_APPLIED 0x481), sent with every POT sample: which amplifier command the output
/// follows and since when. The bench's loop latency is AMP_CMD(k) on the bus → the application it reports here.
struct AppliedCommandFrame {
  std::uint8_t counter = 0;      ///< E2E alive counter 0..14
  bool valid = false;            ///< a command has been applied since power-up (else the echo fields are 0)
  bool enable = false;           ///< Amp_Enable of the applied command
  std::uint16_t tick = 0;        ///< sample tick of this frame (= the Pot_Tick sent with it)
  std::uint16_t cmd_tick = 0;    ///< Amp_Tick of the applied command
  std::uint8_t cmd_counter = 0;  ///< Amp_Counter of the applied command (0..14)
  double age_s = 0.0;            ///< application → this frame's sampling instant [s], 10 µs steps, ≤ 40.95 ms
};

/// CANopen heartbeat (DLC 1). The node is implied by the id (0x700 + node).
struct HeartbeatFrame {
  NodeId node = NodeId::kActuator;
  NmtState state = NmtState::kBootUp;
};

}  // namespace finhil::hil_io
