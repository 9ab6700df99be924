#pragma once
// Dead reckoning of the vehicle-frame origin (on the ground below the tine heel, CONTRACTS.md) in
// the site frame. The fixed drive axle does not slip sideways, so its centre moves along the
// vehicle x axis; the tine heel sits heel_offset_m ahead of it.
//   - Distance comes from the wheel encoder when the truck reports one (1 mm counts: finer and
//     free of the speed report's rounding), otherwise from the trapezoid of the wheel speed.
//   - Heading comes from the yaw-rate gyro, less its bias, when the truck reports one; otherwise
//     from the kinematics v tan(steer) / wheelbase (positive steer turns left going forward,
//     vehicle/messages.hpp). The gyro does not care about wheel slip or a steering sensor offset;
//     the kinematics do.
//   - The gyro bias is the mean of the gyro while the truck stands still (no encoder count and no
//     speed for standstill_s), over at most bias_max_samples samples, so it follows slow changes.
//   - The covariance of (x, y, yaw) grows with distance (slip along and across the path) and with
//     time (gyro noise, what is left of the bias); docs/closed-loop.md gives the model.
// Pure: the caller feeds stamped measurements; nothing allocates.
#include <Eigen/Core>
#include <cstdint>

#include "geometry/pose2.hpp"

namespace forklift::estimation {

using Pose2 = geometry::Pose2;

struct OdometryConfig {
  double wheelbase_m = 1.6;
  double heel_offset_m = 0.45;
  double encoder_counts_per_m = 0.0;  // 0: integrate the wheel speed instead of the encoder
  bool use_gyro = true;
  double standstill_s = 0.5;  // no motion this long: the gyro's readings are its bias
  std::uint32_t bias_max_samples = 3000;
  // Covariance growth (1 sigma). Slip is mostly a scale error (the wheel turns a few percent
  // more than the truck moves, for long stretches): an error of sigma_scale x the displacement,
  // fully correlated along the way, plus random along-track and cross-track errors per root
  // metre; heading error per metre (kinematic heading only), gyro white noise density, and the
  // rate error a fresh bias estimate leaves (shrinking with the samples behind it).
  double sigma_scale = 0.03;
  double sigma_along_per_m = 0.005;
  double sigma_across_per_m = 0.01;
  double sigma_yaw_per_m = 0.02;
  double sigma_gyro_radps_sqrt_s = 0.0005;
  double sigma_gyro_sample_radps = 0.005;  // one gyro sample's noise (for the bias's uncertainty)
};

// One wheel report with what came with it.
struct OdometrySample {
  double stamp_s = 0.0;
  double speed_mps = 0.0;
  bool has_encoder = false;
  std::uint32_t encoder_ticks = 0;  // free running, wraps at 2^32
  double steer_rad = 0.0;
  bool has_yaw_rate = false;
  double yaw_rate_radps = 0.0;  // gyro, bias included
};

class Odometry {
 public:
  // Starts with the vehicle frame (tine heel) at the site origin, heading along x.
  explicit Odometry(const OdometryConfig& config);
  // The kinematic-only odometry of earlier versions (no encoder, no gyro).
  Odometry(double wheelbase_m, double heel_offset_m);

  // One sample. The first only sets the time base. Samples out of order or more than kMaxGapS
  // apart are not integrated (the gap is counted) so a feedback outage cannot become a jump.
  void update(const OdometrySample& sample);
  // Wheel speed and steering only.
  void update(double stamp_s, double speed_mps, double steer_rad);
  // Places the vehicle frame (tine heel) at `heel_pose`; the covariance starts at zero.
  void reset(const Pose2& heel_pose);

  // The vehicle frame origin (tine heel) in the site frame, and its covariance (x, y, yaw).
  [[nodiscard]] Pose2 pose() const;
  [[nodiscard]] Eigen::Matrix3d covariance() const;
  // The drive axle centre, the point the kinematics integrate.
  [[nodiscard]] const Pose2& axle_pose() const { return pose_; }
  [[nodiscard]] double distance_m() const { return distance_m_; }  // path length travelled
  [[nodiscard]] double speed_mps() const { return speed_mps_; }    // latest, signed
  [[nodiscard]] double yaw_rate_radps() const { return yaw_rate_radps_; }  // latest, bias removed
  [[nodiscard]] bool standing() const { return still_s_ >= config_.standstill_s; }
  [[nodiscard]] double gyro_bias_radps() const { return bias_radps_; }
  [[nodiscard]] std::uint32_t bias_samples() const { return bias_samples_; }
  [[nodiscard]] std::uint64_t gaps() const { return gaps_; }
  [[nodiscard]] const OdometryConfig& config() const { return config_; }

  static constexpr double kMaxGapS = 0.25;

 private:
  void integrate(double ds, double dyaw, double dt);
  void learn_bias(const OdometrySample& s, double dt, bool moved);

  OdometryConfig config_;
  Pose2 pose_;
  Eigen::Matrix3d cov_ = Eigen::Matrix3d::Zero();  // of the axle pose, less the scale part
  geometry::Point2 origin_{};  // the axle position at the last reset: the scale error's lever
  double distance_m_ = 0.0;
  double last_stamp_s_ = 0.0;
  double last_speed_mps_ = 0.0;
  std::uint32_t last_ticks_ = 0;
  bool started_ = false;
  std::uint64_t gaps_ = 0;
  double speed_mps_ = 0.0;
  double yaw_rate_radps_ = 0.0;
  double still_s_ = 0.0;
  double bias_radps_ = 0.0;
  std::uint32_t bias_samples_ = 0;
};

}  // namespace forklift::estimation
