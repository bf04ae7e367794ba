#pragma once
// finhil::hil_io — end-to-end protection of the process-data frames: AUTOSAR E2E profile 1
// (CRCOffset 0, CounterOffset 8, DataIDMode BOTH, 4-bit counter 0..14) plus a receiver-side checker per
// message and a monitor that classifies every frame on the bus. Real-time safe: no allocation, no
// exceptions, no locking. Times are whatever clock the caller uses (CLOCK_MONOTONIC ns in real time,
// virtual time in lockstep), passed in explicitly.
//
// CRC, exactly (AUTOSAR E2E_P01 with DataIDMode BOTH, as the AUTOSAR library computes it):
//   crc = Crc_CalculateCRC8(&DataID_lo_hi, 2, 0xFF, FALSE)          // -> register starts at 0xFF^0xFF = 0x00
//   crc = Crc_CalculateCRC8(&data[1], dlc-1, crc, FALSE)
//   crc ^= 0xFF                                                     // undo the library's final XOR
// i.e. one CRC with polynomial 0x1D (SAE J1850), register init 0x00, no final XOR, over the byte sequence
//   [DataID & 0xFF, DataID >> 8, data[1], …, data[dlc-1]]   (byte 0 — the CRC itself — is skipped).
// The alive counter is in bits 8..11 (low nibble of byte 1) and is covered by the CRC.
#include <array>
#include <cstdint>
#include <span>

#include "finhil/hil_io/can_frame.hpp"
#include "finhil/hil_io/frames.hpp"

namespace finhil::hil_io {

/// Profile 1 CRC of a payload (byte 0 excluded), see header comment.
[[nodiscard]] std::uint8_t e2e_p01_crc(std::uint16_t data_id, std::span<const std::uint8_t> payload) noexcept;
/// Write counter (mod 15) into bits 8..11 and the CRC into byte 0. payload.size() must be ≥ 2.
void e2e_p01_protect(std::uint16_t data_id, std::uint8_t counter, std::span<std::uint8_t> payload) noexcept;

/// Sender side: the alive counter of one message. next() returns 0, 1, …, 14, 0, …
class AliveCounter {
 public:
  [[nodiscard]] std::uint8_t next() noexcept {  // real-time
    const std::uint8_t c = value_;
    value_ = static_cast<std::uint8_t>(value_ >= kE2eCounterMax ? 0U : value_ + 1U);
    return c;
  }
  [[nodiscard]] std::uint8_t peek() const noexcept { return value_; }
  void reset(std::uint8_t v = 0) noexcept { value_ = static_cast<std::uint8_t>(v % (kE2eCounterMax + 1U)); }

 private:
  std::uint8_t value_ = 0;
};

/// Classification of one received frame (or of a poll) by the receiver.
enum class E2eStatus : std::uint8_t {
  kOk = 0,         ///< counter advanced by exactly 1: use the data
  kOkSomeLost,     ///< counter advanced by 2..max_delta_counter (frames lost): use the data
  kInitial,        ///< first valid frame (after start, reset() or STALE): use the data
  kRepeated,       ///< same counter as the last frame: ignore (does not refresh freshness)
  kWrongSequence,  ///< counter jump > max_delta_counter: ignore; the sequence re-anchors on this counter
  kWrongCrc,       ///< CRC mismatch: ignore
  kStale,          ///< no usable frame for longer than the timeout (reported by poll(), once per episode)
  kMalformed,      ///< wrong DLC, wrong frame format, counter 15, or undefined enum value: ignore
  kUnknownId,      ///< (FrameMonitor only) id not in the contract: ignore
};
inline constexpr std::size_t kE2eStatusCount = 9;
[[nodiscard]] const char* to_string(E2eStatus s) noexcept;
/// kOk, kOkSomeLost, kInitial: the frame's data may be acted on.
[[nodiscard]] constexpr bool is_usable(E2eStatus s) noexcept {
  return s == E2eStatus::kOk || s == E2eStatus::kOkSomeLost || s == E2eStatus::kInitial;
}

struct E2eCheckerConfig {
  std::uint8_t max_delta_counter = 3;  ///< largest accepted counter jump (2 lost frames at the default); 1..14
  std::int64_t timeout_ns = 0;         ///< STALE after this long without a usable frame; 0 = message default
};

/// Counters of one message's classifications. Plain integers, read them from the owning thread (or copy).
struct E2eCounters {
  std::array<std::uint64_t, kE2eStatusCount> by_status{};  ///< indexed by E2eStatus
  std::uint64_t lost_frames = 0;  ///< sum of (jump − 1) over kOkSomeLost
  [[nodiscard]] std::uint64_t operator[](E2eStatus s) const noexcept {
    return by_status[static_cast<std::size_t>(s)];
  }
  /// E2E errors: frames that failed a check (repeated, wrong sequence, wrong CRC, malformed, wrong id).
  /// Timeouts (stale episodes) are not errors: see timeouts().
  [[nodiscard]] std::uint64_t errors() const noexcept;
  /// Timeouts: stale episodes (no usable frame for longer than the message's timeout).
  [[nodiscard]] std::uint64_t timeouts() const noexcept { return (*this)[E2eStatus::kStale]; }
};

/// Receiver-side state machine of one message. For messages without E2E (heartbeats) it checks the
/// structure (id, DLC, format, NMT state) and freshness only.
class E2eChecker {
 public:
  E2eChecker() noexcept = default;
  E2eChecker(const MessageSpec& m, const E2eCheckerConfig& cfg, std::int64_t now_ns) noexcept;

  /// Classify a frame with this message's id received at now_ns and update the state and counters.
  E2eStatus check(const CanFrame& f, std::int64_t now_ns) noexcept;  // real-time
  /// Freshness: kStale if no usable frame for longer than the timeout (counted once per stale episode;
  /// the time since construction/reset counts when nothing was received yet), else kOk.
  E2eStatus poll(std::int64_t now_ns) noexcept;  // real-time
  /// Forget the sequence (next valid frame is kInitial) and restart the timeout at now_ns. Keeps counters.
  void reset(std::int64_t now_ns) noexcept;
  void clear_counters() noexcept { counters_ = {}; }

  [[nodiscard]] const E2eCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const MessageSpec* message() const noexcept { return spec_; }
  [[nodiscard]] bool stale() const noexcept { return stale_; }
  [[nodiscard]] bool synchronised() const noexcept { return have_last_; }
  [[nodiscard]] std::uint8_t last_counter() const noexcept { return last_counter_; }
  [[nodiscard]] std::int64_t last_usable_ns() const noexcept { return last_usable_ns_; }
  [[nodiscard]] std::int64_t timeout_ns() const noexcept { return timeout_ns_; }
  void set_timeout_ns(std::int64_t t) noexcept { timeout_ns_ = t; }

 private:
  E2eStatus count(E2eStatus s) noexcept;
  const MessageSpec* spec_ = nullptr;
  std::uint8_t max_delta_ = 3;
  std::int64_t timeout_ns_ = 0;
  bool have_last_ = false;
  bool stale_ = false;
  std::uint8_t last_counter_ = 0;
  std::int64_t last_usable_ns_ = 0;  ///< time of the last usable frame (or of construction/reset)
  E2eCounters counters_{};
};

/// One classified frame.
struct FrameCheck {
  const MessageSpec* message = nullptr;  ///< nullptr for kUnknownId
  E2eStatus status = E2eStatus::kUnknownId;
};

/// Receiver for the whole contract: one E2eChecker per message plus an unknown-id counter. A node routes
/// every received frame through check() and acts on a frame only when is_usable(result.status).
class FrameMonitor {
 public:
  explicit FrameMonitor(std::int64_t now_ns = 0, const E2eCheckerConfig& cfg = {}) noexcept;

  FrameCheck check(const CanFrame& f, std::int64_t now_ns) noexcept;  // real-time
  /// Poll every message in mask (bit i = MessageId i) for staleness; returns the mask of stale messages.
  std::uint32_t poll(std::int64_t now_ns, std::uint32_t mask = 0xFFFFFFFFU) noexcept;  // real-time
  void reset(std::int64_t now_ns) noexcept;

  [[nodiscard]] E2eChecker& checker(MessageId m) noexcept { return checkers_[static_cast<std::size_t>(m)]; }
  [[nodiscard]] const E2eChecker& checker(MessageId m) const noexcept {
    return checkers_[static_cast<std::size_t>(m)];
  }
  [[nodiscard]] const E2eCounters& counters(MessageId m) const noexcept { return checker(m).counters(); }
  [[nodiscard]] std::uint64_t unknown_id() const noexcept { return unknown_id_; }
  /// Sum over all messages of E2eCounters::errors() plus unknown ids (CRC, counter, data ID, structure).
  [[nodiscard]] std::uint64_t total_errors() const noexcept;
  /// Sum over all messages of E2eCounters::timeouts() (stale episodes), counted apart from the errors.
  [[nodiscard]] std::uint64_t total_timeouts() const noexcept;

  static constexpr std::uint32_t bit(MessageId m) noexcept { return 1U << static_cast<unsigned>(m); }

 private:
  std::array<E2eChecker, kMessageCount> checkers_{};
  std::uint64_t unknown_id_ = 0;
};

/// A node's receive side of the contract: FrameMonitor + typed decode + the latest usable value of each
/// message. A frame that is not usable (any error class) never changes a stored value — it is only counted.
class ContractReceiver {
 public:
  explicit ContractReceiver(std::int64_t now_ns = 0, const E2eCheckerConfig& cfg = {}) noexcept
      : monitor_(now_ns, cfg) {}

  /// Classify, decode and (if usable) store. Returns the classification.
  FrameCheck on_frame(const CanFrame& f, std::int64_t now_ns) noexcept;  // real-time

  [[nodiscard]] const SyncFrame& sync() const noexcept { return sync_; }
  [[nodiscard]] const AmplifierCommand& amplifier_command() const noexcept { return amp_; }
  [[nodiscard]] const PotentiometerFrame& potentiometer() const noexcept { return pot_; }
  [[nodiscard]] const TachometerFrame& tachometer() const noexcept { return tach_; }
  [[nodiscard]] const ActuatorStatusFrame& actuator_status() const noexcept { return status_; }
  [[nodiscard]] const FinCommandFrame& fin_command() const noexcept { return fin_cmd_; }
  [[nodiscard]] const AppliedCommandFrame& applied_command() const noexcept { return applied_; }
  [[nodiscard]] const HeartbeatFrame& heartbeat(NodeId n) const noexcept {
    return hb_[static_cast<std::size_t>(n) - 1U];
  }
  /// How many usable frames of m were stored (0 = never received a usable one).
  [[nodiscard]] std::uint64_t updates(MessageId m) const noexcept { return updates_[static_cast<std::size_t>(m)]; }

  [[nodiscard]] FrameMonitor& monitor() noexcept { return monitor_; }
  [[nodiscard]] const FrameMonitor& monitor() const noexcept { return monitor_; }

 private:
  FrameMonitor monitor_;
  SyncFrame sync_{};
  AmplifierCommand amp_{};
  PotentiometerFrame pot_{};
  TachometerFrame tach_{};
  ActuatorStatusFrame status_{};
  FinCommandFrame fin_cmd_{};
  AppliedCommandFrame applied_{};
  std::array<HeartbeatFrame, 4> hb_{{{NodeId::kActuator, NmtState::kBootUp},
                                     {NodeId::kController, NmtState::kBootUp},
                                     {NodeId::kBench, NmtState::kBootUp},
                                     {NodeId::kLoadRig, NmtState::kBootUp}}};
  std::array<std::uint64_t, kMessageCount> updates_{};
};

}  // namespace finhil::hil_io
