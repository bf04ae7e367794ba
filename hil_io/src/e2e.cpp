// finhil::hil_io — AUTOSAR E2E profile 1 protection and the receiver-side checker.
#include "finhil/hil_io/e2e.hpp"

#include <type_traits>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/crc8.hpp"

namespace finhil::hil_io {

std::uint8_t e2e_p01_crc(std::uint16_t data_id, std::span<const std::uint8_t> payload) noexcept {
  // Exactly the AUTOSAR call sequence (see e2e.hpp): the chained library calls with start 0xFF and
  // IsFirstCall = FALSE start the register at 0x00; the trailing ^0xFF cancels the library's final XOR.
  const std::array<std::uint8_t, 2> id{static_cast<std::uint8_t>(data_id & 0xFFU),
                                       static_cast<std::uint8_t>(data_id >> 8U)};
  std::uint8_t crc = crc8_j1850_autosar(id, 0xFF, false);
  if (payload.size() > 1) crc = crc8_j1850_autosar(payload.subspan(1), crc, false);
  return static_cast<std::uint8_t>(crc ^ 0xFFU);
}

void e2e_p01_protect(std::uint16_t data_id, std::uint8_t counter, std::span<std::uint8_t> payload) noexcept {
  if (payload.size() < 2) return;
  const auto c = static_cast<std::uint8_t>(counter % (kE2eCounterMax + 1U));
  payload[1] = static_cast<std::uint8_t>((payload[1] & 0xF0U) | c);
  payload[0] = e2e_p01_crc(data_id, payload);
}

const char* to_string(E2eStatus s) noexcept {
  switch (s) {
    case E2eStatus::kOk: return "ok";
    case E2eStatus::kOkSomeLost: return "ok_some_lost";
    case E2eStatus::kInitial: return "initial";
    case E2eStatus::kRepeated: return "repeated";
    case E2eStatus::kWrongSequence: return "wrong_sequence";
    case E2eStatus::kWrongCrc: return "wrong_crc";
    case E2eStatus::kStale: return "stale";
    case E2eStatus::kMalformed: return "malformed";
    case E2eStatus::kUnknownId: return "unknown_id";
  }
  return "?";
}

std::uint64_t E2eCounters::errors() const noexcept {
  return (*this)[E2eStatus::kRepeated] + (*this)[E2eStatus::kWrongSequence] + (*this)[E2eStatus::kWrongCrc] +
         (*this)[E2eStatus::kMalformed] + (*this)[E2eStatus::kUnknownId];
}

E2eChecker::E2eChecker(const MessageSpec& m, const E2eCheckerConfig& cfg, std::int64_t now_ns) noexcept
    : spec_(&m),
      max_delta_(cfg.max_delta_counter < 1 ? std::uint8_t{1}
                                           : (cfg.max_delta_counter > kE2eCounterMax ? kE2eCounterMax
                                                                                      : cfg.max_delta_counter)),
      timeout_ns_(cfg.timeout_ns > 0 ? cfg.timeout_ns : m.default_timeout_ns),
      last_usable_ns_(now_ns) {}

E2eStatus E2eChecker::count(E2eStatus s) noexcept {
  ++counters_.by_status[static_cast<std::size_t>(s)];
  return s;
}

void E2eChecker::reset(std::int64_t now_ns) noexcept {
  have_last_ = false;
  stale_ = false;
  last_usable_ns_ = now_ns;
}

E2eStatus E2eChecker::poll(std::int64_t now_ns) noexcept {
  if (spec_ == nullptr) return E2eStatus::kMalformed;
  if (now_ns - last_usable_ns_ > timeout_ns_) {
    if (!stale_) {
      stale_ = true;
      have_last_ = false;  // the sequence is meaningless after a gap: next valid frame is kInitial
      return count(E2eStatus::kStale);
    }
    return E2eStatus::kStale;
  }
  return E2eStatus::kOk;
}

E2eStatus E2eChecker::check(const CanFrame& f, std::int64_t now_ns) noexcept {
  if (spec_ == nullptr) return E2eStatus::kMalformed;
  const MessageSpec& m = *spec_;
  if (f.extended || f.id != m.id) return count(E2eStatus::kUnknownId);
  if (f.remote || f.error || f.fd || f.dlc != m.dlc) return count(E2eStatus::kMalformed);
  // A gap longer than the timeout is a stale episode even if nobody polled.
  (void)poll(now_ns);

  if (!m.e2e) {
    // Heartbeats: structure and value only.
    HeartbeatFrame hb;
    if (decode(f, hb) != DecodeStatus::kOk) return count(E2eStatus::kMalformed);
    const E2eStatus s = have_last_ ? E2eStatus::kOk : E2eStatus::kInitial;
    have_last_ = true;
    stale_ = false;
    last_usable_ns_ = now_ns;
    return count(s);
  }

  const std::span<const std::uint8_t> payload(f.data.data(), f.dlc);
  if (e2e_p01_crc(m.data_id, payload) != f.data[0]) return count(E2eStatus::kWrongCrc);
  const auto c = static_cast<std::uint8_t>(f.data[1] & 0x0FU);
  if (c > kE2eCounterMax) return count(E2eStatus::kMalformed);
  if (m.message == MessageId::kActuatorStatus && ((f.data[1] >> 4U) & 0x0FU) > 3U) {
    return count(E2eStatus::kMalformed);  // undefined St_State
  }

  E2eStatus s;
  if (!have_last_) {
    s = E2eStatus::kInitial;
  } else {
    const auto delta = static_cast<std::uint8_t>((c + (kE2eCounterMax + 1U) - last_counter_) % (kE2eCounterMax + 1U));
    if (delta == 0) {
      return count(E2eStatus::kRepeated);  // no new data: freshness not refreshed
    }
    if (delta > max_delta_) {
      // Discard the data but re-anchor the sequence on this counter (freshness not refreshed): the next
      // frame continuing from it is OK, a replay of it is REPEATED. A source alternating between two
      // sequences (e.g. live + replayed stale frames) therefore never yields usable data and goes STALE.
      last_counter_ = c;
      return count(E2eStatus::kWrongSequence);
    }
    if (delta == 1) {
      s = E2eStatus::kOk;
    } else {
      s = E2eStatus::kOkSomeLost;
      counters_.lost_frames += static_cast<std::uint64_t>(delta - 1U);
    }
  }
  have_last_ = true;
  stale_ = false;
  last_counter_ = c;
  last_usable_ns_ = now_ns;
  return count(s);
}

FrameMonitor::FrameMonitor(std::int64_t now_ns, const E2eCheckerConfig& cfg) noexcept {
  for (std::size_t i = 0; i < kMessageCount; ++i) checkers_[i] = E2eChecker(kMessages[i], cfg, now_ns);
}

FrameCheck FrameMonitor::check(const CanFrame& f, std::int64_t now_ns) noexcept {
  const MessageSpec* m = find_message(f.id, f.extended);
  if (m == nullptr) {
    ++unknown_id_;
    return {nullptr, E2eStatus::kUnknownId};
  }
  return {m, checkers_[static_cast<std::size_t>(m->message)].check(f, now_ns)};
}

std::uint32_t FrameMonitor::poll(std::int64_t now_ns, std::uint32_t mask) noexcept {
  std::uint32_t stale = 0;
  for (std::size_t i = 0; i < kMessageCount; ++i) {
    if ((mask & (1U << i)) == 0U) continue;
    if (checkers_[i].poll(now_ns) == E2eStatus::kStale) stale |= 1U << i;
  }
  return stale;
}

void FrameMonitor::reset(std::int64_t now_ns) noexcept {
  for (auto& c : checkers_) c.reset(now_ns);
}

std::uint64_t FrameMonitor::total_errors() const noexcept {
  std::uint64_t n = unknown_id_;
  for (const auto& c : checkers_) n += c.counters().errors();
  return n;
}

std::uint64_t FrameMonitor::total_timeouts() const noexcept {
  std::uint64_t n = 0;
  for (const auto& c : checkers_) n += c.counters().timeouts();
  return n;
}

FrameCheck ContractReceiver::on_frame(const CanFrame& f, std::int64_t now_ns) noexcept {
  FrameCheck r = monitor_.check(f, now_ns);
  if (r.message == nullptr || !is_usable(r.status)) return r;
  DecodeStatus st = DecodeStatus::kOk;
  const MessageId m = r.message->message;
  // Decode into a temporary and store only on success: a stored value is never half-updated.
  auto take = [&st, &f](auto& slot) {
    std::remove_reference_t<decltype(slot)> v{};
    st = decode(f, v);
    if (st == DecodeStatus::kOk) slot = v;
  };
  switch (m) {
    case MessageId::kSync: take(sync_); break;
    case MessageId::kAmplifierCommand: take(amp_); break;
    case MessageId::kPotentiometer: take(pot_); break;
    case MessageId::kTachometer: take(tach_); break;
    case MessageId::kActuatorStatus: take(status_); break;
    case MessageId::kFinCommand: take(fin_cmd_); break;
    case MessageId::kAppliedCommand: take(applied_); break;
    default: {
      HeartbeatFrame v;
      st = decode(f, v);
      if (st == DecodeStatus::kOk) hb_[static_cast<std::size_t>(v.node) - 1U] = v;
      break;
    }
  }
  if (st != DecodeStatus::kOk) {  // cannot happen after a usable check; kept as a safety net
    r.status = E2eStatus::kMalformed;
    return r;
  }
  ++updates_[static_cast<std::size_t>(m)];
  return r;
}

}  // namespace finhil::hil_io
