#pragma once
// finhil::bench — bus integrity: does every contract id on a run's CAN bus have exactly one sender on its
// schedule? A CAN bus authenticates nobody, so a second sender (a rogue process on the same UDP bus, a
// misconfigured node, a replay) shows only as frames that break their id's sender sequence. The bench checks
// what its passive listener recorded, frame by frame (docs/can-bus.md "Bus integrity"):
//   * structure: the contract DLC; for E2E messages the CRC (data ID of the contract) and a counter ≠ 15;
//   * the E2E alive counter: +1 per frame; a repeated counter is a duplicate or a second sender (two senders
//     sharing one id's 15 counter values cannot avoid repeats); a jump is counted as frames the listener lost
//     (its socket overflows when lockstep runs flat out on a loaded host), not a finding;
//   * the tick a frame carries: SYNC, POT, TACH and FIN_CMD advance it with every frame, AMP_CMD and ACT_STATUS
//     never go back (a tick < 8 starts a new run's sequence); ACT_APPLIED (an echo of applied commands, not
//     periodic) is checked for structure only;
//   * the rate on the run's time base (lockstep: the SYNC tick; real time: the receive stamps), cumulative from
//     the id's first frame: at most (1 + rate_tolerance) × elapsed / period + slack frames, slack = rate_slack
//     (+ rate_catchup_s / period in real time). Cumulative, not per window: a sender whose cycles ran late
//     catches up with back-to-back frames (its loop runs every missed tick), and only more frames than ticks
//     elapsed are a second sender (lockstep heartbeats are not rate-checked, their wall time is not the run's).
// Frames of ids outside the contract are foreign: counted and reported, never an error. Ids the plan's own
// can_faults act on are exempt (their violations are counted apart).
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <set>
#include <string>

#include "finhil/hil_io/can_frame.hpp"
#include "finhil/hil_io/frames.hpp"

namespace finhil::bench {

struct Plan;

/// What the check expects of the bus of one run.
struct IntegritySchedule {
  bool lockstep = true;
  double period_s = 1e-3;            ///< the control period: the period of every 1 ms-cycle contract message
  bool exempt_all = false;           ///< the plan injects CAN faults on every id
  std::set<std::uint32_t> exempt_ids;  ///< ids the plan's can_faults act on
  double rate_tolerance = 0.02;      ///< clock drift between sender and listener allowed on top of the nominal rate
  std::uint32_t rate_slack = 3;      ///< frames allowed on top of that (receive jitter at the ends)
  double rate_catchup_s = 0.02;      ///< real time: a first cycle this late still catches up without a finding
};
/// The schedule of a plan: time mode, control period, the ids its can_faults touch.
[[nodiscard]] IntegritySchedule schedule_of(const Plan& plan);

/// One frame the check flagged (or the first foreign one).
struct IntegrityFinding {
  std::int64_t t_ns = 0;             ///< receive time, CLOCK_REALTIME ns
  std::uint32_t id = 0;
  std::uint8_t dlc = 0;
  std::array<std::uint8_t, 8> data{};
  std::string message;               ///< contract name ("AMP_CMD"), "" for a foreign id
  std::string why;
  /// "t=1700000000.123456 id=0x101 AMP_CMD data=A1B2C3 (8 bytes): why"
  [[nodiscard]] std::string text() const;
};

struct BusIntegrityReport {
  std::uint64_t frames = 0;
  std::uint64_t contract_frames = 0;
  std::uint64_t violations = 0;         ///< on non-exempt ids: the run is an ERROR "bus integrity"
  std::uint64_t exempt_violations = 0;  ///< on ids the plan's can_faults act on
  std::uint64_t lost_frames = 0;        ///< counter gaps: frames the listener did not receive
  std::uint64_t foreign_frames = 0;     ///< ids outside the contract (not an error)
  std::set<std::uint32_t> foreign_ids;
  std::optional<IntegrityFinding> first;         ///< the first violation
  std::optional<IntegrityFinding> first_foreign;
  [[nodiscard]] bool ok() const noexcept { return violations == 0; }
};

/// The check, fed frame by frame in receive order (not real-time: it allocates for findings).
class BusIntegrityMonitor {
 public:
  explicit BusIntegrityMonitor(IntegritySchedule schedule);
  void on_frame(const hil_io::CanFrame& f);
  [[nodiscard]] const BusIntegrityReport& report() const noexcept { return report_; }

 private:
  struct IdState {
    bool have_counter = false;
    std::uint8_t counter = 0;
    bool have_tick = false;
    std::uint32_t tick = 0;
    bool rate_started = false;
    double rate_t0 = 0.0;        ///< the id's first frame on the run's time base
    std::uint64_t rate_n = 0;    ///< its frames since
  };
  [[nodiscard]] std::string check_contract(const hil_io::MessageSpec& m, const hil_io::CanFrame& f, IdState& s);
  [[nodiscard]] std::string check_rate(const hil_io::MessageSpec& m, IdState& s, double t);
  void flag(const hil_io::CanFrame& f, const hil_io::MessageSpec& m, std::string why);
  IntegritySchedule sched_;
  std::array<IdState, hil_io::kMessageCount> state_{};
  std::uint32_t sync_tick_ = 0;  // lockstep time base
  bool sync_seen_ = false;       // lockstep: frames before the first SYNC are not on the run's time base
  BusIntegrityReport report_;
};

/// Runs the check over a candump log with receive stamps (real time: can.log; lockstep: can.wall.log).
/// Throws std::runtime_error naming the file when it cannot be read.
[[nodiscard]] BusIntegrityReport check_bus_integrity(const std::filesystem::path& wall_log,
                                                     const IntegritySchedule& schedule);

}  // namespace finhil::bench
