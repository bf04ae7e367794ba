#pragma once
// finhil::mcap — a writer of MCAP files (https://mcap.dev/spec, major version 0), written from the public
// specification: Header, Schema, Channel, Message inside uncompressed Chunks, one MessageIndex per channel
// after each chunk, DataEnd (data-section CRC), a summary (Schemas, Channels, ChunkIndexes, Statistics, grouped
// by opcode), SummaryOffsets, Footer (summary CRC) and the magic at both ends. File I/O only: not for a
// real-time thread (it allocates and writes to a stream).
#include <cstddef>
#include <cstdint>
#include <map>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace finhil::mcap {

/// The 8 magic bytes at the start and the end of every MCAP file.
inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

/// Record opcodes (spec §Records).
enum class Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// CRC-32 (ISO-HDLC / zlib: reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF), the CRC the spec
/// uses everywhere. `crc` is a previous result to continue from (0 to start).
[[nodiscard]] std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) noexcept;

/// Chunk compression (spec registry, "well-known compression formats").
enum class Compression : std::uint8_t { kNone, kZstd };
/// True when this build has libzstd (Compression::kZstd usable).
[[nodiscard]] bool zstd_available() noexcept;

struct WriterOptions {
  std::string profile;                ///< Header.profile ("" = none of the well-known profiles)
  std::string library = "finhil-mcap";  ///< Header.library
  std::size_t chunk_size = 1U << 20;  ///< a chunk is closed once its (uncompressed) records reach this many bytes
  Compression compression = Compression::kNone;  ///< kZstd without libzstd: the constructor throws
  int zstd_level = 3;                 ///< ZSTD_compress level (1 fastest … 19)
};

/// What the Statistics record says (also available after close()).
struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

/// Streams an MCAP file to `out`. Schema and Channel records go to the data section when registered (ids from 1;
/// before any chunk holding their messages) and again into the summary. Messages in any order (readers sort by
/// log time; writing in log-time order keeps the chunks' time ranges disjoint). close() writes
/// the last chunk, the summary and the footer; a Writer destroyed without close() leaves an invalid file (no
/// footer), which is what a temp-file + rename caller wants on an exception.
class Writer {
 public:
  /// Writes the magic and the Header.
  explicit Writer(std::ostream& out, WriterOptions options = {});
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// A schema (name e.g. "finhil::msg::TruthSample", encoding e.g. "omgidl" / "jsonschema"). Returns its id (≥ 1).
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel; schema_id 0 = schemaless. Returns its id. Throws std::invalid_argument on an unknown schema id.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// One message; its sequence number is the channel's message count so far. Throws std::invalid_argument on an
  /// unknown channel id, std::runtime_error when the stream fails.
  void write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
             std::span<const std::uint8_t> data);
  void write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
             std::string_view data);
  /// Flushes the open chunk and writes DataEnd, the summary, the summary offsets, the footer and the magic.
  void close();

  [[nodiscard]] const Statistics& statistics() const noexcept { return stats_; }
  /// Bytes written to the stream so far (the file size after close()).
  [[nodiscard]] std::uint64_t bytes_written() const noexcept { return offset_; }

 private:
  struct ChunkIndexEntry {
    std::uint64_t start_time, end_time, chunk_offset, chunk_length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t index_length, compressed_size, uncompressed_size;
    std::string compression;
  };
  void emit(const std::vector<std::uint8_t>& bytes);
  void flush_chunk();

  std::ostream& out_;
  WriterOptions opt_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;  // running CRC of every byte written before DataEnd
  bool closed_ = false;
  std::vector<std::vector<std::uint8_t>> schema_records_, channel_records_;  // record bytes, for the summary
  std::vector<std::uint16_t> channel_schema_;
  // open chunk
  std::vector<std::uint8_t> chunk_, compressed_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;  // ch → (time, offset)
  std::vector<ChunkIndexEntry> chunks_;
  std::vector<std::uint32_t> sequence_;
  Statistics stats_;
};

}  // namespace finhil::mcap
