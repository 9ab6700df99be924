// The seed's steering law mapped to the rear-steered truck, on the simulated plant (steering lag
// and dead band): sign conventions, convergence, and why the last metres use the heel.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "control/steering.hpp"
#include "geometry/pose2.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::control {
namespace {

using geometry::kDegToRad;

struct LawOutcome {
  double tips_lateral_m;
  double heading_rad;
};

// Drives the plant (heel pose in its state) along the line y = 0 with `law` on the point `lead`
// ahead of the axle, from (y0, yaw0) until the tips have travelled `distance_m`.
LawOutcome drive(const SteeringGeometry& g, const SteeringLawGains& gains, double y0, double yaw0,
                 double distance_m, double speed) {
  sim::ForkliftModelParams p;
  p.steering_time_constant_s = 0.15;
  p.steering_dead_band_rad = 0.3 * kDegToRad;
  sim::ForkliftModel m(p, 1);
  m.set_pose(-10.0, y0, yaw0);
  SteeringLaw law(g, gains);
  const ReferenceLine line{{0.0, 0.0, 0.0}};
  double steer = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const sim::ForkliftState& s = m.state();
    const geometry::Pose2 axle = geometry::ahead({s.x_m, s.y_m, s.yaw_rad}, -0.45);
    const LineTracking tips = track_error(axle, 1.65, line);
    if (s.odometer_m >= distance_m) return {tips.lateral_m, tips.heading_rad};
    if (i % 2 == 0) steer = law.steer(track_error(axle, g.lead_m, line), speed, 0.0, 0.01);
    m.step(0.005, {.enabled = true, .steering_angle_rad = steer, .speed_mps = speed});
  }
  return {1e9, 1e9};
}

TEST(SteeringLaw, SteersTowardsTheLineBothSides) {
  SteeringGeometry g;
  SteeringLaw law(g, {});
  // Left of the line (positive lateral): steer right (negative), and the reverse.
  EXPECT_LT(law.steer({0.2, 0.0, -3.0}, 0.5, 0.0, 1.0), 0.0);
  law.reset(0.0);
  EXPECT_GT(law.steer({-0.2, 0.0, -3.0}, 0.5, 0.0, 1.0), 0.0);
  law.reset(0.0);
  // Rate-limited: one 10 ms step moves at most max_steer_rate x 10 ms.
  EXPECT_NEAR(std::abs(law.steer({1.0, 0.0, -3.0}, 0.5, 0.0, 0.01)), g.max_steer_rate_radps * 0.01,
              1e-12);
}

TEST(SteeringLaw, ConvergesFromAFewDecimetresOnTheLaggingPlant) {
  const SteeringGeometry tips{1.6, 1.65, 1.0, 0.7};
  for (const double y0 : {0.3, -0.3}) {
    for (const double yaw0 : {10.0 * kDegToRad, -10.0 * kDegToRad}) {
      const LawOutcome r = drive(tips, SteeringLawGains{}, y0, yaw0, 6.0, 0.4);
      EXPECT_LT(std::abs(r.tips_lateral_m), 0.01) << y0 << " " << yaw0;
      EXPECT_LT(std::abs(r.heading_rad), 0.5 * kDegToRad) << y0 << " " << yaw0;
    }
  }
}

TEST(SteeringLaw, FineLawOnTheHeelSettlesTheHeadingFaster) {
  // From 10 cm and 3 deg, 3 m at the insertion speed.
  const SteeringGeometry tips{1.6, 1.65, 1.0, 0.7};
  const SteeringGeometry heel{1.6, 0.45, 1.0, 0.7};
  const LawOutcome with_tips = drive(tips, SteeringLawGains{}, 0.1, 3.0 * kDegToRad, 3.0, 0.15);
  const LawOutcome with_heel =
      drive(heel, SteeringLawGains{10.0, 3.5}, 0.1, 3.0 * kDegToRad, 3.0, 0.15);
  EXPECT_LT(std::abs(with_heel.heading_rad), std::abs(with_tips.heading_rad));
  EXPECT_LT(std::abs(with_heel.heading_rad), 0.4 * kDegToRad);
  EXPECT_LT(std::abs(with_heel.tips_lateral_m), 0.01);
}

}  // namespace
}  // namespace forklift::control
