#pragma once
// An MCAP reader for the tests, written from the spec independently of the writer's helpers: parse() walks every
// record back and checks the magic, the data-section / chunk / summary CRCs, the summary offsets, the chunk index,
// the message indexes and the statistics; any inconsistency throws std::runtime_error. (Test code: not installed.)
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "finhil/mcap/writer.hpp"

#if FINHIL_MCAP_HAVE_ZSTD
#include <zstd.h>
#endif

namespace finhil::mcap::test {

using Op = finhil::mcap::Op;
using Bytes = std::vector<std::uint8_t>;

struct Cursor {
  const Bytes& b;
  std::size_t p;
  std::size_t end;
  void need(std::size_t n) const {
    if (p + n > end) throw std::runtime_error("truncated at " + std::to_string(p));
  }
  std::uint64_t le(int n) {
    need(static_cast<std::size_t>(n));
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(b[p + static_cast<std::size_t>(i)]) << (8 * i);
    p += static_cast<std::size_t>(n);
    return v;
  }
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::string str() {
    const std::uint32_t n = u32();
    need(n);
    std::string s(reinterpret_cast<const char*>(b.data() + p), n);
    p += n;
    return s;
  }
};

struct Record {
  Op op;
  std::size_t start;    // offset of the opcode
  std::size_t content;  // offset of the content
  std::size_t length;   // content length
  std::size_t end() const { return content + length; }
};

inline Record read_record(const Bytes& b, std::size_t at, std::size_t end) {
  Cursor c{b, at, end};
  const auto op = static_cast<Op>(c.u8());
  const std::uint64_t len = c.u64();
  c.need(static_cast<std::size_t>(len));
  return Record{op, at, c.p, static_cast<std::size_t>(len)};
}

struct Msg {
  std::uint16_t channel;
  std::uint32_t sequence;
  std::uint64_t log_time, publish_time;
  Bytes data;
  bool operator==(const Msg&) const = default;
};

struct Channel {
  std::uint16_t id, schema_id;
  std::string topic, encoding;
  std::map<std::string, std::string> metadata;
};

// What the reader found; every inconsistency throws.
struct Parsed {
  std::vector<Msg> messages;             // in file order
  std::map<std::uint16_t, Channel> channels;
  std::map<std::uint16_t, std::string> schema_names;
  std::size_t chunks = 0, chunk_indexes = 0, message_indexes = 0;
  std::uint64_t stat_messages = 0, stat_start = 0, stat_end = 0;
  std::uint32_t stat_chunks = 0;
  std::map<std::uint16_t, std::uint64_t> stat_counts;
  std::map<Op, std::size_t> summary_groups;  // opcode → records in its group
};

inline std::uint32_t crc_of(const Bytes& b, std::size_t from, std::size_t to) {
  return finhil::mcap::crc32(std::span<const std::uint8_t>(b.data() + from, to - from));
}

inline Msg parse_message(const Bytes& b, const Record& r) {
  Cursor c{b, r.content, r.end()};
  Msg m{};
  m.channel = c.u16();
  m.sequence = c.u32();
  m.log_time = c.u64();
  m.publish_time = c.u64();
  m.data.assign(b.begin() + static_cast<std::ptrdiff_t>(c.p), b.begin() + static_cast<std::ptrdiff_t>(r.end()));
  return m;
}

// The reader's walk in stages: magic and header, the data section (schemas, channels, chunks with their
// message indexes, DataEnd), the summary (grouped by opcode, chunk indexes against the chunks seen, statistics)
// and the summary offsets.
class TestReader {
 public:
  explicit TestReader(const Bytes& b) : b_(b) {}

  Parsed parse() {
    if (b_.size() < 16 || std::memcmp(b_.data(), finhil::mcap::kMagic, 8) != 0)
      throw std::runtime_error("no leading magic");
    if (std::memcmp(b_.data() + b_.size() - 8, finhil::mcap::kMagic, 8) != 0)
      throw std::runtime_error("no trailing magic");
    end_ = b_.size() - 8;
    std::size_t p = 8;
    const Record h = read_record(b_, p, end_);
    if (h.op != Op::kHeader) throw std::runtime_error("first record is not a Header");
    data_section(h.end());
    footer();
    summary();
    summary_offsets();
    if (ci_seen_ != seen_.size()) throw std::runtime_error("a chunk without a chunk index");
    return std::move(out_);
  }

 private:
  struct ChunkSeen {
    std::size_t start, length;
    std::map<std::uint16_t, std::size_t> index_offsets;
    std::size_t index_length = 0;
    std::uint64_t t0, t1;
    std::string compression = {};
    std::uint64_t compressed_size = 0, uncompressed_size = 0;
  };
  using IndexEntries = std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>>;

  const Bytes& b_;
  Parsed out_;
  std::vector<ChunkSeen> seen_;
  std::size_t end_ = 0, data_end_at_ = 0, footer_ = 0, summary_start_ = 0, summary_offset_start_ = 0, ci_seen_ = 0;
  std::map<Op, std::pair<std::size_t, std::size_t>> group_extent_;  // opcode → [first, end)

  void data_section(std::size_t p) {
    for (;;) {
      const Record r = read_record(b_, p, end_);
      p = r.end();
      Cursor c{b_, r.content, r.end()};
      if (r.op == Op::kDataEnd) {
        if (c.u32() != crc_of(b_, 0, r.start)) throw std::runtime_error("data section CRC mismatch");
        data_end_at_ = p;
        return;
      }
      if (r.op == Op::kSchema) {
        const std::uint16_t id = c.u16();
        out_.schema_names[id] = c.str();
      } else if (r.op == Op::kChannel) {
        channel(c);
      } else if (r.op == Op::kChunk) {
        p = chunk(r, c, p);
      } else {
        throw std::runtime_error("unexpected record in the data section");
      }
    }
  }

  void channel(Cursor& c) {
    Channel ch;
    ch.id = c.u16();
    ch.schema_id = c.u16();
    ch.topic = c.str();
    ch.encoding = c.str();
    const std::uint32_t mlen = c.u32();
    Cursor m{b_, c.p, c.p + mlen};
    while (m.p < m.end) {
      std::string k = m.str();
      ch.metadata[k] = m.str();
    }
    if (ch.schema_id && !out_.schema_names.count(ch.schema_id)) throw std::runtime_error("channel before its schema");
    out_.channels[ch.id] = ch;
  }

  // A chunk, its messages and the message indexes after it; returns the position after them.
  std::size_t chunk(const Record& r, Cursor& c, std::size_t p) {
    ++out_.chunks;
    ChunkSeen cs{r.start, r.end() - r.start, {}, 0, c.u64(), c.u64()};
    const std::uint64_t usize = c.u64();
    const std::uint32_t ucrc = c.u32();
    cs.compression = c.str();
    const std::uint64_t rlen = c.u64();
    if (c.p + rlen != r.end()) throw std::runtime_error("chunk sizes");
    cs.compressed_size = rlen;
    cs.uncompressed_size = usize;
    const Bytes plain = decompress(cs.compression, c.p, rlen, usize);
    if (ucrc != crc_of(plain, 0, plain.size())) throw std::runtime_error("chunk CRC mismatch");
    IndexEntries expect_index;
    for (std::size_t q = 0; q < plain.size();) {
      const Record inner = read_record(plain, q, plain.size());
      if (inner.op != Op::kMessage) throw std::runtime_error("unexpected record in chunk");
      Msg m = parse_message(plain, inner);
      if (!out_.channels.count(m.channel)) throw std::runtime_error("message before its channel");
      if (m.log_time < cs.t0 || m.log_time > cs.t1) throw std::runtime_error("chunk time range");
      expect_index[m.channel].emplace_back(m.log_time, q);
      out_.messages.push_back(std::move(m));
      q = inner.end();
    }
    p = message_indexes(p, expect_index, cs);
    seen_.push_back(cs);
    return p;
  }

  [[nodiscard]] Bytes decompress(const std::string& compression, std::size_t at, std::uint64_t rlen,
                                 std::uint64_t usize) const {
    Bytes plain;  // the uncompressed records
    if (compression.empty()) {
      if (rlen != usize) throw std::runtime_error("uncompressed chunk: sizes differ");
      plain.assign(b_.begin() + static_cast<std::ptrdiff_t>(at), b_.begin() + static_cast<std::ptrdiff_t>(at + rlen));
    } else if (compression == "zstd") {
#if FINHIL_MCAP_HAVE_ZSTD
      plain.resize(usize);
      const std::size_t n = ZSTD_decompress(plain.data(), plain.size(), b_.data() + at, rlen);
      if (ZSTD_isError(n) || n != usize) throw std::runtime_error("zstd chunk does not decompress to its size");
#else
      throw std::runtime_error("zstd chunk, reader built without zstd");
#endif
    } else {
      throw std::runtime_error("unknown compression " + compression);
    }
    return plain;
  }

  // MessageIndex records follow the chunk: one per channel with messages in it.
  std::size_t message_indexes(std::size_t p, IndexEntries& expect_index, ChunkSeen& cs) {
    const std::size_t idx_start = p;
    while (p < end_ && read_record(b_, p, end_).op == Op::kMessageIndex) {
      const Record mi = read_record(b_, p, end_);
      Cursor m{b_, mi.content, mi.end()};
      const std::uint16_t ch = m.u16();
      const std::uint32_t n = m.u32();
      std::vector<std::pair<std::uint64_t, std::uint64_t>> got;
      for (std::uint32_t k = 0; k < n / 16; ++k) {
        const std::uint64_t t = m.u64();
        got.emplace_back(t, m.u64());
      }
      if (got != expect_index[ch]) throw std::runtime_error("message index of channel " + std::to_string(ch));
      expect_index.erase(ch);
      cs.index_offsets[ch] = mi.start;
      ++out_.message_indexes;
      p = mi.end();
    }
    if (!expect_index.empty()) throw std::runtime_error("channel without a message index");
    cs.index_length = p - idx_start;
    return p;
  }

  void footer() {
    footer_ = end_ - (1 + 8 + 20);
    Cursor f{b_, footer_, end_};
    if (static_cast<Op>(f.u8()) != Op::kFooter || f.u64() != 20) throw std::runtime_error("bad footer");
    summary_start_ = f.u64();
    summary_offset_start_ = f.u64();
    const std::uint32_t summary_crc = f.u32();
    if (summary_start_ != data_end_at_) throw std::runtime_error("summary does not start after DataEnd");
    if (summary_crc != crc_of(b_, summary_start_, footer_ + 1 + 8 + 16)) throw std::runtime_error("summary CRC mismatch");
  }

  void summary() {
    for (std::size_t q = summary_start_; q < summary_offset_start_;) {
      const Record r = read_record(b_, q, summary_offset_start_);
      auto [it, fresh] = group_extent_.try_emplace(r.op, r.start, r.end());
      if (!fresh) {
        if (it->second.second != r.start) throw std::runtime_error("summary records not grouped by opcode");
        it->second.second = r.end();
      }
      ++out_.summary_groups[r.op];
      Cursor c{b_, r.content, r.end()};
      if (r.op == Op::kChunkIndex) {
        chunk_index(c);
      } else if (r.op == Op::kStatistics) {
        statistics(c);
      } else if (r.op != Op::kSchema && r.op != Op::kChannel) {
        throw std::runtime_error("unexpected record in the summary");
      }
      q = r.end();
    }
  }

  void chunk_index(Cursor& c) {
    if (ci_seen_ >= seen_.size()) throw std::runtime_error("more chunk indexes than chunks");
    const ChunkSeen& cs = seen_[ci_seen_++];
    const std::uint64_t t0 = c.u64(), t1 = c.u64(), off = c.u64(), len = c.u64();
    if (t0 != cs.t0 || t1 != cs.t1 || off != cs.start || len != cs.length) throw std::runtime_error("chunk index");
    const std::uint32_t mlen = c.u32();
    std::map<std::uint16_t, std::size_t> offs;
    for (std::uint32_t k = 0; k < mlen / 10; ++k) {
      const std::uint16_t ch = c.u16();
      offs[ch] = static_cast<std::size_t>(c.u64());
    }
    if (offs != cs.index_offsets || c.u64() != cs.index_length) throw std::runtime_error("chunk index offsets");
    if (c.str() != cs.compression) throw std::runtime_error("chunk index compression");
    const std::uint64_t csize = c.u64(), usize = c.u64();
    if (csize != cs.compressed_size || usize != cs.uncompressed_size) throw std::runtime_error("chunk index sizes");
    ++out_.chunk_indexes;
  }

  void statistics(Cursor& c) {
    out_.stat_messages = c.u64();
    if (c.u16() != out_.schema_names.size() || c.u32() != out_.channels.size()) throw std::runtime_error("stat counts");
    c.u32();
    c.u32();
    out_.stat_chunks = c.u32();
    out_.stat_start = c.u64();
    out_.stat_end = c.u64();
    const std::uint32_t mlen = c.u32();
    for (std::uint32_t k = 0; k < mlen / 10; ++k) {
      const std::uint16_t ch = c.u16();
      out_.stat_counts[ch] = c.u64();
    }
  }

  // Summary offsets: one per group, exactly its extent.
  void summary_offsets() const {
    std::size_t offsets = 0;
    for (std::size_t q = summary_offset_start_; q < footer_;) {
      const Record r = read_record(b_, q, footer_);
      if (r.op != Op::kSummaryOffset) throw std::runtime_error("not a summary offset");
      Cursor c{b_, r.content, r.end()};
      const auto op = static_cast<Op>(c.u8());
      const std::uint64_t start = c.u64(), len = c.u64();
      auto it = group_extent_.find(op);
      if (it == group_extent_.end() || it->second.first != start || it->second.second - start != len)
        throw std::runtime_error("summary offset of opcode " + std::to_string(static_cast<int>(op)));
      ++offsets;
      q = r.end();
    }
    if (offsets != group_extent_.size()) throw std::runtime_error("a summary group without its offset");
  }
};

inline Parsed parse(const Bytes& b) { return TestReader(b).parse(); }

inline Bytes to_bytes(const std::string& s) { return Bytes(s.begin(), s.end()); }

}  // namespace finhil::mcap::test
