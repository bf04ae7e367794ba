#pragma once
// finhil::hil_io — CAN bus emulation: exact frame bit counts (with the real stuff bits of the frame), the
// worst-case formula, and a transmit scheduler that arbitrates contending frames by identifier.
//
// Classic CAN frame layout (ISO 11898-1), bits on the wire:
//   standard: SOF 1 | ID 11 | RTR 1 | IDE 1 | r0 1 | DLC 4 | DATA 8n | CRC 15   ← stuffed region, 34 + 8n bits
//   extended: SOF 1 | ID 11 | SRR 1 | IDE 1 | ID 18 | RTR 1 | r1 1 | r0 1 | DLC 4 | DATA 8n | CRC 15 ← 54 + 8n
//   then (never stuffed) CRC delimiter 1 | ACK 1 | ACK delimiter 1 | EOF 7 | IFS 3 = 13 bits.
// A stuff bit follows every 5 equal bits in the stuffed region (stuff bits count towards the next run).
// Worst case: floor((stuffed_bits - 1) / 4) stuff bits. 8-byte standard frame: 111 bits unstuffed, 135 worst.
// CAN FD frames (ISO 11898-1:2015) are timed with the FD layout and its worst-case dynamic stuffing plus the
// fixed stuff bits of the CRC field; the data phase runs at the data bit rate when BRS is set.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "finhil/hil_io/can_frame.hpp"

namespace finhil::hil_io {

/// The stuffed region (SOF … CRC) of a classic frame as bits (0 = dominant), CRC-15 computed. Returns count.
std::size_t classic_frame_stuffed_region(const CanFrame& f, std::span<std::uint8_t> bits_out) noexcept;
/// CRC-15/CAN (polynomial 0x4599) over a bit sequence.
[[nodiscard]] std::uint16_t can_crc15(std::span<const std::uint8_t> bits) noexcept;
/// Number of stuff bits the transmitter inserts into a bit sequence.
[[nodiscard]] std::uint32_t count_stuff_bits(std::span<const std::uint8_t> bits) noexcept;

/// Frame bits without stuffing (incl. CRC delimiter, ACK, EOF, and the 3-bit intermission).
[[nodiscard]] std::uint32_t frame_bits_unstuffed(const CanFrame& f) noexcept;
/// Frame bits with the exact stuff bits of this frame's content.
[[nodiscard]] std::uint32_t frame_bits_exact(const CanFrame& f) noexcept;
/// Frame bits with worst-case stuffing (upper bound for any content of this id/dlc).
[[nodiscard]] std::uint32_t frame_bits_worst_case(const CanFrame& f) noexcept;

struct BusTiming {
  std::uint32_t bitrate = 1000000;   ///< nominal (arbitration) bit rate, bit/s
  std::uint32_t data_bitrate = 0;    ///< FD data phase with BRS (0 = nominal)
  bool worst_case = false;           ///< time every frame with worst-case stuffing
};
/// Transmission time of `f` on a bus with `timing`, ns.
[[nodiscard]] std::int64_t frame_time_ns(const CanFrame& f, const BusTiming& timing) noexcept;

/// Arbitration priority key: smaller wins. Compares the bits in wire order (base id, then SRR/RTR, IDE, ext id,
/// RTR), so a standard data frame beats an extended frame with the same base id, and data beats remote.
[[nodiscard]] std::uint64_t arbitration_key(const CanFrame& f) noexcept;

struct ScheduledFrame {
  CanFrame frame;
  std::int64_t ready_ns = 0;  ///< when the frame was submitted (pending)
  std::int64_t start_ns = 0;  ///< SOF on the bus
  std::int64_t end_ns = 0;    ///< end of intermission; the frame is delivered at this time
  std::uint32_t bits = 0;
  std::uint64_t seq = 0;      ///< submit order
};

/// Pure (virtual-time) transmit scheduler of one bus: pending frames wait for the bus to be idle; when several
/// are ready at the start of a frame slot the highest priority (lowest arbitration key) wins, ties in submit
/// order. Fixed capacity, allocation-free after construction. Not thread-safe (one owner thread).
class BusScheduler {
 public:
  explicit BusScheduler(BusTiming timing, std::size_t capacity = 1024);
  /// Queues a frame that becomes ready at `ready_ns`. False when full.
  bool submit(const CanFrame& f, std::int64_t ready_ns) noexcept;
  /// Earliest time the next frame can start (max(bus idle, earliest ready)), or nullopt when nothing pending.
  [[nodiscard]] std::optional<std::int64_t> next_start() const noexcept;
  /// Commits the next frame: it starts at next_start(), the winner of arbitration among the frames ready then.
  /// Returns nullopt when nothing pending or the next start is later than `now_ns` (the decision would be
  /// premature: a higher-priority frame might still arrive).
  std::optional<ScheduledFrame> commit(std::int64_t now_ns) noexcept;
  [[nodiscard]] std::int64_t bus_idle_ns() const noexcept { return idle_ns_; }
  /// The bus is busy (another node's frame) until t: nothing starts earlier.
  void occupy_until(std::int64_t t_ns) noexcept { idle_ns_ = idle_ns_ > t_ns ? idle_ns_ : t_ns; }
  [[nodiscard]] std::size_t pending() const noexcept { return pending_.size(); }
  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  [[nodiscard]] const BusTiming& timing() const noexcept { return timing_; }

 private:
  BusTiming timing_;
  std::size_t capacity_;
  std::vector<ScheduledFrame> pending_;
  std::int64_t idle_ns_ = 0;
  std::uint64_t seq_ = 0;
};

}  // namespace finhil::hil_io
