// Bus integrity: one sender per contract id, on its schedule (bus_integrity.hpp, docs/can-bus.md).
#include "finhil/bench/bus_integrity.hpp"

#include <cmath>
#include <cstdio>
#include <span>
#include <stdexcept>

#include "finhil/bench/scenario.hpp"
#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::bench {
namespace {

using hil_io::MessageId;

// Where a message carries its tick, and how the tick must move from frame to frame.
enum class TickRule : std::uint8_t { kNone, kAdvance, kNoReturn };
struct TickOf {
  TickRule rule = TickRule::kNone;
  bool wide = false;  // SYNC: 32 bits (bits 16..47), else 16 bits (16..31)
};
TickOf tick_of(MessageId m) noexcept {
  switch (m) {
    case MessageId::kSync: return {TickRule::kAdvance, true};
    case MessageId::kPotentiometer:
    case MessageId::kTachometer:
    case MessageId::kFinCommand: return {TickRule::kAdvance, false};
    case MessageId::kAmplifierCommand:
    case MessageId::kActuatorStatus: return {TickRule::kNoReturn, false};
    default: return {};
  }
}
// ACT_APPLIED echoes the commands the amplifier applied: not periodic, and its counter follows the echo, not a
// schedule (measured: it restarts mid-run), so only its structure is checked.
bool sequence_checked(MessageId m) noexcept { return m != MessageId::kAppliedCommand; }
bool is_heartbeat(MessageId m) noexcept {
  return m == MessageId::kHeartbeatActuator || m == MessageId::kHeartbeatController ||
         m == MessageId::kHeartbeatBench || m == MessageId::kHeartbeatLoadRig;
}

std::string hex_id(std::uint32_t id) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%03X", static_cast<unsigned>(id));
  return b;
}

}  // namespace

IntegritySchedule schedule_of(const Plan& plan) {
  IntegritySchedule s;
  s.lockstep = plan.time_mode == TimeMode::kLockstep;
  s.period_s = plan.control_period_s > 0.0 ? plan.control_period_s : 1e-3;
  for (const auto& f : plan.can_faults) {
    if (f.can_id == kAnyCanId) s.exempt_all = true;
    else s.exempt_ids.insert(f.can_id);
  }
  return s;
}

std::string IntegrityFinding::text() const {
  char t[48];
  std::snprintf(t, sizeof t, "%lld.%06lld", static_cast<long long>(t_ns / 1'000'000'000),
                static_cast<long long>((t_ns % 1'000'000'000) / 1000));
  std::string d;
  for (std::size_t i = 0; i < dlc && i < data.size(); ++i) {
    char b[4];
    std::snprintf(b, sizeof b, "%02X", data[i]);
    d += b;
  }
  return "t=" + std::string(t) + " id=" + hex_id(id) + (message.empty() ? "" : " " + message) + " data=" +
         (d.empty() ? "-" : d) + " (" + std::to_string(dlc) + " bytes): " + why;
}

BusIntegrityMonitor::BusIntegrityMonitor(IntegritySchedule schedule) : sched_(std::move(schedule)) {}

void BusIntegrityMonitor::flag(const hil_io::CanFrame& f, const hil_io::MessageSpec& m, std::string why) {
  const bool exempt = sched_.exempt_all || sched_.exempt_ids.count(m.id) != 0;
  if (exempt) {
    ++report_.exempt_violations;
    return;
  }
  ++report_.violations;
  if (report_.first) return;
  IntegrityFinding x;
  x.t_ns = f.timestamp_ns;
  x.id = f.id;
  x.dlc = f.dlc;
  for (std::size_t i = 0; i < x.data.size() && i < f.dlc; ++i) x.data[i] = f.data[i];
  x.message = std::string(m.name);
  x.why = std::move(why);
  report_.first = std::move(x);
}

std::string BusIntegrityMonitor::check_contract(const hil_io::MessageSpec& m, const hil_io::CanFrame& f, IdState& s) {
  if (f.remote || f.fd || f.dlc != m.dlc)
    return "malformed: DLC " + std::to_string(f.dlc) + (f.remote ? " remote" : "") + (f.fd ? " FD" : "") +
           " (contract: classic, DLC " + std::to_string(m.dlc) + ")";
  if (m.e2e) {
    const std::span<const std::uint8_t> payload(f.data.data(), f.dlc);
    if (hil_io::e2e_p01_crc(m.data_id, payload) != f.data[0])
      return "E2E CRC mismatch (not the contract's data ID 0x" + hex_id(m.data_id).substr(2) + ")";
    const auto c = static_cast<std::uint8_t>(f.data[1] & 0x0F);
    if (c == 15) return "E2E counter 15 (invalid)";
    if (!sequence_checked(m.message)) return {};
    if (s.have_counter) {
      const int delta = (c - s.counter + 15) % 15;
      s.counter = c;
      if (delta == 0) return "E2E counter " + std::to_string(c) + " repeated: a duplicate frame or a second sender";
      // A jump is frames this listener did not receive (its socket overflows when lockstep runs flat out):
      // counted, not a finding. A second sender cannot avoid repeats: it shares the counter space.
      report_.lost_frames += static_cast<std::uint64_t>(delta - 1);
    }
    s.have_counter = true;
    s.counter = c;
  }
  const TickOf to = tick_of(m.message);
  if (to.rule == TickRule::kNone) return {};
  const std::uint32_t tick = to.wide ? (static_cast<std::uint32_t>(f.data[2]) | (static_cast<std::uint32_t>(f.data[3]) << 8) |
                                        (static_cast<std::uint32_t>(f.data[4]) << 16) |
                                        (static_cast<std::uint32_t>(f.data[5]) << 24))
                                     : (static_cast<std::uint32_t>(f.data[2]) | (static_cast<std::uint32_t>(f.data[3]) << 8));
  if (m.message == MessageId::kSync) {
    sync_tick_ = tick;
    sync_seen_ = true;
  }
  std::string why;
  if (s.have_tick && tick >= 8) {
    const std::uint32_t mod = to.wide ? 0xFFFFFFFFu : 0xFFFFu;
    const std::uint32_t fwd = (tick - s.tick) & mod;
    const bool back = fwd > mod / 2;
    if (to.rule == TickRule::kAdvance && fwd == 0)
      why = "tick " + std::to_string(tick) + " sent twice: a duplicate frame or a second sender";
    else if (back)
      why = "tick " + std::to_string(s.tick) + " -> " + std::to_string(tick) + ": off its sender's schedule (backwards)";
  }
  s.have_tick = true;
  s.tick = tick;
  return why;
}

std::string BusIntegrityMonitor::check_rate(const hil_io::MessageSpec& m, IdState& s, double t) {
  const bool hb = is_heartbeat(m.message);
  if ((hb && sched_.lockstep) || !sequence_checked(m.message)) return {};
  // Lockstep time is the SYNC tick: before the first SYNC (pre-run checks, an external controller's early
  // frames) there is no run time to count frames against; the pre-run checks judge that traffic.
  if (sched_.lockstep && !sync_seen_) return {};
  const double period = m.cycle_time_ms <= 10 ? sched_.period_s : 1e-3 * m.cycle_time_ms;
  if (!s.rate_started) {
    s.rate_started = true;
    s.rate_t0 = t;
    s.rate_n = 0;
  }
  ++s.rate_n;
  const double slack = static_cast<double>(sched_.rate_slack) +
                       (sched_.lockstep ? 0.0 : std::ceil(sched_.rate_catchup_s / period));
  const auto limit =
      static_cast<std::uint64_t>(std::floor((1.0 + sched_.rate_tolerance) * std::max(0.0, t - s.rate_t0) / period + slack));
  if (s.rate_n == limit + 1) {
    char span[32];
    std::snprintf(span, sizeof span, "%.3f", t - s.rate_t0);
    return std::to_string(s.rate_n) + " frames in " + span + " s since its first (its schedule allows " +
           std::to_string(limit) + "): a second sender or an off-schedule sender";
  }
  return {};
}

void BusIntegrityMonitor::on_frame(const hil_io::CanFrame& f) {
  ++report_.frames;
  const hil_io::MessageSpec* m = f.error ? nullptr : hil_io::find_message(f.id, f.extended);
  if (m == nullptr) {
    ++report_.foreign_frames;
    report_.foreign_ids.insert(f.id);
    if (!report_.first_foreign) {
      IntegrityFinding x;
      x.t_ns = f.timestamp_ns;
      x.id = f.id;
      x.dlc = f.dlc;
      for (std::size_t i = 0; i < x.data.size() && i < f.dlc; ++i) x.data[i] = f.data[i];
      x.why = f.error ? "error frame" : "not a contract id";
      report_.first_foreign = std::move(x);
    }
    return;
  }
  ++report_.contract_frames;
  IdState& s = state_[static_cast<std::size_t>(m->message)];
  std::string why = check_contract(*m, f, s);
  const double t = sched_.lockstep ? static_cast<double>(sync_tick_) * sched_.period_s
                                   : static_cast<double>(f.timestamp_ns) * 1e-9;
  std::string rate = check_rate(*m, s, t);
  if (why.empty()) why = std::move(rate);
  if (!why.empty()) flag(f, *m, std::move(why));
}

BusIntegrityReport check_bus_integrity(const std::filesystem::path& wall_log, const IntegritySchedule& schedule) {
  hil_io::CandumpLogReader reader(wall_log.string());
  BusIntegrityMonitor mon(schedule);
  while (auto r = reader.next()) mon.on_frame(r->frame);
  return mon.report();
}

}  // namespace finhil::bench
