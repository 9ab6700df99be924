// PathTracker on sim::ForkliftModel at 100 Hz with a real steering actuator (0.15 s lag, 0.3 deg
// dead band, 60 deg/s) and the drive's 0.4 s lag: Reeds-Shepp manoeuvres end on the goal, the
// reversing law holds only with its point behind the axle (path_tracker.cpp's derivation), the
// commands stay within the limits and step() does not allocate.
#include "control/path_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>

#include "control/reeds_shepp.hpp"
#include "core/alloc_counter.hpp"
#include "geometry/pose2.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::control {
namespace {

using geometry::kDegToRad;
using geometry::Pose2;
constexpr double kDt = 0.01;     // 100 Hz, the loop's rate
constexpr double kHeelM = 0.45;  // drive axle to the vehicle frame (tine heel)

sim::ForkliftModelParams plant_params() {
  sim::ForkliftModelParams p;
  p.steering_time_constant_s = 0.15;
  p.steering_dead_band_rad = 0.3 * kDegToRad;
  return p;
}

Pose2 axle_of(const sim::ForkliftModel& m) {
  const sim::ForkliftState& s = m.state();
  return geometry::ahead({s.x_m, s.y_m, s.yaw_rad}, -kHeelM);
}

std::unique_ptr<Path> plan_path(const Pose2& start, const Pose2& goal,
                                const ReedsSheppOptions& o = {}) {
  auto path = std::make_unique<Path>();
  EXPECT_TRUE(plan_reeds_shepp(start, goal, o, *path).ok());
  return path;
}

struct Drive {
  Pose2 final_axle;
  double max_cross_track_m = 0.0;
  bool done = false;
  bool within_limits = true;
  int cusps_entered = 0;         // times at_cusp went on
  int reversals = 0;             // sign changes of the commanded speed
  bool reversed_moving = false;  // a reversal commanded while the truck still moved
  bool moved_at_cusp = false;    // a speed commanded while at_cusp
  std::uint64_t allocations = 0;
};

struct DriveSetup {
  PathTrackerConfig config{};
  sim::ForkliftModelParams plant = plant_params();
  Pose2 offset{};  // where the truck really starts, relative to the path's start
  double timeout_s = 120.0;
};

// Drives the simulated truck along `path` until the tracker is done or the time runs out.
Drive drive(const Path& path, const DriveSetup& setup = {}) {
  sim::ForkliftModel model(setup.plant, 1);
  const Pose2 heel = geometry::ahead(geometry::compose(path.samples[0].pose, setup.offset), kHeelM);
  model.set_pose(heel.x_m, heel.y_m, heel.yaw_rad);
  const PathTrackerConfig& c = setup.config;
  PathTracker tracker(c);
  tracker.start(path);
  Drive out;
  double last_steer = model.state().steering_angle_rad, last_speed = 0.0;
  bool was_at_cusp = false;
  const std::uint64_t allocations_before = core::alloc_counter::thread_count();
  for (int i = 0; i * kDt < setup.timeout_s; ++i) {
    const sim::ForkliftState& s = model.state();
    TrackerCommand cmd;
    {
      const core::alloc_counter::ScopedCounting counting;
      cmd = tracker.step(axle_of(model), s.speed_mps, s.steering_angle_rad, kDt);
    }
    out.max_cross_track_m = std::max(out.max_cross_track_m, std::abs(cmd.cross_track_m));
    out.within_limits =
        out.within_limits && std::abs(cmd.speed_mps) <= c.max_speed_mps &&
        std::abs(cmd.steer_rad) <= c.max_steer_rad &&
        std::abs(cmd.steer_rad - last_steer) <= c.max_steer_rate_radps * kDt + 1e-12;
    if (cmd.speed_mps * last_speed < 0.0) {
      ++out.reversals;
      out.reversed_moving |= std::abs(s.speed_mps) >= c.standstill_speed_mps;
    }
    if (cmd.speed_mps != 0.0) last_speed = cmd.speed_mps;
    if (cmd.at_cusp && !was_at_cusp) ++out.cusps_entered;
    out.moved_at_cusp |= cmd.at_cusp && cmd.speed_mps != 0.0;
    was_at_cusp = cmd.at_cusp;
    last_steer = cmd.steer_rad;
    if (cmd.done) {
      out.done = true;
      break;
    }
    model.step(kDt, {true, cmd.steer_rad, cmd.speed_mps, 0.0, 0.0, 0.0});
  }
  out.allocations = core::alloc_counter::thread_count() - allocations_before;
  out.final_axle = axle_of(model);
  return out;
}

// Keeps the compiler from eliding an allocation whose result is unused.
const void* volatile g_escape = nullptr;
void escape(const void* p) {
  g_escape = p;
}

double position_error_m(const Drive& r, const Pose2& goal) {
  return std::hypot(r.final_axle.x_m - goal.x_m, r.final_axle.y_m - goal.y_m);
}

double heading_error_rad(const Drive& r, const Pose2& goal) {
  return std::abs(geometry::wrap_angle(r.final_axle.yaw_rad - goal.yaw_rad));
}

// Arrived within 3 cm and 1 deg, on the plan (within 5 cm of it all the way), stopping to reverse
// at every cusp and nowhere else, never beyond the limits.
void expect_manoeuvre(const Pose2& start, const Pose2& goal) {
  const auto path = plan_path(start, goal);
  const Drive r = drive(*path);
  EXPECT_TRUE(r.done);
  EXPECT_TRUE(r.within_limits);
  EXPECT_LT(position_error_m(r, goal), 0.03);
  EXPECT_LT(heading_error_rad(r, goal), 1.0 * kDegToRad);
  EXPECT_LT(r.max_cross_track_m, 0.05);
  EXPECT_EQ(r.cusps_entered, path->cusps);
  EXPECT_EQ(r.reversals, path->cusps);
  EXPECT_FALSE(r.reversed_moving);
  EXPECT_FALSE(r.moved_at_cusp);
  EXPECT_EQ(r.allocations, 0u);
}

TEST(PathTracker, DefaultConfigIsValid) {
  EXPECT_TRUE(validate(PathTrackerConfig{}).ok());
}

TEST(PathTracker, ValidateRejectsAReversingPointThatCannotHold) {
  PathTrackerConfig c;
  c.reverse = {2.0, 1.0, 0.45};  // ahead of the axle: unstable for any positive gains
  EXPECT_FALSE(validate(c).ok());
  c.reverse = {2.0, 1.0, -0.4};  // behind, but by less than k_theta / k_y = 0.5 m
  EXPECT_FALSE(validate(c).ok());
  c.reverse = {2.0, 1.0, -0.6};
  EXPECT_TRUE(validate(c).ok());
  c.forward = {2.0, 1.0, -0.6};  // forward, a point that far behind is the unstable one
  EXPECT_FALSE(validate(c).ok());
  c.forward = {-2.0, 1.0, 0.45};
  EXPECT_FALSE(validate(c).ok());
  c = {};
  c.creep_speed_mps = 2.0 * c.max_speed_mps;
  EXPECT_FALSE(validate(c).ok());
  c = {};
  c.max_steer_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(validate(c).ok());
}

TEST(PathTracker, FromFourMetresToTheSideAndAnyHeading) {
  const Pose2 goal{0.0, 0.0, 0.0};
  for (const double lateral_m : {4.0, -4.0, 1.0}) {
    for (const double heading_deg : {0.0, 30.0, 60.0, 90.0, -45.0, -90.0}) {
      SCOPED_TRACE(::testing::Message() << lateral_m << " m, " << heading_deg << " deg");
      expect_manoeuvre({-3.0, lateral_m, heading_deg * kDegToRad}, goal);
    }
  }
}

TEST(PathTracker, GoalsBehindAndManoeuvresWithCusps) {
  const Pose2 start{0.0, 0.0, 0.0};
  for (const Pose2& goal : {Pose2{-3.0, 0.0, 0.0}, Pose2{-3.0, 0.5, 0.3}, Pose2{-2.0, -1.5, -0.8},
                            Pose2{0.0, 1.0, 0.0} /* parallel shift */,
                            Pose2{0.0, 0.0, std::numbers::pi} /* turn on the spot */,
                            Pose2{1.0, -2.0, -std::numbers::pi / 2}, Pose2{0.5, 0.3, 0.0},
                            Pose2{-4.0, 3.0, std::numbers::pi / 2}}) {
    SCOPED_TRACE(::testing::Message() << goal.x_m << ", " << goal.y_m << ", " << goal.yaw_rad);
    expect_manoeuvre(start, goal);
  }
}

TEST(PathTracker, StraightStopsOnThePointBothWays) {
  for (const double length_m : {3.0, -3.0, 0.3, -0.3}) {
    SCOPED_TRACE(length_m);
    const Pose2 start{1.0, 2.0, 0.4};
    const Pose2 goal = geometry::ahead(start, length_m);
    const Drive r = drive(*plan_path(start, goal));
    EXPECT_TRUE(r.done);
    EXPECT_LT(position_error_m(r, goal), 0.01);
    EXPECT_LT(heading_error_rad(r, goal), 0.1 * kDegToRad);
  }
}

// The derivation in path_tracker.cpp: reversing along a straight 8 m from 10 cm to the side and
// 2 deg off, the point 2 m behind the axle brings the truck onto the line; the same law on the
// axle itself or on the tine heel ahead of it turns the truck away.
TEST(PathTracker, ReversingHoldsOnlyWithThePointBehindTheAxle) {
  const auto path = plan_path({0, 0, 0}, {-8.0, 0.0, 0.0});
  DriveSetup setup;
  setup.offset = {0.0, 0.10, 2.0 * kDegToRad};
  setup.timeout_s = 60.0;
  const Drive behind = drive(*path, setup);
  EXPECT_TRUE(behind.done);
  EXPECT_LT(position_error_m(behind, {-8.0, 0.0, 0.0}), 0.01);
  EXPECT_LT(heading_error_rad(behind, {-8.0, 0.0, 0.0}), 0.5 * kDegToRad);
  EXPECT_LT(behind.max_cross_track_m, 0.11);
  for (const double point_ahead_m : {0.0, 0.45}) {
    SCOPED_TRACE(point_ahead_m);
    setup.config.reverse.point_ahead_m = point_ahead_m;
    const Drive ahead = drive(*path, setup);
    EXPECT_GT(ahead.max_cross_track_m, 0.5);
  }
}

// Forward the mirror image: the tine heel holds; a point 1 m behind the axle with k_theta / k_y
// = 0.5 m does not.
TEST(PathTracker, ForwardPointFarBehindTheAxleDoesNotHold) {
  const auto path = plan_path({0, 0, 0}, {8.0, 0.0, 0.0});
  DriveSetup setup;
  setup.offset = {0.0, 0.10, 2.0 * kDegToRad};
  setup.config.forward = {2.0, 1.0, 0.45};
  const Drive heel = drive(*path, setup);
  EXPECT_LT(position_error_m(heel, {8.0, 0.0, 0.0}), 0.01);
  EXPECT_LT(heel.max_cross_track_m, 0.11);
  setup.config.forward.point_ahead_m = -1.0;
  EXPECT_GT(drive(*path, setup).max_cross_track_m, 0.5);
}

TEST(PathTracker, SlowsInTightCurvature) {
  // 3 m straight, then a quarter turn on a 1 m radius (1.01 rad of steering).
  const ReedsSheppOptions tight{1.0, 0.05};
  const auto path = plan_path({0, 0, 0}, {4.0, 1.0, std::numbers::pi / 2}, tight);
  ASSERT_EQ(path->cusps, 0);
  const PathTrackerConfig c;
  sim::ForkliftModel model(plant_params(), 1);
  const Pose2 heel = geometry::ahead(path->samples[0].pose, kHeelM);
  model.set_pose(heel.x_m, heel.y_m, heel.yaw_rad);
  PathTracker tracker(c);
  tracker.start(*path);
  double fastest_straight = 0.0, fastest_arc = 0.0;
  for (int i = 0; i < 6000; ++i) {
    const sim::ForkliftState& s = model.state();
    const TrackerCommand cmd = tracker.step(axle_of(model), s.speed_mps, s.steering_angle_rad, kDt);
    if (cmd.done) break;
    const double s_m = path->length_m - cmd.remaining_m;
    if (s_m < 2.0) fastest_straight = std::max(fastest_straight, cmd.speed_mps);
    if (s_m > 3.05) fastest_arc = std::max(fastest_arc, cmd.speed_mps);
    model.step(kDt, {true, cmd.steer_rad, cmd.speed_mps, 0.0, 0.0, 0.0});
  }
  EXPECT_TRUE(tracker.done());
  EXPECT_NEAR(fastest_straight, c.max_speed_mps, 1e-9);
  EXPECT_LE(fastest_arc, std::sqrt(c.max_lateral_accel_mps2 * 1.0) + 1e-9);
  EXPECT_GT(fastest_arc, 0.5 * std::sqrt(c.max_lateral_accel_mps2 * 1.0));
}

// Whatever it is fed (poses off the path, noise, NaN), the commands stay within the limits, the
// progress never goes back and nothing is allocated.
TEST(PathTracker, CommandsStayWithinLimitsOnAnyInput) {
  const auto path = plan_path({0, 0, 0}, {0.0, 1.0, 0.0});
  const PathTrackerConfig c;
  PathTracker tracker(c);
  tracker.start(*path);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> xy(-3.0, 3.0), yaw(-std::numbers::pi, std::numbers::pi),
      speed(-2.0, 2.0), steer(-1.5, 1.5);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double last_steer = 0.0;
  std::size_t last_index = 0;
  std::uint64_t allocations = 0;
  for (int i = 0; i < 20000; ++i) {
    const bool bad = i % 97 == 0;
    const Pose2 pose{bad ? nan : xy(rng), xy(rng), yaw(rng)};
    const double measured_speed = i % 89 == 0 ? nan : speed(rng);
    const double measured_steer = i % 83 == 0 ? nan : steer(rng);
    const std::uint64_t before = core::alloc_counter::thread_count();
    TrackerCommand cmd;
    {
      const core::alloc_counter::ScopedCounting counting;
      cmd = tracker.step(pose, measured_speed, measured_steer, kDt);
    }
    allocations += core::alloc_counter::thread_count() - before;
    ASSERT_TRUE(std::isfinite(cmd.speed_mps) && std::isfinite(cmd.steer_rad)) << i;
    ASSERT_LE(std::abs(cmd.speed_mps), c.max_speed_mps) << i;
    ASSERT_LE(std::abs(cmd.steer_rad), c.max_steer_rad) << i;
    if (i > 0) {
      ASSERT_LE(std::abs(cmd.steer_rad - last_steer), c.max_steer_rate_radps * kDt + 1e-12);
    }
    if (bad) {
      EXPECT_EQ(cmd.speed_mps, 0.0);
    }
    ASSERT_GE(tracker.progress_index(), last_index) << i;
    last_steer = cmd.steer_rad;
    last_index = tracker.progress_index();
  }
  EXPECT_EQ(allocations, 0u);
  // The counter does count on this thread.
  const std::uint64_t before = core::alloc_counter::thread_count();
  {
    const core::alloc_counter::ScopedCounting counting;
    escape(std::make_unique<int>(1).get());
  }
  EXPECT_GT(core::alloc_counter::thread_count(), before);
}

TEST(PathTracker, WithoutAPathItIsDone) {
  PathTracker tracker{PathTrackerConfig{}};
  const TrackerCommand cmd = tracker.step({0, 0, 0}, 0.0, 0.2, kDt);
  EXPECT_TRUE(cmd.done);
  EXPECT_EQ(cmd.speed_mps, 0.0);
  EXPECT_DOUBLE_EQ(cmd.steer_rad, 0.2);  // holds the wheel where it is
}

TEST(PathTracker, AtTheGoalAlreadyItWaitsForStandstill) {
  const auto path = plan_path({1, 1, 1}, {1, 1, 1});
  ASSERT_EQ(path->count, 1u);
  PathTracker tracker{PathTrackerConfig{}};
  tracker.start(*path);
  EXPECT_FALSE(tracker.step({1, 1, 1}, 0.3, 0.0, kDt).done);
  const TrackerCommand cmd = tracker.step({1, 1, 1}, 0.0, 0.0, kDt);
  EXPECT_TRUE(cmd.done);
  EXPECT_EQ(cmd.speed_mps, 0.0);
}

}  // namespace
}  // namespace forklift::control
