#pragma once
// finhil::hil_io — Linux SocketCAN raw socket backend (classic CAN, CAN FD with ?fd=1), following can-utils
// candump.c: CAN_RAW_FILTER kernel filters, CAN_RAW_ERR_FILTER = CAN_ERR_MASK (error frames → errors counter and
// delivered with CanFrame::error), SO_TIMESTAMPNS kernel receive timestamps, SO_RXQ_OVFL kernel drop counting.
// The conversion and parsing helpers below are pure and unit-tested without a CAN kernel.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <linux/can.h>
#include <linux/can/raw.h>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_uri.hpp"

namespace finhil::hil_io {

/// CanFrame → struct can_frame (classic; false if the frame is FD or dlc > 8).
bool to_can_frame(const CanFrame& in, struct can_frame& out) noexcept;
/// CanFrame → struct canfd_frame (classic frames also fit; len = dlc).
bool to_canfd_frame(const CanFrame& in, struct canfd_frame& out) noexcept;
/// Kernel frame (read() of `nbytes`: CAN_MTU or CANFD_MTU) → CanFrame. False on a bad size/length.
bool from_kernel_frame(const void* buf, std::size_t nbytes, CanFrame& out) noexcept;
/// IdFilter list → kernel filters (CAN_INV_FILTER for invert).
[[nodiscard]] std::vector<struct can_filter> to_kernel_filters(std::span<const IdFilter> filters);

/// Ancillary data of one recvmsg(): SO_TIMESTAMPNS / SO_TIMESTAMP and SO_RXQ_OVFL.
struct RecvAncillary {
  bool has_timestamp = false;
  std::int64_t timestamp_ns = 0;
  bool has_drop_count = false;
  std::uint32_t drop_count = 0;  ///< kernel's cumulative drop counter of the socket
};
/// Parses the control buffer of a recvmsg (msg_control/msg_controllen as returned by the kernel).
[[nodiscard]] RecvAncillary parse_ancillary(const void* control, std::size_t controllen) noexcept;
/// Difference of the kernel's cumulative 32-bit drop counter, wrap-safe.
[[nodiscard]] std::uint32_t drop_delta(std::uint32_t previous, std::uint32_t current) noexcept;
/// SO_RXQ_OVFL bookkeeping of one socket (socketcan and udp backends): the first reading counts in full, later
/// ones by their wrap-safe difference. `reset()` at open.                                 // real-time
struct DropCounter {
  std::uint32_t last = 0;
  bool have = false;
  /// Frames dropped by the kernel since the previous reading.
  [[nodiscard]] std::uint32_t update(std::uint32_t cumulative) noexcept {
    const std::uint32_t d = have ? drop_delta(last, cumulative) : cumulative;
    last = cumulative;
    have = true;
    return d;
  }
  void reset() noexcept { *this = DropCounter{}; }
};

class SocketCanBus final : public Bus {
 public:
  SocketCanBus(const BusUri& uri, BusOptions options = {});
  ~SocketCanBus() override;
  /// Throws std::runtime_error naming the URI (e.g. "no PF_CAN in this kernel", "no such interface").
  void open() override;
  void close() noexcept override;
  [[nodiscard]] bool is_open() const noexcept override;
  SendResult send(const CanFrame& frame) noexcept override;  // real-time
  void set_filters(std::vector<IdFilter> filters) override;

 private:
  struct Impl;
  void apply_kernel_filters();
  BusUri cfg_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace finhil::hil_io
