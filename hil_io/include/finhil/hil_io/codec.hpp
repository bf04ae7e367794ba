#pragma once
// finhil::hil_io — the codec of the CAN contract (frames.hpp ⇄ fin_actuator.dbc).
//
// Two layers, both real-time safe (no allocation, no exceptions, no reads or writes outside the payload):
//  * a generic DBC signal packer/unpacker driven by SignalSpec (start bit, length, byte order, signedness,
//    scale, offset, range) — usable for any DBC signal, Intel or Motorola;
//  * typed encode/decode functions for every message of the contract, built on the generic layer and the
//    constexpr tables of frames.hpp, adding the AUTOSAR E2E profile 1 CRC/counter (e2e.hpp).
//
// Physical → raw: raw = round_half_away_from_zero((phys − offset) / scale), then clamped to the signal's DBC
// range [minimum, maximum] (and to what its bits can hold). Clamping is reported as EncodeStatus::kClamped;
// a NaN/Inf physical value is encoded as the in-range raw value closest to physical 0 and reported as
// kNotFinite (the caller decides; e.g. a controller must not enable the amplifier with it). The frame is
// always fully written, so a sender never emits garbage.
#include <cstdint>
#include <span>

#include "finhil/hil_io/can_frame.hpp"
#include "finhil/hil_io/frames.hpp"

namespace finhil::hil_io {

/// Result of an encode. Ordered by severity: combining takes the maximum.
enum class EncodeStatus : std::uint8_t {
  kOk = 0,
  kClamped = 1,       ///< some value was outside its range (or not representable) and was saturated
  kInvalidField = 2,  ///< an integer/enum field was invalid (counter > 14, unknown enum); a valid value was sent
  kNotFinite = 3,     ///< a physical value was NaN/±Inf; encoded as the value closest to 0
};
[[nodiscard]] constexpr EncodeStatus worst(EncodeStatus a, EncodeStatus b) noexcept { return a > b ? a : b; }

/// Result of a decode. Anything but kOk leaves the output struct unspecified: do not act on it.
enum class DecodeStatus : std::uint8_t {
  kOk = 0,
  kWrongId,        ///< the frame is not this message (id, or extended id)
  kWrongFormat,    ///< remote, error or CAN FD frame where a classic data frame is specified
  kWrongDlc,       ///< payload length differs from the message's DLC (MALFORMED)
  kWrongCrc,       ///< E2E CRC mismatch
  kInvalidCounter, ///< E2E alive counter 15 (profile 1 uses 0..14)
  kInvalidValue,   ///< an enumerated signal holds a value the contract does not define
  kOutOfFrame,     ///< a signal does not fit in the payload (only for a malformed SignalSpec)
};

[[nodiscard]] const char* to_string(EncodeStatus s) noexcept;
[[nodiscard]] const char* to_string(DecodeStatus s) noexcept;

// ------------------------------------------------------------------ generic signal layer (any DBC signal)

/// True if every bit of the signal lies inside a payload of payload_bytes bytes and length is 1..64.
[[nodiscard]] bool signal_fits(const SignalSpec& s, std::size_t payload_bytes) noexcept;

/// Extract the raw value (sign-extended when s.is_signed). kOutOfFrame if the signal does not fit.
[[nodiscard]] DecodeStatus read_raw(std::span<const std::uint8_t> payload, const SignalSpec& s,
                                    std::int64_t& raw) noexcept;  // real-time
/// Insert the low s.length bits of raw. kOutOfFrame (nothing written) if the signal does not fit.
[[nodiscard]] DecodeStatus write_raw(std::span<std::uint8_t> payload, const SignalSpec& s,
                                     std::int64_t raw) noexcept;  // real-time

/// Raw integer limits of the signal: its bit range intersected with its DBC physical range.
[[nodiscard]] std::int64_t raw_min(const SignalSpec& s) noexcept;
[[nodiscard]] std::int64_t raw_max(const SignalSpec& s) noexcept;

/// physical = raw · scale + offset.
[[nodiscard]] double raw_to_physical(const SignalSpec& s, std::int64_t raw) noexcept;
/// Round to nearest (half away from zero), clamp to [raw_min, raw_max]; see header comment.
[[nodiscard]] EncodeStatus physical_to_raw(const SignalSpec& s, double physical, std::int64_t& raw) noexcept;

/// Encode/decode one signal in a frame's payload (frame.dlc bytes).
[[nodiscard]] EncodeStatus encode_signal(CanFrame& f, const SignalSpec& s, double physical) noexcept;  // real-time
[[nodiscard]] DecodeStatus decode_signal(const CanFrame& f, const SignalSpec& s,
                                         double& physical) noexcept;  // real-time

/// Start a frame for message m: id, dlc, flags cleared, payload zeroed.
void init_frame(CanFrame& f, const MessageSpec& m) noexcept;  // real-time
/// Structural check: id, format flags, DLC. kOk or kWrongId / kWrongFormat / kWrongDlc.
[[nodiscard]] DecodeStatus check_structure(const CanFrame& f, const MessageSpec& m) noexcept;  // real-time

// ------------------------------------------------------------------ typed messages
// encode(): writes a complete frame (id, DLC, payload, E2E counter + CRC for protected messages).
// decode(): checks structure, E2E CRC and counter range, enum values; fills out only on kOk.
// Neither validates sequence/freshness: that is E2eChecker / FrameMonitor (e2e.hpp).

[[nodiscard]] EncodeStatus encode(const SyncFrame& m, CanFrame& out) noexcept;            // real-time
[[nodiscard]] EncodeStatus encode(const AmplifierCommand& m, CanFrame& out) noexcept;     // real-time
[[nodiscard]] EncodeStatus encode(const PotentiometerFrame& m, CanFrame& out) noexcept;   // real-time
[[nodiscard]] EncodeStatus encode(const TachometerFrame& m, CanFrame& out) noexcept;      // real-time
[[nodiscard]] EncodeStatus encode(const ActuatorStatusFrame& m, CanFrame& out) noexcept;  // real-time
[[nodiscard]] EncodeStatus encode(const HeartbeatFrame& m, CanFrame& out) noexcept;       // real-time
[[nodiscard]] EncodeStatus encode(const FinCommandFrame& m, CanFrame& out) noexcept;      // real-time
/// Ap_Age saturates at 40.95 ms (kClamped); a cmd_counter > 14 is kInvalidField (sent modulo 15).
[[nodiscard]] EncodeStatus encode(const AppliedCommandFrame& m, CanFrame& out) noexcept;  // real-time

[[nodiscard]] DecodeStatus decode(const CanFrame& in, SyncFrame& out) noexcept;            // real-time
[[nodiscard]] DecodeStatus decode(const CanFrame& in, AmplifierCommand& out) noexcept;     // real-time
[[nodiscard]] DecodeStatus decode(const CanFrame& in, PotentiometerFrame& out) noexcept;   // real-time
[[nodiscard]] DecodeStatus decode(const CanFrame& in, TachometerFrame& out) noexcept;      // real-time
[[nodiscard]] DecodeStatus decode(const CanFrame& in, ActuatorStatusFrame& out) noexcept;  // real-time
/// Accepts any of the four heartbeat ids; out.node is taken from the id.
[[nodiscard]] DecodeStatus decode(const CanFrame& in, HeartbeatFrame& out) noexcept;       // real-time
[[nodiscard]] DecodeStatus decode(const CanFrame& in, FinCommandFrame& out) noexcept;      // real-time
/// kInvalidValue for an Ap_CmdCounter of 15.
[[nodiscard]] DecodeStatus decode(const CanFrame& in, AppliedCommandFrame& out) noexcept;  // real-time

/// Raw signal value by DBC name (for tools and tests). kOutOfFrame if the message has no such signal.
[[nodiscard]] DecodeStatus decode_signal_by_name(const CanFrame& f, const MessageSpec& m, std::string_view name,
                                                 double& physical) noexcept;

}  // namespace finhil::hil_io
