#pragma once
// finhil::hil_io — python-can udp_multicast wire format (msgpack map, can/interfaces/udp_multicast/utils.py):
//   {"timestamp": float64 s, "arbitration_id": uint, "is_extended_id": bool, "is_remote_frame": bool,
//    "is_error_frame": bool, "channel": nil|int|str, "dlc": uint, "data": bin, "is_fd": bool,
//    "bitrate_switch": bool, "error_state_indicator": bool}
// packed by msgpack.packb(..., use_bin_type=True). The encoder writes exactly this map (channel = node id as an
// int, or nil for node 0). The decoder accepts any key order, any msgpack integer/float width, bin/str/array
// for data, skips unknown keys, never throws, never reads past the span, and allocates nothing.
#include <cstddef>
#include <cstdint>
#include <span>

#include "finhil/hil_io/can_frame.hpp"

namespace finhil::hil_io {

inline constexpr std::size_t kMsgpackMaxFrameBytes = 384;  ///< upper bound of an encoded frame

enum class MsgpackDecodeResult : std::uint8_t {
  kOk = 0,
  kTruncated,       ///< input ended inside an object
  kNotAMap,         ///< top-level object is not a map
  kBadType,         ///< a known key has a value of the wrong type
  kBadValue,        ///< id out of range, dlc/data length inconsistent, > 64 bytes, …
  kMissingField,    ///< arbitration_id or data missing
  kTooDeep,         ///< nesting of an unknown value deeper than the limit
  kTrailingBytes,   ///< bytes after the map
};
[[nodiscard]] const char* to_string(MsgpackDecodeResult r) noexcept;

struct MsgpackCanExtra {
  double timestamp_s = 0.0;         ///< sender's timestamp field
  bool error_state_indicator = false;
  bool has_channel_int = false;     ///< channel was an integer (finhil: sender node id)
  std::int64_t channel = 0;
};

/// Encodes `f` (timestamp field = f.timestamp_ns, node id → channel). Returns bytes written, 0 if `out` is too
/// small (kMsgpackMaxFrameBytes always suffices). real-time: no allocation.
[[nodiscard]] std::size_t encode_msgpack_can(const CanFrame& f, std::uint8_t node, std::span<std::uint8_t> out) noexcept;

/// Decodes one datagram. On kOk, `f` holds the frame (timestamp_ns from the sender's timestamp, channel = the
/// integer channel or 0) and `extra` (optional) the remaining fields. real-time: no allocation, never throws.
[[nodiscard]] MsgpackDecodeResult decode_msgpack_can(std::span<const std::uint8_t> in, CanFrame& f,
                                                     MsgpackCanExtra* extra = nullptr) noexcept;

}  // namespace finhil::hil_io
