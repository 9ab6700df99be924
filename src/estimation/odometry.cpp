#include "estimation/odometry.hpp"

#include <algorithm>
#include <cmath>

namespace forklift::estimation {

namespace {

OdometryConfig kinematic_config(double wheelbase_m, double heel_offset_m) {
  OdometryConfig c;
  c.wheelbase_m = wheelbase_m;
  c.heel_offset_m = heel_offset_m;
  c.use_gyro = false;
  return c;
}

}  // namespace

Odometry::Odometry(const OdometryConfig& config)
    : config_(config), pose_{-config.heel_offset_m, 0.0, 0.0}, origin_{pose_.x_m, pose_.y_m} {}

Odometry::Odometry(double wheelbase_m, double heel_offset_m)
    : Odometry(kinematic_config(wheelbase_m, heel_offset_m)) {}

void Odometry::update(double stamp_s, double speed_mps, double steer_rad) {
  OdometrySample s;
  s.stamp_s = stamp_s;
  s.speed_mps = speed_mps;
  s.steer_rad = steer_rad;
  update(s);
}

void Odometry::update(const OdometrySample& s) {
  speed_mps_ = s.speed_mps;
  if (!started_) {
    started_ = true;
    last_stamp_s_ = s.stamp_s;
    last_speed_mps_ = s.speed_mps;
    last_ticks_ = s.encoder_ticks;
    return;
  }
  const double dt = s.stamp_s - last_stamp_s_;
  if (dt <= 0.0 || dt > kMaxGapS) {
    if (dt != 0.0) ++gaps_;
    last_stamp_s_ = s.stamp_s;
    last_speed_mps_ = s.speed_mps;
    last_ticks_ = s.encoder_ticks;
    return;
  }
  double ds = 0.5 * (s.speed_mps + last_speed_mps_) * dt;  // trapezoid of the speed
  bool moved = s.speed_mps != 0.0 || last_speed_mps_ != 0.0;
  if (s.has_encoder && config_.encoder_counts_per_m > 0.0) {
    // Signed difference of a wrapping 32-bit count.
    const auto counts = static_cast<std::int32_t>(s.encoder_ticks - last_ticks_);
    ds = static_cast<double>(counts) / config_.encoder_counts_per_m;
    moved = moved || counts != 0;
  }
  double dyaw = ds * std::tan(s.steer_rad) / config_.wheelbase_m;
  const bool gyro = config_.use_gyro && s.has_yaw_rate;
  if (gyro) {
    learn_bias(s, dt, moved);
    yaw_rate_radps_ = s.yaw_rate_radps - bias_radps_;
    // Standing still, the heading cannot change: the gyro's reading is bias and noise only.
    dyaw = moved ? yaw_rate_radps_ * dt : 0.0;
  } else {
    yaw_rate_radps_ = dt > 0.0 ? dyaw / dt : 0.0;
  }
  integrate(ds, dyaw, dt);
  if (gyro && moved) {
    // Gyro: white noise grows the heading variance with time; the bias residual with time^2 is
    // bounded by adding its variance per second driven.
    const double bias_sigma =
        config_.sigma_gyro_sample_radps / std::sqrt(std::max<double>(bias_samples_, 1.0));
    cov_(2, 2) += config_.sigma_gyro_radps_sqrt_s * config_.sigma_gyro_radps_sqrt_s * dt +
                  bias_sigma * bias_sigma * dt * dt + 2.0 * bias_sigma * bias_sigma * dt;
  } else if (!gyro) {
    cov_(2, 2) += config_.sigma_yaw_per_m * config_.sigma_yaw_per_m * std::abs(ds);
  }
  distance_m_ += std::abs(ds);
  last_stamp_s_ = s.stamp_s;
  last_speed_mps_ = s.speed_mps;
  last_ticks_ = s.encoder_ticks;
}

void Odometry::learn_bias(const OdometrySample& s, double dt, bool moved) {
  still_s_ = moved ? 0.0 : still_s_ + dt;
  if (moved || still_s_ < config_.standstill_s) return;
  // A running mean over at most bias_max_samples: exact while it fills, then exponential.
  if (bias_samples_ < config_.bias_max_samples) ++bias_samples_;
  bias_radps_ += (s.yaw_rate_radps - bias_radps_) / static_cast<double>(bias_samples_);
}

void Odometry::integrate(double ds, double dyaw, double /*dt*/) {
  // Second order for constant-curvature arcs: move along the mid-interval heading.
  const double mid_yaw = pose_.yaw_rad + 0.5 * dyaw;
  const double c = std::cos(mid_yaw), sn = std::sin(mid_yaw);
  pose_.x_m += ds * c;
  pose_.y_m += ds * sn;
  pose_.yaw_rad = geometry::wrap_angle(pose_.yaw_rad + dyaw);
  // Covariance: the Jacobian of the step with respect to the previous pose, then the slip along
  // and across the path (variances proportional to the distance).
  Eigen::Matrix3d f = Eigen::Matrix3d::Identity();
  f(0, 2) = -ds * sn;
  f(1, 2) = ds * c;
  const double along = config_.sigma_along_per_m * config_.sigma_along_per_m * std::abs(ds);
  const double across = config_.sigma_across_per_m * config_.sigma_across_per_m * std::abs(ds);
  Eigen::Matrix2d r;
  r << c, -sn, sn, c;
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
  q.topLeftCorner<2, 2>() = r * Eigen::Vector2d(along, across).asDiagonal() * r.transpose();
  cov_ = f * cov_ * f.transpose() + q;
}

Pose2 Odometry::pose() const {
  return geometry::ahead(pose_, config_.heel_offset_m);
}

Eigen::Matrix3d Odometry::covariance() const {
  // A scale error of the distance moves the end of any path by scale x (end - start).
  const Eigen::Vector2d d(pose_.x_m - origin_.x_m, pose_.y_m - origin_.y_m);
  Eigen::Matrix3d cov = cov_;
  cov.topLeftCorner<2, 2>() += config_.sigma_scale * config_.sigma_scale * d * d.transpose();
  // The heel is heel_offset_m ahead of the axle: its position error picks up the heading error.
  Eigen::Matrix3d j = Eigen::Matrix3d::Identity();
  j(0, 2) = -config_.heel_offset_m * std::sin(pose_.yaw_rad);
  j(1, 2) = config_.heel_offset_m * std::cos(pose_.yaw_rad);
  return j * cov * j.transpose();
}

void Odometry::reset(const Pose2& heel_pose) {
  pose_ = geometry::ahead(heel_pose, -config_.heel_offset_m);
  origin_ = {pose_.x_m, pose_.y_m};
  cov_.setZero();
  distance_m_ = 0.0;
  started_ = false;
}

}  // namespace forklift::estimation
