// finhil::hil_io — candump log format.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "finhil/hil_io/candump_log.hpp"

using namespace finhil::hil_io;

TEST(Candump, FormatMatchesCanUtils) {
  char buf[160];
  CanFrame f;
  f.id = 0x181;
  f.dlc = 3;
  f.data[0] = 0xDE;
  f.data[1] = 0xAD;
  f.data[2] = 0x0F;
  ASSERT_GT(format_can_frame(f, buf, sizeof buf), 0U);
  EXPECT_STREQ(buf, "181#DEAD0F");
  f.extended = true;
  f.id = 0x1ABCDE;
  format_can_frame(f, buf, sizeof buf);
  EXPECT_STREQ(buf, "001ABCDE#DEAD0F");
  CanFrame r;
  r.id = 0x701;
  r.remote = true;
  format_can_frame(r, buf, sizeof buf);
  EXPECT_STREQ(buf, "701#R");
  r.dlc = 1;
  format_can_frame(r, buf, sizeof buf);
  EXPECT_STREQ(buf, "701#R1");
  CanFrame fd;
  fd.id = 0x123;
  fd.fd = true;
  fd.brs = true;
  fd.dlc = 2;
  fd.data[0] = 1;
  fd.data[1] = 2;
  format_can_frame(fd, buf, sizeof buf);
  EXPECT_STREQ(buf, "123##10102");
  CanFrame z;
  z.id = 0x080;
  format_can_frame(z, buf, sizeof buf);
  EXPECT_STREQ(buf, "080#");
}

TEST(Candump, ParseRoundTripAndErrors) {
  for (const char* s : {"181#DEAD0F", "001ABCDE#0102030405060708", "701#R", "701#R1", "123##10102", "080#"}) {
    const auto f = parse_can_frame(s);
    ASSERT_TRUE(f.has_value()) << s;
    char buf[160];
    format_can_frame(*f, buf, sizeof buf);
    EXPECT_STREQ(buf, s);
  }
  EXPECT_TRUE(parse_can_frame("123#11.22.33").has_value());
  EXPECT_EQ(parse_can_frame("123#11.22.33")->dlc, 3);
  for (const char* bad : {"", "#11", "12#11", "800#11", "123#1", "123#112233445566778899", "12G#00", "123#R9", "123##"}) {
    EXPECT_FALSE(parse_can_frame(bad).has_value()) << bad;
  }
  const auto rec = parse_candump_line("(1765600000.123456) can0 181#0102");
  ASSERT_TRUE(rec.has_value());
  EXPECT_EQ(rec->interface_name, "can0");
  EXPECT_EQ(rec->frame.timestamp_ns, 1765600000123456000LL);
  EXPECT_EQ(rec->frame.dlc, 2);
  EXPECT_TRUE(parse_candump_line("(0.5) vcan0 123#00 R").has_value());  // python-can writes " R"/" T"
  EXPECT_FALSE(parse_candump_line("1765600000.123456 can0 181#0102").has_value());
}

TEST(Candump, WriterReaderRoundTrip) {
  const std::string path = ::testing::TempDir() + "/finhil_candump_test.log";
  {
    CandumpLogWriter w(path, "fin0");
    for (int i = 0; i < 100; ++i) {
      CanFrame f;
      f.id = static_cast<std::uint32_t>(0x100 + i);
      f.dlc = static_cast<std::uint8_t>(i % 9);
      for (int k = 0; k < f.dlc; ++k) f.data[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(i + k);
      f.timestamp_ns = 1765600000000000000LL + i * 1001000LL;
      ASSERT_TRUE(w.write(f));
    }
    EXPECT_EQ(w.lines(), 100U);
  }
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first, "(1765600000.000000) fin0 100#");
  CandumpLogReader r(path);
  int n = 0;
  while (auto rec = r.next()) {
    EXPECT_EQ(rec->frame.id, static_cast<std::uint32_t>(0x100 + n));
    EXPECT_EQ(rec->frame.timestamp_ns, 1765600000000000000LL + n * 1001000LL);
    EXPECT_EQ(rec->interface_name, "fin0");
    ++n;
  }
  EXPECT_EQ(n, 100);
  EXPECT_EQ(r.malformed_lines(), 0U);
  EXPECT_THROW(CandumpLogReader("/nonexistent/dir/x.log"), std::runtime_error);
  std::remove(path.c_str());
}
