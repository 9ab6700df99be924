#include "estimation/mount_calibration.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace forklift::estimation {
namespace {

// The unknowns: the target's pose, then the corrections. delta_x is always a column; when it is
// not estimated it is held at zero (its row and column of the normal matrix are the identity).
enum Param : int { kTx = 0, kTy, kTyaw, kDyaw, kDy, kDx, kParams };
using ParamVector = Eigen::Matrix<double, kParams, 1>;
using ParamMatrix = Eigen::Matrix<double, kParams, kParams>;
using Jacobian = Eigen::Matrix<double, 3, kParams>;

constexpr double kInitialLambda = 1e-4;
constexpr double kMinLambda = 1e-12;
constexpr double kMaxLambda = 1e12;

Error invalid(const char* what) {
  return Error{ErrorCode::kInvalidArgument, 0, what};
}

bool finite(const geometry::Pose2& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.yaw_rad);
}

bool finite(const MountObservation& o) {
  return finite(o.vehicle) && finite(o.detection) && std::isfinite(o.mast.height_m) &&
         std::isfinite(o.mast.tilt_rad);
}

bool valid(const MountCalibrationConfig& c) {
  const double positive[] = {
      c.sigma_along_m,    c.sigma_depth_m,      c.sigma_yaw_rad,     c.prior_yaw_sigma_rad,
      c.prior_y_sigma_m,  c.prior_x_sigma_m,    c.huber_k,           c.reject_k,
      c.step_tolerance_m, c.step_tolerance_rad, c.max_yaw_sigma_rad, c.max_y_sigma_m,
      c.max_x_sigma_m};
  const double non_negative[] = {c.sigma_along_per_m, c.sigma_depth_per_m, c.sigma_yaw_per_m};
  return std::all_of(std::begin(positive), std::end(positive),
                     [](double v) { return std::isfinite(v) && v > 0.0; }) &&
         std::all_of(std::begin(non_negative), std::end(non_negative),
                     [](double v) { return std::isfinite(v) && v >= 0.0; }) &&
         c.max_iterations > 0 && c.min_observations > 0;
}

// The planar part of a 3D pose: the origin's x, y and the heading of its x axis.
geometry::Pose2 planar(const Eigen::Isometry3d& t) {
  const Eigen::Vector3d x_axis = t.linear().col(0);
  return {t.translation().x(), t.translation().y(), std::atan2(x_axis.y(), x_axis.x())};
}

// An observation carried once into the planar model (see the header): everything that does not
// depend on the unknowns.
struct Prepared {
  geometry::Pose2 vehicle;        // heel in the site frame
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
  p.vehicle = o.vehicle;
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

struct Residual {
  Eigen::Vector3d raw;  // depth, along (m), yaw (rad): detection - prediction, face frame
  Eigen::Vector3d z;    // whitened
};

// detection - inverse(S) * T for the parameters `th`, with S = vehicle * P, P the nominal sensor
// pose in the vehicle frame corrected by th's deltas; and, when `j` is given, its derivatives
// (of z). In the sensor frame, with d^ the predicted detection:
//   d r_p / d T_p   = -R(S)^T                d r_yaw / d T_yaw = -1
//   d r_p / d dyaw  = (-d^_y, d^_x)          d r_yaw / d dyaw  = +1
//   d r_p / d dy    = R(P_yaw)^T y_axis      d r_p / d dx      = R(P_yaw)^T x_axis
Residual residual(const Prepared& p, const ParamVector& th, Jacobian* j = nullptr) {
  const geometry::Pose2 mount{p.sensor.x_m + th(kDx) * p.x_axis.x_m + th(kDy) * p.y_axis.x_m,
                              p.sensor.y_m + th(kDx) * p.x_axis.y_m + th(kDy) * p.y_axis.y_m,
                              p.sensor.yaw_rad + th(kDyaw)};
  const geometry::Pose2 sensor = geometry::compose(p.vehicle, mount);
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
  // d r_p / d param in the sensor frame, per column.
  const double jx[kParams] = {-cs,
                              -ss,
                              0.0,
                              -predicted.y_m,
                              cm * p.y_axis.x_m + sm * p.y_axis.y_m,
                              cm * p.x_axis.x_m + sm * p.x_axis.y_m};
  const double jy[kParams] = {ss,
                              -cs,
                              0.0,
                              predicted.x_m,
                              -sm * p.y_axis.x_m + cm * p.y_axis.y_m,
                              -sm * p.x_axis.x_m + cm * p.x_axis.y_m};
  for (int k = 0; k < kParams; ++k) {
    (*j)(0, k) = p.inverse_sigma(0) * (fc * jx[k] + fs * jy[k]);
    (*j)(1, k) = p.inverse_sigma(1) * (-fs * jx[k] + fc * jy[k]);
    (*j)(2, k) = 0.0;
  }
  (*j)(2, kTyaw) = -p.inverse_sigma(2);
  (*j)(2, kDyaw) = p.inverse_sigma(2);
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

// The prior on the corrections (zero mean), and delta_x held when it is not estimated.
void add_prior(const ParamVector& th, const MountCalibrationConfig& c, Normal& n) {
  const auto prior = [&](int i, double sigma) {
    const double info = 1.0 / (sigma * sigma);
    n.h(i, i) += info;
    n.g(i) += info * th(i);
    n.cost += info * th(i) * th(i);
  };
  prior(kDyaw, c.prior_yaw_sigma_rad);
  prior(kDy, c.prior_y_sigma_m);
  if (c.estimate_x) {
    prior(kDx, c.prior_x_sigma_m);
  } else {
    n.h.row(kDx).setZero();
    n.h.col(kDx).setZero();
    n.h(kDx, kDx) = 1.0;
    n.g(kDx) = 0.0;
  }
}

// The robust weights at `th` (into `weights`) and the normal equations with them.
Normal normal_equations(const std::vector<Prepared>& obs, const ParamVector& th, bool rejecting,
                        const MountCalibrationConfig& c, std::vector<double>& weights) {
  Normal n;
  Jacobian j;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const Residual r = residual(obs[i], th, &j);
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
            const ParamVector& th, const MountCalibrationConfig& c) {
  double sum = 0.0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (weights[i] != 0.0) sum += weights[i] * residual(obs[i], th).z.squaredNorm();
  }
  sum += th(kDyaw) * th(kDyaw) / (c.prior_yaw_sigma_rad * c.prior_yaw_sigma_rad) +
         th(kDy) * th(kDy) / (c.prior_y_sigma_m * c.prior_y_sigma_m);
  if (c.estimate_x) sum += th(kDx) * th(kDx) / (c.prior_x_sigma_m * c.prior_x_sigma_m);
  return sum;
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

bool small_step(const ParamVector& step, const MountCalibrationConfig& c) {
  return std::abs(step(kTx)) < c.step_tolerance_m && std::abs(step(kTy)) < c.step_tolerance_m &&
         std::abs(step(kDy)) < c.step_tolerance_m && std::abs(step(kDx)) < c.step_tolerance_m &&
         std::abs(step(kTyaw)) < c.step_tolerance_rad &&
         std::abs(step(kDyaw)) < c.step_tolerance_rad;
}

// RMS residuals and the variance factor over the detections used, and the sigmas and flags.
void summarise(const std::vector<Prepared>& obs, const std::vector<double>& weights,
               const ParamVector& th, const ParamMatrix& covariance_unit,
               const MountCalibrationConfig& c, MountCalibration& out) {
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();
  double chi2 = 0.0;
  std::size_t used = 0;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (weights[i] == 0.0) continue;
    const Residual r = residual(obs[i], th);
    sum_sq += r.raw.cwiseAbs2();
    chi2 += weights[i] * r.z.squaredNorm();
    ++used;
  }
  const int free_params = c.estimate_x ? kParams : kParams - 1;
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
  if (ldlt.info() != Eigen::Success) return invalid(kMountSingular);
  const ParamVector step = ldlt.solve(-n.g);
  if (!step.allFinite()) return invalid(kMountSingular);
  return step;
}

// A damped step that does not raise the cost with these weights, the damping falling after a
// success and rising after a failure; none (nullopt) when no damping up to kMaxLambda gives one.
Result<std::optional<ParamVector>> damped_step(const std::vector<Prepared>& obs,
                                               const std::vector<double>& weights,
                                               const ParamVector& th, const Normal& n,
                                               const MountCalibrationConfig& c, double& lambda) {
  for (; lambda < kMaxLambda; lambda *= 10.0) {
    const Result<ParamVector> step = solve(n, lambda);
    if (!step) return step.error();
    if (cost(obs, weights, th + *step, c) <= n.cost) {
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
  if (!valid(config)) return invalid(kMountBadConfig);
  if (observations.size() < config.min_observations) return invalid(kMountTooFewObservations);
  if (!std::all_of(observations.begin(), observations.end(),
                   [](const MountObservation& o) { return finite(o); })) {
    return invalid(kMountNonFinite);
  }

  std::vector<Prepared> obs;
  obs.reserve(observations.size());
  for (const MountObservation& o : observations) obs.push_back(prepare(o, nominal, config));
  std::vector<double> weights(obs.size(), 1.0);

  // Levenberg-Marquardt on iteratively reweighted least squares: each iteration takes the weights
  // at the current estimate and one damped Gauss-Newton step on the cost with those weights.
  // Huber only until the fit settles; then gross outliers are cut too (cutting from the start
  // could cut good detections while the estimate is still off by the mount error).
  ParamVector th = initial_guess(obs);
  double lambda = kInitialLambda;
  bool rejecting = false;
  MountCalibration out;
  for (out.iterations = 1; out.iterations <= config.max_iterations; ++out.iterations) {
    const Normal n = normal_equations(obs, th, rejecting, config, weights);
    if (n.used < config.min_observations) return invalid(kMountTooManyOutliers);
    // Settled when the undamped (Gauss-Newton) step is below the tolerance: a damped step can be
    // small only because the damping is large.
    const Result<ParamVector> newton = solve(n, 0.0);
    if (!newton) return newton.error();
    bool settled = small_step(*newton, config);
    if (!settled) {
      const Result<std::optional<ParamVector>> step =
          damped_step(obs, weights, th, n, config, lambda);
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
  const Normal n = normal_equations(obs, th, rejecting, config, weights);
  const Eigen::LDLT<ParamMatrix> solver(n.h);
  if (solver.info() != Eigen::Success) return invalid(kMountSingular);
  const ParamMatrix covariance = solver.solve(ParamMatrix::Identity());
  if (!covariance.allFinite()) return invalid(kMountSingular);
  summarise(obs, weights, th, covariance, config, out);
  if (out.observations_used < config.min_observations) return invalid(kMountTooManyOutliers);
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
