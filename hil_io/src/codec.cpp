// finhil::hil_io — generic DBC signal packer/unpacker and the typed codec of the contract.
#include "finhil/hil_io/codec.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "finhil/hil_io/e2e.hpp"

namespace finhil::hil_io {

const char* to_string(EncodeStatus s) noexcept {
  switch (s) {
    case EncodeStatus::kOk: return "ok";
    case EncodeStatus::kClamped: return "clamped";
    case EncodeStatus::kInvalidField: return "invalid_field";
    case EncodeStatus::kNotFinite: return "not_finite";
  }
  return "?";
}

const char* to_string(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kWrongId: return "wrong_id";
    case DecodeStatus::kWrongFormat: return "wrong_format";
    case DecodeStatus::kWrongDlc: return "wrong_dlc";
    case DecodeStatus::kWrongCrc: return "wrong_crc";
    case DecodeStatus::kInvalidCounter: return "invalid_counter";
    case DecodeStatus::kInvalidValue: return "invalid_value";
    case DecodeStatus::kOutOfFrame: return "out_of_frame";
  }
  return "?";
}

namespace {

// Bit position (byte·8 + bit, bit 0 = LSB of the byte) of the i-th bit of the signal counted from its
// least significant bit. Intel: start is the LSB, bits go up. Motorola: start is the MSB; walking from the
// MSB towards the LSB goes down inside a byte and continues at bit 7 of the next byte (DBC saw-tooth).
struct BitWalker {
  const SignalSpec& s;
  // Position of the bit with significance `sig` (0 = LSB).
  [[nodiscard]] std::uint32_t position(std::uint32_t sig) const noexcept {
    if (s.order == ByteOrder::kLittleEndian) return s.start_bit + sig;
    // Motorola: the k-th bit from the MSB (k = length-1-sig).
    std::uint32_t pos = s.start_bit;
    const std::uint32_t k = static_cast<std::uint32_t>(s.length) - 1U - sig;
    for (std::uint32_t j = 0; j < k; ++j) pos = (pos % 8U == 0U) ? pos + 15U : pos - 1U;
    return pos;
  }
};

// Motorola position walk done once, MSB first, into a fixed array (length ≤ 64).
void motorola_positions(const SignalSpec& s, std::array<std::uint32_t, 64>& pos_by_sig) noexcept {
  std::uint32_t pos = s.start_bit;
  for (int sig = static_cast<int>(s.length) - 1; sig >= 0; --sig) {
    pos_by_sig[static_cast<std::size_t>(sig)] = pos;
    pos = (pos % 8U == 0U) ? pos + 15U : pos - 1U;
  }
}

constexpr double kRangeEps = 1e-6;  // raw units; absorbs decimal→binary error of DBC ranges

}  // namespace

bool signal_fits(const SignalSpec& s, std::size_t payload_bytes) noexcept {
  if (s.length == 0 || s.length > 64) return false;
  const std::uint64_t nbits = static_cast<std::uint64_t>(payload_bytes) * 8U;
  if (s.start_bit >= nbits) return false;
  if (s.order == ByteOrder::kLittleEndian) {
    return static_cast<std::uint64_t>(s.start_bit) + s.length <= nbits;
  }
  // Motorola: the LSB is the furthest position; positions only grow past byte boundaries.
  const BitWalker w{s};
  return w.position(0) < nbits;
}

DecodeStatus read_raw(std::span<const std::uint8_t> payload, const SignalSpec& s, std::int64_t& raw) noexcept {
  if (!signal_fits(s, payload.size())) return DecodeStatus::kOutOfFrame;
  std::uint64_t v = 0;
  if (s.order == ByteOrder::kLittleEndian) {
    // Byte-wise: at most 9 chunks, least significant first.
    std::uint32_t got = 0;
    std::uint32_t p = s.start_bit;
    while (got < s.length) {
      const std::uint32_t bit = p % 8U;
      const std::uint32_t take = std::min<std::uint32_t>(8U - bit, s.length - got);
      const auto chunk = static_cast<std::uint64_t>((payload[p / 8U] >> bit) & ((1U << take) - 1U));
      v |= chunk << got;
      got += take;
      p += take;
    }
  } else {
    std::array<std::uint32_t, 64> pos{};
    motorola_positions(s, pos);
    for (std::uint32_t sig = 0; sig < s.length; ++sig) {
      const std::uint32_t p = pos[sig];
      v |= static_cast<std::uint64_t>((payload[p / 8U] >> (p % 8U)) & 1U) << sig;
    }
  }
  if (s.is_signed && s.length < 64 && ((v >> (s.length - 1U)) & 1U) != 0U) {
    v |= ~std::uint64_t{0} << s.length;  // sign-extend
  }
  raw = static_cast<std::int64_t>(v);
  return DecodeStatus::kOk;
}

DecodeStatus write_raw(std::span<std::uint8_t> payload, const SignalSpec& s, std::int64_t raw) noexcept {
  if (!signal_fits(s, payload.size())) return DecodeStatus::kOutOfFrame;
  const auto v = static_cast<std::uint64_t>(raw);
  auto put = [&](std::uint32_t p, std::uint32_t sig) {
    const auto mask = static_cast<std::uint8_t>(1U << (p % 8U));
    if (((v >> sig) & 1U) != 0U) {
      payload[p / 8U] = static_cast<std::uint8_t>(payload[p / 8U] | mask);
    } else {
      payload[p / 8U] = static_cast<std::uint8_t>(payload[p / 8U] & static_cast<std::uint8_t>(~mask));
    }
  };
  if (s.order == ByteOrder::kLittleEndian) {
    std::uint32_t done = 0;
    std::uint32_t p = s.start_bit;
    while (done < s.length) {
      const std::uint32_t bit = p % 8U;
      const std::uint32_t take = std::min<std::uint32_t>(8U - bit, s.length - done);
      const auto mask = static_cast<std::uint8_t>(((1U << take) - 1U) << bit);
      const auto bits = static_cast<std::uint8_t>(((v >> done) << bit) & mask);
      std::uint8_t& byte = payload[p / 8U];
      byte = static_cast<std::uint8_t>((byte & static_cast<std::uint8_t>(~mask)) | bits);
      done += take;
      p += take;
    }
  } else {
    std::array<std::uint32_t, 64> pos{};
    motorola_positions(s, pos);
    for (std::uint32_t sig = 0; sig < s.length; ++sig) put(pos[sig], sig);
  }
  return DecodeStatus::kOk;
}

namespace {
std::int64_t bits_min(const SignalSpec& s) noexcept {
  if (!s.is_signed || s.length == 0) return 0;
  if (s.length >= 64) return std::numeric_limits<std::int64_t>::min();
  return -(std::int64_t{1} << (s.length - 1U));
}
std::int64_t bits_max(const SignalSpec& s) noexcept {
  if (s.length == 0) return 0;
  if (s.is_signed) {
    if (s.length >= 64) return std::numeric_limits<std::int64_t>::max();
    return (std::int64_t{1} << (s.length - 1U)) - 1;
  }
  if (s.length >= 63) return std::numeric_limits<std::int64_t>::max();
  return (std::int64_t{1} << s.length) - 1;
}
// DBC convention: [0|0] means "no range given" → the bit range applies.
bool has_range(const SignalSpec& s) noexcept { return !(s.minimum == 0.0 && s.maximum == 0.0); }

// Physical range end → raw, clamped to the bit range (as double to avoid overflow).
std::int64_t to_raw_bound(const SignalSpec& s, double phys, bool upper) noexcept {
  const double x = (phys - s.offset) / s.scale;
  const double r = upper ? std::floor(x + kRangeEps) : std::ceil(x - kRangeEps);
  const auto lo = static_cast<double>(bits_min(s));
  const auto hi = static_cast<double>(bits_max(s));
  if (!(r > lo)) return bits_min(s);
  if (!(r < hi)) return bits_max(s);
  return static_cast<std::int64_t>(r);
}
}  // namespace

std::int64_t raw_min(const SignalSpec& s) noexcept {
  if (!has_range(s) || s.scale == 0.0) return bits_min(s);
  return s.scale > 0 ? to_raw_bound(s, s.minimum, false) : to_raw_bound(s, s.maximum, false);
}

std::int64_t raw_max(const SignalSpec& s) noexcept {
  if (!has_range(s) || s.scale == 0.0) return bits_max(s);
  return s.scale > 0 ? to_raw_bound(s, s.maximum, true) : to_raw_bound(s, s.minimum, true);
}

double raw_to_physical(const SignalSpec& s, std::int64_t raw) noexcept {
  return static_cast<double>(raw) * s.scale + s.offset;
}

EncodeStatus physical_to_raw(const SignalSpec& s, double physical, std::int64_t& raw) noexcept {
  const std::int64_t lo = raw_min(s);
  const std::int64_t hi = raw_max(s);
  auto clamp = [&](std::int64_t r) { return r < lo ? lo : (r > hi ? hi : r); };
  if (!std::isfinite(physical) || s.scale == 0.0 || !std::isfinite(s.scale)) {
    const double zero = s.scale != 0.0 && std::isfinite(s.scale) ? -s.offset / s.scale : 0.0;
    const double zc = std::fmin(std::fmax(zero, static_cast<double>(lo)), static_cast<double>(hi));
    raw = clamp(static_cast<std::int64_t>(std::llround(std::isfinite(zc) ? zc : 0.0)));
    return EncodeStatus::kNotFinite;
  }
  const double x = (physical - s.offset) / s.scale;
  // Compare as double first so huge values never reach llround.
  if (x >= static_cast<double>(hi) + 0.5) {
    raw = hi;
    return EncodeStatus::kClamped;
  }
  if (x <= static_cast<double>(lo) - 0.5) {
    raw = lo;
    return EncodeStatus::kClamped;
  }
  const std::int64_t r = std::llround(x);
  raw = clamp(r);
  return raw == r ? EncodeStatus::kOk : EncodeStatus::kClamped;
}

EncodeStatus encode_signal(CanFrame& f, const SignalSpec& s, double physical) noexcept {
  std::int64_t raw = 0;
  const EncodeStatus st = physical_to_raw(s, physical, raw);
  const std::size_t n = f.dlc <= f.data.size() ? f.dlc : f.data.size();
  if (write_raw(std::span<std::uint8_t>(f.data.data(), n), s, raw) != DecodeStatus::kOk) {
    return EncodeStatus::kInvalidField;
  }
  return st;
}

DecodeStatus decode_signal(const CanFrame& f, const SignalSpec& s, double& physical) noexcept {
  std::int64_t raw = 0;
  const std::size_t n = f.dlc <= f.data.size() ? f.dlc : f.data.size();
  const DecodeStatus st = read_raw(std::span<const std::uint8_t>(f.data.data(), n), s, raw);
  if (st != DecodeStatus::kOk) return st;
  physical = raw_to_physical(s, raw);
  return DecodeStatus::kOk;
}

void init_frame(CanFrame& f, const MessageSpec& m) noexcept {
  f.id = m.id;
  f.extended = false;
  f.remote = false;
  f.error = false;
  f.fd = false;
  f.brs = false;
  f.dlc = m.dlc;
  f.data.fill(0);
}

DecodeStatus check_structure(const CanFrame& f, const MessageSpec& m) noexcept {
  if (f.extended || f.id != m.id) return DecodeStatus::kWrongId;
  if (f.remote || f.error || f.fd) return DecodeStatus::kWrongFormat;
  if (f.dlc != m.dlc) return DecodeStatus::kWrongDlc;
  return DecodeStatus::kOk;
}

DecodeStatus decode_signal_by_name(const CanFrame& f, const MessageSpec& m, std::string_view name,
                                   double& physical) noexcept {
  const SignalSpec* s = find_signal(m, name);
  if (s == nullptr) return DecodeStatus::kOutOfFrame;
  return decode_signal(f, *s, physical);
}

// ------------------------------------------------------------------ typed messages
namespace {

// Signals of a message by index (the order of the tables in frames.hpp).
const SignalSpec& sig(MessageId m, std::size_t i) noexcept { return message_spec(m).signals[i]; }

std::span<std::uint8_t> payload(CanFrame& f) noexcept { return {f.data.data(), f.dlc}; }
std::span<const std::uint8_t> payload(const CanFrame& f) noexcept { return {f.data.data(), f.dlc}; }

// Integer signals: value fits by construction of the typed fields; a failing write cannot happen for the
// contract's tables (checked by static layout tests), but is still reported.
EncodeStatus put_int(CanFrame& f, const SignalSpec& s, std::int64_t v) noexcept {
  return write_raw(payload(f), s, v) == DecodeStatus::kOk ? EncodeStatus::kOk : EncodeStatus::kInvalidField;
}
EncodeStatus put_bool(CanFrame& f, const SignalSpec& s, bool b) noexcept { return put_int(f, s, b ? 1 : 0); }

std::int64_t get_int(const CanFrame& f, const SignalSpec& s) noexcept {
  std::int64_t v = 0;
  (void)read_raw(payload(f), s, v);  // cannot fail after check_structure (layout fits the DLC)
  return v;
}
double get_phys(const CanFrame& f, const SignalSpec& s) noexcept { return raw_to_physical(s, get_int(f, s)); }

// Counter field validity + E2E protection of a finished payload.
EncodeStatus finish_e2e(CanFrame& f, const MessageSpec& m, std::uint8_t counter) noexcept {
  const EncodeStatus st = counter > kE2eCounterMax ? EncodeStatus::kInvalidField : EncodeStatus::kOk;
  e2e_p01_protect(m.data_id, static_cast<std::uint8_t>(counter % (kE2eCounterMax + 1U)), payload(f));
  return st;
}

// Structure + CRC + counter range of a protected message.
DecodeStatus check_e2e_frame(const CanFrame& f, const MessageSpec& m) noexcept {
  const DecodeStatus st = check_structure(f, m);
  if (st != DecodeStatus::kOk) return st;
  if (!m.e2e) return DecodeStatus::kOk;
  if (e2e_p01_crc(m.data_id, payload(f)) != f.data[0]) return DecodeStatus::kWrongCrc;
  if ((f.data[1] & 0x0FU) > kE2eCounterMax) return DecodeStatus::kInvalidCounter;
  return DecodeStatus::kOk;
}

std::uint8_t counter_of(const CanFrame& f) noexcept { return static_cast<std::uint8_t>(f.data[1] & 0x0FU); }

EncodeStatus put_status(CanFrame& f, MessageId m, const SensorStatus& st) noexcept {
  EncodeStatus r = put_bool(f, sig(m, 2), st.fault);
  r = worst(r, put_bool(f, sig(m, 3), st.clip_low));
  r = worst(r, put_bool(f, sig(m, 4), st.clip_high));
  return worst(r, put_bool(f, sig(m, 5), st.emulated));
}
SensorStatus get_status(const CanFrame& f, MessageId m) noexcept {
  return SensorStatus{get_int(f, sig(m, 2)) != 0, get_int(f, sig(m, 3)) != 0, get_int(f, sig(m, 4)) != 0,
                      get_int(f, sig(m, 5)) != 0};
}

constexpr bool valid_nmt(std::int64_t v) noexcept {
  return v == 0x00 || v == 0x04 || v == 0x05 || v == 0x7F;
}

}  // namespace

EncodeStatus encode(const SyncFrame& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kSync;
  init_frame(out, message_spec(id));
  EncodeStatus r = put_int(out, sig(id, 2), m.tick);
  r = worst(r, encode_signal(out, sig(id, 3), m.period_s));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

EncodeStatus encode(const AmplifierCommand& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kAmplifierCommand;
  init_frame(out, message_spec(id));
  EncodeStatus r = put_bool(out, sig(id, 2), m.enable);
  r = worst(r, put_bool(out, sig(id, 3), m.fault_reset));
  r = worst(r, put_int(out, sig(id, 4), m.tick));
  r = worst(r, encode_signal(out, sig(id, 5), m.u_c_V));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

EncodeStatus encode(const PotentiometerFrame& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kPotentiometer;
  init_frame(out, message_spec(id));
  EncodeStatus r = put_status(out, id, m.status);
  r = worst(r, put_int(out, sig(id, 6), m.tick));
  r = worst(r, put_int(out, sig(id, 7), m.counts));
  r = worst(r, encode_signal(out, sig(id, 8), m.angle_rad));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

EncodeStatus encode(const TachometerFrame& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kTachometer;
  init_frame(out, message_spec(id));
  EncodeStatus r = put_status(out, id, m.status);
  r = worst(r, put_int(out, sig(id, 6), m.tick));
  r = worst(r, put_int(out, sig(id, 7), m.counts));
  r = worst(r, encode_signal(out, sig(id, 8), m.speed_radps));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

EncodeStatus encode(const ActuatorStatusFrame& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kActuatorStatus;
  init_frame(out, message_spec(id));
  auto state = static_cast<std::uint8_t>(m.state);
  EncodeStatus r = EncodeStatus::kOk;
  if (state > static_cast<std::uint8_t>(ActuatorState::kFault)) {
    state = static_cast<std::uint8_t>(ActuatorState::kFault);
    r = EncodeStatus::kInvalidField;
  }
  r = worst(r, put_int(out, sig(id, 2), state));
  r = worst(r, put_int(out, sig(id, 3), m.tick));
  const ActuatorFaults& fl = m.faults;
  const bool bits[8] = {fl.amp_saturated, fl.over_current,  fl.watchdog_tripped, fl.end_stop_neg,
                        fl.end_stop_pos,  fl.safe_state,    fl.e2e_error_seen,   fl.sensor_fault};
  for (std::size_t i = 0; i < 8; ++i) r = worst(r, put_bool(out, sig(id, 4 + i), bits[i]));
  r = worst(r, put_int(out, sig(id, 12), m.e2e_error_count));
  r = worst(r, encode_signal(out, sig(id, 13), m.current_A));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

EncodeStatus encode(const HeartbeatFrame& m, CanFrame& out) noexcept {
  auto node = static_cast<std::uint8_t>(m.node);
  EncodeStatus r = EncodeStatus::kOk;
  if (node < 1 || node > 4) {
    node = static_cast<std::uint8_t>(NodeId::kActuator);
    r = EncodeStatus::kInvalidField;
  }
  const MessageId id = heartbeat_message(static_cast<NodeId>(node));
  init_frame(out, message_spec(id));
  auto state = static_cast<std::int64_t>(m.state);
  if (!valid_nmt(state)) {
    state = static_cast<std::int64_t>(NmtState::kStopped);
    r = EncodeStatus::kInvalidField;
  }
  return worst(r, put_int(out, sig(id, 0), state));
}

EncodeStatus encode(const FinCommandFrame& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kFinCommand;
  init_frame(out, message_spec(id));
  EncodeStatus r = put_bool(out, sig(id, 2), m.rate_valid);
  r = worst(r, put_int(out, sig(id, 3), m.tick));
  r = worst(r, encode_signal(out, sig(id, 4), m.angle_rad));
  r = worst(r, encode_signal(out, sig(id, 5), m.rate_radps));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

EncodeStatus encode(const AppliedCommandFrame& m, CanFrame& out) noexcept {
  constexpr MessageId id = MessageId::kAppliedCommand;
  init_frame(out, message_spec(id));
  EncodeStatus r = put_bool(out, sig(id, 2), m.valid);
  r = worst(r, put_bool(out, sig(id, 3), m.enable));
  r = worst(r, put_int(out, sig(id, 4), m.tick));
  r = worst(r, put_int(out, sig(id, 5), m.cmd_tick));
  const EncodeStatus ctr = m.cmd_counter > kE2eCounterMax ? EncodeStatus::kInvalidField : EncodeStatus::kOk;
  r = worst(r, worst(ctr, put_int(out, sig(id, 6), m.cmd_counter % (kE2eCounterMax + 1U))));
  r = worst(r, encode_signal(out, sig(id, 7), m.age_s));
  return worst(r, finish_e2e(out, message_spec(id), m.counter));
}

DecodeStatus decode(const CanFrame& in, AppliedCommandFrame& out) noexcept {
  constexpr MessageId id = MessageId::kAppliedCommand;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  const std::int64_t cmd_counter = get_int(in, sig(id, 6));
  if (cmd_counter > kE2eCounterMax) return DecodeStatus::kInvalidValue;
  out.counter = counter_of(in);
  out.valid = get_int(in, sig(id, 2)) != 0;
  out.enable = get_int(in, sig(id, 3)) != 0;
  out.tick = static_cast<std::uint16_t>(get_int(in, sig(id, 4)));
  out.cmd_tick = static_cast<std::uint16_t>(get_int(in, sig(id, 5)));
  out.cmd_counter = static_cast<std::uint8_t>(cmd_counter);
  out.age_s = get_phys(in, sig(id, 7));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, FinCommandFrame& out) noexcept {
  constexpr MessageId id = MessageId::kFinCommand;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  out.counter = counter_of(in);
  out.rate_valid = get_int(in, sig(id, 2)) != 0;
  out.tick = static_cast<std::uint16_t>(get_int(in, sig(id, 3)));
  out.angle_rad = get_phys(in, sig(id, 4));
  out.rate_radps = get_phys(in, sig(id, 5));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, SyncFrame& out) noexcept {
  constexpr MessageId id = MessageId::kSync;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  out.counter = counter_of(in);
  out.tick = static_cast<std::uint32_t>(get_int(in, sig(id, 2)));
  out.period_s = get_phys(in, sig(id, 3));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, AmplifierCommand& out) noexcept {
  constexpr MessageId id = MessageId::kAmplifierCommand;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  out.counter = counter_of(in);
  out.enable = get_int(in, sig(id, 2)) != 0;
  out.fault_reset = get_int(in, sig(id, 3)) != 0;
  out.tick = static_cast<std::uint16_t>(get_int(in, sig(id, 4)));
  out.u_c_V = get_phys(in, sig(id, 5));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, PotentiometerFrame& out) noexcept {
  constexpr MessageId id = MessageId::kPotentiometer;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  out.counter = counter_of(in);
  out.status = get_status(in, id);
  out.tick = static_cast<std::uint16_t>(get_int(in, sig(id, 6)));
  out.counts = static_cast<std::uint16_t>(get_int(in, sig(id, 7)));
  out.angle_rad = get_phys(in, sig(id, 8));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, TachometerFrame& out) noexcept {
  constexpr MessageId id = MessageId::kTachometer;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  out.counter = counter_of(in);
  out.status = get_status(in, id);
  out.tick = static_cast<std::uint16_t>(get_int(in, sig(id, 6)));
  out.counts = static_cast<std::int16_t>(get_int(in, sig(id, 7)));
  out.speed_radps = get_phys(in, sig(id, 8));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, ActuatorStatusFrame& out) noexcept {
  constexpr MessageId id = MessageId::kActuatorStatus;
  const DecodeStatus st = check_e2e_frame(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  const std::int64_t state = get_int(in, sig(id, 2));
  if (state > static_cast<std::int64_t>(ActuatorState::kFault)) return DecodeStatus::kInvalidValue;
  out.counter = counter_of(in);
  out.state = static_cast<ActuatorState>(state);
  out.tick = static_cast<std::uint16_t>(get_int(in, sig(id, 3)));
  ActuatorFaults& fl = out.faults;
  bool* bits[8] = {&fl.amp_saturated, &fl.over_current,  &fl.watchdog_tripped, &fl.end_stop_neg,
                   &fl.end_stop_pos,  &fl.safe_state,    &fl.e2e_error_seen,   &fl.sensor_fault};
  for (std::size_t i = 0; i < 8; ++i) *bits[i] = get_int(in, sig(id, 4 + i)) != 0;
  out.e2e_error_count = static_cast<std::uint8_t>(get_int(in, sig(id, 12)));
  out.current_A = get_phys(in, sig(id, 13));
  return DecodeStatus::kOk;
}

DecodeStatus decode(const CanFrame& in, HeartbeatFrame& out) noexcept {
  if (in.extended || in.id < 0x701 || in.id > 0x704) return DecodeStatus::kWrongId;
  const auto node = static_cast<NodeId>(in.id - can_id::kHeartbeatBase);
  const MessageId id = heartbeat_message(node);
  const DecodeStatus st = check_structure(in, message_spec(id));
  if (st != DecodeStatus::kOk) return st;
  const std::int64_t state = get_int(in, sig(id, 0));
  if (!valid_nmt(state)) return DecodeStatus::kInvalidValue;
  out.node = node;
  out.state = static_cast<NmtState>(state);
  return DecodeStatus::kOk;
}

}  // namespace finhil::hil_io
