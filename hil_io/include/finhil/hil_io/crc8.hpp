#pragma once
// finhil::hil_io — CRC-8 SAE J1850 (the AUTOSAR Crc_CalculateCRC8 parameters): polynomial 0x1D
// (x^8 + x^4 + x^3 + x^2 + 1), initial value 0xFF, not reflected, final XOR 0xFF. Check value: 0x4B for the
// ASCII bytes "123456789"; magic check 0xC4. Table-driven, constexpr, no allocation.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace finhil::hil_io {

inline constexpr std::uint8_t kCrc8J1850Poly = 0x1D;
inline constexpr std::uint8_t kCrc8J1850Init = 0xFF;
inline constexpr std::uint8_t kCrc8J1850XorOut = 0xFF;

namespace detail {
constexpr std::array<std::uint8_t, 256> make_crc8_table(std::uint8_t poly) noexcept {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    auto c = static_cast<std::uint8_t>(i);
    for (int b = 0; b < 8; ++b) {
      c = static_cast<std::uint8_t>((c & 0x80U) != 0U ? ((c << 1U) ^ poly) : (c << 1U));
    }
    t[i] = c;
  }
  return t;
}
inline constexpr std::array<std::uint8_t, 256> kCrc8J1850Table = make_crc8_table(kCrc8J1850Poly);
}  // namespace detail

/// Advance the raw CRC register (no init, no final XOR) over bytes. Building block for chained CRCs.
[[nodiscard]] constexpr std::uint8_t crc8_j1850_update(std::uint8_t reg, std::span<const std::uint8_t> bytes) noexcept {
  for (const std::uint8_t b : bytes) reg = detail::kCrc8J1850Table[static_cast<std::uint8_t>(reg ^ b)];
  return reg;
}

/// CRC-8 SAE J1850 of bytes (init 0xFF, final XOR 0xFF).
[[nodiscard]] constexpr std::uint8_t crc8_j1850(std::span<const std::uint8_t> bytes) noexcept {
  return static_cast<std::uint8_t>(crc8_j1850_update(kCrc8J1850Init, bytes) ^ kCrc8J1850XorOut);
}

/// AUTOSAR Crc_CalculateCRC8(data, len, start_value, is_first_call) semantics: the first call starts from
/// 0xFF, a chained call starts from start_value ^ 0xFF (undoing the previous final XOR); result ^ 0xFF.
[[nodiscard]] constexpr std::uint8_t crc8_j1850_autosar(std::span<const std::uint8_t> bytes, std::uint8_t start_value,
                                                        bool is_first_call) noexcept {
  const std::uint8_t reg = is_first_call ? kCrc8J1850Init : static_cast<std::uint8_t>(start_value ^ kCrc8J1850XorOut);
  return static_cast<std::uint8_t>(crc8_j1850_update(reg, bytes) ^ kCrc8J1850XorOut);
}

namespace detail {
inline constexpr std::array<std::uint8_t, 9> kCrcCheckInput{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
}
static_assert(crc8_j1850(detail::kCrcCheckInput) == 0x4B, "CRC-8 SAE J1850 check value");

}  // namespace finhil::hil_io
