#include "estimation/odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace forklift::estimation {
namespace {

TEST(Odometry, StraightLine) {
  Odometry o(1.6, 0.0);
  for (int i = 0; i <= 100; ++i) o.update(i * 0.01, 1.0, 0.0);
  EXPECT_NEAR(o.pose().x_m, 1.0, 1e-9);
  EXPECT_NEAR(o.pose().y_m, 0.0, 1e-12);
  EXPECT_NEAR(o.distance_m(), 1.0, 1e-9);
}

TEST(Odometry, ConstantSteeringFollowsTheCircle) {
  const double wheelbase = 1.6;
  const double steer = 0.3;
  const double radius = wheelbase / std::tan(steer);
  Odometry o(wheelbase, 0.0);
  // A quarter circle at 0.5 m/s, 100 Hz.
  const double duration = (M_PI / 2.0) * radius / 0.5;
  const int steps = static_cast<int>(std::round(duration / 0.01));
  for (int i = 0; i <= steps; ++i) o.update(i * 0.01, 0.5, steer);
  const double travelled = steps * 0.01 * 0.5;
  const double angle = travelled / radius;
  EXPECT_NEAR(o.pose().yaw_rad, angle, 1e-9);  // positive steer turns left (counter-clockwise)
  EXPECT_NEAR(o.pose().x_m, radius * std::sin(angle), 1e-6);
  EXPECT_NEAR(o.pose().y_m, radius * (1.0 - std::cos(angle)), 1e-6);
}

TEST(Odometry, ReportsTheTineHeelAheadOfTheAxle) {
  Odometry o(1.6, 0.45);
  EXPECT_DOUBLE_EQ(o.pose().x_m, 0.0);
  EXPECT_DOUBLE_EQ(o.axle_pose().x_m, -0.45);
  o.reset({0.0, 0.0, M_PI / 2.0});
  EXPECT_NEAR(o.pose().x_m, 0.0, 1e-12);
  EXPECT_NEAR(o.pose().y_m, 0.0, 1e-12);
  EXPECT_NEAR(o.axle_pose().y_m, -0.45, 1e-12);
  for (int i = 0; i <= 10; ++i) o.update(i * 0.01, 1.0, 0.0);
  EXPECT_NEAR(o.pose().y_m, 0.1, 1e-9);
}

TEST(Odometry, GapsAreNotIntegrated) {
  Odometry o(1.6, 0.0);
  o.update(0.0, 1.0, 0.0);
  o.update(0.01, 1.0, 0.0);
  o.update(5.0, 1.0, 0.0);   // a 5 s outage must not become a 5 m jump
  o.update(4.0, 1.0, 0.0);   // out of order
  o.update(4.01, 1.0, 0.0);
  EXPECT_NEAR(o.pose().x_m, 0.02, 1e-9);
  EXPECT_EQ(o.gaps(), 2U);
}

TEST(Odometry, ReverseDrivesBackwards) {
  Odometry o(1.6, 0.0);
  for (int i = 0; i <= 50; ++i) o.update(i * 0.01, -0.4, 0.0);
  EXPECT_NEAR(o.pose().x_m, -0.2, 1e-9);
  EXPECT_NEAR(o.distance_m(), 0.2, 1e-9);
}

}  // namespace
}  // namespace forklift::estimation
