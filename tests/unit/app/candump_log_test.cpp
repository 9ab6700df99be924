#include "vehicle/candump_log.hpp"

#include <gtest/gtest.h>

#include "vehicle/codec.hpp"

namespace forklift::vehicle {
namespace {

TEST(CandumpLog, ParsesBothFormats) {
  auto a = parse_candump_line("(1700000000.250000) vcan0 103#0102030405060708\n");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->id, 0x103U);
  EXPECT_EQ(a->len, 8);
  EXPECT_EQ(a->data[0], 0x01);
  EXPECT_EQ(a->data[7], 0x08);
  EXPECT_DOUBLE_EQ(a->stamp_s, 1700000000.25);
  auto b = parse_candump_line("  vcan0  220   [3]  0A 0B FF");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->id, 0x220U);
  EXPECT_EQ(b->len, 3);
  EXPECT_EQ(b->data[2], 0xFF);
  EXPECT_FALSE(parse_candump_line("garbage"));
  EXPECT_FALSE(parse_candump_line("(1.0) vcan0 10X#00"));
  EXPECT_FALSE(parse_candump_line("  vcan0  220   [4]  0A 0B FF"));  // DLC disagrees
}

// Found by fuzz_candump: ids wider than their format, and stamps that are not times.
TEST(CandumpLog, IdsBeyondTheirWidthAndStampsThatAreNotTimesAreNotFrames) {
  EXPECT_FALSE(parse_candump_line("(1.0) vcan0 24691356#ADBDEF"));  // > 29 bits
  EXPECT_FALSE(parse_candump_line("(1.0) vcan0 FFF#00"));           // > 11 bits
  EXPECT_FALSE(parse_candump_line("  vcan0  800   [1]  00"));
  const auto extended = parse_candump_line("(1.0) vcan0 1FFFFFFF#00");
  ASSERT_TRUE(extended);
  EXPECT_TRUE(extended->extended);
  EXPECT_EQ(extended->id, 0x1FFFFFFFU);
  EXPECT_TRUE(parse_candump_line("(1.0) vcan0 7FF#00"));
  EXPECT_FALSE(parse_candump_line("(inf) vcan0 100#00"));
  EXPECT_FALSE(parse_candump_line("(1.0x) vcan0 100#00"));
  EXPECT_FALSE(parse_candump_line("(1.0 vcan0 100#00"));
  EXPECT_FALSE(parse_candump_line("() vcan0 100#00"));
}

TEST(CandumpLog, CleanStreamAndEachFault) {
  ControllerHeartbeat hb;
  hb.enable = true;
  StreamChecker good;
  for (int i = 0; i < 40; ++i) good.add(encode(hb, static_cast<std::uint8_t>(i & 0xF)));
  EXPECT_TRUE(good.result().clean());
  EXPECT_EQ(good.result().by_id.at(ControllerHeartbeat::kId).frames, 40U);

  StreamChecker faults;
  faults.add(encode(hb, 0));
  faults.add(encode(hb, 1));
  faults.add(encode(hb, 1));  // repeated
  faults.add(encode(hb, 4));  // 2 and 3 missing
  hal::CanFrame bad = encode(hb, 5);
  bad.data[0] ^= 0x01;  // CRC no longer matches
  faults.add(bad);
  hal::CanFrame foreign;
  foreign.id = 0x7FF;
  foreign.len = 1;
  faults.add(foreign);
  const IdCheck& check = faults.result().by_id.at(ControllerHeartbeat::kId);
  EXPECT_FALSE(faults.result().clean());
  EXPECT_EQ(check.repeated_counter, 1U);
  EXPECT_EQ(check.counter_jumps, 2U);
  EXPECT_EQ(check.bad_crc, 1U);
  EXPECT_EQ(faults.result().foreign_frames, 1U);
}

}  // namespace
}  // namespace forklift::vehicle
