#pragma once
// finhil::hil_io — can-utils candump log format (candump -l / canplayer / python-can can.io.CanutilsLogReader):
//   (1700000000.123456) can0 123#DEADBEEF        classic, 3 hex digits = 11-bit id, 8 digits = 29-bit id
//   (1700000000.123456) can0 123#R               remote (python-can/can-utils also accept 123#R<dlc>)
//   (1700000000.123456) can0 123##1DEADBEEF      CAN FD: '##' then one flags nibble (1 = BRS, 2 = ESI)
//   (1700000000.123456) can0 20000080#0000000000000000   error frame (CAN_ERR_FLAG set in the 8-digit id)
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include "finhil/hil_io/can_frame.hpp"

namespace finhil::hil_io {

/// Formats `ID#DATA` (candump's frame text, no timestamp/interface). Returns the length written to `out`
/// (needs ≤ 150 bytes; 0 if too small). real-time: no allocation.
std::size_t format_can_frame(const CanFrame& f, char* out, std::size_t size) noexcept;
/// Parses `ID#DATA` / `ID#R` / `ID##FDATA` (cansend syntax). nullopt on a syntax error.
[[nodiscard]] std::optional<CanFrame> parse_can_frame(std::string_view text) noexcept;

struct CandumpRecord {
  CanFrame frame;
  std::string interface_name;
};
/// Parses one log line `(sec.usec) iface FRAME`. nullopt on a syntax error (empty/comment lines too).
[[nodiscard]] std::optional<CandumpRecord> parse_candump_line(std::string_view line);

/// Appends frames to a candump log file (line-buffered by flush()). Writing allocates nothing.
class CandumpLogWriter {
 public:
  /// Opens (truncates) `path`; throws std::runtime_error naming the path.
  CandumpLogWriter(const std::string& path, std::string interface_name = "can0");
  ~CandumpLogWriter();
  CandumpLogWriter(const CandumpLogWriter&) = delete;
  CandumpLogWriter& operator=(const CandumpLogWriter&) = delete;
  /// Writes `(sec.usec) iface FRAME\n` with f.timestamp_ns (CLOCK_REALTIME). False on an I/O error.
  bool write(const CanFrame& f) noexcept;
  void flush() noexcept;
  [[nodiscard]] std::uint64_t lines() const noexcept { return lines_; }

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  std::string iface_;
  std::uint64_t lines_ = 0;
};

/// Reads a candump log file line by line.
class CandumpLogReader {
 public:
  explicit CandumpLogReader(const std::string& path);  ///< throws std::runtime_error naming the path
  ~CandumpLogReader();
  CandumpLogReader(const CandumpLogReader&) = delete;
  CandumpLogReader& operator=(const CandumpLogReader&) = delete;
  /// Next record; nullopt at end of file. Malformed lines are skipped and counted.
  std::optional<CandumpRecord> next();
  [[nodiscard]] std::uint64_t malformed_lines() const noexcept { return malformed_; }

 private:
  std::FILE* file_ = nullptr;
  std::uint64_t malformed_ = 0;
};

}  // namespace finhil::hil_io
