#include "estimation/pallet_filter.hpp"

#include <Eigen/Cholesky>
#include <cmath>

#include "estimation/squared.hpp"

namespace forklift::estimation {

namespace {

PalletVector as_vector(const PalletMeasurement& m) {
  PalletVector z;
  z << m.face.x_m, m.face.y_m, m.face.yaw_rad, m.left_center_m, m.right_center_m;
  return z;
}

// A covariance of (depth, lateral) in a frame turned by yaw, expressed in the site's (x, y).
Eigen::Matrix2d rotated(double yaw, double var_depth, double var_lateral) {
  Eigen::Matrix2d r;
  r << std::cos(yaw), -std::sin(yaw), std::sin(yaw), std::cos(yaw);
  return r * Eigen::Vector2d(var_depth, var_lateral).asDiagonal() * r.transpose();
}

}  // namespace

PalletMatrix PalletFilter::measurement_covariance(const PalletMeasurement& m) const {
  const PalletFilterConfig& c = config_;
  const double r = std::max(m.range_m, 0.0);
  PalletMatrix cov = PalletMatrix::Zero();
  cov.topLeftCorner<2, 2>() =
      rotated(m.face.yaw_rad, squared(c.sigma_depth_m + c.sigma_depth_per_m * r),
              squared(c.sigma_lateral_m + c.sigma_lateral_per_m * r));
  cov(2, 2) = squared(c.sigma_yaw_rad + c.sigma_yaw_per_m * r);
  cov(3, 3) = cov(4, 4) = squared(c.sigma_slot_m + c.sigma_slot_per_m * r);
  return cov;
}

void PalletFilter::initialise(const PalletMeasurement& m, const PalletMatrix& covariance) {
  x_ = as_vector(m);
  p_ = covariance;
  initialised_ = true;
  rejections_in_a_row_ = 0;
  last_update_s_ = m.stamp_s;
}

void PalletFilter::predict(const geometry::Pose2& before, const geometry::Pose2& after,
                           double dt_s) {
  if (!initialised_) return;
  const double dx = after.x_m - before.x_m, dy = after.y_m - before.y_m;
  const double ds = std::hypot(dx, dy);
  const double yaw = after.yaw_rad;
  // The truck's own pose error over this step, in the site frame: slip along and across its
  // heading, and a heading error.
  const Eigen::Matrix2d q_pos = rotated(yaw, squared(config_.drift_along_per_m) * ds,
                                        squared(config_.drift_across_per_m) * ds);
  const double q_yaw = squared(config_.drift_yaw_per_m) * ds +
                       squared(config_.drift_yaw_per_s) * std::max(dt_s, 0.0);
  // Seen from the truck, its error is the world's error: translating the truck shifts the pallet
  // estimate the same way; turning it rotates the pallet about the truck (lever arm = distance).
  const double rx = x_(0) - after.x_m, ry = x_(1) - after.y_m;
  Eigen::Matrix<double, 3, 3> g;  // d(pallet x, y, yaw) / d(truck x, y, yaw)
  g << 1.0, 0.0, -ry, 0.0, 1.0, rx, 0.0, 0.0, 1.0;
  Eigen::Matrix3d q = Eigen::Matrix3d::Zero();
  q.topLeftCorner<2, 2>() = q_pos;
  q(2, 2) = q_yaw;
  p_.topLeftCorner<3, 3>() += g * q * g.transpose();
}

PalletUpdate PalletFilter::update(const PalletMeasurement& m) {
  if (!initialised_) return PalletUpdate::kNotInitialised;
  const PalletMatrix r = measurement_covariance(m);
  PalletVector innovation = as_vector(m) - x_;
  innovation(2) = geometry::wrap_angle(innovation(2));
  const PalletMatrix s = p_ + r;
  const Eigen::LLT<PalletMatrix> llt(s);
  last_d2_ = innovation.dot(llt.solve(innovation));
  if (!(last_d2_ <= config_.gate_chi2)) {
    ++rejected_;
    const bool same_face =
        std::abs(geometry::wrap_angle(m.face.yaw_rad - x_(2))) <= config_.reinit_max_yaw_change_rad;
    if (++rejections_in_a_row_ >= config_.reinit_after_rejections && same_face) {
      // Consistently elsewhere: the estimate is what is wrong, not the detections.
      initialise(m, r);
      ++reinits_;
      return PalletUpdate::kReinitialised;
    }
    return PalletUpdate::kRejected;
  }
  rejections_in_a_row_ = 0;
  const PalletMatrix k = p_ * llt.solve(PalletMatrix::Identity());
  x_ += k * innovation;
  x_(2) = geometry::wrap_angle(x_(2));
  // Joseph form (H = I): keeps P symmetric positive definite whatever the rounding.
  const PalletMatrix i_k = PalletMatrix::Identity() - k;
  p_ = i_k * p_ * i_k.transpose() + k * r * k.transpose();
  ++accepted_;
  last_update_s_ = m.stamp_s;
  return PalletUpdate::kAccepted;
}

geometry::Pose2 PalletFilter::slot_line() const {
  const double offset = 0.5 * (x_(3) + x_(4));
  const double yaw = x_(2);
  return {x_(0) - offset * std::sin(yaw), x_(1) + offset * std::cos(yaw), yaw};
}

double PalletFilter::lateral_sigma_m() const {
  // Lateral direction of the face and the slot offsets' mean: a linear function of the state.
  const double yaw = x_(2);
  PalletVector j = PalletVector::Zero();
  j(0) = -std::sin(yaw);
  j(1) = std::cos(yaw);
  j(3) = j(4) = 0.5;
  return std::sqrt(j.dot(p_ * j));
}

}  // namespace forklift::estimation
