#include "control/reeds_shepp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>

namespace forklift::control {
namespace {

using geometry::Pose2;

// A Path is ~100 kB: on the heap, not on the test's stack.
std::unique_ptr<Path> plan(const Pose2& start, const Pose2& goal, const ReedsSheppOptions& o = {}) {
  auto path = std::make_unique<Path>();
  const Result<void> r = plan_reeds_shepp(start, goal, o, *path);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().what);
  return path;
}

void expect_pose(const Pose2& a, const Pose2& b, double tol) {
  EXPECT_NEAR(a.x_m, b.x_m, tol);
  EXPECT_NEAR(a.y_m, b.y_m, tol);
  EXPECT_NEAR(geometry::wrap_angle(a.yaw_rad - b.yaw_rad), 0.0, tol);
}

// Every sample's direction and curvature must predict the next pose with the unicycle model of
// the drive axle (x' = v cos yaw, y' = v sin yaw, yaw' = v tan(steer) / L), to O(step^2); the
// spacing is at most the step and s_m is the distance travelled.
void expect_kinematic(const Path& p, double step_m) {
  ASSERT_GE(p.count, 1u);
  const double tol = step_m * step_m;
  for (std::size_t i = 0; i + 1 < p.count; ++i) {
    const PathSample& a = p.samples[i];
    const PathSample& b = p.samples[i + 1];
    const double ds = b.s_m - a.s_m;
    ASSERT_GT(ds, 0.0) << i;
    ASSERT_LE(ds, step_m + 1e-9) << i;
    const double mid = a.pose.yaw_rad + 0.5 * a.curvature_1pm * ds;
    EXPECT_NEAR(b.pose.x_m - a.pose.x_m, a.direction * ds * std::cos(mid), tol) << i;
    EXPECT_NEAR(b.pose.y_m - a.pose.y_m, a.direction * ds * std::sin(mid), tol) << i;
    EXPECT_NEAR(geometry::wrap_angle(b.pose.yaw_rad - a.pose.yaw_rad), a.curvature_1pm * ds, tol)
        << i;
    EXPECT_TRUE(a.direction == 1 || a.direction == -1);
  }
  EXPECT_DOUBLE_EQ(p.length_m, p.samples[p.count - 1].s_m);
  int cusps = 0;
  for (std::size_t i = 1; i < p.count; ++i) {
    if (p.samples[i].direction != p.samples[i - 1].direction) ++cusps;
  }
  EXPECT_EQ(cusps, p.cusps);
}

TEST(ReedsShepp, StraightAheadIsOneForwardStraight) {
  const Pose2 start{1.0, 2.0, 0.5};
  const Pose2 goal = geometry::ahead(start, 3.0);
  const auto p = plan(start, goal);
  EXPECT_NEAR(p->length_m, 3.0, 1e-9);
  EXPECT_EQ(p->cusps, 0);
  EXPECT_EQ(p->count, 61u);  // 3 m every 5 cm, both ends
  for (std::size_t i = 0; i < p->count; ++i) {
    EXPECT_EQ(p->samples[i].direction, 1);
    EXPECT_EQ(p->samples[i].curvature_1pm, 0.0);
    EXPECT_NEAR(p->samples[i].s_m, 0.05 * static_cast<double>(i), 1e-9);
  }
  expect_pose(p->samples[0].pose, start, 0.0);
  expect_pose(p->samples[p->count - 1].pose, goal, 0.0);
  expect_kinematic(*p, 0.05);
}

TEST(ReedsShepp, GoalBehindIsOneReverseStraight) {
  const Pose2 start{0.0, 0.0, std::numbers::pi / 2};
  const Pose2 goal = geometry::ahead(start, -2.0);
  const auto p = plan(start, goal);
  EXPECT_NEAR(p->length_m, 2.0, 1e-9);
  EXPECT_EQ(p->cusps, 0);
  for (std::size_t i = 0; i < p->count; ++i) EXPECT_EQ(p->samples[i].direction, -1);
  expect_pose(p->samples[p->count - 1].pose, goal, 0.0);
  expect_kinematic(*p, 0.05);
}

TEST(ReedsShepp, ArcSignsFollowTheProjectConvention) {
  const double r = 1.5;
  // A quarter turn to the left driving forward: the steering and the path both turn left.
  const auto left = plan({0, 0, 0}, {r, r, std::numbers::pi / 2});
  EXPECT_NEAR(left->length_m, r * std::numbers::pi / 2, 1e-9);
  EXPECT_EQ(left->cusps, 0);
  EXPECT_EQ(left->samples[0].direction, 1);
  EXPECT_NEAR(left->samples[0].curvature_1pm, 1.0 / r, 1e-12);
  // Reversing a quarter turn with the steering to the left (yaw' = v tan(steer) / L < 0): the
  // heading falls as the truck travels, so the path's curvature is negative.
  const auto back = plan({0, 0, 0}, {-r, r, -std::numbers::pi / 2});
  EXPECT_NEAR(back->length_m, r * std::numbers::pi / 2, 1e-9);
  EXPECT_EQ(back->cusps, 0);
  EXPECT_EQ(back->samples[0].direction, -1);
  EXPECT_NEAR(back->samples[0].curvature_1pm, -1.0 / r, 1e-12);
  expect_kinematic(*left, 0.05);
  expect_kinematic(*back, 0.05);
}

TEST(ReedsShepp, LateralShiftNeedsCusps) {
  // A parallel-parking-like shift of 1 m to the left, same heading: no forward-only path is this
  // short, so the shortest one reverses.
  const Pose2 start{0.0, 0.0, 0.0};
  const Pose2 goal{0.0, 1.0, 0.0};
  const auto p = plan(start, goal);
  EXPECT_GE(p->cusps, 1);
  bool forward = false, reverse = false;
  for (std::size_t i = 0; i < p->count; ++i) {
    forward |= p->samples[i].direction > 0;
    reverse |= p->samples[i].direction < 0;
  }
  EXPECT_TRUE(forward && reverse);
  expect_pose(p->samples[p->count - 1].pose, goal, 0.0);
  expect_kinematic(*p, 0.05);
}

TEST(ReedsShepp, RandomPathsAgreeWithTheKinematics) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> xy(-6.0, 6.0), yaw(-std::numbers::pi, std::numbers::pi);
  for (int trial = 0; trial < 50; ++trial) {
    const Pose2 start{xy(rng), xy(rng), yaw(rng)};
    const Pose2 goal{xy(rng), xy(rng), yaw(rng)};
    const ReedsSheppOptions options{1.0 + 0.02 * trial, 0.03 + 0.001 * trial};
    const auto p = plan(start, goal, options);
    SCOPED_TRACE(trial);
    expect_pose(p->samples[0].pose, start, 1e-12);
    expect_pose(p->samples[p->count - 1].pose, goal, 0.0);
    // The sampled poses land on the goal without the final overwrite too: the second-last sample
    // is one step before it.
    expect_kinematic(*p, options.step_m);
    EXPECT_GE(p->length_m, std::hypot(goal.x_m - start.x_m, goal.y_m - start.y_m) - 1e-9);
  }
}

TEST(ReedsShepp, SameStartAndGoalIsOneSample) {
  const auto p = plan({1, 1, 1}, {1, 1, 1});
  EXPECT_EQ(p->count, 1u);
  EXPECT_EQ(p->length_m, 0.0);
  EXPECT_EQ(p->cusps, 0);
}

TEST(ReedsShepp, TooManySamplesIsAnError) {
  auto p = std::make_unique<Path>();
  p->count = 5;
  // 3 m at 1 mm needs 3001 samples.
  const Result<void> fine = plan_reeds_shepp({0, 0, 0}, {3, 0, 0}, {1.5, 0.001}, *p);
  ASSERT_FALSE(fine.ok());
  EXPECT_EQ(fine.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(p->count, 0u);
  // Just within the limit: 2047 intervals.
  EXPECT_TRUE(plan_reeds_shepp({0, 0, 0}, {2.047, 0, 0}, {1.5, 0.001}, *p).ok());
  EXPECT_EQ(p->count, kMaxPathSamples);
  // A goal very far away must not overflow the count.
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1e300, 0, 0}, {}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1e300, 0, 0}, {1.5, 1e300}, *p).ok());
  // Not a sample-count case but as absurd: the goal 10^5 turning radii away.
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {10.0, 0, 0}, {1e-4, 1.0}, *p).ok());
}

TEST(ReedsShepp, NonFiniteInputsAreErrors) {
  auto p = std::make_unique<Path>();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(plan_reeds_shepp({nan, 0, 0}, {1, 0, 0}, {}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1, inf, 0}, {}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1, 0, -inf}, {}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1, 0, 0}, {nan, 0.05}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1, 0, 0}, {0.0, 0.05}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1, 0, 0}, {1.5, 0.0}, *p).ok());
  EXPECT_FALSE(plan_reeds_shepp({0, 0, 0}, {1, 0, 0}, {1.5, inf}, *p).ok());
  const Result<void> r = plan_reeds_shepp({nan, 0, 0}, {1, 0, 0}, {}, *p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(p->count, 0u);
}

}  // namespace
}  // namespace forklift::control
