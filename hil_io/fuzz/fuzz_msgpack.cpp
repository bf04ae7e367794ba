// libFuzzer target: the bus decoders — python-can udp_multicast msgpack (decode_msgpack_can) and the candump
// text formats (parse_can_frame, parse_candump_line).
// Input: [0] selector (bit 0: candump text instead of msgpack), rest: the datagram / text.
// Besides "no crash, no sanitizer report" it traps on a violated property:
//   * the decoder reads only the given span (input copied to an exact-size heap buffer: ASan sees overreads);
//   * a decoded frame is consistent (dlc ≤ 8 classic / ≤ 64 FD, id within 11/29 bits, no BRS without FD);
//   * a decoded frame re-encodes and decodes to the same frame (msgpack) / formats and re-parses (candump).
// Build/run: hil_io/fuzz/run_fuzz.sh hil_io/fuzz/fuzz_msgpack.cpp 20 hil_io/src/msgpack_can.cpp hil_io/src/candump_log.cpp
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string_view>

#include "finhil/hil_io/candump_log.hpp"
#include "finhil/hil_io/msgpack_can.hpp"

using namespace finhil::hil_io;

namespace {
void check(bool ok) {
  if (!ok) __builtin_trap();
}
void consistent(const CanFrame& f) {
  check(f.dlc <= (f.fd ? 64 : 8));
  check(f.extended ? f.id <= 0x1FFFFFFFU : f.id <= 0x7FFU);
  check(!f.brs || f.fd);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t sel = data[0];
  const std::size_t n = size - 1;
  auto buf = std::make_unique<std::uint8_t[]>(n == 0 ? 1 : n);
  std::memcpy(buf.get(), data + 1, n);
  if ((sel & 1U) == 0) {
    CanFrame f;
    MsgpackCanExtra ex;
    if (decode_msgpack_can(std::span<const std::uint8_t>(buf.get(), n), f, &ex) != MsgpackDecodeResult::kOk) return 0;
    consistent(f);
    std::array<std::uint8_t, kMsgpackMaxFrameBytes> out{};
    const std::size_t m = encode_msgpack_can(f, static_cast<std::uint8_t>(f.channel & 0x7FU), out);
    check(m > 0);
    CanFrame g;
    check(decode_msgpack_can(std::span<const std::uint8_t>(out.data(), m), g) == MsgpackDecodeResult::kOk);
    check(g == f);
  } else {
    const std::string_view text(reinterpret_cast<const char*>(buf.get()), n);
    if (auto f = parse_can_frame(text)) {
      if (!f->error) {
        consistent(*f);
        char s[160];
        check(format_can_frame(*f, s, sizeof s) > 0);
        auto g = parse_can_frame(s);
        check(g.has_value() && *g == *f);
      }
    }
    if (auto r = parse_candump_line(text)) {
      if (!r->frame.error) consistent(r->frame);
    }
  }
  return 0;
}
