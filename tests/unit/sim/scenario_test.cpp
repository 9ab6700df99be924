#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "geometry/pose2.hpp"

namespace forklift::sim {
namespace {

using geometry::kDegToRad;

const char* kContractExample = R"([pallet]
type = "epal"
x = 6.0
y = 0.4
yaw_deg = 8.0
on = "truck"
load_height = 0.8

[truck]
bed_height = 1.25
bed_length = 7.0
bed_width = 2.45
x = 7.0
y = 0.0
yaw_deg = 0.0

[start]
x = 0.0
y = 0.0
yaw_deg = 0.0

[mission]
action = "pickup"
voi = [6.0, 0.4, 1.0]

[noise]
range_sigma_m = 0.01
dropout = 0.005
mixed_pixels = true
extrinsic_yaw_sigma_deg = 0.3
extrinsic_pitch_sigma_deg = 0.3

[randomize]
pallet_x = [4.0, 9.0]
pallet_y = [-3.0, 3.0]
pallet_yaw_deg = [-20.0, 20.0]
start_yaw_deg = [-15.0, 15.0]
)";

std::string error_of(const std::string& text) {
  try {
    (void)parse_scenario(text, "s.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Scenario, ReadsTheContractExample) {
  const Scenario s = parse_scenario(kContractExample, "s.toml");
  ASSERT_TRUE(s.pallet.has_value());
  EXPECT_EQ(s.pallet->type, PalletType::kEpal);
  EXPECT_DOUBLE_EQ(s.pallet->x_m, 6.0);
  EXPECT_DOUBLE_EQ(s.pallet->y_m, 0.4);
  EXPECT_NEAR(s.pallet->yaw_rad, 8.0 * kDegToRad, 1e-12);
  EXPECT_EQ(s.pallet->on, Support::kTruck);
  EXPECT_DOUBLE_EQ(s.pallet->load_height_m, 0.8);
  ASSERT_TRUE(s.truck.has_value());
  EXPECT_DOUBLE_EQ(s.truck->bed_height_m, 1.25);
  EXPECT_DOUBLE_EQ(s.truck->bed_width_m, 2.45);
  EXPECT_EQ(s.mission.action, MissionAction::kPickup);
  EXPECT_DOUBLE_EQ(s.mission.voi[2], 1.0);
  EXPECT_TRUE(s.noise.mixed_pixels);
  EXPECT_DOUBLE_EQ(s.noise.dropout, 0.005);
  EXPECT_DOUBLE_EQ(s.noise.extrinsic_yaw_sigma_deg, 0.3);
  ASSERT_TRUE(s.randomize.pallet_yaw_rad.has_value());
  EXPECT_NEAR((*s.randomize.pallet_yaw_rad)[0], -20.0 * kDegToRad, 1e-12);
  EXPECT_FALSE(s.randomize.start_x_m.has_value());
}

TEST(Scenario, DefaultsWithoutPalletAndClutterBoxes) {
  const Scenario s = parse_scenario(
      "[[clutter]]\nx = 3.0\ny = -1.0\nlength = 1.0\nwidth = 0.6\nheight = 0.9\nyaw_deg = 90\n"
      "[[clutter]]\nx = 5.0\ny = 2.0\n",
      "c.toml");
  EXPECT_FALSE(s.pallet.has_value());
  EXPECT_FALSE(s.truck.has_value());
  ASSERT_EQ(s.clutter.size(), 2u);
  EXPECT_DOUBLE_EQ(s.clutter[0].height_m, 0.9);
  EXPECT_NEAR(s.clutter[0].yaw_rad, std::numbers::pi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(s.clutter[1].length_m, 0.5);
  EXPECT_DOUBLE_EQ(s.mounts.tine.y_m, 0.264);
}

TEST(Scenario, ErrorsCarryFileLineAndColumn) {
  EXPECT_EQ(error_of("[pallet]\nx = 1.0\ny = 0.0\ncolour = \"blue\"\n"),
            "s.toml:4:1: error: unknown key 'pallet.colour'");
  EXPECT_EQ(error_of("[pallet]\nx = \"far\"\ny = 0.0\n"),
            "s.toml:2:5: error: 'pallet.x' must be a number");
  EXPECT_EQ(
      error_of("[pallet]\nx = 1.0\ny = 0.0\ntype = \"crate\"\n"),
      "s.toml:4:8: error: 'pallet.type' = \"crate\" is not one of \"epal\", \"gma\", \"custom\"");
  EXPECT_EQ(error_of("[pallet]\nx = 1.0\ny = 0.0\non = \"truck\"\n"),
            "s.toml:1:1: error: 'pallet.on' = \"truck\" needs a [truck] table");
  EXPECT_EQ(error_of("[noise]\ndropout = 1.5\n"),
            "s.toml:2:11: error: 'noise.dropout' must be within [0, 1]");
  EXPECT_EQ(error_of("[randomize]\nstart_x = [2.0, 1.0]\n"),
            "s.toml:2:11: error: 'randomize.start_x' must be [low, high] with low <= high");
  EXPECT_EQ(error_of("[pallet]\nx = 1.0\n"), "s.toml:1:1: error: missing required key 'pallet.y'");
  // toml++'s own syntax errors keep their position.
  EXPECT_NE(error_of("[pallet\n").find("s.toml:1:"), std::string::npos);
}

TEST(Scenario, CustomPalletFaceIsValidated) {
  const std::string head =
      "[pallet]\ntype = \"custom\"\nx = 2\ny = 0\nwidth = 1.0\ndepth = 1.0\n"
      "height = 0.15\n";
  const Scenario ok = parse_scenario(head + "face = [[-0.4, 0.2], [0.0, 0.2], [0.4, 0.2]]\n", "s");
  ASSERT_EQ(ok.pallet->face.size(), 3u);
  EXPECT_DOUBLE_EQ(ok.pallet->face[2].offset_m, 0.4);
  EXPECT_EQ(error_of(head + "face = [[-0.1, 0.3], [0.1, 0.3]]\n"),
            "s.toml:8:8: error: 'pallet.face' has overlapping blocks");
  EXPECT_EQ(error_of(head + "face = [[0.45, 0.2]]\n"),
            "s.toml:8:8: error: 'pallet.face' has a block outside the pallet width");
  EXPECT_EQ(error_of("[pallet]\ntype = \"custom\"\nx = 2\ny = 0\n"),
            "s.toml:1:1: error: missing required key 'pallet.width'");
  EXPECT_EQ(error_of("[pallet]\nx = 2\ny = 0\nwidth = 1.0\n"),
            "s.toml:4:9: error: 'pallet.width' is only for type = \"custom\"");
}

TEST(Scenario, RandomizedDrawsInsideTheRangesDeterministically) {
  const Scenario base = parse_scenario(kContractExample, "s.toml");
  const Scenario a = randomized(base, 7);
  const Scenario b = randomized(base, 7);
  const Scenario c = randomized(base, 8);
  EXPECT_DOUBLE_EQ(a.pallet->x_m, b.pallet->x_m);
  EXPECT_DOUBLE_EQ(a.start.yaw_rad, b.start.yaw_rad);
  EXPECT_NE(a.pallet->x_m, c.pallet->x_m);
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const Scenario s = randomized(base, seed);
    EXPECT_GE(s.pallet->x_m, 4.0);
    EXPECT_LE(s.pallet->x_m, 9.0);
    EXPECT_LE(std::abs(s.pallet->yaw_rad), 20.0 * kDegToRad);
    EXPECT_LE(std::abs(s.start.yaw_rad), 15.0 * kDegToRad);
    EXPECT_DOUBLE_EQ(s.start.x_m, 0.0);  // no range given: unchanged
    // The operator's volume of interest follows the pallet.
    EXPECT_NEAR(s.mission.voi[0] - s.pallet->x_m, 0.0, 1e-9);
    EXPECT_EQ(s.noise.seed, seed);
  }
}

TEST(Scenario, ExampleFilesLoad) {
  const std::string dir = std::string(FORKLIFT_SOURCE_DIR) + "/config/scenarios/";
  const Scenario epal = load_scenario(dir + "ground_epal.toml");
  EXPECT_EQ(epal.pallet->type, PalletType::kEpal);
  EXPECT_EQ(epal.pallet->on, Support::kGround);
  const Scenario gma = load_scenario(dir + "ground_gma.toml");
  EXPECT_EQ(gma.pallet->type, PalletType::kGma);
  const Scenario truck = load_scenario(dir + "truck_pickup.toml");
  EXPECT_EQ(truck.pallet->on, Support::kTruck);
  ASSERT_TRUE(truck.truck.has_value());
  const Scenario clutter = load_scenario(dir + "clutter_no_pallet.toml");
  EXPECT_FALSE(clutter.pallet.has_value());
  EXPECT_GE(clutter.clutter.size(), 3u);
  EXPECT_THROW(load_scenario(dir + "does_not_exist.toml"), ScenarioError);
}

}  // namespace
}  // namespace forklift::sim
