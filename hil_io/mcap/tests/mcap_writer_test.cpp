// finhil::mcap writer: the test reader (mcap_test_reader.hpp, written from the spec) parses every record back and
// checks the magic, the data-section / chunk / summary CRCs, the summary offsets, the chunk index, the message
// indexes and the statistics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <sstream>
#include <stdexcept>

#include "finhil/mcap/writer.hpp"
#include "mcap_test_reader.hpp"

namespace {

using namespace finhil::mcap::test;  // NOLINT: the test reader
using finhil::mcap::Op;

TEST(McapCrc, KnownVector) {
  const std::string s = "123456789";
  EXPECT_EQ(finhil::mcap::crc32(to_bytes(s)), 0xCBF43926U);
  // Continuing a CRC equals the CRC of the concatenation.
  const Bytes a = to_bytes("1234"), b = to_bytes("56789");
  EXPECT_EQ(finhil::mcap::crc32(b, finhil::mcap::crc32(a)), 0xCBF43926U);
}

void round_trip(finhil::mcap::Compression compression) {
  std::mt19937_64 rng(20261217);
  std::ostringstream os;
  finhil::mcap::WriterOptions o;
  o.chunk_size = 4096;  // many chunks
  o.compression = compression;
  finhil::mcap::Writer w(os, o);
  const auto s1 = w.add_schema("finhil::msg::TruthSample", "omgidl", "module finhil { };");
  const auto s2 = w.add_schema("can.Frame", "jsonschema", R"({"type":"object"})");
  const std::uint16_t ch[3] = {w.add_channel(s1, "/truth", "cdr", {{"unit", "SI"}}),
                               w.add_channel(s2, "/can/frames", "json"), w.add_channel(0, "/raw", "")};
  std::vector<Msg> written;
  std::vector<std::uint32_t> seq(4, 0);
  std::uint64_t t = 1'000'000;
  for (int i = 0; i < 3000; ++i) {
    const std::uint16_t c = ch[rng() % 3];
    Bytes data(rng() % 200);
    for (auto& x : data) x = static_cast<std::uint8_t>(rng());
    t += rng() % 1000;
    const std::uint64_t pub = t + rng() % 50;
    w.write(c, t, pub, data);
    written.push_back(Msg{c, seq[c]++, t, pub, data});
  }
  w.close();
  const std::string s = os.str();
  EXPECT_EQ(w.bytes_written(), s.size());
  const Parsed p = parse(to_bytes(s));
  EXPECT_EQ(p.messages, written);
  EXPECT_GT(p.chunks, 10U);
  EXPECT_EQ(p.chunk_indexes, p.chunks);
  EXPECT_EQ(p.stat_chunks, p.chunks);
  EXPECT_EQ(p.stat_messages, written.size());
  EXPECT_EQ(p.stat_start, written.front().log_time);
  EXPECT_EQ(p.stat_end, written.back().log_time);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(p.stat_counts.at(ch[k]), seq[ch[k]]);
  EXPECT_EQ(p.channels.at(ch[0]).metadata.at("unit"), "SI");
  EXPECT_EQ(p.channels.at(ch[1]).topic, "/can/frames");
  EXPECT_EQ(p.schema_names.at(s1), "finhil::msg::TruthSample");
  EXPECT_EQ(p.summary_groups.at(Op::kSchema), 2U);
  EXPECT_EQ(p.summary_groups.at(Op::kChannel), 3U);
  EXPECT_EQ(p.summary_groups.at(Op::kStatistics), 1U);
}

// Bit-by-bit CRC-32 (the definition), against the writer's table-driven one.
std::uint32_t crc_bitwise(const Bytes& b) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (std::uint8_t x : b) {
    c ^= x;
    for (int k = 0; k < 8; ++k) c = (c & 1U) ? 0xEDB88320U ^ (c >> 1) : c >> 1;
  }
  return ~c;
}

TEST(McapCrc, MatchesTheBitwiseDefinition) {
  std::mt19937 rng(7);
  for (std::size_t n : {0U, 1U, 7U, 8U, 9U, 15U, 16U, 17U, 31U, 1000U, 65537U}) {
    Bytes b(n);
    for (auto& x : b) x = static_cast<std::uint8_t>(rng());
    EXPECT_EQ(finhil::mcap::crc32(b), crc_bitwise(b)) << n << " bytes";
  }
}

TEST(McapWriter, RoundTripManyChunksSeeded) { round_trip(finhil::mcap::Compression::kNone); }

TEST(McapWriter, RoundTripZstdChunks) {
  if (!finhil::mcap::zstd_available()) GTEST_SKIP() << "built without libzstd";
  round_trip(finhil::mcap::Compression::kZstd);
}

TEST(McapWriter, ZstdShrinksRedundantData) {
  if (!finhil::mcap::zstd_available()) GTEST_SKIP() << "built without libzstd";
  std::size_t size[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    std::ostringstream os;
    finhil::mcap::WriterOptions o;
    o.compression = k ? finhil::mcap::Compression::kZstd : finhil::mcap::Compression::kNone;
    finhil::mcap::Writer w(os, o);
    const auto c = w.add_channel(0, "/row", "json");
    for (std::uint64_t i = 0; i < 2000; ++i)
      w.write(c, i * 1000000, i * 1000000, std::string_view(R"({"t_s":0.001,"u_c_V":1.25,"theta_m_rad":0.5})"));
    w.close();
    EXPECT_EQ(parse(to_bytes(os.str())).messages.size(), 2000U);
    size[k] = os.str().size();
  }
  EXPECT_LT(size[1] * 3, size[0]);  // the message indexes (16 bytes a message) stay uncompressed
}

TEST(McapWriter, OutOfOrderTimesStayIndexed) {
  std::ostringstream os;
  finhil::mcap::Writer w(os);
  const auto c = w.add_channel(0, "/x", "json");
  for (std::uint64_t t : {50U, 10U, 30U}) w.write(c, t, t, std::string_view("{}"));
  w.close();
  const Parsed p = parse(to_bytes(os.str()));
  ASSERT_EQ(p.messages.size(), 3U);
  EXPECT_EQ(p.stat_start, 10U);
  EXPECT_EQ(p.stat_end, 50U);
  EXPECT_EQ(p.chunks, 1U);
}

TEST(McapWriter, EmptyFileIsValid) {
  std::ostringstream os;
  finhil::mcap::Writer w(os);
  w.close();
  const Parsed p = parse(to_bytes(os.str()));
  EXPECT_TRUE(p.messages.empty());
  EXPECT_EQ(p.chunks, 0U);
  EXPECT_EQ(p.stat_messages, 0U);
}

TEST(McapWriter, ReaderDetectsCorruption) {
  std::ostringstream os;
  finhil::mcap::Writer w(os);
  const auto c = w.add_channel(0, "/x", "json");
  w.write(c, 1, 1, std::string_view(R"({"a":1})"));
  w.close();
  Bytes b = to_bytes(os.str());
  ASSERT_NO_THROW(parse(b));
  const std::string needle = "\"a";
  const auto pos = std::search(b.begin(), b.end(), needle.begin(), needle.end());
  ASSERT_NE(pos, b.end());
  *(pos + 1) = 'b';  // one payload byte: chunk CRC and data CRC no longer match
  EXPECT_THROW(parse(b), std::runtime_error);
}

TEST(McapWriter, RejectsUnknownIds) {
  std::ostringstream os;
  finhil::mcap::Writer w(os);
  EXPECT_THROW(w.add_channel(3, "/x", "json"), std::invalid_argument);
  EXPECT_THROW(w.write(1, 0, 0, std::string_view("x")), std::invalid_argument);
  EXPECT_THROW(finhil::mcap::Writer(os, finhil::mcap::WriterOptions{"", "x", 0}), std::invalid_argument);
}

}  // namespace
