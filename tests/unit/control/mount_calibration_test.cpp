// The tine LIDAR's mount calibration on synthetic data: detections of one pallet face generated
// from a known target and a known mounting error, with the configured detection noise and a small
// odometry drift, along the motions the header's derivation names.
#include "estimation/mount_calibration.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "geometry/pose2.hpp"

namespace forklift::estimation {
namespace {

using geometry::kDegToRad;
constexpr double kHeelOffsetM = 0.45;  // drive axle centre to the heel (config default)

// The configuration's default tine mount (app::default_mount("tine")), and the truth: +0.3 deg of
// yaw and +4 mm to the left.
constexpr geometry::Mount kNominal{1.10, 0.264, -0.025, 0.0, 0.0, 0.0};
constexpr double kTrueDeltaYawRad = 0.3 * kDegToRad;
constexpr double kTrueDeltaYM = 0.004;
// A pallet face 3.5 m ahead of the sensor at the start, turned 2 deg.
constexpr geometry::Pose2 kTarget{4.60, 0.30, 2.0 * kDegToRad};

geometry::Mount true_mount(double delta_x_m = 0.0) {
  geometry::Mount m = kNominal;
  m.x_m += delta_x_m;
  m.y_m += kTrueDeltaYM;
  m.yaw_rad += kTrueDeltaYawRad;
  return m;
}

// The detection a perfect detector makes from the sensor at `sensor` (3D, site frame): where the
// scan plane crosses the face's vertical centre line, and the direction into the face within the
// scan plane. Exact for a tilted sensor too (independent of the estimator's planar model).
geometry::Pose2 perfect_detection(const Eigen::Isometry3d& sensor, const geometry::Pose2& target) {
  const Eigen::Vector3d o = sensor.translation();
  const Eigen::Vector3d nz = sensor.linear().col(2);
  const double z = o.z() - (nz.x() * (target.x_m - o.x()) + nz.y() * (target.y_m - o.y())) / nz.z();
  const Eigen::Vector3d p = sensor.inverse() * Eigen::Vector3d(target.x_m, target.y_m, z);
  const Eigen::Vector3d normal(std::cos(target.yaw_rad), std::sin(target.yaw_rad), 0.0);
  const Eigen::Vector3d line = sensor.linear().transpose() * normal.cross(nz);  // the face line
  Eigen::Vector3d into(-line.y(), line.x(), 0.0);
  if ((sensor.linear() * into).dot(normal) < 0.0) into = -into;
  return {p.x(), p.y(), std::atan2(into.y(), into.x())};
}

// Odometry that drifts a little, as a calibrated truck's does: a distance scale error (encoder),
// a heading scale error (gyro) and a heading random walk per square root of the distance driven
// (turning counts 0.3 m per radian); and, as the gyro's bias learnt while standing leaves it, a
// heading error growing at heading_rate_radps while the truck moves (the odometry holds its
// heading while it stands). Integrated as estimation::Odometry does: the drive axle along the
// odometry's heading. The estimator models the heading rate only; what the others do to the
// approach with turns and back (noise-free, one part at a time): the distance scale +0.6 mm in
// delta_y, the heading scale +0.005 deg, the walk -0.014..+0.013 deg in delta_yaw over three
// draws (each within 0.6 sigma; without the way back, where the drift's rate takes up some of the
// heading scale, that one is +0.065 deg). Ten times these would be several sigmas: the
// calibration needs calibrated odometry and a short manoeuvre.
struct Drift {
  double distance_scale = 0.001;
  double heading_scale = 0.001;
  double heading_walk_per_sqrt_m = 0.0001;
  double heading_rate_radps = 0.0;
};

// The tine LIDAR's scan rate: one detection per scan.
constexpr double kScanPeriodS = 1.0 / 40.0;

struct Scenario {
  std::vector<geometry::Pose2> heel;  // true heel poses, one per detection
  std::vector<double> stamp_s;        // and their capture times
  geometry::MastState mast{0.05, 0.0};
  double delta_x_m = 0.0;  // a true mount error along x, too
  double outlier_fraction = 0.0;
  Drift drift;
  std::uint32_t seed = 1;
};

// The next detection's heel pose, one scan after the last.
void push(Scenario& s, const geometry::Pose2& heel) {
  s.stamp_s.push_back(s.heel.empty() ? 0.0 : s.stamp_s.back() + kScanPeriodS);
  s.heel.push_back(heel);
}

// Standing where the last detection was, for `duration_s`.
void add_stand(Scenario& s, double duration_s) {
  const geometry::Pose2 here = s.heel.back();
  for (int i = 0; i < static_cast<int>(std::lround(duration_s / kScanPeriodS)); ++i) push(s, here);
}

// The detections along `s`; `outliers` (when given) counts the gross ones.
std::vector<MountObservation> observe(const Scenario& s, const MountCalibrationConfig& noise = {},
                                      std::size_t* outliers = nullptr) {
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<MountObservation> out;
  // The odometry integrates the drive axle, kHeelOffsetM behind the heel.
  geometry::Pose2 axle = geometry::ahead(s.heel.front(), -kHeelOffsetM);
  for (std::size_t i = 0; i < s.heel.size(); ++i) {
    if (i > 0) {
      const geometry::Pose2 u = geometry::relative(geometry::ahead(s.heel[i - 1], -kHeelOffsetM),
                                                   geometry::ahead(s.heel[i], -kHeelOffsetM));
      const double step_m = std::hypot(u.x_m, u.y_m) + 0.3 * std::abs(u.yaw_rad);
      const bool moved = s.heel[i].x_m != s.heel[i - 1].x_m || s.heel[i].y_m != s.heel[i - 1].y_m ||
                         s.heel[i].yaw_rad != s.heel[i - 1].yaw_rad;
      // The rate drift over the step, half before its motion and half after: the motion along the
      // heading in the middle of the step, as the odometry integrates it.
      const geometry::Pose2 half{
          0.0, 0.0,
          moved ? 0.5 * s.drift.heading_rate_radps * (s.stamp_s[i] - s.stamp_s[i - 1]) : 0.0};
      const double scale = 1.0 + s.drift.distance_scale;
      const double walk = s.drift.heading_walk_per_sqrt_m * std::sqrt(step_m) * gauss(rng);
      // Standing, the odometry holds its pose.
      const geometry::Pose2 step =
          moved ? geometry::Pose2{u.x_m * scale, u.y_m * scale,
                                  u.yaw_rad * (1.0 + s.drift.heading_scale) + walk}
                : geometry::Pose2{};
      axle = geometry::compose(geometry::compose(geometry::compose(axle, half), step), half);
    }
    const geometry::Pose2 odometry = geometry::ahead(axle, kHeelOffsetM);
    const Eigen::Isometry3d sensor =
        geometry::sensor_in_site(s.heel[i], s.mast, true_mount(s.delta_x_m));
    geometry::Pose2 d = perfect_detection(sensor, kTarget);
    const double range_m = std::hypot(d.x_m, d.y_m);
    double depth = (noise.sigma_depth_m + noise.sigma_depth_per_m * range_m) * gauss(rng);
    double along = (noise.sigma_along_m + noise.sigma_along_per_m * range_m) * gauss(rng);
    double yaw = (noise.sigma_yaw_rad + noise.sigma_yaw_per_m * range_m) * gauss(rng);
    // Drawn for every detection, so that the same seed gives the same noise with or without
    // outliers.
    const bool outlier = uniform(rng) < s.outlier_fraction;
    const double gross_m = 0.12 + 0.10 * uniform(rng);
    if (outlier && outliers != nullptr) ++*outliers;
    if (outlier) {
      // A gross, one-sided mistake: the face found a block to the side, turned a few degrees.
      along += gross_m;
      yaw += 3.0 * kDegToRad;
    }
    const double c = std::cos(d.yaw_rad), sn = std::sin(d.yaw_rad);
    d.x_m += c * depth - sn * along;
    d.y_m += sn * depth + c * along;
    d.yaw_rad += yaw;
    out.push_back({s.stamp_s[i], odometry, s.mast, d});
  }
  return out;
}

// The truck as it moves during a calibration: the tine LIDAR scans at 40 Hz; the truck drives
// at 0.25 m/s (6 mm between scans) and turns at 10 deg/s (0.25 deg between scans).
constexpr double kScanSpacingM = 0.25 / 40.0;
constexpr double kScanSpacingRad = 10.0 * kDegToRad / 40.0;
// The rear wheels at the 70 deg steering limit (config max_steer_deg): the truck turns about a
// point this far to the left of the drive-axle centre (wheelbase / tan(70 deg)).
constexpr double kPivotLeftM = 1.6 / 2.7474774194546216;
// The heel's x where the sensor is `range_m` behind the target, heading 0.
double heel_x_at_range(double range_m) {
  return kTarget.x_m - range_m - kNominal.x_m;
}

// (a) Straight at the target, 2 m: sensor range 3.5 -> 1.5 m.
void add_straight(Scenario& s, double from_range_m, double to_range_m) {
  const double x0 = heel_x_at_range(from_range_m), x1 = heel_x_at_range(to_range_m);
  const int n = static_cast<int>(std::lround(std::abs(x1 - x0) / kScanSpacingM));
  for (int i = 0; i <= n; ++i) push(s, {x0 + (x1 - x0) * i / n, 0.0, 0.0});
}

// Turning on the spot as far as the steering allows: rocking forward and back with the steering
// held at its limit turns the truck about the pivot, here through +-20 deg and back.
void add_turn_on_the_spot(Scenario& s, double range_m) {
  const geometry::Pose2 heel0{heel_x_at_range(range_m), 0.0, 0.0};
  // The pivot in the heel frame: beside the drive axle, which is kHeelOffsetM behind the heel.
  const geometry::Point2 pivot{-kHeelOffsetM, kPivotLeftM};
  const int n = static_cast<int>(std::lround(4.0 * 20.0 * kDegToRad / kScanSpacingRad));
  for (int i = 0; i < n; ++i) {
    const double yaw = 20.0 * kDegToRad * std::sin(2.0 * std::numbers::pi * i / n);
    // Rotate the heel frame about the pivot by yaw.
    const geometry::Pose2 about{pivot.x_m, pivot.y_m, yaw};
    const geometry::Pose2 rel = geometry::compose(about, {-pivot.x_m, -pivot.y_m, 0.0});
    push(s, geometry::compose(heel0, rel));
  }
}

Scenario straight_approach() {
  Scenario s;
  add_straight(s, 3.5, 1.5);
  return s;
}

// Turning on the spot at one range only.
Scenario turn_at_one_range() {
  Scenario s;
  add_turn_on_the_spot(s, 2.5);
  return s;
}

// (b) Turn on the spot 3 m from the face, drive straight to 1.5 m, turn on the spot again.
Scenario approach_with_turns() {
  Scenario s;
  add_turn_on_the_spot(s, 3.0);
  add_straight(s, 3.0, 1.5);
  add_turn_on_the_spot(s, 1.5);
  return s;
}

// (b) and back: then straight back to 3 m and turn there again, where the truck began (the
// return is what holds the heading drift apart from the mount's yaw; see the header).
Scenario approach_with_turns_and_back() {
  Scenario s = approach_with_turns();
  add_straight(s, 1.5, 3.0);
  add_turn_on_the_spot(s, 3.0);
  return s;
}

// (b) S-curve approaches: 2 m towards the face (sensor range 3.5 -> 1.5 m) weaving +-0.12 m
// (heading up to +-21 deg, radius down to 0.85 m), three times, each weave shifted by a third.
Scenario s_curve() {
  Scenario s;
  constexpr double kAmplitudeM = 0.12, kWavelengthM = 2.0;
  const double k = 2.0 * std::numbers::pi / kWavelengthM;
  const double x0 = heel_x_at_range(3.5);
  const int n = static_cast<int>(std::lround(2.0 / kScanSpacingM));
  for (int pass = 0; pass < 3; ++pass) {
    const double phase = 2.0 * std::numbers::pi * pass / 3.0;
    for (int i = 0; i <= n; ++i) {
      const double x = 2.0 * i / n;
      const double y = kAmplitudeM * (std::sin(k * x + phase) - std::sin(phase));
      push(s, {x0 + x, y, std::atan(kAmplitudeM * k * std::cos(k * x + phase))});
    }
  }
  return s;
}

// The mission's calibration script (mission::Mission::step_calibrate) at 0.2 m/s and 10 deg/s:
// at each place four arcs of 0.3 m (15 deg, radius 1.15 m; MissionConfig's calib_steer_rad of
// 0.5 would make them 6 deg at 2.9 m), forward left and back, forward right and back, each ending
// where it began; between the places the straight approach from a sensor range of 2.6 m to 1.4 m.
// The truck stops between steps (the script waits for a standing truck; 0.5 s here). With
// `back_to_far` the script goes on: straight back to 2.6 m and the four arcs there again (the
// truck ends where it began). `end_stand_s` of standing before and after.
constexpr double kCalibSpeedMps = 0.2;
constexpr double kCalibTurnRadps = 10.0 * kDegToRad;
constexpr double kCalibArcM = 0.3;
constexpr double kCalibPauseS = 0.5;

// An arc from the last pose about the centre `radius_m` to the left of the drive axle (right when
// negative), forward through the script's arc length and back.
void add_arc_and_back(Scenario& s, double radius_m) {
  const geometry::Pose2 heel0 = s.heel.back();
  const geometry::Point2 centre{-kHeelOffsetM, radius_m};  // in the heel frame
  const double turn = std::copysign(kCalibArcM / std::abs(radius_m), radius_m);
  const int n = static_cast<int>(std::lround(std::abs(turn) / (kCalibTurnRadps * kScanPeriodS)));
  const auto at = [&](int k) {
    const geometry::Pose2 about{centre.x_m, centre.y_m, turn * k / n};
    return geometry::compose(heel0, geometry::compose(about, {-centre.x_m, -centre.y_m, 0.0}));
  };
  for (int k = 1; k <= n; ++k) push(s, at(k));
  add_stand(s, kCalibPauseS);
  for (int k = n - 1; k >= 0; --k) push(s, at(k));
  add_stand(s, kCalibPauseS);
}

Scenario calibration_manoeuvre(bool back_to_far, double end_stand_s = 0.0) {
  Scenario s;
  const double radius_m = kCalibSpeedMps / kCalibTurnRadps;
  push(s, {heel_x_at_range(2.6), 0.0, 0.0});
  add_stand(s, end_stand_s);
  bool first = true;
  for (const double range_m : {2.6, 1.4, 2.6}) {
    if (!first) {
      const double x0 = s.heel.back().x_m, x1 = heel_x_at_range(range_m);
      const int n =
          static_cast<int>(std::lround(std::abs(x1 - x0) / (kCalibSpeedMps * kScanPeriodS)));
      for (int i = 1; i <= n; ++i) push(s, {x0 + (x1 - x0) * i / n, 0.0, 0.0});
      add_stand(s, kCalibPauseS);
    }
    add_arc_and_back(s, radius_m);
    add_arc_and_back(s, -radius_m);
    if (!first && !back_to_far) break;
    first = false;
  }
  add_stand(s, end_stand_s);
  s.drift = {0.0, 0.0, 0.0, 0.0};
  return s;
}

MountCalibration calibrate(const std::vector<MountObservation>& obs,
                           const MountCalibrationConfig& config = {}) {
  const Result<MountCalibration> r = calibrate_mount(obs, kNominal, config);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().what);
  return r.ok() ? r.value() : MountCalibration{};
}

void print(const char* what, const MountCalibration& c) {
  std::printf(
      "%-16s yaw %+.4f deg (sigma %.4f), y %+.2f mm (sigma %.2f), corr %+.2f, used %zu/%zu, "
      "rms along %.1f mm depth %.1f mm yaw %.3f deg, iterations %d\n"
      "%-16s drift %+.2f (sigma %.2f) 1e-4 rad/s over %.1f s, corr yaw %+.2f y %+.2f target yaw "
      "%+.2f\n",
      what, c.delta_yaw_rad / kDegToRad, c.yaw_sigma_rad / kDegToRad, c.delta_y_m * 1e3,
      c.y_sigma_m * 1e3, c.yaw_y_correlation, c.observations_used,
      c.observations_used + c.observations_rejected, c.rms_along_m * 1e3, c.rms_depth_m * 1e3,
      c.rms_yaw_rad / kDegToRad, c.iterations, "", c.omega_radps * 1e4, c.omega_sigma_radps * 1e4,
      c.drift_span_s, c.yaw_omega_correlation, c.y_omega_correlation,
      c.target_yaw_omega_correlation);
}

void expect_target_recovered(const MountCalibration& c) {
  // The target in the odometry frame, which starts on the true one and drifts by millimetres.
  EXPECT_NEAR(c.target.x_m, kTarget.x_m, 0.02);
  EXPECT_NEAR(c.target.y_m, kTarget.y_m, 0.02);
  EXPECT_NEAR(c.target.yaw_rad, kTarget.yaw_rad, 0.2 * kDegToRad);
}

// The odometry's heading trusted (estimate_drift off): what the geometry gives when the heading
// does not drift. The tests show the default (the drift unknown) beside it where it differs.
MountCalibrationConfig heading_trusted() {
  MountCalibrationConfig c;
  c.estimate_drift = false;
  return c;
}

TEST(MountCalibration, StraightApproachGivesTheYawButNotTheLateralOffset) {
  const MountCalibration c = calibrate(observe(straight_approach()), heading_trusted());
  print("straight", c);
  EXPECT_TRUE(c.converged);
  EXPECT_EQ(c.observations_used, 321u);
  // The yaw from the apparent motion direction: recovered, to about 0.1 deg from 2 m of approach.
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_LT(c.yaw_sigma_rad, 0.15 * kDegToRad);
  // The lateral offset: nothing beyond the prior (a pure translation shifts every detection
  // alike), so it must not be written.
  EXPECT_GT(c.y_sigma_m, 0.8 * MountCalibrationConfig{}.prior_y_sigma_m);
  EXPECT_FALSE(c.lateral_observable);
  EXPECT_FALSE(c.observable);
  expect_target_recovered(c);
  // With the drift unknown (the default) a straight drive holds it apart from the yaw only by the
  // face's direction and the curvature of the range against time (header): the sigma grows.
  const MountCalibration d = calibrate(observe(straight_approach()));
  print("straight, drift", d);
  EXPECT_NEAR(d.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * d.yaw_sigma_rad);
  EXPECT_GT(d.yaw_sigma_rad, 1.1 * c.yaw_sigma_rad);
  EXPECT_LT(d.yaw_omega_correlation, -0.8);
}

// Turning on the spot only turns the truck about the pivot: a mount rotated about the pivot
// (delta_yaw = a, delta_y = a x the sensor's distance ahead of the pivot) sees the same as a truck
// whose every heading is off by a, which the target's pose absorbs. Only delta_y - 1.55 m x
// delta_yaw is observed.
TEST(MountCalibration, TurnOnTheSpotAloneGivesOnlyACombination) {
  const MountCalibration c = calibrate(observe(turn_at_one_range()));
  print("turn at 2.5 m", c);
  EXPECT_TRUE(c.converged);
  EXPECT_GT(c.yaw_y_correlation, 0.95);
  EXPECT_FALSE(c.yaw_observable);
  EXPECT_FALSE(c.lateral_observable);
  EXPECT_FALSE(c.observable);
  constexpr double kLeverM = 1.10 + kHeelOffsetM;  // sensor ahead of the pivot
  const double combination = c.delta_y_m - kLeverM * c.delta_yaw_rad;
  const double sigma =
      std::sqrt(c.y_sigma_m * c.y_sigma_m + kLeverM * kLeverM * c.yaw_sigma_rad * c.yaw_sigma_rad -
                2.0 * kLeverM * c.yaw_y_correlation * c.y_sigma_m * c.yaw_sigma_rad);
  std::printf("delta_y - %.2f m x delta_yaw: %+.2f mm (sigma %.2f), truth %+.2f mm\n", kLeverM,
              combination * 1e3, sigma * 1e3, (kTrueDeltaYM - kLeverM * kTrueDeltaYawRad) * 1e3);
  EXPECT_LT(sigma, 0.003);
  EXPECT_NEAR(combination, kTrueDeltaYM - kLeverM * kTrueDeltaYawRad, 3.0 * sigma);
}

TEST(MountCalibration, ApproachWithTurnsGivesBoth) {
  const MountCalibration c = calibrate(observe(approach_with_turns()), heading_trusted());
  print("approach+turns", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
  EXPECT_LT(c.yaw_sigma_rad, 0.05 * kDegToRad);
  EXPECT_LT(c.y_sigma_m, 0.003);
  EXPECT_TRUE(c.yaw_observable);
  EXPECT_TRUE(c.lateral_observable);
  EXPECT_TRUE(c.observable);
  EXPECT_NEAR(c.variance_factor, 1.0, 0.2);  // the noise is as configured
  expect_target_recovered(c);
  // With the drift unknown (the default), what is left of its uncertainty takes the yaw's sigma
  // over the gate (the approach's heading error against the mount's, header): the fit says so
  // and must not be written. Going back to where it began holds them apart again.
  const MountCalibration d = calibrate(observe(approach_with_turns()));
  print("+turns, drift", d);
  EXPECT_NEAR(d.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * d.yaw_sigma_rad);
  EXPECT_GT(d.yaw_sigma_rad, 0.05 * kDegToRad);
  EXPECT_FALSE(d.yaw_observable);
  EXPECT_FALSE(d.observable);
  const MountCalibration b = calibrate(observe(approach_with_turns_and_back()));
  print("+turns and back", b);
  EXPECT_NEAR(b.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * b.yaw_sigma_rad);
  EXPECT_NEAR(b.delta_y_m, kTrueDeltaYM, 3.0 * b.y_sigma_m);
  EXPECT_LT(b.yaw_sigma_rad, c.yaw_sigma_rad);  // more data, and the drift held apart
  EXPECT_TRUE(b.observable);
  expect_target_recovered(b);
}

TEST(MountCalibration, SCurveGivesBoth) {
  const MountCalibration c = calibrate(observe(s_curve()));
  print("s-curve", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
  EXPECT_LT(c.yaw_sigma_rad, 0.05 * kDegToRad);
  EXPECT_LT(c.y_sigma_m, 0.003);
  EXPECT_TRUE(c.observable);
  expect_target_recovered(c);
}

// Without noise and drift the fit is the truth (less the priors' pull, the variance ratio: 1 % of
// delta_y here): the model and its derivatives agree with an independent generator. With the mast
// tilted the planar approximation shows (the face's direction is 0.02-0.04 deg off), and stays
// far below the sigmas. (The heading-drift test does the same with the drift.)
TEST(MountCalibration, NoiseFreeDataGiveTheTruth) {
  MountCalibrationConfig silent;
  silent.sigma_along_m = silent.sigma_along_per_m = silent.sigma_depth_m = 0.0;
  silent.sigma_depth_per_m = silent.sigma_yaw_rad = silent.sigma_yaw_per_m = 0.0;
  for (const double tilt_deg : {0.0, 3.0}) {
    for (Scenario s : {approach_with_turns_and_back(), s_curve()}) {
      s.drift = {0.0, 0.0, 0.0};
      s.mast = {0.40, tilt_deg * kDegToRad};
      const MountCalibration c = calibrate(observe(s, silent));
      print(tilt_deg == 0.0 ? "noise-free" : "noise-free tilt", c);
      EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 0.002 * kDegToRad);
      EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 0.00005);
      EXPECT_LT(c.rms_along_m, 0.0002);
      EXPECT_LT(c.rms_depth_m, 0.0002);
    }
  }
}

// Over many noise draws the errors are as large as the sigmas say (the sigmas are what the caller
// gates the write on, so they must not be optimistic). Without drift: drift is a bias the sigmas
// do not cover (see Drift).
TEST(MountCalibration, SigmasMatchTheSpreadOverNoiseDraws) {
  constexpr int kRuns = 30;
  double sum_sq_yaw = 0.0, sum_sq_y = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    Scenario s = approach_with_turns();
    s.drift = {0.0, 0.0, 0.0};
    s.seed = 100 + static_cast<std::uint32_t>(run);
    const MountCalibration c = calibrate(observe(s));
    sum_sq_yaw += std::pow((c.delta_yaw_rad - kTrueDeltaYawRad) / c.yaw_sigma_rad, 2);
    sum_sq_y += std::pow((c.delta_y_m - kTrueDeltaYM) / c.y_sigma_m, 2);
  }
  const double rms_yaw = std::sqrt(sum_sq_yaw / kRuns), rms_y = std::sqrt(sum_sq_y / kRuns);
  std::printf("normalised error rms over %d runs: yaw %.2f, y %.2f\n", kRuns, rms_yaw, rms_y);
  // 30 draws: the rms of 30 unit normals is within 0.7..1.3 with > 99 % probability.
  EXPECT_GT(rms_yaw, 0.7);
  EXPECT_LT(rms_yaw, 1.3);
  EXPECT_GT(rms_y, 0.7);
  EXPECT_LT(rms_y, 1.3);
}

// The robust weighting, on the geometry alone (the odometry's heading trusted).
TEST(MountCalibration, FivePercentOutliersDoNotMoveTheEstimate) {
  Scenario clean = approach_with_turns();
  Scenario dirty = clean;
  dirty.outlier_fraction = 0.05;
  std::size_t outliers = 0;
  const std::vector<MountObservation> dirty_obs = observe(dirty, {}, &outliers);
  const MountCalibration a = calibrate(observe(clean), heading_trusted());
  const MountCalibration b = calibrate(dirty_obs, heading_trusted());
  print("clean", a);
  print("5 % outliers", b);
  EXPECT_TRUE(b.converged);
  EXPECT_NEAR(b.delta_yaw_rad, a.delta_yaw_rad, a.yaw_sigma_rad);
  EXPECT_NEAR(b.delta_y_m, a.delta_y_m, a.y_sigma_m);
  EXPECT_NEAR(b.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * b.yaw_sigma_rad);
  EXPECT_NEAR(b.delta_y_m, kTrueDeltaYM, 3.0 * b.y_sigma_m);
  EXPECT_TRUE(b.observable);
  // The gross ones are cut, no good one.
  std::printf("outliers %zu, rejected %zu\n", outliers, b.observations_rejected);
  EXPECT_GT(outliers, 30u);
  EXPECT_EQ(b.observations_rejected, outliers);
  // Huber alone (nothing cut) holds them too here (one-sided along the face, they mostly move the
  // target), with sigmas grown by the outliers' chi-square; plain least squares does not.
  MountCalibrationConfig huber_only = heading_trusted();
  huber_only.reject_k = 1e9;
  const MountCalibration h = calibrate(dirty_obs, huber_only);
  print("huber only", h);
  EXPECT_EQ(h.observations_rejected, 0u);
  EXPECT_NEAR(h.delta_yaw_rad, a.delta_yaw_rad, a.yaw_sigma_rad);
  EXPECT_NEAR(h.delta_y_m, a.delta_y_m, a.y_sigma_m);
  MountCalibrationConfig plain = heading_trusted();
  plain.huber_k = plain.reject_k = 1e9;
  const MountCalibration l = calibrate(dirty_obs, plain);
  print("least squares", l);
  EXPECT_GT(std::abs(l.delta_yaw_rad - a.delta_yaw_rad), a.yaw_sigma_rad);
}

TEST(MountCalibration, TiltedAndRaisedMastIsTakenThroughTheChain) {
  Scenario s = approach_with_turns();
  s.mast = {0.40, 3.0 * kDegToRad};  // raised, tilted forward: the scan plane dips towards the face
  const MountCalibration c = calibrate(observe(s));
  print("tilted 3 deg", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
}

TEST(MountCalibration, AlongTheTineOnlyWithTurnsAndAsAnOption) {
  Scenario s = approach_with_turns();
  s.delta_x_m = 0.005;
  // Without drift: the odometry's distance scale is what delta_x trades against (0.1 % of it
  // moved delta_x by -3 mm here, noise-free), besides the LIDAR's range bias.
  s.drift = {0.0, 0.0, 0.0};
  MountCalibrationConfig config;
  config.estimate_x = true;
  const MountCalibration c = calibrate(observe(s), config);
  std::printf("estimate_x: x %+.2f mm (sigma %.2f)\n", c.delta_x_m * 1e3, c.x_sigma_m * 1e3);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_x_m, 0.005, 3.0 * c.x_sigma_m);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
  // Straight at the target x is the target's depth: the prior is all there is.
  const MountCalibration straight = calibrate(observe(straight_approach()), config);
  EXPECT_GT(straight.x_sigma_m, 0.8 * config.prior_x_sigma_m);
  EXPECT_FALSE(straight.observable);
  // Off by default: no x correction at all.
  EXPECT_DOUBLE_EQ(calibrate(observe(s)).delta_x_m, 0.0);
}

TEST(MountCalibration, NoMountErrorGivesNoCorrection) {
  Scenario s = approach_with_turns();
  std::vector<MountObservation> obs = observe(s);
  // The same detections seen from a sensor that is where it is said to be.
  const Result<MountCalibration> r = calibrate_mount(obs, true_mount(), {});
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->delta_yaw_rad, 0.0, 3.0 * r->yaw_sigma_rad);
  EXPECT_NEAR(r->delta_y_m, 0.0, 3.0 * r->y_sigma_m);
}

TEST(MountCalibration, DegenerateInputIsANamedError) {
  std::vector<MountObservation> obs = observe(approach_with_turns());
  const std::vector<MountObservation> few(obs.begin(), obs.begin() + 19);
  const Result<MountCalibration> r = calibrate_mount(few, kNominal, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_STREQ(r.error().what, kMountTooFewObservations);
  EXPECT_FALSE(calibrate_mount({}, kNominal, {}).ok());

  std::vector<MountObservation> nan = obs;
  nan[7].detection.x_m = std::nan("");
  EXPECT_STREQ(calibrate_mount(nan, kNominal, {}).error().what, kMountNonFinite);

  MountCalibrationConfig bad;
  bad.sigma_along_m = 0.0;
  EXPECT_STREQ(calibrate_mount(obs, kNominal, bad).error().what, kMountBadConfig);

  // Half the detections are junk (anywhere within a metre, any yaw within 30 deg): once they
  // are cut, fewer than min_observations are left.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> spread(-1.0, 1.0);
  std::vector<MountObservation> mixed(obs.begin(), obs.begin() + 30);
  for (int i = 0; i < 30; ++i) {
    MountObservation o = obs[static_cast<std::size_t>(100 + i)];
    o.detection.x_m += spread(rng);
    o.detection.y_m += spread(rng);
    o.detection.yaw_rad += 30.0 * kDegToRad * spread(rng);
    mixed.push_back(o);
  }
  MountCalibrationConfig strict;
  strict.min_observations = 40;
  const Result<MountCalibration> m = calibrate_mount(mixed, kNominal, strict);
  ASSERT_FALSE(m.ok());
  EXPECT_STREQ(m.error().what, kMountTooManyOutliers);
}

// The closed-loop finding: the gyro bias learnt while standing is off by a few 1e-4 rad/s, so the
// odometry's heading error grows over the manoeuvre (here 3e-4 rad/s: 0.3 deg over the 18 s moved
// in the mission's script, 0.5 deg over the 30 s of the script with the way back).
constexpr double kDriftRadps = 3e-4;

// Detections without noise (for observe(): the fit keeps the default weights).
MountCalibrationConfig noise_free() {
  MountCalibrationConfig silent;
  silent.sigma_along_m = silent.sigma_along_per_m = silent.sigma_depth_m = 0.0;
  silent.sigma_depth_per_m = silent.sigma_yaw_rad = silent.sigma_yaw_per_m = 0.0;
  return silent;
}

// The mission's script as it is (arcs at 2.6 m, the approach, arcs at 1.4 m): the drift is seen
// (the face's direction, the arcs driven forward and back) but the approach's growing heading
// error is most of what gives delta_yaw (header), so what is left of the drift's uncertainty more
// than doubles the yaw's variance: the fit is unbiased and says it cannot tell (over the gate).
// Ignoring the drift instead gives the closed-loop runs' result: a bias many sigmas large under
// sigmas that claim it observable. Standing at each end (a few seconds) does not help.
TEST(MountCalibration, TheScriptWithoutAReturnCannotSeparateTheDrift) {
  Scenario s = calibration_manoeuvre(false);
  s.drift.heading_rate_radps = kDriftRadps;
  const MountCalibration c = calibrate(observe(s));
  print("script, drift", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.drift_span_s, 18.0, 0.05);  // the clock stood during the 4.5 s of stops
  EXPECT_NEAR(c.omega_radps, kDriftRadps, 3.0 * c.omega_sigma_radps);
  EXPECT_LT(c.omega_sigma_radps, 0.2 * kDriftRadps);  // the drift itself is seen
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_LT(c.yaw_omega_correlation, -0.8);
  EXPECT_GT(c.yaw_sigma_rad, 0.06 * kDegToRad);
  EXPECT_FALSE(c.yaw_observable);
  EXPECT_FALSE(c.observable);

  // The fit as before the stamps (the drift not modelled): biased by +0.5 deg, 14 sigmas.
  const MountCalibration old = calibrate(observe(s), heading_trusted());
  print("script, ignored", old);
  EXPECT_GT(old.delta_yaw_rad - kTrueDeltaYawRad, 0.1 * kDegToRad);
  EXPECT_GT(old.delta_yaw_rad - kTrueDeltaYawRad, 5.0 * old.yaw_sigma_rad);
  EXPECT_TRUE(old.yaw_observable);  // which is what made it dangerous
  EXPECT_DOUBLE_EQ(old.omega_radps, 0.0);
  const MountCalibration old_exact = calibrate(observe(s, noise_free()), heading_trusted());
  print("ignored, exact", old_exact);
  EXPECT_GT(old_exact.delta_yaw_rad - kTrueDeltaYawRad, 0.1 * kDegToRad);

  // Standing 3 s at each end: more detections at two viewpoints, no more time moved.
  Scenario stands = calibration_manoeuvre(false, 3.0);
  stands.drift.heading_rate_radps = kDriftRadps;
  const MountCalibration st = calibrate(observe(stands));
  print("script, stands", st);
  EXPECT_NEAR(st.drift_span_s, c.drift_span_s, 1e-9);
  EXPECT_LT(st.yaw_omega_correlation, -0.8);
  EXPECT_FALSE(st.yaw_observable);
}

// The script with the way back (the recommended one): straight back to 2.6 m and the four arcs
// there again, so every pose of the approach and the far arcs is seen at two times far apart. The
// drift separates from the mount (correlation near 0), and the mount is the truth.
TEST(MountCalibration, HeadingDriftIsTakenOutOfTheMountYaw) {
  Scenario s = calibration_manoeuvre(true);
  s.drift.heading_rate_radps = kDriftRadps;
  const MountCalibration c = calibrate(observe(s));
  print("drift modelled", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 0.05 * kDegToRad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
  EXPECT_NEAR(c.omega_radps, kDriftRadps, 3.0 * c.omega_sigma_radps);
  EXPECT_LT(c.omega_sigma_radps, 0.1 * kDriftRadps);
  EXPECT_LT(std::abs(c.yaw_omega_correlation), 0.3);
  EXPECT_LT(std::abs(c.y_omega_correlation), 0.3);
  EXPECT_TRUE(c.observable);
  EXPECT_NEAR(c.variance_factor, 1.0, 0.2);
  expect_target_recovered(c);
  // The clock ran only while the truck moved: 30 s of the 37.5 s.
  EXPECT_NEAR(c.drift_span_s, 30.0, 0.05);

  // Noise-free: the model is exact (the axle's path turned back, the heel rebuilt about it), to
  // the priors' pull.
  const MountCalibration exact = calibrate(observe(s, noise_free()));
  print("drift noise-free", exact);
  EXPECT_NEAR(exact.delta_yaw_rad, kTrueDeltaYawRad, 0.002 * kDegToRad);
  EXPECT_NEAR(exact.delta_y_m, kTrueDeltaYM, 0.00005);
  EXPECT_NEAR(exact.omega_radps, kDriftRadps, 1e-7);
  EXPECT_LT(exact.rms_along_m, 0.0001);
  // Exact for a drift of any size (a gyro whose bias was never learnt: 0.01 rad/s, 17 deg).
  Scenario large = s;
  large.drift.heading_rate_radps = 0.01;
  const MountCalibration l = calibrate(observe(large, noise_free()));
  EXPECT_NEAR(l.delta_yaw_rad, kTrueDeltaYawRad, 0.002 * kDegToRad);
  EXPECT_NEAR(l.omega_radps, 0.01, 2e-6);  // the prior's pull: 1e-4 of it
  // Turning the heel's path instead of the axle's leaves 11 % of the drift and 0.3 mm of residual.
  MountCalibrationConfig heel;
  heel.odometry_axle_x_m = 0.0;
  const MountCalibration h = calibrate(observe(s, noise_free()), heel);
  EXPECT_GT(std::abs(h.omega_radps - kDriftRadps), 0.05 * kDriftRadps);
  EXPECT_GT(h.rms_along_m, 0.0002);
  // Modelling the drift costs nothing when there is none.
  Scenario still = s;
  still.drift.heading_rate_radps = 0.0;
  const MountCalibration a = calibrate(observe(still), heading_trusted());
  const MountCalibration b = calibrate(observe(still));
  EXPECT_LT(b.yaw_sigma_rad, 1.02 * a.yaw_sigma_rad);
  EXPECT_NEAR(b.omega_radps, 0.0, 3.0 * b.omega_sigma_radps);
}

// The stamps order the observations, not their place in the span.
TEST(MountCalibration, ObservationsInAnyOrder) {
  Scenario s = calibration_manoeuvre(true);
  s.drift.heading_rate_radps = kDriftRadps;
  const std::vector<MountObservation> obs = observe(s);
  std::vector<MountObservation> shuffled = obs;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(3));
  const MountCalibration a = calibrate(obs);
  const MountCalibration b = calibrate(shuffled);
  EXPECT_NEAR(b.delta_yaw_rad, a.delta_yaw_rad, 1e-9);
  EXPECT_NEAR(b.omega_radps, a.omega_radps, 1e-10);
  std::vector<MountObservation> bad = obs;
  bad[3].stamp_s = std::nan("");
  EXPECT_STREQ(calibrate_mount(bad, kNominal, {}).error().what, kMountNonFinite);
}

// The sigmas with the drift unknown are as honest as without: over noise draws on the script with
// the way back, the errors of delta_yaw, delta_y and omega are as large as their sigmas say (100
// draws: 1.07, 0.92, 0.99; sets of 30 spread from 0.66 to 1.27 for the yaw, so 60 here).
TEST(MountCalibration, SigmasMatchTheSpreadWithTheDrift) {
  constexpr int kRuns = 60;
  double sum_sq_yaw = 0.0, sum_sq_y = 0.0, sum_sq_omega = 0.0;
  for (int run = 0; run < kRuns; ++run) {
    Scenario s = calibration_manoeuvre(true);
    s.drift.heading_rate_radps = kDriftRadps;
    s.seed = 1000 + static_cast<std::uint32_t>(run);
    const MountCalibration c = calibrate(observe(s));
    sum_sq_yaw += std::pow((c.delta_yaw_rad - kTrueDeltaYawRad) / c.yaw_sigma_rad, 2);
    sum_sq_y += std::pow((c.delta_y_m - kTrueDeltaYM) / c.y_sigma_m, 2);
    sum_sq_omega += std::pow((c.omega_radps - kDriftRadps) / c.omega_sigma_radps, 2);
  }
  const double rms_yaw = std::sqrt(sum_sq_yaw / kRuns), rms_y = std::sqrt(sum_sq_y / kRuns);
  const double rms_omega = std::sqrt(sum_sq_omega / kRuns);
  std::printf("with drift, normalised error rms over %d runs: yaw %.2f, y %.2f, drift %.2f\n",
              kRuns, rms_yaw, rms_y, rms_omega);
  // The rms of 60 unit normals is within 0.75..1.25 with > 99 % probability.
  EXPECT_GT(rms_yaw, 0.7);
  EXPECT_LT(rms_yaw, 1.3);
  EXPECT_GT(rms_y, 0.7);
  EXPECT_LT(rms_y, 1.3);
  EXPECT_GT(rms_omega, 0.7);
  EXPECT_LT(rms_omega, 1.3);
}

TEST(MountCalibration, CorrectedMountAddsTheDeltas) {
  MountCalibration c;
  c.delta_yaw_rad = 0.01;
  c.delta_y_m = 0.004;
  c.delta_x_m = -0.002;
  const geometry::Mount m = corrected_mount(kNominal, c);
  EXPECT_DOUBLE_EQ(m.x_m, kNominal.x_m - 0.002);
  EXPECT_DOUBLE_EQ(m.y_m, kNominal.y_m + 0.004);
  EXPECT_DOUBLE_EQ(m.z_m, kNominal.z_m);
  EXPECT_DOUBLE_EQ(m.yaw_rad, 0.01);
}

}  // namespace
}  // namespace forklift::estimation
