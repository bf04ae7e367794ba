#pragma once
// finhil::hil_io — deterministic CAN fault injection as a Bus decorator. A FaultInjector wraps any Bus and
// applies a list of faults (mirroring IDL finhil::CanFault) in its send path or its receive path.
//
// Determinism: one xoshiro256** stream seeded from FaultInjectorConfig::seed; draws happen in frame order, so
// the same frame sequence under the same seed yields the same faults. send() of one FaultInjector must not be
// called from several threads concurrently (the engine state is single-owner, like a node's tx path).
//
// Fault kinds (a fault is active while t_start_s <= t < t_end_s, t from set_time_origin(), default open();
// t_end_s < 0: until the end; it matches a frame when can_id is kAnyId or equal to the frame's id, and node_id
// is 0 or equal to the node: the injector's own node in the send path, the sender's node (CanFrame::channel) in
// the receive path):
//   kDrop     frame lost with probability p
//   kDelay    frame held back delay_s ± U(jitter_s) (with probability p), then forwarded (reorders the stream)
//   kCorrupt  `corrupt_bits` distinct payload bits flipped with probability p
//   kRepeat   frame sent, then `repeat_count` identical copies (with probability p)
//   kStuck    payload frozen: the first matching frame's payload is replayed for every later matching frame
//   kBabble   the node floods `babble_id` (can_id, or 0x000 when kAnyId) every delay_s (0: 100 µs) — a
//             high-priority frame that wins arbitration on an emulated bus and starves the others
//   kBusOff   the node is bus-off: its frames are discarded (send → SendResult::kBusOff; receive: frames from
//             that node, or everything if node_id is 0, vanish)
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "finhil/hil_io/bus.hpp"

namespace finhil::hil_io {

enum class CanFaultKind : std::uint8_t { kDrop, kDelay, kCorrupt, kRepeat, kStuck, kBabble, kBusOff };
[[nodiscard]] const char* to_string(CanFaultKind k) noexcept;
/// Parses "drop", "delay", "corrupt", "repeat", "stuck", "babble", "bus_off" (also IDL "CF_DROP" …). Throws
/// std::invalid_argument naming the value.
[[nodiscard]] CanFaultKind parse_can_fault_kind(const std::string& s);

inline constexpr std::uint32_t kAnyId = 0xFFFFFFFFU;

/// Mirrors IDL finhil::CanFault (+ three extensions at the end).
struct CanFault {
  CanFaultKind kind = CanFaultKind::kDrop;
  std::uint32_t can_id = kAnyId;  ///< kAnyId: every id
  std::uint8_t node_id = 0;       ///< 0: any node
  double probability = 1.0;       ///< per frame (drop/delay/corrupt/repeat)
  double delay_s = 0.0;           ///< kDelay: delay; kBabble: flood period
  double jitter_s = 0.0;          ///< kDelay: uniform ± jitter
  double t_start_s = 0.0;
  double t_end_s = -1.0;          ///< < 0: until the end of the run
  // extensions
  std::uint32_t corrupt_bits = 1;  ///< kCorrupt: distinct bits flipped per frame (1..64)
  std::uint32_t repeat_count = 1;  ///< kRepeat: extra copies
  std::uint8_t babble_dlc = 8;     ///< kBabble: payload length of the flood frames
};

enum class FaultPath : std::uint8_t { kSend, kReceive };

struct FaultInjectorConfig {
  std::vector<CanFault> faults;
  std::uint64_t seed = 1;
  FaultPath path = FaultPath::kSend;
  std::uint8_t node_id = 0;          ///< this node (send path node matching)
  std::size_t delay_capacity = 4096;  ///< frames that may be held back at once
};

struct FaultCounters {
  std::uint64_t seen = 0, dropped = 0, delayed = 0, corrupted = 0, repeated = 0, stuck = 0, babbled = 0,
                bus_off = 0;
};

/// The pure, deterministic decision core (no I/O, no clock): what happens to one frame at time t.
class FaultEngine {
 public:
  static constexpr std::size_t kMaxOut = 16;
  struct Output {
    CanFrame frame;
    std::int64_t delay_ns = 0;  ///< 0: forward now
  };
  struct Decision {
    std::array<Output, kMaxOut> out{};
    std::size_t count = 0;
    bool bus_off = false;
  };
  FaultEngine(std::vector<CanFault> faults, std::uint64_t seed, FaultPath path, std::uint8_t node_id);
  /// Applies every active matching fault, in list order. real-time: no allocation.
  void apply(const CanFrame& in, double t_s, Decision& d) noexcept;
  /// Babble faults active at t (index list into faults()).
  [[nodiscard]] bool babble_active(std::size_t fault_index, double t_s) const noexcept;
  [[nodiscard]] const std::vector<CanFault>& faults() const noexcept { return faults_; }
  [[nodiscard]] FaultCounters counters() const noexcept;
  void count_babbled() noexcept { babbled_.fetch_add(1, std::memory_order_relaxed); }
  /// A babble flood frame for fault `i`.
  [[nodiscard]] CanFrame babble_frame(std::size_t i) const noexcept;
  [[nodiscard]] static bool active(const CanFault& f, double t_s) noexcept;

 private:
  double uniform() noexcept;  // [0,1)
  std::uint64_t next() noexcept;
  bool matches(const CanFault& f, const CanFrame& fr) const noexcept;
  std::vector<CanFault> faults_;
  FaultPath path_;
  std::uint8_t node_;
  std::array<std::uint64_t, 4> s_{};
  struct StuckSlot {
    bool used = false;
    std::uint32_t id = 0;
    bool extended = false;
    std::uint8_t dlc = 0;
    std::array<std::uint8_t, 64> data{};
  };
  std::vector<StuckSlot> stuck_;  // fixed size, per (fault, id)
  std::atomic<std::uint64_t> seen_{0}, dropped_{0}, delayed_{0}, corrupted_{0}, repeated_{0}, stuck_n_{0},
      babbled_{0}, bus_off_{0};
};

class FaultInjector final : public Bus {
 public:
  /// Wraps `inner` (opened by open() if not yet open). The injector's own receive queue/callback carry the
  /// inner bus's frames (after the faults when path == kReceive).
  FaultInjector(std::unique_ptr<Bus> inner, FaultInjectorConfig config, BusOptions options = {});
  ~FaultInjector() override;
  void open() override;
  void close() noexcept override;
  [[nodiscard]] bool is_open() const noexcept override;
  SendResult send(const CanFrame& frame) noexcept override;  // real-time (single sender thread)
  void set_filters(std::vector<IdFilter> filters) override;
  /// t = 0 of the fault windows, CLOCK_MONOTONIC ns (default: the time of open()).
  void set_time_origin_ns(std::int64_t mono_ns) noexcept { origin_ns_.store(mono_ns); }
  [[nodiscard]] FaultCounters fault_counters() const noexcept { return engine_.counters(); }
  [[nodiscard]] Bus& inner() noexcept { return *inner_; }

 private:
  struct Impl;
  void forward(const CanFrame& f) noexcept;
  void on_inner_frame(const CanFrame& f) noexcept;
  std::unique_ptr<Bus> inner_;
  FaultInjectorConfig cfg_;
  FaultEngine engine_;
  std::atomic<std::int64_t> origin_ns_{0};
  std::unique_ptr<Impl> impl_;
};

/// Wraps `bus` in a FaultInjector when `config.faults` is not empty (returns `bus` unchanged otherwise).
[[nodiscard]] std::unique_ptr<Bus> with_faults(std::unique_ptr<Bus> bus, FaultInjectorConfig config);

}  // namespace finhil::hil_io
