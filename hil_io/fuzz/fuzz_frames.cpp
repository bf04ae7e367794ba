// libFuzzer target: every frame decoder of the CAN contract, the generic signal unpacker/packer and the
// receiver state machine (E2eChecker / FrameMonitor / ContractReceiver).
//
// Input layout: [0] message selector / id mode, [1] DLC, [2] flags, [3..4] time step, [5..] payload.
//   flags bit 0: fix the E2E CRC (so the fuzzer reaches the decoders past the CRC check)
//         bit 1: extended id, bit 2: remote, bit 3: CAN FD, bit 4: id taken raw from the payload's last bytes
//
// Besides "no crash, no sanitizer report", it aborts on a violated property:
//   * a decoder's result never depends on payload bytes beyond the DLC;
//   * a frame that decodes kOk re-encodes (kOk) to the same id, DLC and defined signal bits;
//   * the generic read/write never touch memory outside an exact-size payload (heap copy, ASan);
//   * the checker's per-status counters add up to the frames it classified.
// Build/run: hil_io/fuzz/run_fuzz.sh hil_io/fuzz/fuzz_frames.cpp 20 hil_io/src/codec.cpp hil_io/src/e2e.cpp
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "finhil/hil_io/codec.hpp"
#include "finhil/hil_io/e2e.hpp"

using namespace finhil::hil_io;

namespace {

[[noreturn]] void violated(const char* what) {
  __builtin_trap();
  (void)what;
}
#define PROPERTY(cond)                \
  do {                                \
    if (!(cond)) violated(#cond);     \
  } while (0)

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Equality of decoded structs (doubles compared bit-exactly; both came from the same raw value).
bool eq(const SyncFrame& a, const SyncFrame& b) {
  return a.counter == b.counter && a.tick == b.tick && same_bits(a.period_s, b.period_s);
}
bool eq(const AmplifierCommand& a, const AmplifierCommand& b) {
  return a.counter == b.counter && a.enable == b.enable && a.fault_reset == b.fault_reset && a.tick == b.tick &&
         same_bits(a.u_c_V, b.u_c_V);
}
bool eq(const PotentiometerFrame& a, const PotentiometerFrame& b) {
  return a.counter == b.counter && a.status == b.status && a.tick == b.tick && a.counts == b.counts &&
         same_bits(a.angle_rad, b.angle_rad);
}
bool eq(const TachometerFrame& a, const TachometerFrame& b) {
  return a.counter == b.counter && a.status == b.status && a.tick == b.tick && a.counts == b.counts &&
         same_bits(a.speed_radps, b.speed_radps);
}
bool eq(const ActuatorStatusFrame& a, const ActuatorStatusFrame& b) {
  return a.counter == b.counter && a.state == b.state && a.tick == b.tick && a.faults == b.faults &&
         a.e2e_error_count == b.e2e_error_count && same_bits(a.current_A, b.current_A);
}
bool eq(const AppliedCommandFrame& a, const AppliedCommandFrame& b) {
  return a.counter == b.counter && a.valid == b.valid && a.enable == b.enable && a.tick == b.tick &&
         a.cmd_tick == b.cmd_tick && a.cmd_counter == b.cmd_counter && same_bits(a.age_s, b.age_s);
}
bool eq(const HeartbeatFrame& a, const HeartbeatFrame& b) { return a.node == b.node && a.state == b.state; }

// Bits of the payload covered by the message's signals (undefined/reserved bits are sent as 0).
void defined_mask(const MessageSpec& m, std::uint8_t* mask) {
  std::memset(mask, 0, 64);
  for (const auto& s : m.signals) {
    for (unsigned b = 0; b < s.length; ++b) {
      const unsigned p = s.start_bit + b;  // contract signals are Intel
      mask[p / 8] = static_cast<std::uint8_t>(mask[p / 8] | (1U << (p % 8)));
    }
  }
}

template <class T>
void check_decoder(const CanFrame& f, const CanFrame& f_beyond) {
  T a{};
  T b{};
  const DecodeStatus sa = decode(f, a);
  const DecodeStatus sb = decode(f_beyond, b);
  PROPERTY(sa == sb);
  if (sa != DecodeStatus::kOk) return;
  PROPERTY(eq(a, b));
  CanFrame re;
  PROPERTY(encode(a, re) == EncodeStatus::kOk);
  PROPERTY(re.id == f.id && re.dlc == f.dlc && !re.extended && !re.remote && !re.fd);
  const MessageSpec* m = find_message(f.id);
  PROPERTY(m != nullptr);
  std::uint8_t mask[64];
  defined_mask(*m, mask);
  // Reserved bits are ignored on receive and sent as 0; the CRC covers them, so byte 0 of an E2E message
  // is compared only when the input had its reserved bits clear.
  bool reserved_clear = true;
  for (std::size_t i = 0; i < f.dlc; ++i) reserved_clear = reserved_clear && (f.data[i] & ~mask[i]) == 0;
  for (std::size_t i = 0; i < f.dlc; ++i) {
    if (i == 0 && m->e2e && !reserved_clear) continue;
    PROPERTY((re.data[i] & mask[i]) == (f.data[i] & mask[i]));
    PROPERTY((re.data[i] & static_cast<std::uint8_t>(~mask[i])) == 0);
  }
}

void fuzz_generic(const std::uint8_t* data, std::size_t size) {
  if (size < 5) return;
  SignalSpec s{"fuzz",
               static_cast<std::uint16_t>(data[0] | (data[1] << 8)),
               data[2],
               (data[3] & 1U) != 0U ? ByteOrder::kBigEndian : ByteOrder::kLittleEndian,
               (data[3] & 2U) != 0U,
               1.0,
               0.0,
               0.0,
               0.0,
               ""};
  const std::size_t n = data[4] % 65U;
  // Exact-size heap copies: any read or write outside [0, n) is an ASan report.
  std::unique_ptr<std::uint8_t[]> buf(new std::uint8_t[n == 0 ? 1 : n]);
  for (std::size_t i = 0; i < n; ++i) buf[i] = (5 + i < size) ? data[5 + i] : 0;
  const std::span<std::uint8_t> pl(buf.get(), n);
  std::int64_t raw = 0;
  const DecodeStatus r = read_raw(pl, s, raw);
  PROPERTY((r == DecodeStatus::kOk) == signal_fits(s, n));
  if (r == DecodeStatus::kOk) {
    PROPERTY(write_raw(pl, s, raw) == DecodeStatus::kOk);
    std::int64_t again = 0;
    PROPERTY(read_raw(pl, s, again) == DecodeStatus::kOk && again == raw);
    // Scaling never misbehaves on arbitrary doubles either.
    double phys = 0;
    std::memcpy(&phys, data, size >= 8 ? 8 : 0);
    std::int64_t out = 0;
    const EncodeStatus es = physical_to_raw(s, phys, out);
    PROPERTY(out >= raw_min(s) && out <= raw_max(s));
    (void)es;
  } else {
    PROPERTY(write_raw(pl, s, 0) == DecodeStatus::kOutOfFrame);
  }
}

// Receiver state persists across inputs (like a long-running node); invariants are checked per input.
ContractReceiver& receiver() {
  static ContractReceiver rx(0, E2eCheckerConfig{3, 10'000'000});
  return rx;
}
std::int64_t g_now = 0;
std::uint64_t g_checked[kMessageCount]{};
std::uint64_t g_unknown = 0;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz_generic(data, size);
  if (size < 5) return 0;

  const std::uint8_t sel = data[0];
  const std::uint8_t flags = data[2];
  CanFrame f;
  f.dlc = static_cast<std::uint8_t>(data[1] % 65U);
  const std::size_t avail = size - 5;
  for (std::size_t i = 0; i < 64; ++i) f.data[i] = i < avail ? data[5 + i] : 0;
  if ((flags & 0x10U) != 0U && size >= 7) {
    f.id = static_cast<std::uint32_t>(data[size - 1] | (data[size - 2] << 8)) & 0x7FFU;
  } else {
    f.id = kMessages[sel % kMessageCount].id;
  }
  f.extended = (flags & 0x02U) != 0U;
  f.remote = (flags & 0x04U) != 0U;
  f.fd = (flags & 0x08U) != 0U;
  if ((flags & 0x01U) != 0U) {
    if (const MessageSpec* m = find_message(f.id); m != nullptr && m->e2e && f.dlc >= 2) {
      f.data[0] = e2e_p01_crc(m->data_id, {f.data.data(), f.dlc});
    }
  }
  CanFrame beyond = f;
  for (std::size_t i = f.dlc; i < 64; ++i) beyond.data[i] = static_cast<std::uint8_t>(~beyond.data[i]);

  check_decoder<SyncFrame>(f, beyond);
  check_decoder<AmplifierCommand>(f, beyond);
  check_decoder<PotentiometerFrame>(f, beyond);
  check_decoder<TachometerFrame>(f, beyond);
  check_decoder<ActuatorStatusFrame>(f, beyond);
  check_decoder<HeartbeatFrame>(f, beyond);
  check_decoder<AppliedCommandFrame>(f, beyond);

  // Every generic signal of the selected message decodes within the DLC or reports kOutOfFrame.
  const MessageSpec& ms = kMessages[sel % kMessageCount];
  for (const auto& s : ms.signals) {
    double v = 0;
    const DecodeStatus st = decode_signal(f, s, v);
    PROPERTY((st == DecodeStatus::kOk) == signal_fits(s, f.dlc));
  }

  // Receiver state machine.
  g_now += static_cast<std::int64_t>(data[3] | (data[4] << 8)) * 1000;
  ContractReceiver& rx = receiver();
  const FrameCheck r = rx.on_frame(f, g_now);
  if (r.message == nullptr) {
    PROPERTY(r.status == E2eStatus::kUnknownId);
    ++g_unknown;
  } else {
    ++g_checked[static_cast<std::size_t>(r.message->message)];
    PROPERTY(r.status != E2eStatus::kUnknownId && r.status != E2eStatus::kStale);
  }
  PROPERTY(rx.monitor().unknown_id() == g_unknown);
  for (std::size_t i = 0; i < kMessageCount; ++i) {
    const E2eCounters& c = rx.monitor().counters(static_cast<MessageId>(i));
    std::uint64_t frames = 0;
    for (std::size_t k = 0; k < kE2eStatusCount; ++k) {
      if (k != static_cast<std::size_t>(E2eStatus::kStale)) frames += c.by_status[k];
    }
    PROPERTY(frames == g_checked[i]);
  }
  (void)rx.monitor().poll(g_now);
  return 0;
}
