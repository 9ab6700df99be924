#include "vehicle/dbc_file.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>

namespace forklift::vehicle {
namespace {

constexpr std::string_view kSample = R"(VERSION "x"

NS_ :
	CM_
	BA_
	VAL_

BS_:

BU_: ALPHA BETA

BO_ 291 Sample: 8 ALPHA
 SG_ Speed : 0|16@1- (0.01,-5) [-300|300] "m/s" BETA,ALPHA
 SG_ Gear : 16|3@1+ (1,0) [0|4] "" BETA
 SG_ Mux M : 24|2@1+ (1,0) [0|3] "" BETA
 SG_ Big m1 : 32|8@0+ (1,0) [0|255] "" BETA

BO_ 2147484000 Extended: 4 BETA
 SG_ X : 0|32@1+ (1,0) [0|4294967295] "ticks" ALPHA

CM_ "File comment
over two lines";
CM_ BU_ ALPHA "a node";
CM_ BO_ 291 "A sample message.";
CM_ SG_ 291 Gear "The gear.";
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 10000;
BA_ "GenMsgCycleTime" BO_ 291 20;
BA_ "OtherAttribute" BO_ 291 7;
VAL_ 291 Gear 0 "PARK" 1 "DRIVE" 4 "LOW" ;
)";

TEST(DbcFile, ParsesTheProjectSubset) {
  DbcDiagnostic diag;
  Result<DbcFile> parsed = parse_dbc(kSample, &diag);
  ASSERT_TRUE(parsed.ok()) << diag.line << ": " << diag.message;
  const DbcFile& dbc = *parsed;
  EXPECT_EQ(dbc.nodes, (std::vector<std::string>{"ALPHA", "BETA"}));
  EXPECT_EQ(dbc.comment, "File comment\nover two lines");
  ASSERT_EQ(dbc.messages.size(), 2U);

  const DbcMessage* m = dbc.find_message(291);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->name, "Sample");
  EXPECT_EQ(m->length, 8U);
  EXPECT_EQ(m->sender, "ALPHA");
  EXPECT_FALSE(m->extended);
  EXPECT_EQ(m->cycle_ms, 20U);
  EXPECT_EQ(m->comment, "A sample message.");
  ASSERT_EQ(m->signals.size(), 4U);

  const DbcSignal* speed = m->find_signal("Speed");
  ASSERT_NE(speed, nullptr);
  EXPECT_EQ(speed->start_bit, 0U);
  EXPECT_EQ(speed->length, 16U);
  EXPECT_TRUE(speed->little_endian);
  EXPECT_TRUE(speed->is_signed);
  EXPECT_DOUBLE_EQ(speed->scale, 0.01);
  EXPECT_DOUBLE_EQ(speed->offset, -5.0);
  EXPECT_DOUBLE_EQ(speed->min, -300.0);
  EXPECT_DOUBLE_EQ(speed->max, 300.0);
  EXPECT_EQ(speed->unit, "m/s");
  EXPECT_EQ(speed->receivers, (std::vector<std::string>{"BETA", "ALPHA"}));

  const DbcSignal* gear = m->find_signal("Gear");
  ASSERT_NE(gear, nullptr);
  EXPECT_FALSE(gear->is_signed);
  EXPECT_EQ(gear->comment, "The gear.");
  ASSERT_EQ(gear->values.size(), 3U);
  EXPECT_EQ(gear->values[2].first, 4);
  EXPECT_EQ(gear->values[2].second, "LOW");

  EXPECT_EQ(m->find_signal("Mux")->multiplex, "M");
  EXPECT_EQ(m->find_signal("Big")->multiplex, "m1");
  EXPECT_FALSE(m->find_signal("Big")->little_endian);

  const DbcMessage* ext = dbc.find_message(2147484000U - 0x80000000U);
  ASSERT_NE(ext, nullptr);
  EXPECT_TRUE(ext->extended);
  EXPECT_EQ(ext->name, "Extended");
  EXPECT_FALSE(ext->cycle_ms.has_value());
  EXPECT_DOUBLE_EQ(ext->find_signal("X")->max, 4294967295.0);
}

TEST(DbcFile, ReportsTheLineOfAnError) {
  struct Case {
    std::string_view text;
    int line;
    std::string_view message_part;
  };
  const std::array<Case, 6> cases{{
      {"BU_: A\n SG_ S : 0|8@1+ (1,0) [0|1] \"\" A\n", 2, "outside a BO_"},
      {"BO_ 1 M: 8 A\n SG_ S : 0|8@2+ (1,0) [0|1] \"\" A\n", 2, "byte order"},
      {"BO_ 1 M: 8 A\n SG_ S : 0|8@1+ (1;0) [0|1] \"\" A\n", 2, "(SCALE,OFFSET)"},
      {"BO_ 1 M: 8 A\n\nVAL_ 1 Nope 0 \"X\" ;\n", 3, "unknown message or signal"},
      {"BO_ 1 M: 8 A\nBA_ \"GenMsgCycleTime\" BO_ 2 10;\n", 2, "unknown message"},
      {"BO_ 1 M: 8 A\nCM_ BO_ 1 \"never closed;\n", 2, "unterminated"},
  }};
  for (const Case& c : cases) {
    DbcDiagnostic diag;
    Result<DbcFile> parsed = parse_dbc(c.text, &diag);
    ASSERT_FALSE(parsed.ok()) << c.text;
    EXPECT_EQ(parsed.error().code, ErrorCode::kMalformed);
    EXPECT_EQ(diag.line, c.line) << c.text;
    EXPECT_NE(diag.message.find(c.message_part), std::string::npos) << diag.message;
  }
}

TEST(DbcFile, LoadReportsAMissingFile) {
  DbcDiagnostic diag;
  Result<DbcFile> parsed = load_dbc("/nonexistent/forklift.dbc", &diag);
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.error().code, ErrorCode::kNotFound);
  EXPECT_NE(diag.message.find("/nonexistent/forklift.dbc"), std::string::npos);
}

TEST(DbcFile, ExtractsAndInsertsIntelSignalsBitByBit) {
  DbcSignal s;
  s.start_bit = 4;
  s.length = 12;
  s.is_signed = true;
  std::array<std::uint8_t, 8> data{};
  ASSERT_TRUE(dbc_insert_raw(s, -2, data).ok());  // 0xFFE in bits 4..15
  EXPECT_EQ(data[0], 0xE0);
  EXPECT_EQ(data[1], 0xFF);
  EXPECT_EQ(data[2], 0x00);
  Result<std::int64_t> raw = dbc_extract_raw(s, data);
  ASSERT_TRUE(raw.ok());
  EXPECT_EQ(*raw, -2);
  s.is_signed = false;
  EXPECT_EQ(*dbc_extract_raw(s, data), 0xFFE);
  s.scale = 0.5;
  s.offset = 1.0;
  EXPECT_DOUBLE_EQ(dbc_physical(s, 10), 6.0);

  s.start_bit = 60;  // runs past byte 7
  EXPECT_EQ(dbc_extract_raw(s, data).error().code, ErrorCode::kInvalidArgument);
  s.start_bit = 0;
  s.little_endian = false;
  EXPECT_EQ(dbc_extract_raw(s, data).error().code, ErrorCode::kNotSupported);
}

}  // namespace
}  // namespace forklift::vehicle
