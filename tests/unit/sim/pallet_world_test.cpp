// The pallet as an object: tines entering cleanly, touching, lifting, carrying and setting down,
// and the truck bed, with truck states placed by hand.
#include "sim/pallet_world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "geometry/pose2.hpp"

namespace forklift::sim {
namespace {

using geometry::kDegToRad;

Scenario ground_epal(double x = 5.0, double y = 0.0, double yaw = 0.0) {
  Scenario s;
  PalletSpec p;
  p.type = PalletType::kEpal;
  p.x_m = x;
  p.y_m = y;
  p.yaw_rad = yaw;
  s.pallet = p;
  return s;
}

ForkliftState at(double x, double y, double yaw, double height, double lift = 0.0) {
  ForkliftState s;
  s.x_m = x;
  s.y_m = y;
  s.yaw_rad = yaw;
  s.mast_height_m = height;
  s.lift_velocity_mps = lift;
  return s;
}

// Slot of an EPAL: z 0.022 .. 0.122; a 50 mm tine centred in it has its top at 0.097.
constexpr double kSlotTine = 0.097;

TEST(Obb, SeparatingAxes) {
  const Aabb box{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)};
  const Eigen::Vector3d half(0.1, 0.1, 0.1);
  EXPECT_TRUE(obb_overlaps_aabb({0.5, 0.5, 0.5}, Eigen::Matrix3d::Identity(), half, box));
  EXPECT_FALSE(obb_overlaps_aabb({1.2, 0.5, 0.5}, Eigen::Matrix3d::Identity(), half, box));
  // Rotated 45 deg about z: its corner reaches 0.1 * sqrt(2) = 0.141 from its centre.
  const Eigen::Matrix3d r = Eigen::AngleAxisd(45 * kDegToRad, Eigen::Vector3d::UnitZ()).matrix();
  EXPECT_TRUE(obb_overlaps_aabb({1.13, 0.5, 0.5}, r, half, box));
  EXPECT_FALSE(obb_overlaps_aabb({1.15, 0.5, 0.5}, r, half, box));
  // Near a box edge diagonally: only a cross-product axis separates them.
  const Eigen::Matrix3d r2 =
      Eigen::AngleAxisd(45 * kDegToRad, Eigen::Vector3d(1, 1, 0).normalized()).matrix();
  EXPECT_FALSE(obb_overlaps_aabb({1.2, 1.2, 0.5}, r2, Eigen::Vector3d(0.05, 0.05, 0.5), box));
}

TEST(PalletWorld, CleanInsertionIsMeasuredAtTheFaceThenLiftCarriesThePallet) {
  PalletWorld w(ground_epal(5.0, 0.0));
  EXPECT_NEAR(w.slot_line_offset_m(), 0.0, 1e-9);
  // Drive straight in, 3 mm left of the slot line, turned 0.2 deg.
  const double yaw = 0.2 * kDegToRad;
  double t = 0.0;
  for (double x = 2.0; x <= 4.97; x += 0.01, t += 0.05) {
    w.step(at(x, 0.003, yaw, kSlotTine), t);
  }
  EXPECT_FALSE(w.first_contact());
  ASSERT_TRUE(w.crossing());
  EXPECT_NEAR(w.crossing()->lateral_m, 0.003 + (5.0 - 3.8) * std::tan(yaw), 3e-4);
  EXPECT_NEAR(w.crossing()->heading_rad, yaw, 1e-9);
  EXPECT_NEAR(w.insertion_m(), 1.2 - 0.03, 0.01);
  // Lift: the tine top meets the deck's underside at 0.122, and the pallet comes up.
  double h = kSlotTine;
  for (; h < 0.25; h += 0.002, t += 0.01) w.step(at(4.97, 0.003, yaw, h, 0.2), t);
  EXPECT_FALSE(w.first_contact()) << w.first_contact()->what << " " << w.first_contact()->part;
  EXPECT_EQ(w.state(), PalletState::kCarried);
  EXPECT_NEAR(w.pallet_z_m(), h - 0.002 - 0.122, 0.003);
  EXPECT_GT(w.load_kg(), 20.0);
  // Back out 2 m and turn: the pallet comes along.
  for (double x = 4.97; x >= 2.97; x -= 0.01, t += 0.05) w.step(at(x, 0.003, yaw, h), t);
  EXPECT_NEAR(w.pallet_pose().x_m, 3.0, 0.01);
  // Lower it onto the ground and on to the middle of the slot: it stays there.
  for (; h > kSlotTine; h -= 0.002, t += 0.01) w.step(at(2.97, 0.003, yaw, h, -0.2), t);
  EXPECT_EQ(w.state(), PalletState::kResting);
  EXPECT_TRUE(w.set_down());
  EXPECT_DOUBLE_EQ(w.pallet_z_m(), 0.0);
  for (double x = 2.97; x >= 1.5; x -= 0.01, t += 0.05) w.step(at(x, 0.003, yaw, h), t);
  EXPECT_NEAR(w.pallet_pose().x_m, 3.0, 0.01);
  EXPECT_FALSE(w.first_contact());
}

TEST(PalletWorld, TinesTooLowHitTheBottomBoardAndPushThePallet) {
  PalletWorld w(ground_epal(5.0, 0.0));
  double t = 0.0;
  for (double x = 3.0; x <= 4.5; x += 0.01, t += 0.05) w.step(at(x, 0.0, 0.0, 0.05), t);
  ASSERT_TRUE(w.first_contact());
  EXPECT_STREQ(w.first_contact()->what, "tine");
  EXPECT_STREQ(w.first_contact()->part, "bottom_board");
  EXPECT_GT(w.pallet_pose().x_m, 5.2);  // pushed along
}

TEST(PalletWorld, TinesBesideTheSlotHitABlock) {
  PalletWorld w(ground_epal(5.0, 0.0));
  double t = 0.0;
  for (double x = 3.0; x <= 4.0; x += 0.01, t += 0.05) w.step(at(x, 0.15, 0.0, kSlotTine), t);
  ASSERT_TRUE(w.first_contact());
  EXPECT_STREQ(w.first_contact()->part, "block");
  EXPECT_NEAR(w.crossing()->lateral_m, 0.15, 1e-9);  // measured before it touched
}

TEST(PalletWorld, DrivingTooDeepTouchesWithTheCarriage) {
  PalletWorld w(ground_epal(5.0, 0.0));
  double t = 0.0;
  for (double x = 3.0; x <= 5.05; x += 0.01, t += 0.05) w.step(at(x, 0.0, 0.0, kSlotTine), t);
  ASSERT_TRUE(w.first_contact());
  EXPECT_STREQ(w.first_contact()->what, "carriage");
}

TEST(PalletWorld, LiftingWithTheTipsOnlyTipsThePallet) {
  PalletWorld w(ground_epal(5.0, 0.0));
  double t = 0.0;
  for (double x = 3.0; x <= 4.0; x += 0.01, t += 0.05) w.step(at(x, 0.0, 0.0, kSlotTine), t);
  for (double h = kSlotTine; h < 0.2; h += 0.002, t += 0.01) w.step(at(4.0, 0.0, 0.0, h, 0.2), t);
  ASSERT_TRUE(w.first_contact());
  EXPECT_STREQ(w.first_contact()->part, "deck_board");
  EXPECT_EQ(w.state(), PalletState::kResting);
}

TEST(PalletWorld, TruckBedPickupAndTheBedEdge) {
  Scenario s = ground_epal(7.05, 0.0);
  s.pallet->on = Support::kTruck;
  TruckSpec truck;
  truck.bed_height_m = 1.2;
  truck.x_m = 7.0;
  s.truck = truck;
  PalletWorld w(s);
  EXPECT_TRUE(w.on_truck());
  const double h = 1.2 + kSlotTine;
  double t = 0.0;
  for (double x = 4.0; x <= 6.98; x += 0.01, t += 0.05) w.step(at(x, 0.0, 0.0, h), t);
  EXPECT_FALSE(w.first_contact());
  EXPECT_FALSE(w.first_truck_contact());
  // Lift and back out; the carriage never went over the edge.
  double z = h;
  for (; z < h + 0.1; z += 0.002, t += 0.01) w.step(at(6.98, 0.0, 0.0, z, 0.2), t);
  EXPECT_EQ(w.state(), PalletState::kCarried);
  EXPECT_FALSE(w.on_truck());
  for (double x = 6.98; x >= 5.0; x -= 0.01, t += 0.05) w.step(at(x, 0.0, 0.0, z), t);
  EXPECT_FALSE(w.first_contact());
  EXPECT_FALSE(w.first_truck_contact());
  // Driving the mast into the bed edge is a truck contact.
  PalletWorld w2(s);
  for (double x = 4.0; x <= 7.3; x += 0.01, t += 0.05) w2.step(at(x, 0.0, 0.0, 1.5), t);
  ASSERT_TRUE(w2.first_truck_contact());
}

TEST(PalletWorld, ColumnsVaryWithinTheType) {
  Scenario s = ground_epal(5.0, 0.0);
  s.pallet->column_shift_m = {0.02, 0.0, 0.0};
  PalletWorld w(s);
  // The left opening is 20 mm wider and its centre 10 mm further left: the slot line moves 5 mm.
  EXPECT_NEAR(w.slot_line_offset_m(), 0.005, 1e-9);
}

}  // namespace
}  // namespace forklift::sim
