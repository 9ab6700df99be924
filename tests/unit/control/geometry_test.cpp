#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "geometry/carriage.hpp"
#include "geometry/pose2.hpp"

namespace forklift::geometry {
namespace {

TEST(Pose2, ComposeThenInverseIsIdentity) {
  const Pose2 a{1.0, 2.0, 0.7};
  const Pose2 b{-0.5, 3.0, -2.9};
  const Pose2 ab = compose(a, b);
  const Pose2 back = compose(inverse(a), ab);
  EXPECT_NEAR(back.x_m, b.x_m, 1e-12);
  EXPECT_NEAR(back.y_m, b.y_m, 1e-12);
  EXPECT_NEAR(back.yaw_rad, b.yaw_rad, 1e-12);
  const Pose2 r = relative(a, ab);
  EXPECT_NEAR(r.x_m, b.x_m, 1e-12);
  EXPECT_NEAR(r.yaw_rad, b.yaw_rad, 1e-12);
}

TEST(Pose2, KnownValues) {
  // A frame 2 m along x, turned left a quarter: its +x is the site's +y.
  const Pose2 f{2.0, 0.0, std::numbers::pi / 2};
  const Point2 p = transform(f, {1.0, 0.0});
  EXPECT_NEAR(p.x_m, 2.0, 1e-12);
  EXPECT_NEAR(p.y_m, 1.0, 1e-12);
  const Point2 q = inverse_transform(f, {2.0, 1.0});
  EXPECT_NEAR(q.x_m, 1.0, 1e-12);
  EXPECT_NEAR(q.y_m, 0.0, 1e-12);
  EXPECT_NEAR(wrap_angle(3.0 * std::numbers::pi / 2), -std::numbers::pi / 2, 1e-12);
  const Pose2 m = interpolate({0, 0, 3.0}, {1, 0, -3.0}, 0.5);  // the short way, through pi
  EXPECT_NEAR(std::abs(m.yaw_rad), std::numbers::pi, 1e-9);
  EXPECT_NEAR(m.x_m, 0.5, 1e-12);
}

TEST(Carriage, SensorHeightFollowsMastAndTilt) {
  const Mount tine{1.10, 0.264, -0.025, 0.0, 0.0, 0.0};
  const Eigen::Isometry3d level = sensor_in_site({0, 0, 0}, {0.30, 0.0}, tine);
  EXPECT_NEAR(level.translation().z(), 0.275, 1e-12);
  EXPECT_NEAR(level.translation().x(), 1.10, 1e-12);
  // Tilting forward by a small angle lowers a point 1.1 m ahead by about 1.1 * angle.
  const double tilt = 0.02;
  const Eigen::Isometry3d tilted = sensor_in_site({0, 0, 0}, {0.30, tilt}, tine);
  EXPECT_NEAR(tilted.translation().z(), 0.275 * std::cos(tilt) - 1.10 * std::sin(tilt), 1e-12);
  // A detection straight ahead of the sensor lands ahead of it in the site frame, at its height.
  const PlacedDetection d = place_in_site(
      sensor_in_site({5, 1, std::numbers::pi / 2}, {0.3, 0.0}, tine), {2.0, 0.0, 0.0});
  EXPECT_NEAR(d.pose.x_m, 5.0 - 0.264, 1e-12);
  EXPECT_NEAR(d.pose.y_m, 1.0 + 1.10 + 2.0, 1e-12);
  EXPECT_NEAR(d.pose.yaw_rad, std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(d.z_m, 0.275, 1e-12);
}

}  // namespace
}  // namespace forklift::geometry
