#pragma once
// Calibrating the tine LIDAR's mounting from the truck's own data: detections of one static flat
// target (a pallet face) taken while the truck moves, with the truck's odometry pose at each
// capture. Unknowns: the target's pose in the site frame (x, y, yaw) and the correction to the
// nominal mount, delta_yaw and delta_y (and, as an option with a prior, delta_x). A batch
// nonlinear least-squares fit (Levenberg-Marquardt on fixed-size normal equations, Huber
// reweighting, gross outliers cut); it runs off the control loop (the observations are a span the
// caller keeps, typically a std::vector).
//
// The model, per observation i (heel pose V_i from odometry, mast state, detection d_i in the
// sensor frame): d_i = inverse(S_i) * T, with S_i = V_i * P_i the sensor's planar pose in the site
// frame and P_i = (p_x + delta_x, p_y + delta_y, p_yaw + delta_yaw) its planar pose in the vehicle
// frame. p is the planar part of geometry::carriage_in_vehicle(mast) * mount_transform(nominal)
// (the origin's x, y and the heading of the sensor's x axis), and d_i is first carried into that
// level frame by the same 3D chain (geometry::place_in_site), so mast height and tilt are taken
// exactly for the nominal mount. It is for a horizontal scanner (the tine LIDAR: roll and pitch
// of the mount near zero). The approximation: the correction is applied in the horizontal plane.
// The tilt is about the carriage's y axis, so delta_y is exact; delta_x acts as cos(tilt) * delta_x
// (taken into account); a mount-yaw change turns the sensor's heading by delta_yaw / cos(tilt),
// which is delta_yaw to within 0.4 % at 5 deg of tilt. For a level sensor (no tilt, no roll or
// pitch) the model is exact.
//
// What the data can tell. A change B of the mount (a rigid motion of the sensor in the vehicle
// frame) changes every detection i as if the target had moved by V_i B V_i^-1 (V_i the truck's
// pose). The target's pose is unknown, so the change cannot be seen exactly when V_i B V_i^-1 is
// the same for every observation:
// - A mount translation b (delta_y, delta_x): V_i B V_i^-1 is a translation by R(theta_i) b, the
//   same for all i while the heading theta_i is. Driving without turning (straight at the target)
//   shifts every detection alike and cannot see delta_y; the truck must turn between
//   observations (the shifts then differ by about |b| x the heading change).
// - A mount rotation by a about a point Q of the vehicle frame (delta_yaw = a, the sensor moving
//   by a x (sensor - Q), i.e. delta_y = a (x_sensor - x_Q)): V_i B V_i^-1 is a rotation by a
//   about V_i(Q), the same for all i only if V_i(Q) stays at one site point, i.e. the truck only
//   turns about Q. Driving straight moves every Q, so delta_yaw is observable: the target appears
//   to move along a line turned by delta_yaw from the truck's own motion (the apparent motion
//   direction); sigma ~ sigma_along / (std(distance driven) sqrt(N)).
// - Hence: a straight approach gives delta_yaw and not delta_y. A turn on the spot (about the
//   pivot P the steering limit sets) gives only delta_y - (x_sensor - x_P) delta_yaw (about
//   1.55 m for the tine LIDAR): a mount turned about P is a truck whose every heading is off.
//   Both need turning at more than one place: turns before and after a straight approach, or an
//   S-curve (its pivot moves along). Approach + turns, about 900 detections: 0.034 deg, 1.6 mm.
// - delta_x is weak in practice: straight ahead it is the same as a LIDAR range bias (UTM-30LX:
//   some tens of mm, unit to unit), and it trades against the odometry's distance scale (0.1 %
//   moved it by 3 mm in the tests), so it is off by default and, when on, held by a prior.
// Every correction has a weak prior (prior_*_sigma), so a motion that cannot observe one still
// gives a well-posed problem: that correction's sigma then stays near its prior and the result
// says it is not observable.
//
// The sigmas assume independent detection errors. That holds for the range noise from scan to
// scan, not for errors that depend on the viewpoint (which returns fall on the blocks' edges,
// mixed pixels), which scans a few millimetres apart share: the sigmas are then optimistic by a
// factor the synthetic tests cannot show. Repeat the manoeuvre and compare, and space the
// detections by motion (the tests: 6 mm or 0.25 deg apart, 40 Hz at 0.25 m/s and 10 deg/s).
// Odometry drift during the manoeuvre is not modelled: a heading drift enters delta_yaw at about
// its own size, a distance scale error delta_y at about 0.7 mm per 0.1 % (tests), so calibrate
// the odometry first and keep the manoeuvre short (a minute, a few metres).
#include <cstddef>
#include <span>

#include "geometry/carriage.hpp"
#include "geometry/pose2.hpp"
#include "hal/result.hpp"

namespace forklift::estimation {

// One single-scan detection of the target with the truck's state at its capture time.
struct MountObservation {
  geometry::Pose2 vehicle;    // heel pose in the site frame (odometry, at the capture time)
  geometry::MastState mast;   // height and tilt at the capture time
  geometry::Pose2 detection;  // face centre and direction into the target, sensor frame
};

struct MountCalibrationConfig {
  // Single-detection noise (1 sigma) = base + per_m x range, in the target face's frame: along the
  // face, depth (along its normal) and yaw. Defaults: the pallet detector's single-scan spread.
  double sigma_along_m = 0.005;
  double sigma_along_per_m = 0.003;
  double sigma_depth_m = 0.004;
  double sigma_depth_per_m = 0.002;
  double sigma_yaw_rad = 0.0034907;    // 0.2 deg
  double sigma_yaw_per_m = 0.0017453;  // 0.1 deg per metre
  // Priors on the corrections (zero mean: the nominal mount is the best guess without data). Loose
  // enough not to pull an observable correction, tight enough to keep an unobservable one bounded.
  double prior_yaw_sigma_rad = 0.034907;  // 2 deg
  double prior_y_sigma_m = 0.02;
  bool estimate_x = false;  // delta_x: weakly observable, see above
  double prior_x_sigma_m = 0.01;
  // Robust weighting on each detection's whitened residual norm |z| (3 components; a bad
  // detection is a wrong face fit, bad in all of them): Huber weight min(1, huber_k / |z|). Huber
  // bounds each outlier's pull to huber_k sigmas, but what is left of it still adds up over many
  // outliers and inflates the variance factor (and so the sigmas); once the fit has settled, a
  // detection with |z| > reject_k is not used at all.
  double huber_k = 3.0;
  double reject_k = 8.0;
  // Solver.
  int max_iterations = 100;
  // Converged when the Gauss-Newton step moves no position more than this and no angle more.
  double step_tolerance_m = 1e-8;
  double step_tolerance_rad = 1e-9;
  std::size_t min_observations = 20;  // fewer (before or after outlier rejection): an error
  // Observable: the 1-sigma of the correction below these (the caller writes a correction to the
  // configuration only when it is).
  double max_yaw_sigma_rad = 0.00087266;  // 0.05 deg
  double max_y_sigma_m = 0.003;
  double max_x_sigma_m = 0.003;
};

struct MountCalibration {
  // Corrections to add to the nominal mount (true = nominal + delta); see corrected_mount().
  double delta_yaw_rad = 0.0;
  double delta_y_m = 0.0;
  double delta_x_m = 0.0;  // 0 unless estimate_x
  // 1-sigma from the inverse normal matrix (scaled up when the residuals are larger than the
  // configured noise says; never scaled down).
  double yaw_sigma_rad = 0.0;
  double y_sigma_m = 0.0;
  double x_sigma_m = 0.0;
  double yaw_y_correlation = 0.0;
  geometry::Pose2 target;  // the target face in the site frame: centre, direction into it
  double target_x_sigma_m = 0.0;
  double target_y_sigma_m = 0.0;
  double target_yaw_sigma_rad = 0.0;
  // RMS residuals of the detections used, in the face's frame.
  double rms_along_m = 0.0;
  double rms_depth_m = 0.0;
  double rms_yaw_rad = 0.0;
  double variance_factor = 1.0;  // weighted chi-square per degree of freedom (~1: noise as set)
  std::size_t observations_used = 0;
  std::size_t observations_rejected = 0;
  int iterations = 0;
  bool converged = false;
  bool yaw_observable = false;      // converged and yaw_sigma_rad < max_yaw_sigma_rad
  bool lateral_observable = false;  // converged and y_sigma_m < max_y_sigma_m
  // Both (and delta_x's sigma below max_x_sigma_m when estimated): only then may the caller write
  // the corrected mount.
  bool observable = false;
};

// The calibration's errors (Error::what; code kInvalidArgument).
inline constexpr const char* kMountTooFewObservations =
    "mount calibration: fewer observations than min_observations";
inline constexpr const char* kMountTooManyOutliers =
    "mount calibration: fewer than min_observations left after outlier rejection";
inline constexpr const char* kMountNonFinite = "mount calibration: a non-finite observation";
inline constexpr const char* kMountBadConfig =
    "mount calibration: non-positive sigma or threshold in the configuration";
inline constexpr const char* kMountSingular =
    "mount calibration: the normal equations are singular";

// Fits the target pose and the mount correction to `observations`, taken with the sensor mounted
// at `nominal` (the mount the configuration holds). Allocates (a working copy of the
// observations) and iterates over all of them per step: call it off the control loop.
Result<MountCalibration> calibrate_mount(std::span<const MountObservation> observations,
                                         const geometry::Mount& nominal,
                                         const MountCalibrationConfig& config = {});

// `nominal` with the calibration's corrections applied (what the configuration should hold).
geometry::Mount corrected_mount(const geometry::Mount& nominal, const MountCalibration& c);

}  // namespace forklift::estimation
