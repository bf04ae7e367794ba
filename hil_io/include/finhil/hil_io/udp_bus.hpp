#pragma once
// finhil::hil_io — CAN over UDP multicast, wire-compatible with python-can's `udp_multicast` interface
// (msgpack frames, see msgpack_can.hpp; default group 239.74.163.2, port 43113).
//
// Confinement: IP_MULTICAST_IF and IP_ADD_MEMBERSHIP on `iface` (default 127.0.0.1), TTL 1, IP_MULTICAST_LOOP on:
// every member of the group on this host sees every frame, like a bus. The receive socket binds to the group
// address (so parallel runs on other groups/ports never see each other's frames).
// Own frames: python-can's udp_multicast declares receive_own_messages unsupported (False), so a finhil node
// ignores its own transmissions by default: it sends from a separate socket bound to iface:ephemeral-port and
// drops datagrams whose source is that address (counted in own_ignored). `own=1` receives them.
// Emulation: bitrate=N paces this node's transmissions at the bus bit rate and arbitrates its pending frames by
// identifier (BusScheduler); every frame received from another node defers this node's frame on the bus by that
// frame's time, so several pacing nodes together are no faster than the bus (cross-process contention is
// first-come, not by id; inproc arbitrates all members by id).
#include <memory>

#include "finhil/hil_io/bus.hpp"
#include "finhil/hil_io/bus_uri.hpp"

namespace finhil::hil_io {

class UdpBus final : public Bus {
 public:
  UdpBus(const BusUri& uri, BusOptions options = {});
  ~UdpBus() override;
  void open() override;
  void close() noexcept override;
  [[nodiscard]] bool is_open() const noexcept override;
  SendResult send(const CanFrame& frame) noexcept override;  // real-time
  [[nodiscard]] const BusUri& config() const noexcept { return cfg_; }
  /// Batching (lockstep nodes): after cork(), send() queues frames (up to 64; bit-rate emulation off) and
  /// flush() transmits them in order with one sendmmsg() — still one CAN frame per datagram (python-can wire
  /// format), but one system call and one wake-up of each receiver instead of one per frame. real-time
  void cork() noexcept;
  SendResult flush() noexcept;  // real-time; also uncorks. kOk if every queued frame went out

 private:
  struct Impl;
  SendResult transmit_now(const CanFrame& frame) noexcept;
  BusUri cfg_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace finhil::hil_io
