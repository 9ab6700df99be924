#include "vehicle/crc8.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <string_view>

#include "vehicle/codec.hpp"

namespace forklift::vehicle {
namespace {

std::span<const std::uint8_t> bytes(std::string_view text) {
  return {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
}

// The catalogue's check value, at compile time and at run time, table and bitwise.
constexpr std::array<std::uint8_t, 9> kCheckInput{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
static_assert(crc8_sae_j1850(kCheckInput) == 0x4B);

TEST(Crc8, PublishedCheckValue) {
  EXPECT_EQ(crc8_sae_j1850(bytes("123456789")), 0x4B);
  EXPECT_EQ(crc8_sae_j1850_bitwise(bytes("123456789")), 0x4B);
}

TEST(Crc8, EmptyInputIsInitXorOut) {
  // No bytes: the register stays at init 0xFF, then xorout 0xFF gives 0x00.
  EXPECT_EQ(crc8_sae_j1850({}), 0x00);
}

TEST(Crc8, SingleBytesWorkedByHand) {
  // 0x00: register 0xFF ^ 0x00 = 0xFF. Eight shifts, xoring 0x1D whenever the top bit falls out:
  // FF->E3->DB->AB->4B->96->31->62->C4; C4 ^ FF = 0x3B.
  const std::array<std::uint8_t, 1> zero{0x00};
  EXPECT_EQ(crc8_sae_j1850(zero), 0x3B);
  // 0xFF: register 0xFF ^ 0xFF = 0x00 stays 0x00 through the shifts; 0x00 ^ 0xFF = 0xFF.
  const std::array<std::uint8_t, 1> ones{0xFF};
  EXPECT_EQ(crc8_sae_j1850(ones), 0xFF);
}

TEST(Crc8, TableMatchesBitwiseForEveryByteAndPairs) {
  for (unsigned a = 0; a < 256; ++a) {
    const std::array<std::uint8_t, 1> one{static_cast<std::uint8_t>(a)};
    ASSERT_EQ(crc8_sae_j1850(one), crc8_sae_j1850_bitwise(one)) << a;
    for (unsigned b = 0; b < 256; b += 17) {
      const std::array<std::uint8_t, 2> two{static_cast<std::uint8_t>(a),
                                            static_cast<std::uint8_t>(b)};
      ASSERT_EQ(crc8_sae_j1850(two), crc8_sae_j1850_bitwise(two)) << a << "," << b;
    }
  }
}

TEST(Crc8, FrameCrcCoversIdLowHighThenSevenDataBytes) {
  // SteeringCmd 0x100, payload 01 74 14 00 00 00 05: the CRC input is 00 01 01 74 14 00 00 00 05.
  hal::CanFrame frame;
  frame.id = 0x100;
  frame.len = 8;
  frame.data = {0x01, 0x74, 0x14, 0x00, 0x00, 0x00, 0x05, 0x00};
  const std::array<std::uint8_t, 9> input{0x00, 0x01, 0x01, 0x74, 0x14, 0x00, 0x00, 0x00, 0x05};
  EXPECT_EQ(frame_crc(frame), crc8_sae_j1850_bitwise(input));
  EXPECT_EQ(frame_crc(frame), 0x25);
  // The CRC byte itself is not part of the input.
  frame.data[7] = 0xAA;
  EXPECT_EQ(frame_crc(frame), 0x25);
  // MastReport 0x210: id bytes 10 02.
  frame.id = 0x210;
  frame.data = {0xD2, 0x04, 0xF4, 0x01, 0x64, 0x00, 0x04, 0x00};
  const std::array<std::uint8_t, 9> mast{0x10, 0x02, 0xD2, 0x04, 0xF4, 0x01, 0x64, 0x00, 0x04};
  EXPECT_EQ(frame_crc(frame), crc8_sae_j1850_bitwise(mast));
  EXPECT_EQ(frame_crc(frame), 0x3C);
}

}  // namespace
}  // namespace forklift::vehicle
