// finhil::hil_io — CAN frame timing (exact and worst-case bit stuffing) and the arbitrating transmit scheduler.
#include "finhil/hil_io/bus_emulation.hpp"

#include <algorithm>
#include <array>

namespace finhil::hil_io {

namespace {
constexpr std::uint32_t kTrailerBits = 1 + 1 + 1 + 7 + 3;  // CRC delim, ACK, ACK delim, EOF, IFS

std::size_t classic_len(const CanFrame& f) noexcept {
  if (f.remote) return 0;
  return f.dlc > 8 ? 8 : f.dlc;
}
std::uint32_t classic_dlc_field(const CanFrame& f) noexcept { return f.dlc > 8 ? 8U : f.dlc; }

struct BitSink {
  std::span<std::uint8_t> out;
  std::size_t n = 0;
  void put(std::uint32_t value, int bits) noexcept {
    for (int i = bits - 1; i >= 0; --i) {
      if (n < out.size()) out[n] = static_cast<std::uint8_t>((value >> i) & 1U);
      ++n;
    }
  }
};

std::uint32_t fd_payload_len(const CanFrame& f) noexcept {
  // FD payload lengths are quantised: 0..8, 12, 16, 20, 24, 32, 48, 64
  static constexpr std::array<std::uint32_t, 8> steps{12, 16, 20, 24, 32, 48, 64, 64};
  if (f.dlc <= 8) return f.dlc;
  for (auto s : steps) {
    if (f.dlc <= s) return s;
  }
  return 64;
}

struct FdBits {
  std::uint32_t nominal = 0;
  std::uint32_t data = 0;
};
FdBits fd_bits(const CanFrame& f, bool stuffing) noexcept {
  const std::uint32_t n = fd_payload_len(f);
  const std::uint32_t arb = f.extended ? 36U : 17U;  // SOF … BRS
  const std::uint32_t ctl = 1 + 4;                    // ESI, DLC
  const std::uint32_t crc = n <= 16 ? 17U : 21U;
  const std::uint32_t stuff_count = 4;
  std::uint32_t nominal = arb + kTrailerBits;
  std::uint32_t data = ctl + 8 * n + stuff_count + crc;
  if (stuffing) {
    const std::uint32_t dyn_region = arb + ctl + 8 * n;
    const std::uint32_t dyn = (dyn_region - 1) / 4;
    const std::uint32_t dyn_arb = (arb - 1) / 4;
    nominal += dyn_arb;
    data += dyn - dyn_arb;
    data += (stuff_count + crc + 3) / 4;  // fixed stuff bits of the CRC field (one every 4 bits, first included)
  }
  return {nominal, data};
}
}  // namespace

std::uint16_t can_crc15(std::span<const std::uint8_t> bits) noexcept {
  std::uint16_t crc = 0;
  for (auto b : bits) {
    const bool nxt = ((b & 1U) != 0) != (((crc >> 14) & 1U) != 0);
    crc = static_cast<std::uint16_t>((crc << 1) & 0x7FFF);
    if (nxt) crc ^= 0x4599;
  }
  return crc;
}

std::size_t classic_frame_stuffed_region(const CanFrame& f, std::span<std::uint8_t> bits_out) noexcept {
  BitSink s{bits_out};
  s.put(0, 1);  // SOF
  const std::uint32_t dlc = classic_dlc_field(f);
  if (f.extended) {
    const std::uint32_t id = f.id & 0x1FFFFFFFU;
    s.put(id >> 18, 11);
    s.put(1, 1);  // SRR
    s.put(1, 1);  // IDE
    s.put(id & 0x3FFFFU, 18);
    s.put(f.remote ? 1U : 0U, 1);
    s.put(0, 2);  // r1, r0
  } else {
    s.put(f.id & 0x7FFU, 11);
    s.put(f.remote ? 1U : 0U, 1);
    s.put(0, 2);  // IDE, r0
  }
  s.put(dlc, 4);
  const std::size_t len = classic_len(f);
  for (std::size_t i = 0; i < len; ++i) s.put(f.data[i], 8);
  const std::size_t pre_crc = s.n;
  if (pre_crc <= bits_out.size()) {
    s.put(can_crc15(bits_out.first(pre_crc)), 15);
  } else {
    s.put(0, 15);
  }
  return s.n;
}

std::uint32_t count_stuff_bits(std::span<const std::uint8_t> bits) noexcept {
  if (bits.empty()) return 0;
  std::uint32_t stuff = 0;
  std::uint8_t prev = bits[0] & 1U;
  int run = 1;
  for (std::size_t i = 1; i < bits.size(); ++i) {
    const std::uint8_t b = bits[i] & 1U;
    if (b == prev) {
      ++run;
    } else {
      prev = b;
      run = 1;
    }
    if (run == 5) {  // the transmitter inserts the complement, which starts a new run
      ++stuff;
      prev = static_cast<std::uint8_t>(prev ^ 1U);
      run = 1;
    }
  }
  return stuff;
}

std::uint32_t frame_bits_unstuffed(const CanFrame& f) noexcept {
  if (f.fd) {
    const auto b = fd_bits(f, false);
    return b.nominal + b.data;
  }
  const auto len = static_cast<std::uint32_t>(classic_len(f));
  return (f.extended ? 54U : 34U) + 8U * len + kTrailerBits;
}

std::uint32_t frame_bits_worst_case(const CanFrame& f) noexcept {
  if (f.fd) {
    const auto b = fd_bits(f, true);
    return b.nominal + b.data;
  }
  const auto len = static_cast<std::uint32_t>(classic_len(f));
  const std::uint32_t region = (f.extended ? 54U : 34U) + 8U * len;
  return region + (region - 1) / 4 + kTrailerBits;
}

std::uint32_t frame_bits_exact(const CanFrame& f) noexcept {
  if (f.fd) return frame_bits_worst_case(f);  // FD: worst-case dynamic stuffing (documented)
  std::array<std::uint8_t, 160> bits{};
  const std::size_t n = classic_frame_stuffed_region(f, bits);
  return static_cast<std::uint32_t>(n) + count_stuff_bits(std::span<const std::uint8_t>(bits.data(), n)) + kTrailerBits;
}

std::int64_t frame_time_ns(const CanFrame& f, const BusTiming& t) noexcept {
  const std::int64_t rate = t.bitrate > 0 ? t.bitrate : 1000000;
  if (f.fd) {
    const auto b = fd_bits(f, true);
    const std::int64_t drate = (f.brs && t.data_bitrate > 0) ? t.data_bitrate : rate;
    return (static_cast<std::int64_t>(b.nominal) * 1000000000LL + rate - 1) / rate +
           (static_cast<std::int64_t>(b.data) * 1000000000LL + drate - 1) / drate;
  }
  const std::uint32_t bits = t.worst_case ? frame_bits_worst_case(f) : frame_bits_exact(f);
  return (static_cast<std::int64_t>(bits) * 1000000000LL + rate - 1) / rate;
}

std::uint64_t arbitration_key(const CanFrame& f) noexcept {
  if (f.extended) {
    const std::uint32_t id = f.id & 0x1FFFFFFFU;
    return (static_cast<std::uint64_t>(id >> 18) << 21) | (1ULL << 20) | (1ULL << 19) |
           (static_cast<std::uint64_t>(id & 0x3FFFFU) << 1) | (f.remote ? 1ULL : 0ULL);
  }
  return (static_cast<std::uint64_t>(f.id & 0x7FFU) << 21) | (f.remote ? (1ULL << 20) : 0ULL);
}

BusScheduler::BusScheduler(BusTiming timing, std::size_t capacity) : timing_(timing), capacity_(capacity) {
  pending_.reserve(capacity);
}

bool BusScheduler::submit(const CanFrame& f, std::int64_t ready_ns) noexcept {
  if (pending_.size() >= capacity_) return false;
  ScheduledFrame s;
  s.frame = f;
  s.ready_ns = ready_ns;
  s.seq = seq_++;
  pending_.push_back(s);  // capacity reserved: no allocation
  return true;
}

std::optional<std::int64_t> BusScheduler::next_start() const noexcept {
  if (pending_.empty()) return std::nullopt;
  std::int64_t earliest = pending_.front().ready_ns;
  for (const auto& p : pending_) earliest = std::min(earliest, p.ready_ns);
  return std::max(idle_ns_, earliest);
}

std::optional<ScheduledFrame> BusScheduler::commit(std::int64_t now_ns) noexcept {
  const auto start = next_start();
  if (!start || *start > now_ns) return std::nullopt;
  std::size_t best = pending_.size();
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    const auto& p = pending_[i];
    if (p.ready_ns > *start) continue;
    if (best == pending_.size()) {
      best = i;
      continue;
    }
    const auto kp = arbitration_key(p.frame), kb = arbitration_key(pending_[best].frame);
    if (kp < kb || (kp == kb && p.seq < pending_[best].seq)) best = i;
  }
  ScheduledFrame s = pending_[best];
  pending_[best] = pending_.back();
  pending_.pop_back();
  s.start_ns = *start;
  s.bits = timing_.worst_case ? frame_bits_worst_case(s.frame) : frame_bits_exact(s.frame);
  s.end_ns = s.start_ns + frame_time_ns(s.frame, timing_);
  idle_ns_ = s.end_ns;
  return s;
}

}  // namespace finhil::hil_io
