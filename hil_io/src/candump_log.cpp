// finhil::hil_io — candump log format writer/reader (can-utils lib.c sprint_canframe / parse_canframe).
#include "finhil/hil_io/candump_log.hpp"

#include <cerrno>
#include <cinttypes>
#include <cstring>
#include <stdexcept>

namespace finhil::hil_io {

namespace {
constexpr char kHex[] = "0123456789ABCDEF";
int hexval(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

std::size_t format_can_frame(const CanFrame& f, char* out, std::size_t size) noexcept {
  if (size < 150) return 0;
  std::size_t n = 0;
  auto put_hex = [&](std::uint32_t v, int digits) {
    for (int i = digits - 1; i >= 0; --i) out[n++] = kHex[(v >> (4 * i)) & 0xFU];
  };
  if (f.error) {
    put_hex(CanFrame::kErrorFlag | (f.id & 0x1FFFFFFFU), 8);
  } else if (f.extended) {
    put_hex(f.id & 0x1FFFFFFFU, 8);
  } else {
    put_hex(f.id & 0x7FFU, 3);
  }
  out[n++] = '#';
  const std::size_t len = f.dlc > (f.fd ? 64 : 8) ? (f.fd ? 64U : 8U) : f.dlc;
  if (f.fd) {
    out[n++] = '#';
    out[n++] = kHex[f.brs ? 1 : 0];
  } else if (f.remote) {
    out[n++] = 'R';
    if (f.dlc > 0 && f.dlc <= 8) out[n++] = kHex[f.dlc];
    out[n] = '\0';
    return n;
  }
  for (std::size_t i = 0; i < len; ++i) {
    out[n++] = kHex[f.data[i] >> 4];
    out[n++] = kHex[f.data[i] & 0xFU];
  }
  out[n] = '\0';
  return n;
}

std::optional<CanFrame> parse_can_frame(std::string_view t) noexcept {
  const auto hash = t.find('#');
  if (hash == std::string_view::npos || hash == 0) return std::nullopt;
  const std::string_view id_s = t.substr(0, hash);
  if (id_s.size() != 3 && id_s.size() != 8) return std::nullopt;
  std::uint32_t id = 0;
  for (char c : id_s) {
    const int v = hexval(c);
    if (v < 0) return std::nullopt;
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  CanFrame f{};
  if (id_s.size() == 3) {
    if (id > 0x7FF) return std::nullopt;
    f.id = id;
  } else {
    f.error = (id & CanFrame::kErrorFlag) != 0;
    f.extended = !f.error;
    f.id = id & 0x1FFFFFFFU;
  }
  std::string_view rest = t.substr(hash + 1);
  std::size_t maxlen = 8;
  if (!rest.empty() && rest.front() == '#') {
    if (rest.size() < 2) return std::nullopt;
    const int flags = hexval(rest[1]);
    if (flags < 0) return std::nullopt;
    f.fd = true;
    f.brs = (flags & 1) != 0;
    maxlen = 64;
    rest = rest.substr(2);
  } else if (!rest.empty() && (rest.front() == 'R' || rest.front() == 'r')) {
    f.remote = true;
    if (rest.size() == 2) {
      const int d = hexval(rest[1]);
      if (d < 0 || d > 8) return std::nullopt;
      f.dlc = static_cast<std::uint8_t>(d);
    } else if (rest.size() > 2) {
      return std::nullopt;
    }
    return f;
  }
  std::size_t len = 0;
  for (std::size_t i = 0; i < rest.size();) {
    if (rest[i] == '.') {  // cansend allows '.' separators
      ++i;
      continue;
    }
    if (i + 1 >= rest.size()) return std::nullopt;
    const int hi = hexval(rest[i]), lo = hexval(rest[i + 1]);
    if (hi < 0 || lo < 0 || len >= maxlen) return std::nullopt;
    f.data[len++] = static_cast<std::uint8_t>(hi * 16 + lo);
    i += 2;
  }
  f.dlc = static_cast<std::uint8_t>(len);
  return f;
}

std::optional<CandumpRecord> parse_candump_line(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  if (line.size() < 5 || line.front() != '(') return std::nullopt;
  const auto close = line.find(')');
  if (close == std::string_view::npos) return std::nullopt;
  const std::string_view ts = line.substr(1, close - 1);
  const auto dot = ts.find('.');
  if (dot == std::string_view::npos || dot == 0) return std::nullopt;
  std::int64_t sec = 0, frac = 0;
  for (char c : ts.substr(0, dot)) {
    if (c < '0' || c > '9' || sec > 900000000LL) return std::nullopt;  // ≤ 9.0e9 s: fits int64 ns
    sec = sec * 10 + (c - '0');
  }
  const std::string_view fs = ts.substr(dot + 1);
  if (fs.empty() || fs.size() > 9) return std::nullopt;
  for (char c : fs) {
    if (c < '0' || c > '9') return std::nullopt;
    frac = frac * 10 + (c - '0');
  }
  for (std::size_t k = fs.size(); k < 9; ++k) frac *= 10;
  std::string_view rest = line.substr(close + 1);
  auto skip_ws = [&] {
    while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  };
  skip_ws();
  const auto sp = rest.find(' ');
  if (sp == std::string_view::npos || sp == 0) return std::nullopt;
  CandumpRecord r;
  r.interface_name = std::string(rest.substr(0, sp));
  rest = rest.substr(sp + 1);
  skip_ws();
  std::string_view frame = rest;
  if (const auto sp2 = rest.find(' '); sp2 != std::string_view::npos) {  // optional " R"/" T" (candump -L -x)
    frame = rest.substr(0, sp2);
  }
  auto f = parse_can_frame(frame);
  if (!f) return std::nullopt;
  r.frame = *f;
  r.frame.timestamp_ns = sec * 1000000000LL + frac;
  return r;
}

CandumpLogWriter::CandumpLogWriter(const std::string& path, std::string interface_name)
    : path_(path), iface_(std::move(interface_name)) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr)
    throw std::runtime_error("candump log '" + path + "': cannot open for writing: " + std::strerror(errno));
}

CandumpLogWriter::~CandumpLogWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

bool CandumpLogWriter::write(const CanFrame& f) noexcept {
  char frame[160];
  if (format_can_frame(f, frame, sizeof frame) == 0) return false;
  const std::int64_t t = f.timestamp_ns < 0 ? 0 : f.timestamp_ns;
  const int n = std::fprintf(file_, "(%010" PRId64 ".%06" PRId64 ") %s %s\n", static_cast<std::int64_t>(t / 1000000000),
                             static_cast<std::int64_t>((t % 1000000000) / 1000), iface_.c_str(), frame);
  if (n < 0) return false;
  ++lines_;
  return true;
}

void CandumpLogWriter::flush() noexcept { std::fflush(file_); }

CandumpLogReader::CandumpLogReader(const std::string& path) {
  file_ = std::fopen(path.c_str(), "r");
  if (file_ == nullptr)
    throw std::runtime_error("candump log '" + path + "': cannot open for reading: " + std::strerror(errno));
}

CandumpLogReader::~CandumpLogReader() {
  if (file_ != nullptr) std::fclose(file_);
}

std::optional<CandumpRecord> CandumpLogReader::next() {
  char line[512];
  while (std::fgets(line, sizeof line, file_) != nullptr) {
    std::string_view l(line);
    while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.remove_suffix(1);
    if (l.empty() || l.front() == '#') continue;
    if (auto r = parse_candump_line(l)) return r;
    ++malformed_;
  }
  return std::nullopt;
}

}  // namespace finhil::hil_io
