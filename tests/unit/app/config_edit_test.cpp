// Writing the tine LIDAR's calibrated mount into configuration files, comments and all.
#include "app/config_edit.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "app/config.hpp"
#include "geometry/pose2.hpp"

namespace forklift::app {
namespace {

namespace fs = std::filesystem;

using geometry::kDegToRad;

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

const LidarSection& lidar(const Config& c, const std::string& name) {
  for (const LidarSection& l : c.lidars) {
    if (l.name == name) return l;
  }
  throw std::runtime_error("no lidar " + name);
}

class ConfigEdit : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("config_edit_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // Nothing but the file itself in the folder (no temporary left behind).
  void expect_only(const fs::path& file) {
    for (const auto& e : fs::directory_iterator(dir_)) EXPECT_EQ(e.path(), file);
  }
  fs::path dir_;
};

TEST_F(ConfigEdit, InsertsTheKeysIntoSimToml) {
  const fs::path file = dir_ / "sim.toml";
  fs::copy_file(fs::path(FORKLIFT_SOURCE_DIR) / "config" / "sim.toml", file);
  const std::string before = file_text(file);
  ASSERT_EQ(before.find("mount_"), std::string::npos);  // no mount keys yet

  std::string diff;
  const Result<void> r = set_lidar_mount_keys(file, "tine", 0.26812345, 0.31234, &diff);
  ASSERT_TRUE(r.ok()) << r.error().what;

  // Exactly two lines more, right after the table's last key; the rest byte for byte.
  const std::string anchor = "[lidar.tine]\nurl = \"sim:tine\"\nintensity = false\n";
  ASSERT_NE(before.find(anchor), std::string::npos);
  std::string expected = before;
  expected.insert(before.find(anchor) + anchor.size(),
                  "mount_y_m = 0.268123\nmount_yaw_deg = 0.3123\n");
  EXPECT_EQ(file_text(file), expected);
  EXPECT_NE(diff.find("+mount_y_m = 0.268123\n+mount_yaw_deg = 0.3123\n"), std::string::npos)
      << diff;
  EXPECT_NE(diff.find(",0 +"), std::string::npos) << diff;  // an insertion hunk
  std::printf("%s", diff.c_str());

  const Config c = load_config(file);
  EXPECT_DOUBLE_EQ(lidar(c, "tine").mount.y_m, 0.268123);
  EXPECT_NEAR(lidar(c, "tine").mount.yaw_rad, 0.3123 * kDegToRad, 1e-12);
  EXPECT_DOUBLE_EQ(lidar(c, "tine").mount.x_m, default_mount("tine").x_m);  // untouched
  EXPECT_DOUBLE_EQ(lidar(c, "left").mount.y_m, default_mount("left").y_m);
  expect_only(file);
}

constexpr const char* kWithKeys = R"(# a truck
[vehicle]
can = "sim:truck"

[lidar.tine]   # the Hokuyo on the left tine
url = "sim:tine"
mount_x_m = 1.10
mount_y_m   =  0.264      # tape measure, 2024-05-02
# yaw from the first calibration
mount_yaw_deg = -0.1500#after a knock

[lidar.left]
url = "sim:left"
mount_y_m = 0.55          # must not change
)";

TEST_F(ConfigEdit, ReplacesValuesAndKeepsComments) {
  const fs::path file = dir_ / "truck.toml";
  write(file, kWithKeys);
  std::string diff;
  ASSERT_TRUE(set_lidar_mount_keys(file, "tine", 0.2681, -0.05, &diff).ok());
  std::string expected = kWithKeys;
  const auto swap = [&](const std::string& from, const std::string& to) {
    const auto at = expected.find(from);
    ASSERT_NE(at, std::string::npos);
    expected.replace(at, from.size(), to);
  };
  swap("mount_y_m   =  0.264      #", "mount_y_m   =  0.268100      #");
  swap("mount_yaw_deg = -0.1500#", "mount_yaw_deg = -0.0500#");
  EXPECT_EQ(file_text(file), expected);
  EXPECT_EQ(diff, "--- " + file.string() + "\n+++ " + file.string() +
                      "\n"
                      "@@ -8 +8 @@\n"
                      "-mount_y_m   =  0.264      # tape measure, 2024-05-02\n"
                      "+mount_y_m   =  0.268100      # tape measure, 2024-05-02\n"
                      "@@ -10 +10 @@\n"
                      "-mount_yaw_deg = -0.1500#after a knock\n"
                      "+mount_yaw_deg = -0.0500#after a knock\n");
  const Config c = load_config(file);
  EXPECT_DOUBLE_EQ(lidar(c, "tine").mount.y_m, 0.2681);
  EXPECT_NEAR(lidar(c, "tine").mount.yaw_rad, -0.05 * kDegToRad, 1e-12);
  EXPECT_DOUBLE_EQ(lidar(c, "tine").mount.x_m, 1.10);
  EXPECT_DOUBLE_EQ(lidar(c, "left").mount.y_m, 0.55);

  // The same values again: nothing to change, nothing written.
  ASSERT_TRUE(set_lidar_mount_keys(file, "tine", 0.2681, -0.05, &diff).ok());
  EXPECT_EQ(diff, "");
  EXPECT_EQ(file_text(file), expected);
  expect_only(file);
}

TEST_F(ConfigEdit, OneKeyPresentTheOtherInsertedAfterTheLastKey) {
  const fs::path file = dir_ / "one.toml";
  write(file,
        "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nmount_y_m = 0.264 # measured\nurl = "
        "\"sim:tine\"\n\n# next\n[lidar.left]\nurl = \"sim:left\"");
  ASSERT_TRUE(set_lidar_mount_keys(file, "tine", 0.27, 0.3, nullptr).ok());
  EXPECT_EQ(file_text(file),
            "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nmount_y_m = 0.270000 # measured\nurl = "
            "\"sim:tine\"\nmount_yaw_deg = 0.3000\n\n# next\n[lidar.left]\nurl = \"sim:left\"");
  // The table last in a file without a final newline.
  const fs::path last = dir_ / "last.toml";
  write(last, "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"");
  ASSERT_TRUE(set_lidar_mount_keys(last, "tine", 0.25, -0.00001, nullptr).ok());
  EXPECT_EQ(file_text(last),
            "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"\nmount_y_m = "
            "0.250000\nmount_yaw_deg = 0.0000\n");
}

TEST_F(ConfigEdit, NoTineTableIsAnErrorAndTheFileIsUnchanged) {
  const fs::path file = dir_ / "bench.toml";
  const std::string text =
      "[vehicle]\ncan = \"sim:truck\"\n[lidar.left]\nurl = \"sim:left\"\n# [lidar.tine]\n";
  write(file, text);
  std::string diff = "stale";
  const Result<void> r = set_lidar_mount_keys(file, "tine", 0.27, 0.3, &diff);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_STREQ(r.error().what, kEditNoLidarTable);
  EXPECT_EQ(file_text(file), text);
  EXPECT_EQ(diff, "");
  expect_only(file);
}

TEST_F(ConfigEdit, AFileThatWouldNotParseIsLeftUntouched) {
  const fs::path file = dir_ / "broken.toml";
  // The table is there, but the file is not a valid configuration (an unknown key).
  const std::string text =
      "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"\n"
      "mount_typo_m = 1.0\n";
  write(file, text);
  const Result<void> r = set_lidar_mount_keys(file, "tine", 0.27, 0.3, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kMalformed);
  EXPECT_STREQ(r.error().what, kEditWouldNotParse);
  EXPECT_EQ(file_text(file), text);
  expect_only(file);
}

// A file that parses, with the key written in a form the line editor does not recognise (quoted):
// the edit would add a second mount_y_m, the check catches it, and the file stays as it was.
TEST_F(ConfigEdit, AnEditThatWouldBreakTheFileIsRefused) {
  const fs::path file = dir_ / "quoted.toml";
  const std::string text =
      "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"\n\"mount_y_m\" = 0.26\n";
  write(file, text);
  ASSERT_DOUBLE_EQ(lidar(load_config(file), "tine").mount.y_m, 0.26);
  const Result<void> r = set_lidar_mount_keys(file, "tine", 0.27, 0.3, nullptr);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kMalformed);
  EXPECT_EQ(file_text(file), text);
  expect_only(file);
}

TEST_F(ConfigEdit, KeepsTheModeAndEditsThroughASymlink) {
  const fs::path file = dir_ / "real.toml";
  write(file, "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"\n");
  fs::permissions(file, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  const fs::path link = dir_ / "link.toml";
  fs::create_symlink(file, link);
  ASSERT_TRUE(set_lidar_mount_keys(link, "tine", 0.27, 0.3, nullptr).ok());
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(fs::status(file).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  EXPECT_DOUBLE_EQ(lidar(load_config(link), "tine").mount.y_m, 0.27);
}

TEST_F(ConfigEdit, ReadsBackWhatWasPrintedForManyValues) {
  const fs::path file = dir_ / "round.toml";
  write(file, "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"\n");
  for (const double y : {0.264, 0.2680004999, -0.0123456789, 1e-7, 0.0}) {
    for (const double yaw : {0.0, 0.30000499, -0.123456, 179.99994}) {
      ASSERT_TRUE(set_lidar_mount_keys(file, "tine", y, yaw, nullptr).ok()) << y << " " << yaw;
      const Config config = load_config(file);  // lidar() returns into it: keep it alive
      const LidarSection& l = lidar(config, "tine");
      EXPECT_NEAR(l.mount.y_m, y, 0.5e-6 + 1e-15);
      EXPECT_NEAR(l.mount.yaw_rad / kDegToRad, yaw, 0.5e-4 + 1e-12);
    }
  }
}

TEST_F(ConfigEdit, BadArgumentsAreRefused) {
  const fs::path file = dir_ / "x.toml";
  write(file, "[vehicle]\ncan = \"sim:truck\"\n[lidar.tine]\nurl = \"sim:tine\"\n");
  EXPECT_EQ(set_lidar_mount_keys(file, "tine", std::nan(""), 0.3, nullptr).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(set_lidar_mount_keys(file, "tine", 0.27, INFINITY, nullptr).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(set_lidar_mount_keys(file, "ti ne]", 0.27, 0.3, nullptr).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(set_lidar_mount_keys(dir_ / "missing.toml", "tine", 0.27, 0.3, nullptr).error().code,
            ErrorCode::kIo);
}

}  // namespace
}  // namespace forklift::app
