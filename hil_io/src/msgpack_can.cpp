// finhil::hil_io — python-can udp_multicast msgpack codec (bounds-checked, allocation-free, never throws).
#include "finhil/hil_io/msgpack_can.hpp"

#include <bit>
#include <cstring>
#include <string_view>

namespace finhil::hil_io {

const char* to_string(MsgpackDecodeResult r) noexcept {
  switch (r) {
    case MsgpackDecodeResult::kOk: return "ok";
    case MsgpackDecodeResult::kTruncated: return "truncated";
    case MsgpackDecodeResult::kNotAMap: return "not_a_map";
    case MsgpackDecodeResult::kBadType: return "bad_type";
    case MsgpackDecodeResult::kBadValue: return "bad_value";
    case MsgpackDecodeResult::kMissingField: return "missing_field";
    case MsgpackDecodeResult::kTooDeep: return "too_deep";
    case MsgpackDecodeResult::kTrailingBytes: return "trailing_bytes";
  }
  return "?";
}

namespace {

// ---------------- writer ----------------
struct Writer {
  std::span<std::uint8_t> out;
  std::size_t n = 0;
  bool ok = true;
  void byte(std::uint8_t b) noexcept {
    if (n >= out.size()) {
      ok = false;
      return;
    }
    out[n++] = b;
  }
  void be(std::uint64_t v, int bytes) noexcept {
    for (int i = bytes - 1; i >= 0; --i) byte(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void str(std::string_view s) noexcept {  // keys are < 32 bytes: fixstr
    byte(static_cast<std::uint8_t>(0xA0U | s.size()));
    for (char c : s) byte(static_cast<std::uint8_t>(c));
  }
  void boolean(bool b) noexcept { byte(b ? 0xC3 : 0xC2); }
  void uint(std::uint64_t v) noexcept {
    if (v < 128) {
      byte(static_cast<std::uint8_t>(v));
    } else if (v <= 0xFF) {
      byte(0xCC);
      be(v, 1);
    } else if (v <= 0xFFFF) {
      byte(0xCD);
      be(v, 2);
    } else if (v <= 0xFFFFFFFFULL) {
      byte(0xCE);
      be(v, 4);
    } else {
      byte(0xCF);
      be(v, 8);
    }
  }
  void f64(double d) noexcept {
    byte(0xCB);
    be(std::bit_cast<std::uint64_t>(d), 8);
  }
  void bin(const std::uint8_t* p, std::size_t len) noexcept {
    byte(0xC4);
    byte(static_cast<std::uint8_t>(len));
    for (std::size_t i = 0; i < len; ++i) byte(p[i]);
  }
};

// ---------------- reader ----------------
enum class Kind : std::uint8_t { kNil, kBool, kUint, kInt, kFloat, kStr, kBin, kArray, kMap, kExt };
struct Value {
  Kind kind = Kind::kNil;
  bool b = false;
  std::uint64_t u = 0;
  std::int64_t i = 0;
  double d = 0.0;
  const std::uint8_t* p = nullptr;  // str/bin/ext payload
  std::size_t len = 0;              // str/bin/ext byte length, array/map element count
};

struct Reader {
  std::span<const std::uint8_t> in;
  std::size_t pos = 0;
  bool need(std::size_t k) const noexcept { return in.size() - pos >= k; }
  std::uint64_t be(int bytes) noexcept {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8U) | in[pos++];
    return v;
  }
  // Reads one header (scalars complete; str/bin/ext: payload pointer, skipped; array/map: count only).
  MsgpackDecodeResult header(Value& v) noexcept {
    if (!need(1)) return MsgpackDecodeResult::kTruncated;
    const std::uint8_t t = in[pos++];
    auto payload = [&](std::size_t len, Kind k) -> MsgpackDecodeResult {
      if (!need(len)) return MsgpackDecodeResult::kTruncated;
      v.kind = k;
      v.p = in.data() + pos;
      v.len = len;
      pos += len;
      return MsgpackDecodeResult::kOk;
    };
    auto lenfield = [&](int bytes, Kind k) -> MsgpackDecodeResult {
      if (!need(static_cast<std::size_t>(bytes))) return MsgpackDecodeResult::kTruncated;
      return payload(static_cast<std::size_t>(be(bytes)), k);
    };
    auto count = [&](int bytes, Kind k) -> MsgpackDecodeResult {
      if (!need(static_cast<std::size_t>(bytes))) return MsgpackDecodeResult::kTruncated;
      v.kind = k;
      v.len = static_cast<std::size_t>(be(bytes));
      return MsgpackDecodeResult::kOk;
    };
    auto fixed = [&](int bytes, Kind k) -> MsgpackDecodeResult {
      if (!need(static_cast<std::size_t>(bytes))) return MsgpackDecodeResult::kTruncated;
      const std::uint64_t raw = be(bytes);
      v.kind = k;
      if (k == Kind::kUint) {
        v.u = raw;
      } else if (k == Kind::kInt) {
        const int shift = 64 - 8 * bytes;
        v.i = static_cast<std::int64_t>(raw << shift) >> shift;
      } else if (bytes == 4) {
        v.d = static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(raw)));
      } else {
        v.d = std::bit_cast<double>(raw);
      }
      return MsgpackDecodeResult::kOk;
    };
    if (t <= 0x7F) {
      v.kind = Kind::kUint;
      v.u = t;
      return MsgpackDecodeResult::kOk;
    }
    if (t >= 0xE0) {
      v.kind = Kind::kInt;
      v.i = static_cast<std::int8_t>(t);
      return MsgpackDecodeResult::kOk;
    }
    if ((t & 0xF0U) == 0x80U) {
      v.kind = Kind::kMap;
      v.len = t & 0x0FU;
      return MsgpackDecodeResult::kOk;
    }
    if ((t & 0xF0U) == 0x90U) {
      v.kind = Kind::kArray;
      v.len = t & 0x0FU;
      return MsgpackDecodeResult::kOk;
    }
    if ((t & 0xE0U) == 0xA0U) return payload(t & 0x1FU, Kind::kStr);
    switch (t) {
      case 0xC0: v.kind = Kind::kNil; return MsgpackDecodeResult::kOk;
      case 0xC2: v.kind = Kind::kBool; v.b = false; return MsgpackDecodeResult::kOk;
      case 0xC3: v.kind = Kind::kBool; v.b = true; return MsgpackDecodeResult::kOk;
      case 0xC4: return lenfield(1, Kind::kBin);
      case 0xC5: return lenfield(2, Kind::kBin);
      case 0xC6: return lenfield(4, Kind::kBin);
      case 0xC7: {  // ext8: len, type, payload
        if (!need(2)) return MsgpackDecodeResult::kTruncated;
        const std::size_t len = in[pos];
        pos += 2;
        return payload(len, Kind::kExt);
      }
      case 0xC8: {
        if (!need(3)) return MsgpackDecodeResult::kTruncated;
        const auto len = static_cast<std::size_t>(be(2));
        ++pos;
        return payload(len, Kind::kExt);
      }
      case 0xC9: {
        if (!need(5)) return MsgpackDecodeResult::kTruncated;
        const auto len = static_cast<std::size_t>(be(4));
        ++pos;
        return payload(len, Kind::kExt);
      }
      case 0xCA: return fixed(4, Kind::kFloat);
      case 0xCB: return fixed(8, Kind::kFloat);
      case 0xCC: return fixed(1, Kind::kUint);
      case 0xCD: return fixed(2, Kind::kUint);
      case 0xCE: return fixed(4, Kind::kUint);
      case 0xCF: return fixed(8, Kind::kUint);
      case 0xD0: return fixed(1, Kind::kInt);
      case 0xD1: return fixed(2, Kind::kInt);
      case 0xD2: return fixed(4, Kind::kInt);
      case 0xD3: return fixed(8, Kind::kInt);
      case 0xD4: if (!need(1)) return MsgpackDecodeResult::kTruncated; ++pos; return payload(1, Kind::kExt);
      case 0xD5: if (!need(1)) return MsgpackDecodeResult::kTruncated; ++pos; return payload(2, Kind::kExt);
      case 0xD6: if (!need(1)) return MsgpackDecodeResult::kTruncated; ++pos; return payload(4, Kind::kExt);
      case 0xD7: if (!need(1)) return MsgpackDecodeResult::kTruncated; ++pos; return payload(8, Kind::kExt);
      case 0xD8: if (!need(1)) return MsgpackDecodeResult::kTruncated; ++pos; return payload(16, Kind::kExt);
      case 0xD9: return lenfield(1, Kind::kStr);
      case 0xDA: return lenfield(2, Kind::kStr);
      case 0xDB: return lenfield(4, Kind::kStr);
      case 0xDC: return count(2, Kind::kArray);
      case 0xDD: return count(4, Kind::kArray);
      case 0xDE: return count(2, Kind::kMap);
      case 0xDF: return count(4, Kind::kMap);
      default: return MsgpackDecodeResult::kBadType;  // 0xC1 (never used)
    }
  }
  // Skips the elements of an array/map header just read (recursively, bounded depth).
  MsgpackDecodeResult skip_children(const Value& v, int depth) noexcept {
    if (v.kind != Kind::kArray && v.kind != Kind::kMap) return MsgpackDecodeResult::kOk;
    if (depth > 32) return MsgpackDecodeResult::kTooDeep;
    // every element takes ≥ 1 byte: a count larger than the remaining input is truncated input
    const std::size_t n = v.kind == Kind::kMap ? v.len * 2 : v.len;
    if ((v.kind == Kind::kMap && v.len > in.size()) || n > in.size() - pos) return MsgpackDecodeResult::kTruncated;
    for (std::size_t k = 0; k < n; ++k) {
      Value c;
      if (auto r = header(c); r != MsgpackDecodeResult::kOk) return r;
      if (auto r = skip_children(c, depth + 1); r != MsgpackDecodeResult::kOk) return r;
    }
    return MsgpackDecodeResult::kOk;
  }
};

bool key_is(const Value& k, std::string_view name) noexcept {
  return k.kind == Kind::kStr && k.len == name.size() && std::memcmp(k.p, name.data(), k.len) == 0;
}
bool as_bool(const Value& v, bool& out) noexcept {
  if (v.kind == Kind::kBool) out = v.b;
  else if (v.kind == Kind::kUint) out = v.u != 0;
  else if (v.kind == Kind::kNil) out = false;
  else return false;
  return true;
}
bool as_uint(const Value& v, std::uint64_t& out) noexcept {
  if (v.kind == Kind::kUint) out = v.u;
  else if (v.kind == Kind::kInt && v.i >= 0) out = static_cast<std::uint64_t>(v.i);
  else return false;
  return true;
}

}  // namespace

std::size_t encode_msgpack_can(const CanFrame& f, std::uint8_t node, std::span<std::uint8_t> out) noexcept {
  Writer w{out};
  const std::size_t len = f.dlc > (f.fd ? 64U : 8U) ? (f.fd ? 64U : 8U) : f.dlc;
  w.byte(0x8B);  // fixmap, 11 entries — the key order of python-can's pack_message
  w.str("timestamp");
  w.f64(static_cast<double>(f.timestamp_ns) * 1e-9);
  w.str("arbitration_id");
  w.uint(f.extended ? (f.id & 0x1FFFFFFFU) : (f.id & 0x7FFU));
  w.str("is_extended_id");
  w.boolean(f.extended);
  w.str("is_remote_frame");
  w.boolean(f.remote);
  w.str("is_error_frame");
  w.boolean(f.error);
  w.str("channel");
  if (node == 0) w.byte(0xC0);
  else w.uint(node);
  w.str("dlc");
  w.uint(f.remote ? f.dlc : len);
  w.str("data");
  w.bin(f.data.data(), f.remote ? 0 : len);
  w.str("is_fd");
  w.boolean(f.fd);
  w.str("bitrate_switch");
  w.boolean(f.fd && f.brs);
  w.str("error_state_indicator");
  w.boolean(false);
  return w.ok ? w.n : 0;
}

MsgpackDecodeResult decode_msgpack_can(std::span<const std::uint8_t> in, CanFrame& f, MsgpackCanExtra* extra) noexcept {
  Reader r{in};
  Value top;
  if (auto res = r.header(top); res != MsgpackDecodeResult::kOk) return res;
  if (top.kind != Kind::kMap) return MsgpackDecodeResult::kNotAMap;
  if (top.len > in.size()) return MsgpackDecodeResult::kTruncated;
  CanFrame out{};
  MsgpackCanExtra ex{};
  bool have_id = false, have_data = false, have_dlc = false;
  std::uint64_t id = 0, dlc = 0;
  for (std::size_t k = 0; k < top.len; ++k) {
    Value key, val;
    if (auto res = r.header(key); res != MsgpackDecodeResult::kOk) return res;
    if (auto res = r.skip_children(key, 1); res != MsgpackDecodeResult::kOk) return res;
    if (auto res = r.header(val); res != MsgpackDecodeResult::kOk) return res;
    if (key_is(key, "timestamp")) {
      if (val.kind == Kind::kFloat) ex.timestamp_s = val.d;
      else if (val.kind == Kind::kUint) ex.timestamp_s = static_cast<double>(val.u);
      else if (val.kind == Kind::kInt) ex.timestamp_s = static_cast<double>(val.i);
      else if (val.kind != Kind::kNil) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "arbitration_id")) {
      if (!as_uint(val, id)) return MsgpackDecodeResult::kBadType;
      have_id = true;
    } else if (key_is(key, "is_extended_id")) {
      if (!as_bool(val, out.extended)) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "is_remote_frame")) {
      if (!as_bool(val, out.remote)) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "is_error_frame")) {
      if (!as_bool(val, out.error)) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "is_fd")) {
      if (!as_bool(val, out.fd)) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "bitrate_switch")) {
      if (!as_bool(val, out.brs)) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "error_state_indicator")) {
      if (!as_bool(val, ex.error_state_indicator)) return MsgpackDecodeResult::kBadType;
    } else if (key_is(key, "dlc")) {
      if (val.kind == Kind::kNil) continue;
      if (!as_uint(val, dlc)) return MsgpackDecodeResult::kBadType;
      have_dlc = true;
    } else if (key_is(key, "channel")) {
      if (val.kind == Kind::kUint || val.kind == Kind::kInt) {
        ex.has_channel_int = true;
        ex.channel = val.kind == Kind::kUint ? static_cast<std::int64_t>(val.u) : val.i;
      } else if (val.kind == Kind::kArray || val.kind == Kind::kMap) {
        if (auto res = r.skip_children(val, 1); res != MsgpackDecodeResult::kOk) return res;
      }
    } else if (key_is(key, "data")) {
      if (val.kind == Kind::kBin || val.kind == Kind::kStr) {
        if (val.len > 64) return MsgpackDecodeResult::kBadValue;
        std::memcpy(out.data.data(), val.p, val.len);
        out.dlc = static_cast<std::uint8_t>(val.len);
      } else if (val.kind == Kind::kArray) {  // a list of byte values
        if (val.len > 64) return MsgpackDecodeResult::kBadValue;
        for (std::size_t b = 0; b < val.len; ++b) {
          Value e;
          if (auto res = r.header(e); res != MsgpackDecodeResult::kOk) return res;
          std::uint64_t x = 0;
          if (!as_uint(e, x) || x > 255) return MsgpackDecodeResult::kBadValue;
          out.data[b] = static_cast<std::uint8_t>(x);
        }
        out.dlc = static_cast<std::uint8_t>(val.len);
      } else if (val.kind == Kind::kNil) {
        out.dlc = 0;
      } else {
        return MsgpackDecodeResult::kBadType;
      }
      have_data = true;
    } else {
      if (auto res = r.skip_children(val, 1); res != MsgpackDecodeResult::kOk) return res;
    }
  }
  if (r.pos != in.size()) return MsgpackDecodeResult::kTrailingBytes;
  if (!have_id) return MsgpackDecodeResult::kMissingField;
  if (out.extended ? id > 0x1FFFFFFFU : id > 0x7FFU) return MsgpackDecodeResult::kBadValue;
  out.id = static_cast<std::uint32_t>(id);
  if (!out.fd) out.brs = false;
  const unsigned maxlen = out.fd ? 64U : 8U;
  if (out.remote) {
    if (out.fd) return MsgpackDecodeResult::kBadValue;
    if (have_data && out.dlc != 0) return MsgpackDecodeResult::kBadValue;
    if (have_dlc && dlc > 8) return MsgpackDecodeResult::kBadValue;
    out.dlc = have_dlc ? static_cast<std::uint8_t>(dlc) : 0;
  } else {
    if (!have_data && !have_dlc) return MsgpackDecodeResult::kMissingField;
    if (out.dlc > maxlen) return MsgpackDecodeResult::kBadValue;
    // python-can's Message(check=True): dlc must equal len(data) for data frames
    if (have_dlc && have_data && dlc != out.dlc) return MsgpackDecodeResult::kBadValue;
    if (have_dlc && !have_data) {
      if (dlc > maxlen) return MsgpackDecodeResult::kBadValue;
      out.dlc = static_cast<std::uint8_t>(dlc);
    }
  }
  const double ts = ex.timestamp_s;
  out.timestamp_ns = (ts > -9.2e9 && ts < 9.2e9) ? static_cast<std::int64_t>(ts * 1e9) : 0;
  if (ex.has_channel_int && ex.channel >= 0 && ex.channel <= 0xFFFF) out.channel = static_cast<std::uint16_t>(ex.channel);
  f = out;
  if (extra != nullptr) *extra = ex;
  return MsgpackDecodeResult::kOk;
}

}  // namespace finhil::hil_io
