#include "estimation/mount_calibration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace forklift::estimation {
namespace {

// The unknowns: the target's pose, then the corrections, then the heading drift. delta_x and omega
// are always columns; one not estimated is held at zero (its row and column of the normal matrix
// are the identity).
enum Param : int { kTx = 0, kTy, kTyaw, kDyaw, kDy, kDx, kOmega, kParams };
using ParamVector = Eigen::Matrix<double, kParams, 1>;
using ParamMatrix = Eigen::Matrix<double, kParams, kParams>;
using Jacobian = Eigen::Matrix<double, 3, kParams>;

constexpr double kInitialLambda = 1e-4;
constexpr double kMinLambda = 1e-12;
constexpr double kMaxLambda = 1e12;
// A relative change of the cost below this is its rounding (a sum of thousands of terms), with a
// margin: a step that promises less has nothing to take (1e-12 of a cost of 3000 is a step of
// 5e-5 sigma).
constexpr double kCostRounding = 1e-12;
// Two observations whose odometry poses differ by less than this were taken standing: the drift's
// clock does not run between them (the odometry holds a standing truck's pose exactly).
constexpr double kStillM = 1e-6;
constexpr double kStillRad = 1e-7;

bool finite(const MountObservation& o) {
  return std::isfinite(o.stamp_s) && finite(o.vehicle) && finite(o.detection) &&
         std::isfinite(o.mast.height_m) && std::isfinite(o.mast.tilt_rad);
}

bool valid(const MountCalibrationConfig& c) {
  const double positive[] = {
      c.sigma_along_m,    c.sigma_depth_m,          c.sigma_yaw_rad,     c.prior_yaw_sigma_rad,
      c.prior_y_sigma_m,  c.prior_x_sigma_m,        c.huber_k,           c.reject_k,
      c.step_tolerance_m, c.step_tolerance_rad,     c.max_yaw_sigma_rad, c.max_y_sigma_m,
      c.max_x_sigma_m,    c.prior_omega_sigma_radps};
  const double non_negative[] = {c.sigma_along_per_m, c.sigma_depth_per_m, c.sigma_yaw_per_m};
  return std::all_of(std::begin(positive), std::end(positive),
                     [](double v) { return std::isfinite(v) && v > 0.0; }) &&
         std::all_of(std::begin(non_negative), std::end(non_negative),
                     [](double v) { return std::isfinite(v) && v >= 0.0; }) &&
         std::isfinite(c.odometry_axle_x_m) && c.max_iterations > 0 && c.min_observations > 0;
}

// The planar part of a 3D pose: the origin's x, y and the heading of its x axis.
geometry::Pose2 planar(const Eigen::Isometry3d& t) {
  const Eigen::Vector3d x_axis = t.linear().col(0);
  return {t.translation().x(), t.translation().y(), std::atan2(x_axis.y(), x_axis.x())};
}

// An observation carried once into the planar model (see the header): everything that does not
// depend on the unknowns.
struct Prepared {
  double stamp_s = 0.0;
  geometry::Pose2 vehicle;        // heel in the site frame (odometry)
  geometry::Point2 axle;          // the odometry's drive axle in the site frame
  double moved_s = 0.0;           // the drift's clock: time moved since the first observation
  geometry::Pose2 sensor;         // nominal sensor pose in the vehicle frame, planar
  geometry::Point2 x_axis;        // the carriage's x axis in the vehicle frame, horizontal part
  geometry::Point2 y_axis;        // and its y axis
  geometry::Pose2 detection;      // in the level frame of `sensor`
  double face_cos = 1.0;          // the detected face's direction (into it) in that frame: the
  double face_sin = 0.0;          // residual's depth and along-face axes
  Eigen::Vector3d inverse_sigma;  // 1 / (depth, along, yaw) sigma at this range
};

Prepared prepare(const MountObservation& o, const geometry::Mount& nominal,
                 const MountCalibrationConfig& c) {
  const Eigen::Isometry3d carriage = geometry::carriage_in_vehicle(o.mast);
  const Eigen::Isometry3d sensor = carriage * geometry::mount_transform(nominal);
  Prepared p;
  p.stamp_s = o.stamp_s;
  p.vehicle = o.vehicle;
  p.axle = geometry::transform(o.vehicle, {c.odometry_axle_x_m, 0.0});
  p.sensor = planar(sensor);
  p.x_axis = {carriage.linear()(0, 0), carriage.linear()(1, 0)};
  p.y_axis = {carriage.linear()(0, 1), carriage.linear()(1, 1)};
  // The detection into the vehicle frame by the 3D chain (the sensor may be tilted with the
  // mast), then into the level frame the planar model works in.
  p.detection = geometry::relative(p.sensor, geometry::place_in_site(sensor, o.detection).pose);
  p.face_cos = std::cos(p.detection.yaw_rad);
  p.face_sin = std::sin(p.detection.yaw_rad);
  const double range_m = std::hypot(p.detection.x_m, p.detection.y_m);
  p.inverse_sigma << 1.0 / (c.sigma_depth_m + c.sigma_depth_per_m * range_m),
      1.0 / (c.sigma_along_m + c.sigma_along_per_m * range_m),
      1.0 / (c.sigma_yaw_rad + c.sigma_yaw_per_m * range_m);
  return p;
}

// The drift's clock along the observations (sorted by stamp): the time between two observations
// counts when the odometry pose moved between them.
void run_drift_clock(std::vector<Prepared>& obs) {
  for (std::size_t k = 1; k < obs.size(); ++k) {
    const geometry::Pose2& a = obs[k - 1].vehicle;
    const geometry::Pose2& b = obs[k].vehicle;
    const bool moved = std::abs(b.x_m - a.x_m) > kStillM || std::abs(b.y_m - a.y_m) > kStillM ||
                       std::abs(geometry::wrap_angle(b.yaw_rad - a.yaw_rad)) > kStillRad;
    obs[k].moved_s = obs[k - 1].moved_s + (moved ? obs[k].stamp_s - obs[k - 1].stamp_s : 0.0);
  }
}

// The vehicle pose with the drift omega taken out, and its derivatives by omega.
struct Vehicle {
  geometry::Pose2 pose;
  double dx = 0.0, dy = 0.0, dyaw = 0.0;  // d pose / d omega
};

// The true vehicle poses for the drift omega (see the header): the heading less omega tau; the
// axle's path from the odometry's, each step turned back by omega at the step's middle; the heel
// rebuilt about the axle. Without the drift, the odometry's poses.
void correct_drift(const std::vector<Prepared>& obs, double omega, const MountCalibrationConfig& c,
                   std::vector<Vehicle>& out) {
  out.resize(obs.size());
  if (!c.estimate_drift) {
    for (std::size_t k = 0; k < obs.size(); ++k) out[k] = {obs[k].vehicle};
    return;
  }
  geometry::Point2 axle = obs.front().axle;  // the true axle, and its derivative by omega
  geometry::Point2 d_axle{};
  for (std::size_t k = 0; k < obs.size(); ++k) {
    if (k > 0) {
      const double mid_s = 0.5 * (obs[k - 1].moved_s + obs[k].moved_s);
      const double ux = obs[k].axle.x_m - obs[k - 1].axle.x_m;
      const double uy = obs[k].axle.y_m - obs[k - 1].axle.y_m;
      const double cw = std::cos(omega * mid_s), sw = std::sin(omega * mid_s);
      const double rx = cw * ux + sw * uy, ry = -sw * ux + cw * uy;  // R(-omega mid) u
      axle.x_m += rx;
      axle.y_m += ry;
      // d/d omega of R(-omega mid) u = -mid J R(-omega mid) u.
      d_axle.x_m += mid_s * ry;
      d_axle.y_m -= mid_s * rx;
    }
    const double yaw = obs[k].vehicle.yaw_rad - omega * obs[k].moved_s;
    const double cy = std::cos(yaw), sy = std::sin(yaw), ax = c.odometry_axle_x_m;
    Vehicle& v = out[k];
    v.pose = {axle.x_m - cy * ax, axle.y_m - sy * ax, geometry::wrap_angle(yaw)};
    v.dyaw = -obs[k].moved_s;
    v.dx = d_axle.x_m + sy * ax * v.dyaw;
    v.dy = d_axle.y_m - cy * ax * v.dyaw;
  }
}

struct Residual {
  Eigen::Vector3d raw;  // depth, along (m), yaw (rad): detection - prediction, face frame
  Eigen::Vector3d z;    // whitened
};

// detection - inverse(S) * T for the parameters `th`, with S = V * P, V the vehicle pose with th's
// drift taken out (`v`), P the nominal sensor pose in the vehicle frame corrected by th's deltas;
// and, when `j` is given, its derivatives (of z). In the sensor frame, with d^ the predicted
// detection and J the quarter turn:
//   d r_p / d T_p   = -R(S)^T                d r_yaw / d T_yaw = -1
//   d r_p / d dyaw  = J d^                   d r_yaw / d dyaw  = +1
//   d r_p / d dy    = R(P_yaw)^T y_axis      d r_p / d dx      = R(P_yaw)^T x_axis
//   d r_p / d omega = R(S)^T dV_p + J (d^ + R(P_yaw)^T P_p) dV_yaw   d r_yaw / d omega = dV_yaw
// (a turn of V is a turn of the sensor about V's origin, P_p away).
Residual residual(const Prepared& p, const Vehicle& v, const ParamVector& th,
                  Jacobian* j = nullptr) {
  const geometry::Pose2 mount{p.sensor.x_m + th(kDx) * p.x_axis.x_m + th(kDy) * p.y_axis.x_m,
                              p.sensor.y_m + th(kDx) * p.x_axis.y_m + th(kDy) * p.y_axis.y_m,
                              p.sensor.yaw_rad + th(kDyaw)};
  const geometry::Pose2 sensor = geometry::compose(v.pose, mount);
  const geometry::Pose2 predicted = geometry::relative(sensor, {th(kTx), th(kTy), th(kTyaw)});
  const double rx = p.detection.x_m - predicted.x_m, ry = p.detection.y_m - predicted.y_m;
  // Sensor frame -> face frame (depth, along).
  const double fc = p.face_cos, fs = p.face_sin;
  Residual r;
  r.raw << fc * rx + fs * ry, -fs * rx + fc * ry,
      geometry::wrap_angle(p.detection.yaw_rad - predicted.yaw_rad);
  r.z = p.inverse_sigma.cwiseProduct(r.raw);
  if (j == nullptr) return r;

  const double cs = std::cos(sensor.yaw_rad), ss = std::sin(sensor.yaw_rad);
  const double cm = std::cos(mount.yaw_rad), sm = std::sin(mount.yaw_rad);
  // The vehicle origin seen from the sensor, in the sensor's axes: the lever of a vehicle turn.
  const double lx = cm * mount.x_m + sm * mount.y_m, ly = -sm * mount.x_m + cm * mount.y_m;
  // d r_p / d param in the sensor frame, per column.
  const double jx[kParams] = {-cs,
                              -ss,
                              0.0,
                              -predicted.y_m,
                              cm * p.y_axis.x_m + sm * p.y_axis.y_m,
                              cm * p.x_axis.x_m + sm * p.x_axis.y_m,
                              cs * v.dx + ss * v.dy - (predicted.y_m + ly) * v.dyaw};
  const double jy[kParams] = {ss,
                              -cs,
                              0.0,
                              predicted.x_m,
                              -sm * p.y_axis.x_m + cm * p.y_axis.y_m,
                              -sm * p.x_axis.x_m + cm * p.x_axis.y_m,
                              -ss * v.dx + cs * v.dy + (predicted.x_m + lx) * v.dyaw};
  for (int k = 0; k < kParams; ++k) {
    (*j)(0, k) = p.inverse_sigma(0) * (fc * jx[k] + fs * jy[k]);
    (*j)(1, k) = p.inverse_sigma(1) * (-fs * jx[k] + fc * jy[k]);
    (*j)(2, k) = 0.0;
  }
  (*j)(2, kTyaw) = -p.inverse_sigma(2);
  (*j)(2, kDyaw) = p.inverse_sigma(2);
  (*j)(2, kOmega) = p.inverse_sigma(2) * v.dyaw;
  return r;
}

// Huber's weight on the whitened norm; 0 beyond reject_k once rejection is on.
double robust_weight(double norm, bool rejecting, const MountCalibrationConfig& c) {
  if (rejecting && norm > c.reject_k) return 0.0;
  return norm <= c.huber_k ? 1.0 : c.huber_k / norm;
}

struct Normal {
  ParamMatrix h = ParamMatrix::Zero();
  ParamVector g = ParamVector::Zero();
  double cost = 0.0;
  std::size_t used = 0;  // detections with a non-zero weight
};

// The prior on the corrections and the drift (zero mean), and delta_x and omega held when they
// are not estimated.
void add_prior(const ParamVector& th, const MountCalibrationConfig& c, Normal& n) {
  const auto prior = [&](int i, double sigma) {
    const double info = 1.0 / (sigma * sigma);
    n.h(i, i) += info;
    n.g(i) += info * th(i);
    n.cost += info * th(i) * th(i);
  };
  const auto hold = [&](int i) {
    n.h.row(i).setZero();
    n.h.col(i).setZero();
    n.h(i, i) = 1.0;
    n.g(i) = 0.0;
  };
  prior(kDyaw, c.prior_yaw_sigma_rad);
  prior(kDy, c.prior_y_sigma_m);
  if (c.estimate_x) {
    prior(kDx, c.prior_x_sigma_m);
  } else {
    hold(kDx);
  }
  if (c.estimate_drift) {
    prior(kOmega, c.prior_omega_sigma_radps);
  } else {
    hold(kOmega);
  }
}

// The prior's share of the cost at `th`.
double prior_cost(const ParamVector& th, const MountCalibrationConfig& c) {
  const auto term = [&](int i, double sigma) { return th(i) * th(i) / (sigma * sigma); };
  double sum = term(kDyaw, c.prior_yaw_sigma_rad) + term(kDy, c.prior_y_sigma_m);
  if (c.estimate_x) sum += term(kDx, c.prior_x_sigma_m);
  if (c.estimate_drift) sum += term(kOmega, c.prior_omega_sigma_radps);
  return sum;
}

// The robust weights at `th` (into `weights`) and the normal equations with them.
Normal normal_equations(const std::vector<Prepared>& obs, const ParamVector& th, bool rejecting,
                        const MountCalibrationConfig& c, std::vector<double>& weights,
                        std::vector<Vehicle>& vehicles) {
  Normal n;
  Jacobian j;
  correct_drift(obs, th(kOmega), c, vehicles);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const Residual r = residual(obs[i], vehicles[i], th, &j);
    weights[i] = robust_weight(r.z.norm(), rejecting, c);
    if (weights[i] == 0.0) continue;
    ++n.used;
    // The upper triangle by hand (Eigen's small products are slow in unoptimised builds).
    for (int a = 0; a < kParams; ++a) {
      const double wa[3] = {weights[i] * j(0, a), weights[i] * j(1, a), weights[i] * j(2, a)};
      n.g(a) += wa[0] * r.z(0) + wa[1] * r.z(1) + wa[2] * r.z(2);
      for (int b = a; b < kParams; ++b)
        n.h(a, b) += wa[0] * j(0, b) + wa[1] * j(1, b) + wa[2] * j(2, b);
    }
    n.cost += weights[i] * r.z.squaredNorm();
  }
  n.h.triangularView<Eigen::StrictlyLower>() = n.h.transpose();
  add_prior(th, c, n);
  return n;
}

// The cost at `th` with the weights kept.
double cost(const std::vector<Prepared>& obs, const std::vector<double>& weights,
            const ParamVector& th, const MountCalibrationConfig& c,
            std::vector<Vehicle>& vehicles) {
  correct_drift(obs, th(kOmega), c, vehicles);
  double sum = 0.0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (weights[i] != 0.0) sum += weights[i] * residual(obs[i], vehicles[i], th).z.squaredNorm();
  }
  return sum + prior_cost(th, c);
}

double median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The starting target pose: every detection placed with the nominal mount, the median of each
// component (a few bad detections do not move it). Angles as offsets from the first, so the
// median does not straddle the wrap.
ParamVector initial_guess(const std::vector<Prepared>& obs) {
  std::vector<double> xs, ys, yaws;
  xs.reserve(obs.size());
  ys.reserve(obs.size());
  yaws.reserve(obs.size());
  double yaw0 = 0.0;
  for (const Prepared& p : obs) {
    const geometry::Pose2 t =
        geometry::compose(geometry::compose(p.vehicle, p.sensor), p.detection);
    if (xs.empty()) yaw0 = t.yaw_rad;
    xs.push_back(t.x_m);
    ys.push_back(t.y_m);
    yaws.push_back(geometry::wrap_angle(t.yaw_rad - yaw0));
  }
  ParamVector th = ParamVector::Zero();
  th(kTx) = median(std::move(xs));
  th(kTy) = median(std::move(ys));
  th(kTyaw) = geometry::wrap_angle(yaw0 + median(std::move(yaws)));
  return th;
}

// The drift's step counts by the heading it moves over the time moved (`span_s`).
bool small_step(const ParamVector& step, double span_s, const MountCalibrationConfig& c) {
  return std::abs(step(kTx)) < c.step_tolerance_m && std::abs(step(kTy)) < c.step_tolerance_m &&
         std::abs(step(kDy)) < c.step_tolerance_m && std::abs(step(kDx)) < c.step_tolerance_m &&
         std::abs(step(kTyaw)) < c.step_tolerance_rad &&
         std::abs(step(kDyaw)) < c.step_tolerance_rad &&
         std::abs(step(kOmega)) * span_s < c.step_tolerance_rad;
}

// RMS residuals and the variance factor over the detections used, and the sigmas and flags.
void summarise(const std::vector<Prepared>& obs, const std::vector<double>& weights,
               const ParamVector& th, const ParamMatrix& covariance_unit,
               const MountCalibrationConfig& c, std::vector<Vehicle>& vehicles,
               MountCalibration& out) {
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();
  double chi2 = 0.0;
  std::size_t used = 0;
  correct_drift(obs, th(kOmega), c, vehicles);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (weights[i] == 0.0) continue;
    const Residual r = residual(obs[i], vehicles[i], th);
    sum_sq += r.raw.cwiseAbs2();
    chi2 += weights[i] * r.z.squaredNorm();
    ++used;
  }
  const int free_params = kParams - (c.estimate_x ? 0 : 1) - (c.estimate_drift ? 0 : 1);
  const double dof = std::max(1.0, 3.0 * static_cast<double>(used) - free_params);
  out.variance_factor = chi2 / dof;
  // Residuals larger than the configured noise say the noise was set too small: the sigmas grow
  // with them. Smaller ones are not trusted to shrink the sigmas (the noise model is a floor).
  const ParamMatrix cov = covariance_unit * std::max(1.0, out.variance_factor);
  const double n = static_cast<double>(std::max<std::size_t>(used, 1));
  out.rms_depth_m = std::sqrt(sum_sq(0) / n);
  out.rms_along_m = std::sqrt(sum_sq(1) / n);
  out.rms_yaw_rad = std::sqrt(sum_sq(2) / n);
  out.observations_used = used;
  out.observations_rejected = obs.size() - used;

  out.target = {th(kTx), th(kTy), geometry::wrap_angle(th(kTyaw))};
  out.delta_yaw_rad = th(kDyaw);
  out.delta_y_m = th(kDy);
  out.delta_x_m = c.estimate_x ? th(kDx) : 0.0;
  out.target_x_sigma_m = std::sqrt(cov(kTx, kTx));
  out.target_y_sigma_m = std::sqrt(cov(kTy, kTy));
  out.target_yaw_sigma_rad = std::sqrt(cov(kTyaw, kTyaw));
  out.yaw_sigma_rad = std::sqrt(cov(kDyaw, kDyaw));
  out.y_sigma_m = std::sqrt(cov(kDy, kDy));
  out.x_sigma_m = c.estimate_x ? std::sqrt(cov(kDx, kDx)) : 0.0;
  out.yaw_y_correlation = cov(kDyaw, kDy) / (out.yaw_sigma_rad * out.y_sigma_m);
  out.drift_span_s = obs.back().moved_s;
  if (c.estimate_drift) {
    out.omega_radps = th(kOmega);
    out.omega_sigma_radps = std::sqrt(cov(kOmega, kOmega));
    const auto correlation = [&](int i) {
      return cov(i, kOmega) / std::sqrt(cov(i, i) * cov(kOmega, kOmega));
    };
    out.yaw_omega_correlation = correlation(kDyaw);
    out.y_omega_correlation = correlation(kDy);
    out.target_yaw_omega_correlation = correlation(kTyaw);
  }
  out.yaw_observable = out.converged && out.yaw_sigma_rad < c.max_yaw_sigma_rad;
  out.lateral_observable = out.converged && out.y_sigma_m < c.max_y_sigma_m;
  out.observable = out.yaw_observable && out.lateral_observable &&
                   (!c.estimate_x || out.x_sigma_m < c.max_x_sigma_m);
}

// The step of the normal equations damped by lambda (Levenberg-Marquardt: the diagonal scaled by
// 1 + lambda).
Result<ParamVector> solve(const Normal& n, double lambda) {
  ParamMatrix damped = n.h;
  damped.diagonal() *= 1.0 + lambda;
  const Eigen::LDLT<ParamMatrix> ldlt(damped);
  if (ldlt.info() != Eigen::Success) return invalid_argument(kMountSingular);
  const ParamVector step = ldlt.solve(-n.g);
  if (!step.allFinite()) return invalid_argument(kMountSingular);
  return step;
}

// A damped step that lowers the cost with these weights, the damping falling after a success and
// rising after a failure; none (nullopt) when no damping up to kMaxLambda gives one. Strictly
// lower: a step in a direction the data barely hold (a correction held by its prior only) can be
// above the step tolerance and change the cost by less than its rounding, and taking such steps
// (ever more damped) would never settle.
Result<std::optional<ParamVector>> damped_step(const std::vector<Prepared>& obs,
                                               const std::vector<double>& weights,
                                               const ParamVector& th, const Normal& n,
                                               const MountCalibrationConfig& c,
                                               std::vector<Vehicle>& vehicles, double& lambda) {
  for (; lambda < kMaxLambda; lambda *= 10.0) {
    const Result<ParamVector> step = solve(n, lambda);
    if (!step) return step.error();
    if (cost(obs, weights, th + *step, c, vehicles) < n.cost) {
      lambda = std::max(lambda * 0.1, kMinLambda);
      return std::optional<ParamVector>(*step);
    }
  }
  lambda = kInitialLambda;
  return std::optional<ParamVector>();
}

}  // namespace

Result<MountCalibration> calibrate_mount(std::span<const MountObservation> observations,
                                         const geometry::Mount& nominal,
                                         const MountCalibrationConfig& config) {
  if (!valid(config)) return invalid_argument(kMountBadConfig);
  if (observations.size() < config.min_observations)
    return invalid_argument(kMountTooFewObservations);
  if (!std::all_of(observations.begin(), observations.end(),
                   [](const MountObservation& o) { return finite(o); })) {
    return invalid_argument(kMountNonFinite);
  }

  std::vector<Prepared> obs;
  obs.reserve(observations.size());
  for (const MountObservation& o : observations) obs.push_back(prepare(o, nominal, config));
  // The drift's clock runs along the stamps.
  std::stable_sort(obs.begin(), obs.end(),
                   [](const Prepared& a, const Prepared& b) { return a.stamp_s < b.stamp_s; });
  run_drift_clock(obs);
  const double span_s = obs.back().moved_s;
  std::vector<double> weights(obs.size(), 1.0);
  std::vector<Vehicle> vehicles;

  // Levenberg-Marquardt on iteratively reweighted least squares: each iteration takes the weights
  // at the current estimate and one damped Gauss-Newton step on the cost with those weights.
  // Huber only until the fit settles; then gross outliers are cut too (cutting from the start
  // could cut good detections while the estimate is still off by the mount error).
  ParamVector th = initial_guess(obs);
  double lambda = kInitialLambda;
  bool rejecting = false;
  MountCalibration out;
  for (out.iterations = 1; out.iterations <= config.max_iterations; ++out.iterations) {
    const Normal n = normal_equations(obs, th, rejecting, config, weights, vehicles);
    if (n.used < config.min_observations) return invalid_argument(kMountTooManyOutliers);
    // Settled when the undamped (Gauss-Newton) step is below the tolerance (a damped step can be
    // small only because the damping is large), or when what it promises to take off the cost is
    // below the cost's rounding: along a direction the data hold weakly (a correction held by its
    // prior, the drift against the mount's yaw) a step above the tolerance can be a millionth of
    // a sigma, and no cost evaluation can tell whether it helps.
    const Result<ParamVector> newton = solve(n, 0.0);
    if (!newton) return newton.error();
    const double promised = 0.5 * newton->dot(n.h * *newton);
    bool settled = small_step(*newton, span_s, config) || promised <= kCostRounding * n.cost;
    if (!settled) {
      const Result<std::optional<ParamVector>> step =
          damped_step(obs, weights, th, n, config, vehicles, lambda);
      if (!step) return step.error();
      // No step lowers the cost: this is its minimum, to the cost's rounding.
      settled = !step->has_value();
      if (!settled) th += **step;
    }
    if (settled) {
      if (rejecting) {
        out.converged = true;
        break;
      }
      rejecting = true;
      lambda = kInitialLambda;  // new weights: a fresh descent
    }
  }
  out.iterations = std::min(out.iterations, config.max_iterations);

  // The covariance of the estimate: the inverse of the undamped normal matrix at the solution.
  const Normal n = normal_equations(obs, th, rejecting, config, weights, vehicles);
  const Eigen::LDLT<ParamMatrix> solver(n.h);
  if (solver.info() != Eigen::Success) return invalid_argument(kMountSingular);
  const ParamMatrix covariance = solver.solve(ParamMatrix::Identity());
  if (!covariance.allFinite()) return invalid_argument(kMountSingular);
  summarise(obs, weights, th, covariance, config, vehicles, out);
  if (out.observations_used < config.min_observations)
    return invalid_argument(kMountTooManyOutliers);
  return out;
}

geometry::Mount corrected_mount(const geometry::Mount& nominal, const MountCalibration& c) {
  geometry::Mount m = nominal;
  m.x_m += c.delta_x_m;
  m.y_m += c.delta_y_m;
  m.yaw_rad = geometry::wrap_angle(m.yaw_rad + c.delta_yaw_rad);
  return m;
}

}  // namespace forklift::estimation
