#include "perception/scan_file.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

namespace forklift::perception {
namespace {

TEST(ScanFile, ParsesTheContractFormat) {
  std::string error;
  const auto rec = parse_scan_line(
      R"({"stamp": 12.345, "frame": "tine", "angle_min": -2.356194, "angle_increment": 0.004363323,)"
      R"( "range_min": 0.023, "range_max": 60.0, "ranges": [1.234, null, 2.5], "intensities": [1, 2, 3],)"
      R"( "voi": [2.0, -0.5, 1.0]})",
      error);
  ASSERT_TRUE(rec.has_value()) << error;
  const hokuyo::Scan& s = *rec->scan;
  EXPECT_EQ(rec->frame, "tine");
  EXPECT_DOUBLE_EQ(s.stamp_s, 12.345);
  EXPECT_DOUBLE_EQ(s.angle_min_rad, -2.356194);
  EXPECT_DOUBLE_EQ(s.angle_increment_rad, 0.004363323);
  EXPECT_DOUBLE_EQ(s.range_max_m, 60.0);
  EXPECT_EQ(s.count, 3);
  EXPECT_FLOAT_EQ(s.ranges_m[0], 1.234f);
  EXPECT_TRUE(s.valid(0));
  EXPECT_FALSE(s.valid(1));
  EXPECT_EQ(s.codes[1], hokuyo::RangeCode::kNoObject);
  EXPECT_TRUE(s.has_intensity);
  EXPECT_FLOAT_EQ(s.intensities[2], 3.0f);
  ASSERT_TRUE(rec->voi.has_value());
  EXPECT_DOUBLE_EQ(rec->voi->y_m, -0.5);
}

TEST(ScanFile, RejectsMalformedLinesWithAReason) {
  std::string error;
  EXPECT_FALSE(parse_scan_line("[1, 2]", error));
  EXPECT_EQ(error, "not a JSON object");
  EXPECT_FALSE(parse_scan_line(R"({"angle_min": 0, "angle_increment": 0.1})", error));
  EXPECT_EQ(error, "missing \"ranges\" array");
  EXPECT_FALSE(parse_scan_line(R"({"angle_increment": 0.1, "ranges": []})", error));
  EXPECT_EQ(error, "missing or non-numeric \"angle_min\"");
  EXPECT_FALSE(
      parse_scan_line(R"({"angle_min": 0, "angle_increment": 0.1, "ranges": ["x"]})", error));
  EXPECT_EQ(error, "ranges[0] is neither a number nor null");
  EXPECT_FALSE(parse_scan_line(
      R"({"angle_min": 0, "angle_increment": 0.1, "ranges": [1], "voi": [1]})", error));
  EXPECT_EQ(error, "\"voi\" must be [x, y, r]");
}

// Every field is checked as the flags are, and before a double is narrowed to float.
TEST(ScanFile, RefusesValuesNoScanCanHave) {
  std::string error;
  const std::string head = R"({"angle_min": 0, "angle_increment": 0.1, )";
  EXPECT_FALSE(parse_scan_line(head + R"("ranges": [1, 1e300]})", error));
  EXPECT_EQ(error, "ranges[1] = 1e+300 is not a range (0 to 1000 m, or null)");
  EXPECT_FALSE(parse_scan_line(head + R"("ranges": [-0.5]})", error));
  EXPECT_EQ(error, "ranges[0] = -0.5 is not a range (0 to 1000 m, or null)");
  EXPECT_FALSE(parse_scan_line(head + R"("ranges": [1], "intensities": [1e40]})", error));
  EXPECT_EQ(error, "intensities[0] = 1e+40 is not an intensity (0 to 1e9)");
  EXPECT_FALSE(parse_scan_line(head + R"("ranges": [1], "voi": [1, 0, -0.5]})", error));
  EXPECT_EQ(error, "\"voi\": the VOI's radius must be in (0, 50] m, not -0.5");
  EXPECT_FALSE(parse_scan_line(head + R"("ranges": [1], "voi": [1e308, 0, 1]})", error));
  EXPECT_EQ(error, "\"voi\": the VOI's centre must be finite and within 1000 m");
  EXPECT_FALSE(
      parse_scan_line(R"({"angle_min": 0, "angle_increment": -0.1, "ranges": [1]})", error));
  EXPECT_EQ(error, "\"angle_min\" must be within +-2 pi and \"angle_increment\" in (0, 0.5] rad");
  EXPECT_FALSE(parse_scan_line(head + R"("range_max": 1e9, "ranges": [1]})", error));
  EXPECT_EQ(error, "\"range_min\" and \"range_max\" must satisfy 0 <= min <= max <= 1000 m");
  // A number JSON allows but a double cannot hold is not JSON this parser can use.
  EXPECT_FALSE(parse_scan_line(head + R"("ranges": [1e400]})", error));
  EXPECT_EQ(error, "not a JSON object");
}

TEST(ScanFile, ADirectoryIsNotAScanFile) {
  const ScanFile f = read_scan_file("/tmp");
  EXPECT_FALSE(f.ok());
  EXPECT_EQ(f.error, "/tmp: is a directory, not a scan file");
  EXPECT_TRUE(f.scans.empty());
  const ScanFile missing = read_scan_file("/nonexistent/scans.jsonl");
  EXPECT_EQ(missing.error, "/nonexistent/scans.jsonl: cannot be read (No such file or directory)");
}

TEST(ScanFile, WritesAndReadsBack) {
  hokuyo::Scan s;
  s.count = 4;
  s.angle_min_rad = -0.5;
  s.angle_increment_rad = 0.25;
  s.range_min_m = 0.023;
  s.range_max_m = 30.0;
  s.stamp_s = 7.5;
  for (std::size_t i = 0; i < 4; ++i) {
    s.ranges_m[i] = 1.0f + 0.5f * static_cast<float>(i);
    s.codes[i] = hokuyo::RangeCode::kValid;
  }
  s.codes[2] = hokuyo::RangeCode::kInterference;
  const std::string path = ::testing::TempDir() + "/scan_file_test.jsonl";
  {
    std::ofstream out(path);
    out << scan_to_json_line(s, "tine", Voi{1.0, 2.0, 0.5}) << "\n\n"
        << scan_to_json_line(s, "left") << "\n";
  }
  const ScanFile file = read_scan_file(path);
  ASSERT_TRUE(file.ok()) << file.error;
  ASSERT_EQ(file.scans.size(), 2u);
  const hokuyo::Scan& r = *file.scans[0].scan;
  EXPECT_EQ(r.count, 4);
  EXPECT_FLOAT_EQ(r.ranges_m[3], 2.5f);
  EXPECT_FALSE(r.valid(2));
  EXPECT_DOUBLE_EQ(r.stamp_s, 7.5);
  EXPECT_DOUBLE_EQ(file.scans[0].voi->radius_m, 0.5);
  EXPECT_FALSE(file.scans[1].voi.has_value());
  EXPECT_EQ(file.scans[1].frame, "left");
  {
    std::ofstream out(path, std::ios::app);
    out << "{oops\n";
  }
  const ScanFile bad = read_scan_file(path);
  EXPECT_EQ(bad.error, path + ":4: not a JSON object");
  EXPECT_EQ(bad.scans.size(), 2u);
  EXPECT_EQ(read_scan_file(path + ".missing").error,
            path + ".missing: cannot be read (No such file or directory)");
  std::remove(path.c_str());
}

}  // namespace
}  // namespace forklift::perception
