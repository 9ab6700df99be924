// The tine LIDAR's mount calibration on synthetic data: detections of one pallet face generated
// from a known target and a known mounting error, with the configured detection noise and a small
// odometry drift, along the motions the header's derivation names.
#include "estimation/mount_calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

namespace forklift::estimation {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kHeelOffsetM = 0.45;  // drive axle centre to the heel (config default)

// The configuration's default tine mount (app::default_mount("tine")), and the truth: +0.3 deg of
// yaw and +4 mm to the left.
constexpr geometry::Mount kNominal{1.10, 0.264, -0.025, 0.0, 0.0, 0.0};
constexpr double kTrueDeltaYawRad = 0.3 * kDeg;
constexpr double kTrueDeltaYM = 0.004;
// A pallet face 3.5 m ahead of the sensor at the start, turned 2 deg.
constexpr geometry::Pose2 kTarget{4.60, 0.30, 2.0 * kDeg};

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
// (turning counts 0.3 m per radian). The estimator does not model drift; what it does to the
// approach with turns (noise-free, one part at a time): the distance scale +0.7 mm in delta_y,
// the heading scale +0.006 deg, the walk -0.02..+0.007 deg in delta_yaw over three draws (each
// within 0.7 sigma). Ten times these would be several sigmas: the calibration needs calibrated
// odometry and a short manoeuvre.
struct Drift {
  double distance_scale = 0.001;
  double heading_scale = 0.001;
  double heading_walk_per_sqrt_m = 0.0001;
};

struct Scenario {
  std::vector<geometry::Pose2> heel;  // true heel poses, one per detection
  geometry::MastState mast{0.05, 0.0};
  double delta_x_m = 0.0;  // a true mount error along x, too
  double outlier_fraction = 0.0;
  Drift drift;
  std::uint32_t seed = 1;
};

// The detections along `s`; `outliers` (when given) counts the gross ones.
std::vector<MountObservation> observe(const Scenario& s, const MountCalibrationConfig& noise = {},
                                      std::size_t* outliers = nullptr) {
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<MountObservation> out;
  geometry::Pose2 odometry = s.heel.front();
  for (std::size_t i = 0; i < s.heel.size(); ++i) {
    if (i > 0) {
      const geometry::Pose2 u = geometry::relative(s.heel[i - 1], s.heel[i]);
      const double step_m = std::hypot(u.x_m, u.y_m) + 0.3 * std::abs(u.yaw_rad);
      odometry = geometry::compose(
          odometry, {u.x_m * (1.0 + s.drift.distance_scale), u.y_m * (1.0 + s.drift.distance_scale),
                     u.yaw_rad * (1.0 + s.drift.heading_scale) +
                         s.drift.heading_walk_per_sqrt_m * std::sqrt(step_m) * gauss(rng)});
    }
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
      yaw += 3.0 * kDeg;
    }
    const double c = std::cos(d.yaw_rad), sn = std::sin(d.yaw_rad);
    d.x_m += c * depth - sn * along;
    d.y_m += sn * depth + c * along;
    d.yaw_rad += yaw;
    out.push_back({odometry, s.mast, d});
  }
  return out;
}

// The truck as it moves during a calibration: the tine LIDAR scans at 40 Hz; the truck drives
// at 0.25 m/s (6 mm between scans) and turns at 10 deg/s (0.25 deg between scans).
constexpr double kScanSpacingM = 0.25 / 40.0;
constexpr double kScanSpacingRad = 10.0 * kDeg / 40.0;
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
  const int n = static_cast<int>(std::lround((x1 - x0) / kScanSpacingM));
  for (int i = 0; i <= n; ++i) s.heel.push_back({x0 + (x1 - x0) * i / n, 0.0, 0.0});
}

// Turning on the spot as far as the steering allows: rocking forward and back with the steering
// held at its limit turns the truck about the pivot, here through +-20 deg and back.
void add_turn_on_the_spot(Scenario& s, double range_m) {
  const geometry::Pose2 heel0{heel_x_at_range(range_m), 0.0, 0.0};
  // The pivot in the heel frame: beside the drive axle, which is kHeelOffsetM behind the heel.
  const geometry::Point2 pivot{-kHeelOffsetM, kPivotLeftM};
  const int n = static_cast<int>(std::lround(4.0 * 20.0 * kDeg / kScanSpacingRad));
  for (int i = 0; i < n; ++i) {
    const double yaw = 20.0 * kDeg * std::sin(2.0 * std::numbers::pi * i / n);
    // Rotate the heel frame about the pivot by yaw.
    const geometry::Pose2 about{pivot.x_m, pivot.y_m, yaw};
    const geometry::Pose2 rel = geometry::compose(about, {-pivot.x_m, -pivot.y_m, 0.0});
    s.heel.push_back(geometry::compose(heel0, rel));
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
      s.heel.push_back({x0 + x, y, std::atan(kAmplitudeM * k * std::cos(k * x + phase))});
    }
  }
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
      "rms along %.1f mm depth %.1f mm yaw %.3f deg, iterations %d\n",
      what, c.delta_yaw_rad / kDeg, c.yaw_sigma_rad / kDeg, c.delta_y_m * 1e3, c.y_sigma_m * 1e3,
      c.yaw_y_correlation, c.observations_used, c.observations_used + c.observations_rejected,
      c.rms_along_m * 1e3, c.rms_depth_m * 1e3, c.rms_yaw_rad / kDeg, c.iterations);
}

void expect_target_recovered(const MountCalibration& c) {
  // The target in the odometry frame, which starts on the true one and drifts by millimetres.
  EXPECT_NEAR(c.target.x_m, kTarget.x_m, 0.02);
  EXPECT_NEAR(c.target.y_m, kTarget.y_m, 0.02);
  EXPECT_NEAR(c.target.yaw_rad, kTarget.yaw_rad, 0.2 * kDeg);
}

TEST(MountCalibration, StraightApproachGivesTheYawButNotTheLateralOffset) {
  const MountCalibration c = calibrate(observe(straight_approach()));
  print("straight", c);
  EXPECT_TRUE(c.converged);
  EXPECT_EQ(c.observations_used, 321u);
  // The yaw from the apparent motion direction: recovered, to about 0.1 deg from 2 m of approach.
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_LT(c.yaw_sigma_rad, 0.15 * kDeg);
  // The lateral offset: nothing beyond the prior (a pure translation shifts every detection
  // alike), so it must not be written.
  EXPECT_GT(c.y_sigma_m, 0.8 * MountCalibrationConfig{}.prior_y_sigma_m);
  EXPECT_FALSE(c.lateral_observable);
  EXPECT_FALSE(c.observable);
  expect_target_recovered(c);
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
  const MountCalibration c = calibrate(observe(approach_with_turns()));
  print("approach+turns", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
  EXPECT_LT(c.yaw_sigma_rad, 0.05 * kDeg);
  EXPECT_LT(c.y_sigma_m, 0.003);
  EXPECT_TRUE(c.yaw_observable);
  EXPECT_TRUE(c.lateral_observable);
  EXPECT_TRUE(c.observable);
  EXPECT_NEAR(c.variance_factor, 1.0, 0.2);  // the noise is as configured
  expect_target_recovered(c);
}

TEST(MountCalibration, SCurveGivesBoth) {
  const MountCalibration c = calibrate(observe(s_curve()));
  print("s-curve", c);
  EXPECT_TRUE(c.converged);
  EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 3.0 * c.yaw_sigma_rad);
  EXPECT_NEAR(c.delta_y_m, kTrueDeltaYM, 3.0 * c.y_sigma_m);
  EXPECT_LT(c.yaw_sigma_rad, 0.05 * kDeg);
  EXPECT_LT(c.y_sigma_m, 0.003);
  EXPECT_TRUE(c.observable);
  expect_target_recovered(c);
}

// Without noise and drift the fit is the truth (less the priors' pull, 0.1 % of the variance
// ratio): the model and its derivatives agree with an independent generator. With the mast
// tilted the planar approximation shows, and stays far below the sigmas.
TEST(MountCalibration, NoiseFreeDataGiveTheTruth) {
  MountCalibrationConfig silent;
  silent.sigma_along_m = silent.sigma_along_per_m = silent.sigma_depth_m = 0.0;
  silent.sigma_depth_per_m = silent.sigma_yaw_rad = silent.sigma_yaw_per_m = 0.0;
  for (const double tilt_deg : {0.0, 3.0}) {
    for (Scenario s : {approach_with_turns(), s_curve()}) {
      s.drift = {0.0, 0.0, 0.0};
      s.mast = {0.40, tilt_deg * kDeg};
      const MountCalibration c = calibrate(observe(s, silent));
      print(tilt_deg == 0.0 ? "noise-free" : "noise-free tilt", c);
      EXPECT_NEAR(c.delta_yaw_rad, kTrueDeltaYawRad, 0.002 * kDeg);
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

TEST(MountCalibration, FivePercentOutliersDoNotMoveTheEstimate) {
  Scenario clean = approach_with_turns();
  Scenario dirty = clean;
  dirty.outlier_fraction = 0.05;
  std::size_t outliers = 0;
  const std::vector<MountObservation> dirty_obs = observe(dirty, {}, &outliers);
  const MountCalibration a = calibrate(observe(clean));
  const MountCalibration b = calibrate(dirty_obs);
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
  MountCalibrationConfig huber_only;
  huber_only.reject_k = 1e9;
  const MountCalibration h = calibrate(dirty_obs, huber_only);
  print("huber only", h);
  EXPECT_EQ(h.observations_rejected, 0u);
  EXPECT_NEAR(h.delta_yaw_rad, a.delta_yaw_rad, a.yaw_sigma_rad);
  EXPECT_NEAR(h.delta_y_m, a.delta_y_m, a.y_sigma_m);
  MountCalibrationConfig plain;
  plain.huber_k = plain.reject_k = 1e9;
  const MountCalibration l = calibrate(dirty_obs, plain);
  print("least squares", l);
  EXPECT_GT(std::abs(l.delta_yaw_rad - a.delta_yaw_rad), a.yaw_sigma_rad);
}

TEST(MountCalibration, TiltedAndRaisedMastIsTakenThroughTheChain) {
  Scenario s = approach_with_turns();
  s.mast = {0.40, 3.0 * kDeg};  // raised, tilted forward: the scan plane dips towards the face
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
    o.detection.yaw_rad += 30.0 * kDeg * spread(rng);
    mixed.push_back(o);
  }
  MountCalibrationConfig strict;
  strict.min_observations = 40;
  const Result<MountCalibration> m = calibrate_mount(mixed, kNominal, strict);
  ASSERT_FALSE(m.ok());
  EXPECT_STREQ(m.error().what, kMountTooManyOutliers);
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
