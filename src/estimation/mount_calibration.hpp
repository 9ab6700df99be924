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
//   S-curve (its pivot moves along). Approach + turns, about 900 detections: 0.034 deg, 1.6 mm
//   with the odometry's heading trusted; with its drift unknown the approach must also be driven
//   back (below).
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
// Other odometry drift is not modelled: a distance scale error enters delta_y at about 0.6 mm
// per 0.1 % (tests), so calibrate the odometry first and keep the manoeuvre short (a minute, a
// few metres). A heading that drifts with time is (below).
//
// Heading drift. The odometry's heading is the gyro less a bias learnt while standing; what is
// left of the bias, omega (~2e-4 rad/s from 500 samples, plus the report's quantisation), turns
// the odometry's heading away from the truth at omega while the truck moves (the odometry holds
// its heading while it stands, estimation/odometry.cpp). A constant heading error is a rigid
// motion of the whole odometry frame, which the target's pose absorbs; one that grows with time
// is not, and without a model a fit puts it into delta_yaw (+0.12 deg in the closed-loop runs,
// with sigmas of 0.035 deg; +0.5 deg at 3e-4 rad/s in the tests).
// The model (estimate_drift): the true heading at observation i is the odometry's less
// omega tau_i, tau_i the time moved since the first observation (the clock stops between two
// observations with the same odometry pose: standing). The odometry moves its drive axle
// (odometry_axle_x_m) along its own, wrong heading, so the true axle path is the odometry's with
// each step between observations turned back by omega tau (at the step's middle), and the pose is
// rebuilt about the axle. To first order the axle's position error at i is
//   omega J integral_0^tau_i (a_i - a(s)) ds   (J the quarter turn, a(s) the axle's path),
// nothing while standing, the displacement times the time moved after it: 3 mm at the end of the
// tests' approach (1.2 m, 3e-4 rad/s), as much as delta_y's sigma, so it is modelled, not dropped;
// the model is exact for any omega. Turning the heel's path instead of the axle's would leave
// 0.45 m x omega tau (4 mm after 30 s; 11 % of omega in the tests).
// What separates omega from delta_yaw and the target's yaw. Per detection at range r, a heading
// error e turns the sensor about the axle, l = 1.55 m behind it: the face's direction in the
// detection moves by e and its centre along the face by about e (r + l) (and the position error on
// top); delta_yaw = a moves them by a and a r; the target's pose absorbs a constant direction and
// a constant site-frame shift.
// - The face's direction sees only target yaw - delta_yaw, a constant, and the drift's
//   omega tau_i: its trend over the time moved is omega alone, whatever the motion, while the
//   target is in view (sigma ~ sigma_yaw / (std(tau) sqrt(N))). This leans on the direction having
//   no error that changes with the viewpoint along the manoeuvre (see above: a 3 deg mast tilt's
//   0.03 deg moved delta_yaw by 0.015 deg through it in the script without the way back).
// - The face's centre: a pose seen at two times (an arc driven forward and back, or the approach
//   driven in and back out) gives two detections that differ only by the drift,
//   omega (tau_2 - tau_1) (r + l) along the face, whatever the mount and the face's direction.
//   Without that, along a straight approach at speed v (r = r_0 - v tau) the mount gives a r(tau)
//   and the drift omega integral (r + l) dtau, which differ only by the curvature v tau^2 / 2: an
//   omega error d looks like a = d (r_0 + l) / v (20 s x d). Driven back out, a r(tau) comes back
//   while the drift grows on, and the two separate.
// - Standing tells nothing about omega (neither the odometry's heading nor the truth moves) and is
//   harmless (the clock stops). A stand longer than the odometry's standstill_s re-learns the bias,
//   which changes omega from there on (one rate is fitted); the mission's stops between moves
//   (0.2 s) are shorter.
// Hence, with the tests' numbers (3e-4 rad/s, noise as configured): the mission's script as it
// was (arcs forward and back at 2.6 m, the approach to 1.4 m, arcs) sees omega (sigma 3e-5 rad/s)
// but its correlation with delta_yaw is -0.84 and delta_yaw's sigma 0.068 deg, over the gate
// (stands at the ends do not change that); driving back out to 2.6 m and the arcs there again
// (the truck ends where it began) takes the correlation to 0.02 and the sigmas to 0.030 deg,
// 1.8 mm, 1e-5 rad/s. The result's yaw_omega_correlation says which case a run was.
#include <cstddef>
#include <span>

#include "geometry/carriage.hpp"
#include "geometry/pose2.hpp"
#include "hal/result.hpp"

namespace forklift::estimation {

// One single-scan detection of the target with the truck's state at its capture time.
struct MountObservation {
  double stamp_s = 0.0;       // capture time (the drift's clock)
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
  // The heading drift omega (see above): the odometry's heading error grows at omega (rad/s) over
  // the time moved. On by default with a weak prior (a bias learnt over a few seconds is good to
  // a few 1e-4 rad/s); off, the odometry's heading is taken as it is (the fit before the stamps).
  // Observations without stamps (all equal) stop the clock: omega then stays at its prior.
  bool estimate_drift = true;
  double prior_omega_sigma_radps = 1e-3;
  // The point of the vehicle frame the odometry integrates along its heading (the drive axle's
  // centre, OdometryConfig::heel_offset_m behind the heel): the drift turns its path.
  double odometry_axle_x_m = -0.45;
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
  // The heading drift (0 unless estimate_drift): the odometry's heading error grew at omega over
  // the time moved, drift_span_s (the odometry's heading less omega x time moved is the truth).
  double omega_radps = 0.0;
  double omega_sigma_radps = 0.0;
  double drift_span_s = 0.0;
  // How much of delta_yaw's, delta_y's and the target yaw's uncertainty is the drift's: near +-1,
  // the manoeuvre cannot tell them apart (see the header).
  double yaw_omega_correlation = 0.0;
  double y_omega_correlation = 0.0;
  double target_yaw_omega_correlation = 0.0;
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

// Fits the target pose and the mount correction (and the heading drift) to `observations`, taken
// with the sensor mounted at `nominal` (the mount the configuration holds), in any order (they
// are taken in the order of their stamps). Allocates (a working copy of the observations) and
// iterates over all of them per step: call it off the control loop.
Result<MountCalibration> calibrate_mount(std::span<const MountObservation> observations,
                                         const geometry::Mount& nominal,
                                         const MountCalibrationConfig& config = {});

// `nominal` with the calibration's corrections applied (what the configuration should hold).
geometry::Mount corrected_mount(const geometry::Mount& nominal, const MountCalibration& c);

}  // namespace forklift::estimation
