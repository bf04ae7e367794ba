#pragma once
// finhil::hil_io — the one CAN frame type every backend, codec and tool uses. Fixed size, trivially copyable.
#include <array>
#include <cstdint>
#include <cstring>

namespace finhil::hil_io {

struct CanFrame {
  static constexpr std::uint32_t kExtendedFlag = 0x80000000U;  ///< same bit as Linux CAN_EFF_FLAG
  static constexpr std::uint32_t kRtrFlag = 0x40000000U;       ///< CAN_RTR_FLAG
  static constexpr std::uint32_t kErrorFlag = 0x20000000U;     ///< CAN_ERR_FLAG

  std::uint32_t id = 0;          ///< 11-bit or 29-bit identifier (without flags)
  bool extended = false;
  bool remote = false;
  bool error = false;            ///< error frame (socketcan) — data holds the error class
  bool fd = false;               ///< CAN FD frame
  bool brs = false;              ///< CAN FD bit-rate switch
  std::uint8_t dlc = 0;          ///< payload length in bytes (0..8 classic, 0..64 FD)
  std::array<std::uint8_t, 64> data{};
  std::int64_t timestamp_ns = 0; ///< receive (or send) time, CLOCK_REALTIME ns (kernel/hw when available)
  std::uint16_t channel = 0;     ///< backend-defined source channel

  [[nodiscard]] bool operator==(const CanFrame& o) const noexcept {
    return id == o.id && extended == o.extended && remote == o.remote && error == o.error && fd == o.fd &&
           dlc == o.dlc && std::memcmp(data.data(), o.data.data(), dlc) == 0;
  }
};

}  // namespace finhil::hil_io
