// Odometry, pose history and the two Kalman filters on virtual time: known inputs, known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <optional>
#include <random>

#include "estimation/odometry.hpp"
#include "estimation/pallet_filter.hpp"
#include "estimation/pose_history.hpp"
#include "estimation/truck_bed_filter.hpp"
#include "geometry/pose2.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::estimation {
namespace {

using geometry::kDegToRad;

OdometryConfig gyro_config() {
  OdometryConfig c;
  c.encoder_counts_per_m = 1000.0;
  c.use_gyro = true;
  return c;
}

OdometrySample sample(const sim::ForkliftState& s, double stamp) {
  OdometrySample o;
  o.stamp_s = stamp;
  o.speed_mps = s.speed_mps;
  o.has_encoder = true;
  o.encoder_ticks = static_cast<std::uint32_t>(s.encoder_count);
  o.steer_rad = s.steering_angle_rad;
  o.has_yaw_rate = true;
  o.yaw_rate_radps = s.measured_yaw_rate_radps;
  return o;
}

TEST(Odometry, LearnsTheGyroBiasStandingAndHoldsHeading) {
  sim::ForkliftModelParams p;
  p.yaw_rate_bias_radps = 0.004;
  p.yaw_rate_noise_sigma_radps = 0.005;
  sim::ForkliftModel model(p, 3);
  Odometry odo(gyro_config());
  double t = 0.0;
  for (int i = 0; i < 500; ++i) {  // 5 s standing
    model.step(0.01, {.enabled = true, .brake = 1.0});
    t += 0.01;
    odo.update(sample(model.state(), t));
  }
  EXPECT_TRUE(odo.standing());
  EXPECT_NEAR(odo.gyro_bias_radps(), 0.004, 0.0015);
  EXPECT_DOUBLE_EQ(odo.pose().yaw_rad, 0.0);  // standing: the gyro's reading is not a turn
  // Drive a curve; the bias-corrected gyro follows the true heading closely.
  for (int i = 0; i < 1000; ++i) {
    model.step(0.01, {.enabled = true, .steering_angle_rad = 0.2, .speed_mps = 0.8});
    t += 0.01;
    odo.update(sample(model.state(), t));
  }
  EXPECT_NEAR(odo.pose().yaw_rad, model.state().yaw_rad, 0.01);
  EXPECT_NEAR(odo.pose().x_m, model.state().x_m, 0.05);
  EXPECT_NEAR(odo.pose().y_m, model.state().y_m, 0.05);
}

TEST(Odometry, EncoderCountsWrapAndGiveDistance) {
  OdometryConfig c = gyro_config();
  c.use_gyro = false;
  Odometry odo(c);
  const std::uint32_t start = 0xFFFFFF00u;  // wraps within the run
  for (int i = 0; i <= 100; ++i) {
    OdometrySample s;
    s.stamp_s = i * 0.01;
    s.speed_mps = 1.0;
    s.has_encoder = true;
    s.encoder_ticks = start + static_cast<std::uint32_t>(i * 10);  // 10 mm per 10 ms
    odo.update(s);
  }
  EXPECT_NEAR(odo.pose().x_m, 1.0, 1e-9);
  EXPECT_NEAR(odo.distance_m(), 1.0, 1e-9);
}

TEST(Odometry, SlipMakesItOverestimateAndTheCovarianceCoversIt) {
  sim::ForkliftModelParams p;
  p.slip_ratio = 0.03;
  p.yaw_rate_bias_radps = 0.0;
  sim::ForkliftModel model(p, 5);
  Odometry odo(gyro_config());
  double t = 0.0;
  for (int i = 0; i < 1500; ++i) {  // 15 s at 1 m/s, straight
    model.step(0.01, {.enabled = true, .speed_mps = 1.0});
    t += 0.01;
    odo.update(sample(model.state(), t));
  }
  const double error = odo.pose().x_m - model.state().x_m;
  EXPECT_GT(error, 0.0);  // the wheel turned more than the truck moved
  const double sigma_x = std::sqrt(odo.covariance()(0, 0));
  EXPECT_LT(error, 3.0 * sigma_x);
  EXPECT_GT(sigma_x, 0.0);
  // Covariance grows with distance.
  EXPECT_GT(odo.covariance()(0, 0), 0.0);
}

TEST(PoseHistory, InterpolatesAndRefusesWhatItDoesNotHave) {
  PoseHistory h;
  for (int i = 0; i < 400; ++i) {
    h.push({i * 0.01, {i * 0.01, 0.0, i * 0.001}, {0.1 + i * 0.001, 0.0}});
  }
  EXPECT_EQ(h.size(), PoseHistory::kCapacity);
  const auto mid = h.at(3.005);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->vehicle.x_m, 3.005, 1e-9);
  EXPECT_NEAR(mid->vehicle.yaw_rad, 0.3005, 1e-9);
  EXPECT_NEAR(mid->mast.height_m, 0.4005, 1e-9);
  const auto ahead = h.at(3.99 + 0.03);  // extrapolated
  ASSERT_TRUE(ahead);
  EXPECT_NEAR(ahead->vehicle.x_m, 4.02, 1e-9);
  EXPECT_FALSE(h.at(3.99 + 0.2));  // too far ahead
  EXPECT_FALSE(h.at(0.5));         // older than the history
  h.push({1.0, {}, {}});           // out of order: ignored
  EXPECT_NEAR(h.newest()->stamp_s, 3.99, 1e-12);
}

PalletMeasurement measure(std::mt19937_64& rng, const geometry::Pose2& truth, double range,
                          double lateral_bias = 0.0) {
  std::normal_distribution<double> n(0.0, 1.0);
  PalletMeasurement m;
  const double sl = 0.004 + 0.003 * range, sd = 0.004 + 0.002 * range, sy = 0.003 + 0.002 * range;
  const double dl = sl * n(rng) + lateral_bias, dd = sd * n(rng);
  m.face = {truth.x_m + dd * std::cos(truth.yaw_rad) - dl * std::sin(truth.yaw_rad),
            truth.y_m + dd * std::sin(truth.yaw_rad) + dl * std::cos(truth.yaw_rad),
            truth.yaw_rad + sy * n(rng)};
  m.left_center_m = 0.26375 + 0.01 * n(rng);
  m.right_center_m = -0.26375 + 0.01 * n(rng);
  m.range_m = range;
  return m;
}

TEST(PalletFilter, ConvergesToTheTruthWithinItsCovariance) {
  std::mt19937_64 rng(17);
  const geometry::Pose2 truth{6.0, 0.4, 8.0 * kDegToRad};
  PalletFilter f;
  PalletMeasurement first = measure(rng, truth, 5.0);
  f.initialise(first, f.measurement_covariance(first));
  int outside = 0;
  for (int i = 0; i < 400; ++i) {
    const double range = 5.0 - i * 0.01;
    ASSERT_NE(f.update(measure(rng, truth, range)), PalletUpdate::kNotInitialised);
    const double ex = f.state()(0) - truth.x_m, ey = f.state()(1) - truth.y_m;
    const double d2 = ex * ex / f.covariance()(0, 0) + ey * ey / f.covariance()(1, 1);
    if (i > 50 && d2 > 13.8) ++outside;  // chi-square 2 dof, 99.9 %
  }
  EXPECT_LE(outside, 4);
  EXPECT_NEAR(f.face().x_m, truth.x_m, 0.003);
  EXPECT_NEAR(f.face().y_m, truth.y_m, 0.003);
  EXPECT_NEAR(f.face().yaw_rad, truth.yaw_rad, 0.1 * kDegToRad);
  EXPECT_NEAR(f.slot_line().y_m, truth.y_m, 0.003);
  EXPECT_LT(f.lateral_sigma_m(), 0.002);
  EXPECT_GT(f.accepted(), 390U);
}

TEST(PalletFilter, GatingRejectsAnOutlierAndCountsIt) {
  std::mt19937_64 rng(3);
  const geometry::Pose2 truth{4.0, 0.0, 0.0};
  PalletFilter f;
  PalletMeasurement first = measure(rng, truth, 3.0);
  f.initialise(first, f.measurement_covariance(first));
  for (int i = 0; i < 50; ++i) f.update(measure(rng, truth, 3.0));
  const PalletVector before = f.state();
  const std::uint64_t rejected = f.rejected();  // a 99 % gate also refuses about 1 % of the truth
  EXPECT_LE(rejected, 3U);
  PalletMeasurement outlier = measure(rng, {4.0, 0.25, 0.0}, 3.0);  // a neighbouring face
  EXPECT_EQ(f.update(outlier), PalletUpdate::kRejected);
  EXPECT_EQ(f.rejected(), rejected + 1);
  EXPECT_EQ(f.state(), before);
  EXPECT_GT(f.last_mahalanobis2(), 15.09);
}

TEST(PalletFilter, RestartsAfterARunOfRejections) {
  std::mt19937_64 rng(4);
  PalletFilter f;
  PalletMeasurement first = measure(rng, {4.0, 0.0, 0.0}, 3.0);
  f.initialise(first, f.measurement_covariance(first));
  for (int i = 0; i < 50; ++i) f.update(measure(rng, {4.0, 0.0, 0.0}, 3.0));
  PalletUpdate last = PalletUpdate::kAccepted;
  for (int i = 0; i < 15; ++i) last = f.update(measure(rng, {4.0, 0.5, 0.0}, 3.0));
  EXPECT_EQ(last, PalletUpdate::kReinitialised);
  EXPECT_EQ(f.reinitialisations(), 1U);
  EXPECT_NEAR(f.face().y_m, 0.5, 0.05);
}

TEST(PalletFilter, TruckMotionGrowsTheCovarianceWithTheLeverArm) {
  // The same motion of the truck towards pallets 2 m and 8 m away: a heading error of the truck
  // swings the far one further sideways; along the motion both grow alike.
  std::mt19937_64 rng(5);
  PalletFilter near, far;
  const PalletMeasurement m_near = measure(rng, {2.0, 0.0, 0.0}, 2.0);
  const PalletMeasurement m_far = measure(rng, {8.0, 0.0, 0.0}, 8.0);
  near.initialise(m_near, PalletMatrix::Identity() * 1e-6);
  far.initialise(m_far, PalletMatrix::Identity() * 1e-6);
  near.predict({0, 0, 0}, {1.0, 0, 0}, 1.0);
  far.predict({0, 0, 0}, {1.0, 0, 0}, 1.0);
  EXPECT_GT(far.covariance()(1, 1), near.covariance()(1, 1) * 1.5);
  EXPECT_NEAR(far.covariance()(0, 0), near.covariance()(0, 0), 1e-7);
  EXPECT_GT(far.covariance()(2, 2), 1e-6);
  EXPECT_NEAR(far.covariance()(2, 2), near.covariance()(2, 2), 1e-12);
}

TEST(TruckBedFilter, PriorFromTheVoiThenDetectionsFindTheBed) {
  TruckBedFilter f;
  f.initialise_from_voi({7.5, 0.0}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  EXPECT_NEAR(f.height_m(), 1.0, 1e-12);
  EXPECT_NEAR(f.yaw_rad(), 0.0, 1e-12);
  // The real bed: edge at x = 7 + 0.05 y (yaw about -2.9 deg into it), height 1.25.
  const double yaw = std::atan2(-0.05, 1.0);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 0.005);
  for (int i = 0; i < 60; ++i) {
    const double yl = 0.55 + 0.1 * n(rng), yr = -0.55 + 0.1 * n(rng);
    BedMeasurement m;
    m.left = {7.0 + 0.05 * yl + n(rng), yl};
    m.right = {7.0 + 0.05 * yr + n(rng), yr};
    m.height_m = 1.25 + n(rng);
    EXPECT_NE(f.update(m), BedUpdate::kNotInitialised);
  }
  EXPECT_TRUE(f.detected());
  EXPECT_NEAR(f.height_m(), 1.25, 0.005);
  EXPECT_NEAR(f.yaw_rad(), yaw, 0.5 * kDegToRad);
  EXPECT_NEAR(f.depth_of({7.0, 0.0}), 0.0, 0.01);
  // The foot of the normal from (6, 1) onto x = 7 + 0.05 y.
  const geometry::Pose2 e = f.edge_at({6.0, 1.0});
  EXPECT_NEAR(e.x_m, 7.047, 0.01);
  EXPECT_NEAR(e.y_m, 0.948, 0.01);
  // A detection of something else (1 m nearer) is gated out.
  BedMeasurement wrong;
  wrong.left = {6.0, 0.55};
  wrong.right = {6.0, -0.55};
  wrong.height_m = 0.6;
  EXPECT_EQ(f.update(wrong), BedUpdate::kRejected);
  EXPECT_EQ(f.rejected(), 1U);
}

// The line through one plane's edge points: its inward normal, the one nearer the hint; nothing
// from a trace too short across the plane or too scattered to be a line.
TEST(EdgeTrace, TraceYawKnownAnswers) {
  EdgeTrace t;
  for (int i = 0; i < 8; ++i) {
    const double y = -0.3 + 0.08 * i;
    t.add({7.0 + 0.2 * y, y}, 0.02);
  }
  double yaw = 0.0;
  ASSERT_TRUE(trace_yaw(t, 0.0, 0.3, 0.015, yaw));
  EXPECT_NEAR(yaw, std::atan2(-0.2, 1.0), 1e-9);
  ASSERT_TRUE(trace_yaw(t, 3.0, 0.3, 0.015, yaw));  // the hint picks the other normal
  EXPECT_NEAR(geometry::wrap_angle(yaw - std::atan2(0.2, -1.0)), 0.0, 1e-9);
  EXPECT_FALSE(trace_yaw(t, 0.0, 0.7, 0.015, yaw));  // 0.57 m long: short of 0.7
  EdgeTrace scattered;
  for (int i = 0; i < 8; ++i) scattered.add({7.0 + (i % 2 == 0 ? 0.05 : -0.05), 0.1 * i}, 0.02);
  EXPECT_FALSE(trace_yaw(scattered, 0.0, 0.3, 0.015, yaw));
  EdgeTrace few;
  for (int i = 0; i < 4; ++i) few.add({7.0, 0.2 * i}, 0.02);
  EXPECT_FALSE(trace_yaw(few, 0.0, 0.3, 0.015, yaw));
  // Points nearer than the spacing to the last kept are not kept; the ring keeps the last 32.
  EdgeTrace ring;
  ring.add({0.0, 0.0}, 0.02);
  ring.add({0.0, 0.01}, 0.02);
  EXPECT_EQ(ring.count, 1U);
  for (int i = 1; i <= 40; ++i) ring.add({0.0, 0.05 * i}, 0.02);
  EXPECT_EQ(ring.count, EdgeTrace::kCapacity);
}

// Trial 321 of the default campaign, in miniature. The bed's rear edge is x = 8.3 + tan(0.17)
// (y - 0.9) (yaw -0.17), its right corner at y = -0.3. The left plane traces the edge while the
// truck turns; the right plane passes outside the corner and meets the side 0.6 m deeper, which
// makes pairs at +0.29 rad: within the guard's 0.3 rad of the prior (on the VOI's bearing). Those
// are refused while the trace disagrees, and do not fix the line; a pair with both points on the
// rear edge does.
TEST(TruckBedFilter, APairThroughTheBedsSideIsRefusedByTheOtherPlanesTrace) {
  TruckBedFilter f;
  f.initialise_from_voi({8.7, 0.27}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  const double slope = std::tan(0.17);
  const auto edge_x = [&](double y) { return 8.3 + slope * (y - 0.9); };
  BedMeasurement m;
  m.height_m = 1.33;
  m.range_m = 5.0;
  m.has_right = false;
  for (int i = 0; i < 10; ++i) {  // the truck turning: the left point sweeps along the edge
    const double y = -0.2 + 0.1 * i;
    m.left = {edge_x(y), y};
    EXPECT_NE(f.update(m), BedUpdate::kNotInitialised);
  }
  EXPECT_FALSE(f.line_fixed());
  m.has_right = true;
  m.left = {edge_x(0.96), 0.96};
  m.right = {8.72, -0.42};  // on the side, beyond the corner
  for (int i = 0; i < 20; ++i) EXPECT_EQ(f.update(m), BedUpdate::kRejected) << i;
  EXPECT_EQ(f.refused_by_trace(), 20U);
  EXPECT_FALSE(f.line_fixed());
  m.right = {edge_x(-0.1), -0.1};  // both on the rear edge
  EXPECT_EQ(f.update(m), BedUpdate::kAccepted);
  EXPECT_TRUE(f.line_fixed());
  EXPECT_NEAR(f.yaw_rad(), -0.17, 0.01);
  // Without the trace (no turn before the pairs) the side pair would have fixed the line.
  TruckBedFilter straight;
  straight.initialise_from_voi({8.7, 0.27}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  m.right = {8.72, -0.42};
  EXPECT_EQ(straight.update(m), BedUpdate::kAccepted);
  EXPECT_GT(straight.yaw_rad(), 0.2);
}

// A trace along the bed's side (a plane moving along it, far from the prior's heading) says
// nothing about the rear edge: pairs on the edge are not refused by it.
TEST(TruckBedFilter, ATraceAlongTheSideDoesNotRefuseTheEdge) {
  TruckBedFilter f;
  f.initialise_from_voi({8.0, 0.0}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  BedMeasurement m;
  m.height_m = 1.2;
  m.range_m = 5.0;
  m.has_left = false;
  for (int i = 0; i < 10; ++i) {
    m.right = {7.6 + 0.1 * i, -1.2};  // along the side y = -1.2
    (void)f.update(m);
  }
  m.has_left = true;
  m.left = {7.5, 0.5};
  m.right = {7.5, -0.5};
  EXPECT_EQ(f.update(m), BedUpdate::kAccepted);
  EXPECT_EQ(f.refused_by_trace(), 0U);
  EXPECT_NEAR(f.yaw_rad(), 0.0, 1e-9);
}

// Along the edge: the left end's evidence, its corner and what contradicts it.
TEST(BedEnd, EvidenceKnownAnswers) {
  EXPECT_NEAR(along_edge(0.0, {7.0, 0.4}), 0.4, 1e-12);
  EXPECT_NEAR(along_edge(0.5 * std::numbers::pi, {0.4, 7.0}), -0.4, 1e-12);
  BedEnd left;
  EXPECT_FALSE(corner_along(left, 0.0));
  note_inside(left, 0.0, 1.0, {7.0, 0.3}, 0.05);
  note_inside(left, 0.0, 1.0, {7.0, 0.1}, 0.05);  // not farther out: the outermost stays
  EXPECT_NEAR(left.inside.y_m, 0.3, 1e-12);
  note_beyond(left, 0.0, 1.0, {7.4, 0.2}, 0.05);  // 0.1 inside the face seen: contradicted
  EXPECT_FALSE(corner_along(left, 0.0));
  note_beyond(left, 0.0, 1.0, {7.4, 0.6}, 0.05);
  note_beyond(left, 0.0, 1.0, {7.2, 0.5}, 0.05);  // the innermost past the corner is kept
  ASSERT_TRUE(corner_along(left, 0.0));
  EXPECT_NEAR(*corner_along(left, 0.0), 0.5, 1e-12);
  note_inside(left, 0.0, 1.0, {7.0, 0.53}, 0.05);  // at the corner, within the tolerance
  ASSERT_TRUE(corner_along(left, 0.0));
  note_inside(left, 0.0, 1.0, {7.0, 0.6}, 0.05);  // the face reaches past it: no corner there
  EXPECT_FALSE(corner_along(left, 0.0));
  BedEnd right;  // outward is -y for the right end
  note_inside(right, 0.0, -1.0, {7.0, -0.3}, 0.05);
  note_beyond(right, 0.0, -1.0, {7.3, -0.55}, 0.05);
  ASSERT_TRUE(corner_along(right, 0.0));
  EXPECT_NEAR(*corner_along(right, 0.0), -0.55, 1e-12);
}

// The bed's rear edge is x = 7 (yaw 0), its right corner at y = -0.6. Once both planes have
// fixed the line, the truck turns right: the right plane slides past the corner and meets the
// bed's side (the line y = -0.6, deeper the farther out the plane crosses the edge), while the
// left plane stays on the rear edge. Those pairs are refused without re-initialising the line
// however many come, and the corner is found where the side is.
TEST(TruckBedFilter, APlanePastTheCornerIsRefusedAndFindsIt) {
  TruckBedFilter f;
  f.initialise_from_voi({7.5, 0.0}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 0.005);
  BedMeasurement m;
  m.height_m = 1.2;
  m.range_m = 5.0;
  for (int i = 0; i < 30; ++i) {
    m.left = {7.0 + n(rng), 0.5};
    m.right = {7.0 + n(rng), -0.5};
    EXPECT_EQ(f.update(m), BedUpdate::kAccepted) << i;
  }
  EXPECT_FALSE(f.corner(BedSide::kRight));
  const double slant = std::tan(0.3);  // the planes' angle to the bed's side
  for (int k = 0; k < 40; ++k) {
    const double shift = -0.01 * k;
    const double crossing = -0.5 + shift;  // where the right plane crosses the edge's line
    m.left = {7.0 + n(rng), 0.5 + shift};
    m.right = crossing >= -0.6 ? geometry::Point2{7.0 + n(rng), crossing}
                               : geometry::Point2{7.0 + (-0.6 - crossing) / slant, -0.6};
    const bool on_face = crossing >= -0.6;
    const bool deep = m.right.x_m > 7.1;  // past the off-face threshold, with its 3 sigma
    const BedUpdate u = f.update(m);
    if (on_face) {
      EXPECT_EQ(u, BedUpdate::kAccepted) << k;
    } else if (deep) {
      EXPECT_EQ(u, BedUpdate::kRejected) << k;
    }
    EXPECT_NE(u, BedUpdate::kReinitialised) << k;
  }
  EXPECT_GE(f.refused_by_extent(), 25U);
  EXPECT_NEAR(f.yaw_rad(), 0.0, 0.005);
  EXPECT_NEAR(f.depth_of({7.0, 0.0}), 0.0, 0.01);
  const std::optional<geometry::Point2> corner = f.corner(BedSide::kRight);
  ASSERT_TRUE(corner);
  EXPECT_NEAR(corner->y_m, -0.6, 0.02);
  EXPECT_NEAR(corner->x_m, 7.0, 0.01);  // on the edge line
  EXPECT_FALSE(f.corner(BedSide::kLeft));
  // A plane past the corner found is refused even where its point is not deep: not on the face.
  m.left = {7.0, 0.1};
  m.right = {7.05, -0.75};
  EXPECT_EQ(f.update(m), BedUpdate::kRejected);
  // A pair with both points on the face is still accepted.
  m.left = {7.0, 0.4};
  m.right = {7.0, -0.4};
  EXPECT_EQ(f.update(m), BedUpdate::kAccepted);
  // reset() forgets the corners; a restart from the VOI keeps them.
  f.initialise_from_voi({7.5, 0.0}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  EXPECT_TRUE(f.corner(BedSide::kRight));
  f.reset();
  EXPECT_FALSE(f.corner(BedSide::kRight));
}

// Standing before the line is fixed, the right plane past the right corner: its point on the
// side behind the rear edge turns every pair's normal to the left, past the heading guard. A run
// of such refusals names the right plane as the one past its corner, there; a run turned the
// other way, the left. Refusals that alternate name nothing.
TEST(TruckBedFilter, GuardRefusalsTurnedOneWayNameThePlanePastTheCorner) {
  const auto run = [](double right_depth, double left_depth, int count) {
    TruckBedFilter f;
    f.initialise_from_voi({7.5, 0.0}, {0.0, 0.0, 0.0}, BedPriorConfig{});
    BedMeasurement m;
    m.height_m = 1.2;
    m.range_m = 5.0;
    m.left = {7.0 + left_depth, 0.7};
    m.right = {7.0 + right_depth, -0.7};
    for (int i = 0; i < count; ++i) EXPECT_EQ(f.update(m), BedUpdate::kRejected) << i;
    return f;
  };
  const TruckBedFilter right = run(0.6, 0.0, 5);  // 0.6 m deeper over 1.4 m: +0.40 rad
  ASSERT_TRUE(right.corner(BedSide::kRight));
  EXPECT_NEAR(along_edge(right.yaw_rad(), *right.corner(BedSide::kRight)), -0.7, 1e-9);
  EXPECT_FALSE(right.corner(BedSide::kLeft));
  EXPECT_FALSE(right.line_fixed());
  const TruckBedFilter left = run(0.0, 0.6, 5);
  ASSERT_TRUE(left.corner(BedSide::kLeft));
  EXPECT_NEAR(along_edge(left.yaw_rad(), *left.corner(BedSide::kLeft)), 0.7, 1e-9);
  EXPECT_FALSE(left.corner(BedSide::kRight));
  EXPECT_FALSE(run(0.6, 0.0, 4).corner(BedSide::kRight));  // one short of the run
  TruckBedFilter alternating;
  alternating.initialise_from_voi({7.5, 0.0}, {0.0, 0.0, 0.0}, BedPriorConfig{});
  BedMeasurement m;
  m.height_m = 1.2;
  m.range_m = 5.0;
  for (int i = 0; i < 12; ++i) {
    const double d = i % 2 == 0 ? 0.6 : -0.6;
    m.left = {7.0, 0.7};
    m.right = {7.0 + d, -0.7};
    EXPECT_EQ(alternating.update(m), BedUpdate::kRejected) << i;
  }
  EXPECT_FALSE(alternating.corner(BedSide::kLeft));
  EXPECT_FALSE(alternating.corner(BedSide::kRight));
}

}  // namespace
}  // namespace forklift::estimation
