// MCAP writer (finhil/mcap/writer.hpp), from the public specification https://mcap.dev/spec.
#include "finhil/mcap/writer.hpp"

#include <array>
#include <stdexcept>

#if FINHIL_MCAP_HAVE_ZSTD
#include <zstd.h>
#endif

namespace finhil::mcap {
namespace {

// Slicing-by-8 tables: t[0] is the byte-wise table, t[k][i] the CRC of byte i followed by k zero bytes.
using CrcTables = std::array<std::array<std::uint32_t, 256>, 8>;
constexpr CrcTables make_crc_tables() {
  CrcTables t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
    t[0][i] = c;
  }
  for (std::size_t k = 1; k < 8; ++k)
    for (std::size_t i = 0; i < 256; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFU];
  return t;
}
constexpr CrcTables kCrc = make_crc_tables();

std::uint32_t load_le32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

// Little-endian serialisation helpers (spec §Serialization).
class Buf {
 public:
  std::vector<std::uint8_t> b;
  void u8(std::uint8_t v) { b.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void bytes(std::span<const std::uint8_t> d) { b.insert(b.end(), d.begin(), d.end()); }
  void str(std::string_view s) {  // uint32 length + bytes
    u32(length32(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  }
  void string_map(const std::map<std::string, std::string>& m) {
    Buf e;
    for (const auto& [k, v] : m) {
      e.str(k);
      e.str(v);
    }
    u32(length32(e.b.size()));
    bytes(e.b);
  }
  void count_map(const std::map<std::uint16_t, std::uint64_t>& m) {
    u32(length32(m.size() * 10));
    for (const auto& [k, v] : m) {
      u16(k);
      u64(v);
    }
  }
  static std::uint32_t length32(std::size_t n) {
    if (n > 0xFFFFFFFFULL) throw std::length_error("mcap: field longer than 4 GiB");
    return static_cast<std::uint32_t>(n);
  }

 private:
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
};

// <opcode><uint64 content length><content>
std::vector<std::uint8_t> record(Op op, const std::vector<std::uint8_t>& content) {
  Buf r;
  r.u8(static_cast<std::uint8_t>(op));
  r.u64(content.size());
  r.bytes(content);
  return std::move(r.b);
}

}  // namespace

bool zstd_available() noexcept { return FINHIL_MCAP_HAVE_ZSTD != 0; }

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc) noexcept {
  crc = ~crc;
  const std::uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  for (; n >= 8; n -= 8, p += 8) {
    const std::uint32_t lo = crc ^ load_le32(p), hi = load_le32(p + 4);
    crc = kCrc[7][lo & 0xFFU] ^ kCrc[6][(lo >> 8) & 0xFFU] ^ kCrc[5][(lo >> 16) & 0xFFU] ^ kCrc[4][lo >> 24] ^
          kCrc[3][hi & 0xFFU] ^ kCrc[2][(hi >> 8) & 0xFFU] ^ kCrc[1][(hi >> 16) & 0xFFU] ^ kCrc[0][hi >> 24];
  }
  for (; n > 0; --n, ++p) crc = kCrc[0][(crc ^ *p) & 0xFFU] ^ (crc >> 8);
  return ~crc;
}

Writer::Writer(std::ostream& out, WriterOptions options) : out_(out), opt_(std::move(options)) {
  if (opt_.chunk_size == 0) throw std::invalid_argument("mcap: WriterOptions.chunk_size must be > 0");
  if (opt_.compression == Compression::kZstd && !zstd_available())
    throw std::invalid_argument("mcap: WriterOptions.compression zstd: this build has no libzstd");
  emit(std::vector<std::uint8_t>(std::begin(kMagic), std::end(kMagic)));
  Buf h;
  h.str(opt_.profile);
  h.str(opt_.library);
  emit(record(Op::kHeader, h.b));
}

void Writer::emit(const std::vector<std::uint8_t>& bytes) {
  out_.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw std::runtime_error("mcap: write failed at byte " + std::to_string(offset_));
  if (!closed_) data_crc_ = crc32(bytes, data_crc_);
  offset_ += bytes.size();
}

std::uint16_t Writer::add_schema(std::string_view name, std::string_view encoding, std::string_view data) {
  if (closed_) throw std::logic_error("mcap: add_schema after close()");
  if (schema_records_.size() >= 0xFFFF) throw std::length_error("mcap: more than 65535 schemas");
  const auto id = static_cast<std::uint16_t>(schema_records_.size() + 1);
  Buf s;
  s.u16(id);
  s.str(name);
  s.str(encoding);
  s.str(data);  // uint32 length-prefixed bytes
  schema_records_.push_back(record(Op::kSchema, s.b));
  emit(schema_records_.back());
  stats_.schema_count = id;
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  if (closed_) throw std::logic_error("mcap: add_channel after close()");
  if (schema_id > schema_records_.size())
    throw std::invalid_argument("mcap: channel '" + std::string(topic) + "': unknown schema id " +
                                std::to_string(schema_id));
  if (channel_records_.size() >= 0xFFFF) throw std::length_error("mcap: more than 65535 channels");
  const auto id = static_cast<std::uint16_t>(channel_records_.size() + 1);
  Buf c;
  c.u16(id);
  c.u16(schema_id);
  c.str(topic);
  c.str(message_encoding);
  c.string_map(metadata);
  channel_records_.push_back(record(Op::kChannel, c.b));
  emit(channel_records_.back());
  channel_schema_.push_back(schema_id);
  sequence_.push_back(0);
  stats_.channel_count = id;
  return id;
}

void Writer::write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                   std::string_view data) {
  write(channel_id, log_time_ns, publish_time_ns,
        std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(data.data()), data.size()));
}

void Writer::write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                   std::span<const std::uint8_t> data) {
  if (closed_) throw std::logic_error("mcap: write after close()");
  if (channel_id == 0 || channel_id > channel_records_.size())
    throw std::invalid_argument("mcap: unknown channel id " + std::to_string(channel_id));
  const std::uint64_t offset_in_chunk = chunk_.size();
  Buf m;
  m.u8(static_cast<std::uint8_t>(Op::kMessage));
  m.u64(2 + 4 + 8 + 8 + data.size());
  m.u16(channel_id);
  m.u32(sequence_[channel_id - 1U]++);
  m.u64(log_time_ns);
  m.u64(publish_time_ns);
  m.bytes(data);
  chunk_.insert(chunk_.end(), m.b.begin(), m.b.end());
  chunk_index_[channel_id].emplace_back(log_time_ns, offset_in_chunk);
  if (!chunk_has_messages_ || log_time_ns < chunk_start_) chunk_start_ = log_time_ns;
  if (!chunk_has_messages_ || log_time_ns > chunk_end_) chunk_end_ = log_time_ns;
  if (stats_.message_count == 0 || log_time_ns < stats_.message_start_time) stats_.message_start_time = log_time_ns;
  if (stats_.message_count == 0 || log_time_ns > stats_.message_end_time) stats_.message_end_time = log_time_ns;
  chunk_has_messages_ = true;
  ++stats_.message_count;
  ++stats_.channel_message_counts[channel_id];
  if (chunk_.size() >= opt_.chunk_size) flush_chunk();
}

void Writer::flush_chunk() {
  if (!chunk_has_messages_) return;
  const char* compression = "";
  const std::vector<std::uint8_t>* records = &chunk_;
#if FINHIL_MCAP_HAVE_ZSTD
  if (opt_.compression == Compression::kZstd) {
    compressed_.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress(compressed_.data(), compressed_.size(), chunk_.data(), chunk_.size(), opt_.zstd_level);
    if (ZSTD_isError(n)) throw std::runtime_error(std::string("mcap: zstd: ") + ZSTD_getErrorName(n));
    compressed_.resize(n);
    compression = "zstd";
    records = &compressed_;
  }
#endif
  Buf c;
  c.u64(chunk_start_);
  c.u64(chunk_end_);
  c.u64(chunk_.size());               // uncompressed_size
  c.u32(crc32(chunk_));               // uncompressed_crc (of the uncompressed records)
  c.str(compression);
  c.u64(records->size());             // records: uint64 length-prefixed, compressed
  c.bytes(*records);
  ChunkIndexEntry e{chunk_start_, chunk_end_, offset_, 0, {}, 0, records->size(), chunk_.size(), compression};
  const std::vector<std::uint8_t> rec = record(Op::kChunk, c.b);
  e.chunk_length = rec.size();
  emit(rec);
  const std::uint64_t index_start = offset_;
  for (const auto& [ch, entries] : chunk_index_) {
    Buf mi;
    mi.u16(ch);
    mi.u32(Buf::length32(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      mi.u64(t);
      mi.u64(off);
    }
    e.index_offsets[ch] = offset_;
    emit(record(Op::kMessageIndex, mi.b));
  }
  e.index_length = offset_ - index_start;
  chunks_.push_back(std::move(e));
  ++stats_.chunk_count;
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void Writer::close() {
  if (closed_) return;
  flush_chunk();
  {
    Buf d;
    d.u32(data_crc_);  // CRC of every byte before the DataEnd record
    closed_ = true;    // from here on the data-section CRC is final
    emit(record(Op::kDataEnd, d.b));
  }
  // Summary: records grouped by opcode; each group is indexed by a SummaryOffset.
  const std::uint64_t summary_start = offset_;
  std::uint32_t summary_crc = 0;
  struct Group {
    Op op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto put = [&](const std::vector<std::uint8_t>& rec) {
    summary_crc = crc32(rec, summary_crc);
    emit(rec);
  };
  auto group = [&](Op op, const std::vector<std::vector<std::uint8_t>>& records) {
    if (records.empty()) return;
    const std::uint64_t start = offset_;
    for (const auto& r : records) put(r);
    groups.push_back({op, start, offset_ - start});
  };
  group(Op::kSchema, schema_records_);
  group(Op::kChannel, channel_records_);
  std::vector<std::vector<std::uint8_t>> chunk_indexes;
  for (const auto& e : chunks_) {
    Buf ci;
    ci.u64(e.start_time);
    ci.u64(e.end_time);
    ci.u64(e.chunk_offset);
    ci.u64(e.chunk_length);
    ci.count_map(e.index_offsets);
    ci.u64(e.index_length);
    ci.str(e.compression);
    ci.u64(e.compressed_size);
    ci.u64(e.uncompressed_size);
    chunk_indexes.push_back(record(Op::kChunkIndex, ci.b));
  }
  group(Op::kChunkIndex, chunk_indexes);
  {
    Buf s;
    s.u64(stats_.message_count);
    s.u16(stats_.schema_count);
    s.u32(stats_.channel_count);
    s.u32(0);  // attachment_count
    s.u32(0);  // metadata_count
    s.u32(stats_.chunk_count);
    s.u64(stats_.message_start_time);
    s.u64(stats_.message_end_time);
    s.count_map(stats_.channel_message_counts);
    group(Op::kStatistics, {record(Op::kStatistics, s.b)});
  }
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    Buf so;
    so.u8(static_cast<std::uint8_t>(g.op));
    so.u64(g.start);
    so.u64(g.length);
    put(record(Op::kSummaryOffset, so.b));
  }
  // Footer: the summary CRC covers the summary, the summary offsets and the footer up to summary_offset_start.
  Buf f;
  f.u8(static_cast<std::uint8_t>(Op::kFooter));
  f.u64(8 + 8 + 4);
  f.u64(summary_start);
  f.u64(summary_offset_start);
  summary_crc = crc32(f.b, summary_crc);
  f.u32(summary_crc);
  emit(f.b);
  emit(std::vector<std::uint8_t>(std::begin(kMagic), std::end(kMagic)));
  out_.flush();
  if (!out_) throw std::runtime_error("mcap: flush failed");
}

}  // namespace finhil::mcap
