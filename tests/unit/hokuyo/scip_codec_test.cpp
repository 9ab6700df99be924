#include "hokuyo/scip_codec.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>

namespace forklift::hokuyo::scip {
namespace {

std::string encoded(std::uint32_t value, std::size_t width) {
  std::string s(width, '?');
  EXPECT_TRUE(encode_value(value, {s.data(), s.size()}));
  return s;
}

TEST(ScipChecksum, GoldenVectors) {
  EXPECT_EQ(checksum("00"), 'P');
  EXPECT_EQ(checksum("99"), 'b');
  EXPECT_EQ(checksum("02"), 'R');
  EXPECT_EQ(checksum("0E"), 'e');
  EXPECT_EQ(checksum("Hokuyo"), 'o');
  EXPECT_EQ(checksum("DMIN:23"), '7');
  EXPECT_EQ(checksum("MODL:UTM-30LX-EW"), 'I');
  EXPECT_EQ(checksum("m2@0"), '?');
  EXPECT_EQ(checksum("4SAF"), '>');
}

TEST(ScipValues, GoldenEncodings) {
  EXPECT_EQ(encoded(1234, 2), "CB");
  EXPECT_EQ(encoded(5432, 3), "1Dh");
  EXPECT_EQ(encoded(1234, 3), "0CB");
  EXPECT_EQ(encoded(23, 3), "00G");
  EXPECT_EQ(encoded(16000000, 4), "m2@0");
  EXPECT_EQ(encoded(0x123456, 4), "4SAF");
  EXPECT_EQ(decode_value("CB"), 1234U);
  EXPECT_EQ(decode_value("1Dh"), 5432U);
  EXPECT_EQ(decode_value("00G"), 23U);
  EXPECT_EQ(decode_value("m2@0"), 16000000U);
}

TEST(ScipValues, RejectsOutOfRangeAndBadCharacters) {
  char two[2];
  EXPECT_FALSE(encode_value(4096, two));  // 12 bits max
  EXPECT_TRUE(encode_value(4095, two));
  EXPECT_EQ(std::string(two, 2), "oo");
  char four[4];
  EXPECT_FALSE(encode_value(1U << 24, four));
  EXPECT_EQ(decode_value("0/"), std::nullopt);  // '/' is 0x2f, below the alphabet
  EXPECT_EQ(decode_value("0p"), std::nullopt);  // 'p' is 0x70, above it
  EXPECT_EQ(decode_value(""), std::nullopt);
  EXPECT_EQ(decode_value("00000"), std::nullopt);
}

TEST(ScipValues, RoundTripsRandomValues) {
  std::mt19937 rng(3);
  for (int i = 0; i < 2000; ++i) {
    const std::size_t width = 1 + static_cast<std::size_t>(i % 4);
    const std::uint32_t value = static_cast<std::uint32_t>(rng()) & ((1U << (6 * width)) - 1);
    std::string s(width, '?');
    ASSERT_TRUE(encode_value(value, {s.data(), s.size()}));
    for (char c : s) ASSERT_TRUE(is_encoded_char(c));
    EXPECT_EQ(decode_value(s), value);
  }
}

TEST(ScipCommands, SimpleCommandsEncodeExactly) {
  const std::pair<Command, const char*> cases[] = {{Command::kVV, "VV\n"}, {Command::kPP, "PP\n"},
                                                   {Command::kII, "II\n"}, {Command::kBM, "BM\n"},
                                                   {Command::kQT, "QT\n"}, {Command::kRS, "RS\n"},
                                                   {Command::kRB, "RB\n"}};
  for (const auto& [command, text] : cases) {
    auto line = encode_simple(command);
    ASSERT_TRUE(line.ok());
    EXPECT_EQ(line->text(), text);
  }
  EXPECT_EQ(encode_simple(Command::kVV, "A1")->text(), "VV;A1\n");
  EXPECT_FALSE(encode_simple(Command::kMD).ok());
}

TEST(ScipCommands, TimeCommands) {
  EXPECT_EQ(encode_time(0)->text(), "TM0\n");
  EXPECT_EQ(encode_time(1, "F0001")->text(), "TM1;F0001\n");
  EXPECT_EQ(encode_time(2)->text(), "TM2\n");
  EXPECT_FALSE(encode_time(3).ok());
}

TEST(ScipCommands, ScanCommandsEncodeExactly) {
  ScanRequest md{Command::kMD, 0, 2, 0, 0, 1};
  EXPECT_EQ(encode_scan(md)->text(), "MD0000000200001\n");  // the reference page's golden vector
  ScanRequest me{Command::kME, 540, 540, 0, 0, 1};
  EXPECT_EQ(encode_scan(me)->text(), "ME0540054000001\n");
  ScanRequest ms{Command::kMS, 44, 725, 1, 2, 0};
  EXPECT_EQ(encode_scan(ms, "abc")->text(), "MS0044072501200;abc\n");
  ScanRequest gd{Command::kGD, 0, 1080, 1};
  EXPECT_EQ(encode_scan(gd)->text(), "GD0000108001\n");
  ScanRequest gs{Command::kGS, 10, 20, 3};
  EXPECT_EQ(encode_scan(gs)->text(), "GS0010002003\n");
  ScanRequest nd{Command::kND, 0, 1080, 1, 0, 0};
  EXPECT_EQ(encode_scan(nd, "Z")->text(), "ND0000108001000;Z\n");
  ScanRequest full{Command::kMD, 0, 1080, 1, 0, 0};
  EXPECT_EQ(encode_scan(full, "ABCDEFGHIJKLMNOP")->text(), "MD0000108001000;ABCDEFGHIJKLMNOP\n");
}

TEST(ScipCommands, ScanCommandsRejectBadFields) {
  EXPECT_FALSE(encode_scan({Command::kMD, 10, 5, 1, 0, 0}).ok());
  EXPECT_FALSE(encode_scan({Command::kMD, 0, 10, 100, 0, 0}).ok());
  EXPECT_FALSE(encode_scan({Command::kMD, 0, 10, 1, 10, 0}).ok());
  EXPECT_FALSE(encode_scan({Command::kMD, 0, 10, 1, 0, 100}).ok());
  EXPECT_FALSE(encode_scan({Command::kVV, 0, 10, 1, 0, 0}).ok());
  const auto bad_tag = encode_scan({Command::kMD, 0, 10, 1, 0, 0}, "no;semicolons");
  ASSERT_FALSE(bad_tag.ok());
  EXPECT_STREQ(bad_tag.error().what,
               "SCIP string characters: at most 16 of A-Z a-z 0-9 space . _ + @");
  EXPECT_FALSE(encode_simple(Command::kQT, "ABCDEFGHIJKLMNOPQ").ok());  // 17 characters
  EXPECT_TRUE(valid_tag("a b.c_d+e@f"));
  EXPECT_FALSE(valid_tag("tab\t"));
}

TEST(ScipCommands, StepCount) {
  EXPECT_EQ(step_count({Command::kMD, 0, 1080, 1}), 1081U);
  EXPECT_EQ(step_count({Command::kMD, 0, 1080, 0}), 1081U);
  EXPECT_EQ(step_count({Command::kMD, 0, 1080, 2}), 541U);
  EXPECT_EQ(step_count({Command::kMD, 0, 3, 2}), 2U);
  EXPECT_EQ(step_count({Command::kMD, 0, 2, 3}), 1U);
}

struct StatusCase {
  Command command;
  const char* code;
  Status expected;
};

TEST(ScipStatus, EveryCodeHasItsName) {
  const StatusCase cases[] = {
      {Command::kMD, "00", Status::kOk},
      {Command::kMD, "99", Status::kScanData},
      {Command::kVV, "0A", Status::kCannotCreateReply},
      {Command::kVV, "0B", Status::kBufferShortage},
      {Command::kMD, "0C", Status::kInsufficientParameters1},
      {Command::kPP, "0D", Status::kUndefinedCommand1},
      {Command::kUnknown, "0E", Status::kUndefinedCommand2},
      {Command::kMD, "0F", Status::kInsufficientParameters2},
      {Command::kQT, "0G", Status::kTagTooLong},
      {Command::kQT, "0H", Status::kTagInvalidCharacters},
      {Command::kII, "0I", Status::kFirmwareUpdating},
      {Command::kMD, "0L", Status::kAbnormalState},
      {Command::kTM, "0L", Status::kAbnormalState},
      {Command::kMD, "01", Status::kBadStartStep},
      {Command::kGD, "02", Status::kBadEndStep},
      {Command::kME, "03", Status::kBadCluster},
      {Command::kMS, "04", Status::kEndStepOutOfRange},
      {Command::kMD, "05", Status::kEndStepBeforeStart},
      {Command::kMD, "06", Status::kBadScanInterval},
      {Command::kMD, "07", Status::kBadScanCount},
      {Command::kGD, "10", Status::kLaserOff},
      {Command::kMD, "21", Status::kStoppedToVerifyError},
      {Command::kMD, "49", Status::kStoppedToVerifyError},
      {Command::kMD, "50", Status::kHardwareFault},
      {Command::kME, "97", Status::kHardwareFault},
      {Command::kMD, "98", Status::kResumedAfterFault},
      {Command::kBM, "01", Status::kLaserMalfunction},
      {Command::kBM, "02", Status::kLaserAlreadyOn},
      {Command::kTM, "01", Status::kInvalidControlCode},
      {Command::kTM, "02", Status::kAlreadyInTimeAdjust},
      {Command::kTM, "03", Status::kAlreadyOutOfTimeAdjust},
      {Command::kTM, "04", Status::kNotInTimeAdjust},
      {Command::kRB, "01", Status::kRebootPending},
      {Command::kRB, "00", Status::kOk},
      // Codes a command does not define are unknown, never success.
      {Command::kQT, "01", Status::kUnknown},
      {Command::kMD, "08", Status::kUnknown},
      {Command::kMD, "0Z", Status::kUnknown},
      {Command::kMD, "x0", Status::kUnknown},
      {Command::kMD, "0", Status::kUnknown},
  };
  for (const StatusCase& c : cases) {
    EXPECT_EQ(classify_status(c.command, c.code), c.expected)
        << to_string(c.command) << " status " << c.code;
  }
}

TEST(ScipStatus, SuccessAndNames) {
  EXPECT_TRUE(is_success(Status::kOk));
  EXPECT_TRUE(is_success(Status::kScanData));
  EXPECT_TRUE(is_success(Status::kLaserAlreadyOn));
  EXPECT_FALSE(is_success(Status::kUndefinedCommand2));
  EXPECT_FALSE(is_success(Status::kAbnormalState));
  EXPECT_FALSE(is_success(Status::kUnknown));
  EXPECT_STREQ(to_string(Status::kAbnormalState), "0L: sensor is in an abnormal state (needs RB)");
  EXPECT_STREQ(to_string(Status::kUndefinedCommand2), "0E: undefined command 2");
  for (int s = 0; s <= static_cast<int>(Status::kUnknown); ++s) {
    EXPECT_STRNE(to_string(static_cast<Status>(s)), "") << s;
  }
}

TEST(ScipCommands, CommandNamesRoundTrip) {
  for (int c = 1; c <= static_cast<int>(Command::kNE); ++c) {
    const char* name = to_string(static_cast<Command>(c));
    EXPECT_EQ(command_from(name[0], name[1]), static_cast<Command>(c)) << name;
  }
  EXPECT_EQ(command_from('X', 'X'), Command::kUnknown);
}

}  // namespace
}  // namespace forklift::hokuyo::scip
