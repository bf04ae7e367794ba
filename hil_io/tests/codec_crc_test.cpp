// CRC-8 SAE J1850 and the AUTOSAR E2E profile 1 CRC.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "finhil/hil_io/crc8.hpp"
#include "finhil/hil_io/e2e.hpp"

namespace finhil::hil_io {
namespace {

// Bit-by-bit reference (independent of the table), MSB first, poly 0x1D.
std::uint8_t crc_bitwise(std::uint8_t reg, const std::vector<std::uint8_t>& bytes) {
  for (std::uint8_t b : bytes) {
    reg = static_cast<std::uint8_t>(reg ^ b);
    for (int i = 0; i < 8; ++i) reg = static_cast<std::uint8_t>((reg & 0x80) ? (reg << 1) ^ 0x1D : (reg << 1));
  }
  return reg;
}

TEST(Crc8J1850, CheckValueOf123456789Is0x4B) {
  const std::array<std::uint8_t, 9> in{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(crc8_j1850(in), 0x4B);
}

TEST(Crc8J1850, MagicCheckIs0xC4) {
  // Running the register (init 0xFF, before the final XOR) over data + CRC leaves the residue 0xC4
  // (AUTOSAR "magic check"), whatever the data.
  std::mt19937 rng(3);
  for (int n = 0; n < 50; ++n) {
    std::vector<std::uint8_t> in(1 + rng() % 12);
    for (auto& b : in) b = static_cast<std::uint8_t>(rng());
    in.push_back(crc8_j1850(in));
    EXPECT_EQ(crc8_j1850_update(0xFF, in), 0xC4);
  }
}

TEST(Crc8J1850, AutosarVectorsFromTheCrcLibrarySpec) {
  // SWS_Crc 8-bit SAE J1850 example table.
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 4>{0x00, 0x00, 0x00, 0x00}), 0x59);
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 3>{0xF2, 0x01, 0x83}), 0x37);
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 4>{0x0F, 0xAA, 0x00, 0x55}), 0x79);
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 4>{0x00, 0xFF, 0x55, 0x11}), 0xB8);
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 9>{0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}), 0xCB);
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 3>{0x92, 0x6B, 0x55}), 0x8C);
  EXPECT_EQ(crc8_j1850(std::array<std::uint8_t, 4>{0xFF, 0xFF, 0xFF, 0xFF}), 0x74);
}

TEST(Crc8J1850, TableEqualsBitwiseReferenceOnRandomData) {
  std::mt19937 rng(42);
  for (int n = 0; n < 500; ++n) {
    std::vector<std::uint8_t> v(static_cast<std::size_t>(rng() % 40));
    for (auto& b : v) b = static_cast<std::uint8_t>(rng());
    EXPECT_EQ(crc8_j1850(v), static_cast<std::uint8_t>(crc_bitwise(0xFF, v) ^ 0xFF));
  }
}

TEST(Crc8J1850, AutosarChainedCallsEqualOneCall) {
  const std::array<std::uint8_t, 9> in{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  const std::uint8_t a = crc8_j1850_autosar(std::span(in).first(4), 0, true);
  EXPECT_EQ(crc8_j1850_autosar(std::span(in).subspan(4), a, false), 0x4B);
}

TEST(E2eP01Crc, IsJ1850PolyWithZeroInitAndNoXorOverDataIdThenPayloadWithoutByte0) {
  std::mt19937 rng(7);
  for (int n = 0; n < 300; ++n) {
    std::array<std::uint8_t, 8> p{};
    for (auto& b : p) b = static_cast<std::uint8_t>(rng());
    const auto id = static_cast<std::uint16_t>(rng());
    std::vector<std::uint8_t> seq{static_cast<std::uint8_t>(id & 0xFF), static_cast<std::uint8_t>(id >> 8)};
    seq.insert(seq.end(), p.begin() + 1, p.end());
    EXPECT_EQ(e2e_p01_crc(id, p), crc_bitwise(0x00, seq));
    // Byte 0 (the CRC slot) does not influence the CRC.
    auto q = p;
    q[0] = static_cast<std::uint8_t>(q[0] ^ 0xA5);
    EXPECT_EQ(e2e_p01_crc(id, q), e2e_p01_crc(id, p));
  }
}

TEST(E2eP01Crc, DataIdIsPartOfTheCrc) {
  const std::array<std::uint8_t, 8> p{0, 3, 1, 2, 3, 4, 5, 6};
  EXPECT_NE(e2e_p01_crc(0xF181, p), e2e_p01_crc(0xF281, p));
  EXPECT_NE(e2e_p01_crc(0xF181, p), e2e_p01_crc(0x81F1, p));  // byte order of the data ID matters
}

TEST(E2eP01Protect, WritesCounterLowNibbleKeepsHighNibbleAndCrcVerifies) {
  std::array<std::uint8_t, 8> p{0, 0xA0, 1, 2, 3, 4, 5, 6};
  e2e_p01_protect(0xF181, 9, p);
  EXPECT_EQ(p[1], 0xA9);
  EXPECT_EQ(p[0], e2e_p01_crc(0xF181, p));
  e2e_p01_protect(0xF181, 15, p);  // counter taken mod 15
  EXPECT_EQ(p[1] & 0x0F, 0);
}

TEST(E2eP01Crc, SingleBitErrorsAreAllDetected) {
  std::array<std::uint8_t, 8> p{0, 4, 0x10, 0x20, 0x30, 0x40, 0x50, 0x60};
  e2e_p01_protect(0xF281, 4, p);
  for (std::size_t bit = 0; bit < 64; ++bit) {
    auto q = p;
    q[bit / 8] = static_cast<std::uint8_t>(q[bit / 8] ^ (1U << (bit % 8)));
    EXPECT_NE(q[0], e2e_p01_crc(0xF281, q)) << "bit " << bit;
  }
}

}  // namespace
}  // namespace finhil::hil_io
