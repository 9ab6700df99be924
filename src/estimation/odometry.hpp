#pragma once
// Dead reckoning of the vehicle-frame origin (on the ground below the tine heel, CONTRACTS.md) in
// the site frame, from wheel speed and the measured rear steering angle. The fixed drive axle does
// not slip sideways, so its centre moves along the vehicle x axis and the yaw rate is
// v * tan(steer) / wheelbase (positive steer turns left when driving forward, as in
// vehicle/messages.hpp); the tine heel sits heel_offset_m ahead of it on the x axis.
// Pure: the caller feeds stamped measurements.
#include <cstdint>

#include "geometry/pose2.hpp"

namespace forklift::estimation {

using Pose2 = geometry::Pose2;

class Odometry {
 public:
  // Starts with the vehicle frame (tine heel) at the site origin, heading along x.
  Odometry(double wheelbase_m, double heel_offset_m)
      : wheelbase_m_(wheelbase_m), heel_offset_m_(heel_offset_m), pose_{-heel_offset_m, 0.0, 0.0} {}

  // One wheel-speed sample taken at stamp_s, with the latest steering angle. The first sample
  // only sets the time base. Samples out of order or more than max_gap_s apart are not integrated
  // (the gap is counted) so a feedback outage cannot turn into a jump.
  void update(double stamp_s, double speed_mps, double steer_rad);
  // Places the vehicle frame (tine heel) at `heel_pose`.
  void reset(const Pose2& heel_pose);

  // The vehicle frame origin (tine heel) in the site frame.
  [[nodiscard]] Pose2 pose() const;
  // The drive axle centre, the point the kinematics integrate.
  [[nodiscard]] const Pose2& axle_pose() const { return pose_; }
  [[nodiscard]] double distance_m() const { return distance_m_; }  // path length travelled
  [[nodiscard]] std::uint64_t gaps() const { return gaps_; }

  static constexpr double kMaxGapS = 0.25;

 private:
  double wheelbase_m_;
  double heel_offset_m_;
  Pose2 pose_;
  double distance_m_ = 0.0;
  double last_stamp_s_ = 0.0;
  double last_speed_mps_ = 0.0;
  bool started_ = false;
  std::uint64_t gaps_ = 0;
};

}  // namespace forklift::estimation
