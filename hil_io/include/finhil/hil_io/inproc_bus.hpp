#pragma once
// finhil::hil_io — in-memory CAN bus: `inproc://NAME` members of the same process share one hub (a named bus in
// a process-wide registry). Every member except the sender sees every frame (like a CAN bus without own-message
// loopback). Thread-safe; send() is lock-free (one lock-free queue push per member plus an eventfd write when the
// member has a callback). With bitrate=N one hub-wide scheduler times and arbitrates all members' frames.
#include <memory>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_uri.hpp"

namespace finhil::hil_io {

class InprocHub;

class InprocBus final : public Bus {
 public:
  InprocBus(const BusUri& uri, BusOptions options = {});
  ~InprocBus() override;
  void open() override;
  void close() noexcept override;
  [[nodiscard]] bool is_open() const noexcept override;
  SendResult send(const CanFrame& frame) noexcept override;  // real-time

  /// Hub → member delivery (called on the sender's thread or the hub's emulation thread).
  void hub_deliver(const CanFrame& frame) noexcept;
  [[nodiscard]] std::uint8_t node() const noexcept { return cfg_.node; }

 private:
  void arm_read();
  struct Impl;
  BusUri cfg_;
  std::unique_ptr<Impl> impl_;
};

/// Number of members currently joined to inproc bus `name` (0 if it does not exist).
[[nodiscard]] std::size_t inproc_member_count(const std::string& name);

}  // namespace finhil::hil_io
