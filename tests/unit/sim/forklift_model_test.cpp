#include "sim/forklift_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "geometry/pose2.hpp"

namespace forklift::sim {
namespace {

constexpr double kDt = 0.01;
using geometry::kDegToRad;

ActuatorInputs drive(double speed_mps, double steering_rad = 0.0) {
  ActuatorInputs in;
  in.enabled = true;
  in.speed_mps = speed_mps;
  in.steering_angle_rad = steering_rad;
  return in;
}

void run(ForkliftModel& model, const ActuatorInputs& in, double duration_s) {
  const int steps = static_cast<int>(std::lround(duration_s / kDt));
  for (int i = 0; i < steps; ++i) model.step(kDt, in);
}

struct Point {
  double x;
  double y;
};

Point drive_axle(const ForkliftModel& model) {
  const auto& s = model.state();
  const double a = model.params().load_distance_m;
  return {s.x_m - a * std::cos(s.yaw_rad), s.y_m - a * std::sin(s.yaw_rad)};
}

// Centre of the circle through three points.
Point circumcentre(Point p, Point q, Point r) {
  const double d = 2.0 * (p.x * (q.y - r.y) + q.x * (r.y - p.y) + r.x * (p.y - q.y));
  const double p2 = p.x * p.x + p.y * p.y;
  const double q2 = q.x * q.x + q.y * q.y;
  const double r2 = r.x * r.x + r.y * r.y;
  return {(p2 * (q.y - r.y) + q2 * (r.y - p.y) + r2 * (p.y - q.y)) / d,
          (p2 * (r.x - q.x) + q2 * (p.x - r.x) + r2 * (q.x - p.x)) / d};
}

TEST(ForkliftModel, StartsAtRestWithForksDown) {
  const ForkliftModel model({}, 1);
  const auto& s = model.state();
  EXPECT_EQ(s.x_m, 0.0);
  EXPECT_EQ(s.speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(s.mast_height_m, 0.05);
  EXPECT_EQ(s.tilt_rad, 0.0);
  EXPECT_EQ(s.encoder_count, 0);
}

TEST(ForkliftModel, SmallSpeedStepFollowsTheTimeConstant) {
  // 0.2 m/s / 0.4 s = 0.5 m/s^2 < the 0.8 m/s^2 limit: a pure first-order response.
  ForkliftModel model({}, 1);
  run(model, drive(0.2), 0.4);
  EXPECT_NEAR(model.state().speed_mps, 0.2 * (1.0 - std::exp(-1.0)), 1e-9);
  run(model, drive(0.2), 1.6);  // 5 time constants in all
  EXPECT_NEAR(model.state().speed_mps, 0.2 * (1.0 - std::exp(-5.0)), 1e-9);
}

TEST(ForkliftModel, LargeSpeedStepIsAccelerationLimitedThenReachesTheSetpoint) {
  ForkliftModel model({}, 1);
  run(model, drive(1.5), 0.5);
  EXPECT_NEAR(model.state().speed_mps, 0.8 * 0.5, 1e-9);
  EXPECT_NEAR(model.state().acceleration_mps2, 0.8, 1e-9);
  run(model, drive(1.5), 6.0);
  EXPECT_NEAR(model.state().speed_mps, 1.5, 1e-3);
  EXPECT_LE(model.state().speed_mps, 1.5);
}

TEST(ForkliftModel, DriveDecelerationIsLimited) {
  ForkliftModel model({}, 1);
  run(model, drive(2.0), 10.0);
  ASSERT_NEAR(model.state().speed_mps, 2.0, 1e-3);
  const double v0 = model.state().speed_mps;
  run(model, drive(0.0), 0.5);
  EXPECT_NEAR(model.state().speed_mps, v0 - 1.2 * 0.5, 1e-9);
  EXPECT_FALSE(model.state().braking);
}

TEST(ForkliftModel, SpeedCommandIsClampedToTheForwardAndReverseMaxima) {
  ForkliftModel forward({}, 1);
  run(forward, drive(4.0), 15.0);
  EXPECT_NEAR(forward.state().speed_mps, 2.0, 1e-6);
  ForkliftModel reverse({}, 1);
  run(reverse, drive(-4.0), 15.0);
  EXPECT_NEAR(reverse.state().speed_mps, -1.5, 1e-6);
  EXPECT_LT(reverse.state().x_m, -10.0);
}

TEST(ForkliftModel, SteeringIsRateLimitedAndSaturates) {
  ForkliftModel model({}, 1);
  ActuatorInputs in = drive(0.0, 2.0);
  run(model, in, 0.5);
  EXPECT_NEAR(model.state().steering_angle_rad, 60.0 * kDegToRad * 0.5, 1e-9);
  run(model, in, 1.5);
  EXPECT_NEAR(model.state().steering_angle_rad, 75.0 * kDegToRad, 1e-12);
  in.steering_angle_rad = -2.0;
  run(model, in, 1.0);  // 60 deg back from +75
  EXPECT_NEAR(model.state().steering_angle_rad, 15.0 * kDegToRad, 1e-9);
  run(model, in, 3.0);
  EXPECT_NEAR(model.state().steering_angle_rad, -75.0 * kDegToRad, 1e-12);
}

TEST(ForkliftModel, PositiveSteeringTurnsLeftForwardAndRightInReverse) {
  ForkliftModel forward({}, 1);
  run(forward, drive(0.0, 0.3), 1.0);
  run(forward, drive(0.5, 0.3), 2.0);
  EXPECT_GT(forward.state().yaw_rad, 0.1);
  EXPECT_GT(forward.state().y_m, 0.0);
  EXPECT_GT(forward.state().yaw_rate_radps, 0.0);

  ForkliftModel reverse({}, 1);
  run(reverse, drive(0.0, 0.3), 1.0);
  run(reverse, drive(-0.5, 0.3), 2.0);
  EXPECT_LT(reverse.state().yaw_rad, -0.1);
  EXPECT_LT(reverse.state().yaw_rate_radps, 0.0);
}

TEST(ForkliftModel, TurningRadiusIsWheelbaseOverTanSteerAtTheDriveAxle) {
  const double steer = 0.5;
  ForkliftModel model({}, 1);
  run(model, drive(0.0, steer), 1.0);  // steer at standstill first
  ASSERT_NEAR(model.state().steering_angle_rad, steer, 1e-12);
  std::vector<Point> axle;
  std::vector<Point> heel;
  for (int i = 0; i < 3000; ++i) {
    model.step(kDt, drive(0.5, steer));
    axle.push_back(drive_axle(model));
    heel.push_back({model.state().x_m, model.state().y_m});
  }
  // Sample after the speed has settled (the geometry does not depend on speed anyway).
  const Point centre = circumcentre(axle[1000], axle[1700], axle[2400]);
  const double expected = 1.6 / std::tan(steer);
  EXPECT_NEAR(expected, model.turning_radius_m(steer), 1e-12);
  for (std::size_t i = 500; i < axle.size(); i += 250) {
    EXPECT_NEAR(std::hypot(axle[i].x - centre.x, axle[i].y - centre.y), expected, 1e-6);
    // The tine heel is 0.45 m ahead of the axle, perpendicular to the radius.
    EXPECT_NEAR(std::hypot(heel[i].x - centre.x, heel[i].y - centre.y), std::hypot(expected, 0.45),
                1e-6);
  }
  EXPECT_GT(centre.y, 0.0);  // turning left: the centre is on the left of the start pose
  EXPECT_NEAR(model.state().yaw_rate_radps, model.state().speed_mps * std::tan(steer) / 1.6, 1e-12);
}

TEST(ForkliftModel, ServiceBrakeStopsWithinTheComputedDistance) {
  for (const double brake : {1.0, 0.5}) {
    ForkliftModel model({}, 1);
    run(model, drive(2.0), 10.0);
    const double v0 = model.state().speed_mps;
    const double start = model.state().odometer_m;
    ActuatorInputs in = drive(2.0);
    in.brake = brake;
    run(model, in, 3.0);
    const double decel = 2.5 * brake;
    EXPECT_EQ(model.state().speed_mps, 0.0) << brake;
    EXPECT_TRUE(model.state().braking);
    EXPECT_NEAR(model.state().odometer_m - start, v0 * v0 / (2.0 * decel), 1e-9) << brake;
  }
}

TEST(ForkliftModel, DisabledTruckMakesAControlledStop) {
  ForkliftModel model({}, 1);
  run(model, drive(-1.5), 10.0);
  const double v0 = model.state().speed_mps;
  ASSERT_LT(v0, -1.4);
  const double start = model.state().wheel_travel_m;
  ActuatorInputs in = drive(-1.5);
  in.enabled = false;
  model.step(kDt, in);
  EXPECT_NEAR(model.state().speed_mps, v0 + 1.5 * kDt, 1e-12);
  run(model, in, 2.0);
  EXPECT_EQ(model.state().speed_mps, 0.0);
  EXPECT_NEAR(model.state().wheel_travel_m - start, -v0 * v0 / (2.0 * 1.5), 1e-9);
  run(model, in, 1.0);
  EXPECT_NEAR(model.state().wheel_travel_m - start, -v0 * v0 / (2.0 * 1.5), 1e-9);
}

TEST(ForkliftModel, LiftIsRateLimitedAndStaysInRange) {
  ForkliftModel model({}, 1);
  ActuatorInputs in;
  in.lift_velocity_mps = 1.0;  // above the 0.45 m/s limit
  run(model, in, 1.0);
  EXPECT_NEAR(model.state().mast_height_m, 0.05 + 0.45, 1e-9);
  EXPECT_NEAR(model.state().lift_velocity_mps, 0.45, 1e-9);
  run(model, in, 10.0);
  EXPECT_DOUBLE_EQ(model.state().mast_height_m, 4.0);
  EXPECT_EQ(model.state().lift_velocity_mps, 0.0);
  in.lift_velocity_mps = -1.0;
  run(model, in, 1.0);
  EXPECT_NEAR(model.state().mast_height_m, 3.5, 1e-9);
  EXPECT_NEAR(model.state().lift_velocity_mps, -0.5, 1e-9);
  run(model, in, 10.0);
  EXPECT_DOUBLE_EQ(model.state().mast_height_m, 0.05);
}

TEST(ForkliftModel, TiltIsRateLimitedAndStaysInRange) {
  ForkliftModel model({}, 1);
  ActuatorInputs in;
  in.tilt_rad = 0.5;
  run(model, in, 1.0);
  EXPECT_NEAR(model.state().tilt_rad, 4.0 * kDegToRad, 1e-9);
  run(model, in, 2.0);
  EXPECT_NEAR(model.state().tilt_rad, 5.0 * kDegToRad, 1e-12);
  in.tilt_rad = -0.5;
  run(model, in, 2.0);
  EXPECT_NEAR(model.state().tilt_rad, -3.0 * kDegToRad, 1e-9);
  run(model, in, 5.0);
  EXPECT_NEAR(model.state().tilt_rad, -10.0 * kDegToRad, 1e-12);
}

TEST(ForkliftModel, EncoderCountIsTheFloorOfTheTravelInCounts) {
  ForkliftModelParams params;
  params.encoder_counts_per_m = 100.0;  // 1 cm per count makes the steps visible
  ForkliftModel model(params, 1);
  std::int64_t previous = 0;
  for (int i = 0; i < 300; ++i) {
    model.step(kDt, drive(0.3));
    const auto& s = model.state();
    EXPECT_EQ(s.encoder_count, static_cast<std::int64_t>(std::floor(s.wheel_travel_m * 100.0)));
    EXPECT_GE(s.encoder_count, previous);
    previous = s.encoder_count;
  }
  EXPECT_GT(previous, 50);
  // Reverse past the start: counts go negative, still floored.
  for (int i = 0; i < 1200; ++i) model.step(kDt, drive(-0.3));
  const auto& s = model.state();
  ASSERT_LT(s.wheel_travel_m, 0.0);
  EXPECT_EQ(s.encoder_count, static_cast<std::int64_t>(std::floor(s.wheel_travel_m * 100.0)));
  EXPECT_LT(s.encoder_count, 0);
  EXPECT_GT(s.odometer_m, std::abs(s.wheel_travel_m) + 1.5);
}

TEST(ForkliftModel, YawRateSensorHasTheConfiguredBiasAndNoise) {
  ForkliftModelParams params;
  params.yaw_rate_bias_radps = 0.01;
  params.yaw_rate_noise_sigma_radps = 0.02;
  ForkliftModel model(params, 42);
  constexpr int kSamples = 40000;
  double sum = 0.0;
  double sum_sq = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    model.step(kDt, ActuatorInputs{});
    ASSERT_EQ(model.state().yaw_rate_radps, 0.0);
    const double m = model.state().measured_yaw_rate_radps;
    sum += m;
    sum_sq += m * m;
  }
  const double mean = sum / kSamples;
  const double sigma = std::sqrt(sum_sq / kSamples - mean * mean);
  // 5 standard errors: sigma / sqrt(N) = 1e-4 for the mean, about 0.35 % for sigma.
  EXPECT_NEAR(mean, 0.01, 5e-4);
  EXPECT_NEAR(sigma, 0.02, 0.02 * 0.02);
}

TEST(ForkliftModel, SameSeedSameTrajectoryDifferentSeedDifferentNoise) {
  auto trajectory = [](std::uint64_t seed) {
    ForkliftModel model({}, seed);
    std::vector<ForkliftState> out;
    for (int i = 0; i < 500; ++i) {
      model.step(kDt, drive(1.0, 0.4 * std::sin(i * 0.02)));
      out.push_back(model.state());
    }
    return out;
  };
  const auto a = trajectory(7);
  const auto b = trajectory(7);
  const auto c = trajectory(8);
  int noise_differs = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x_m, b[i].x_m);
    EXPECT_EQ(a[i].yaw_rad, b[i].yaw_rad);
    EXPECT_EQ(a[i].measured_yaw_rate_radps, b[i].measured_yaw_rate_radps);
    EXPECT_EQ(a[i].x_m, c[i].x_m);  // the dynamics are noise-free
    if (a[i].measured_yaw_rate_radps != c[i].measured_yaw_rate_radps) ++noise_differs;
  }
  EXPECT_EQ(noise_differs, static_cast<int>(a.size()));
}

TEST(ForkliftModel, SetPoseMovesTheTruckAndTheMotionFollowsItsHeading) {
  ForkliftModel model({}, 1);
  model.set_pose(3.0, -2.0, std::numbers::pi / 2.0);
  run(model, drive(0.5), 4.0);
  EXPECT_NEAR(model.state().x_m, 3.0, 1e-9);
  EXPECT_NEAR(model.state().y_m, -2.0 + model.state().odometer_m, 1e-9);
}

TEST(ForkliftModel, NegativeOrNonFiniteInputsAreHarmless) {
  ForkliftModel model({}, 1);
  model.step(-1.0, drive(1.0));
  EXPECT_EQ(model.state().time_s, 0.0);
  ActuatorInputs in = drive(std::nan(""), std::nan(""));
  in.tilt_rad = std::nan("");
  run(model, in, 1.0);
  EXPECT_EQ(model.state().speed_mps, 0.0);
  EXPECT_EQ(model.state().steering_angle_rad, 0.0);
  EXPECT_EQ(model.state().tilt_rad, 0.0);
}

}  // namespace
}  // namespace forklift::sim
