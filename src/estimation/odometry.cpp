#include "estimation/odometry.hpp"

#include <cmath>

namespace forklift::estimation {

void Odometry::update(double stamp_s, double speed_mps, double steer_rad) {
  if (!started_) {
    started_ = true;
    last_stamp_s_ = stamp_s;
    last_speed_mps_ = speed_mps;
    return;
  }
  const double dt = stamp_s - last_stamp_s_;
  if (dt <= 0.0 || dt > kMaxGapS) {
    if (dt != 0.0) ++gaps_;
    last_stamp_s_ = stamp_s;
    last_speed_mps_ = speed_mps;
    return;
  }
  // Trapezoidal speed, heading at mid-interval: second order for constant curvature arcs.
  const double ds = 0.5 * (speed_mps + last_speed_mps_) * dt;
  const double dyaw = ds * std::tan(steer_rad) / wheelbase_m_;
  const double mid_yaw = pose_.yaw_rad + 0.5 * dyaw;
  pose_.x_m += ds * std::cos(mid_yaw);
  pose_.y_m += ds * std::sin(mid_yaw);
  pose_.yaw_rad = std::remainder(pose_.yaw_rad + dyaw, 2.0 * M_PI);
  distance_m_ += std::fabs(ds);
  last_stamp_s_ = stamp_s;
  last_speed_mps_ = speed_mps;
}

Pose2 Odometry::pose() const {
  return {pose_.x_m + heel_offset_m_ * std::cos(pose_.yaw_rad),
          pose_.y_m + heel_offset_m_ * std::sin(pose_.yaw_rad), pose_.yaw_rad};
}

void Odometry::reset(const Pose2& heel_pose) {
  pose_ = {heel_pose.x_m - heel_offset_m_ * std::cos(heel_pose.yaw_rad),
           heel_pose.y_m - heel_offset_m_ * std::sin(heel_pose.yaw_rad), heel_pose.yaw_rad};
  distance_m_ = 0.0;
  started_ = false;
}

}  // namespace forklift::estimation
