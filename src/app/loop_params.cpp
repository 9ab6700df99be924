#include "app/loop_params.hpp"

#include <algorithm>
#include <cmath>

#include "geometry/pose2.hpp"

namespace forklift::app {

namespace {
using geometry::kDegToRad;
}  // namespace

ControlLoopParams loop_params(const Config& c) {
  ControlLoopParams p;
  p.limits.max_speed_mps = c.vehicle.max_speed_mps;
  p.limits.max_steer_rad = c.vehicle.max_steer_deg * kDegToRad;
  p.limits.max_lift_mps = c.vehicle.max_lift_mps;
  p.limits.max_tilt_rad = c.vehicle.max_tilt_deg * kDegToRad;
  p.limits.max_duration_s = c.bench.max_duration_s;
  p.wheelbase_m = c.vehicle.wheelbase_m;
  p.heel_offset_m = c.vehicle.heel_offset_m;
  p.safety_timeouts.feedback_s = c.vehicle.feedback_timeout_s;
  p.safety_timeouts.system_state_s = c.vehicle.state_timeout_s;
  p.safety_limits.max_speed_mps[0] = c.vehicle.max_speed_mps;
  p.safety_limits.max_speed_mps[1] = std::min(c.vehicle.max_speed_mps, 0.5);
  p.safety_limits.max_speed_mps[2] = std::min(c.vehicle.max_speed_mps, 0.2);
  p.safety_limits.max_steer_rad = c.vehicle.max_steer_deg * kDegToRad;
  p.safety_limits.max_lift_mps = c.vehicle.max_lift_mps;
  p.safety_limits.max_tilt_rad = c.vehicle.max_tilt_deg * kDegToRad;
  p.safety_limits.min_tilt_rad = -c.vehicle.max_tilt_deg * kDegToRad;
  p.safety_limits.stop_decel_mps2 = c.vehicle.stop_decel_mps2;
  p.shutdown_timeout_s = c.vehicle.shutdown_timeout_s;
  p.safety_timeouts.mast_sensor_s = c.mast_sensor.stale_s;
  p.horn_s = c.gpio.horn_s;
  p.encoder_counts_per_m = c.vehicle.encoder_counts_per_m;
  p.use_gyro = c.vehicle.use_gyro;
  for (std::size_t i = 0; i < kMaxLidars; ++i) {
    p.mounts[i] = default_mount(i == kTineLidar ? "tine" : i == kLeftLidar ? "left" : "right");
  }
  for (const LidarSection& l : c.lidars) p.mounts[lidar_slot(l.name)] = l.mount;
  p.mission = mission_config(c, p);
  return p;
}

mission::MissionConfig mission_config(const Config& c, const ControlLoopParams& p) {
  mission::MissionConfig m;
  m.controller =
      c.mission.controller == "mpc" ? mission::Controller::kMpc : mission::Controller::kSteeringLaw;
  m.heel_offset_m = c.vehicle.heel_offset_m;
  m.tine_length_m = c.mission.tine_length_m;
  m.steering.wheelbase_m = c.vehicle.wheelbase_m;
  m.steering.lead_m = c.vehicle.heel_offset_m + c.mission.tine_length_m;  // the tine tips
  m.steering.max_steer_rad = std::min(1.0, p.safety_limits.max_steer_rad);
  m.steering.max_steer_rate_radps = std::min(0.7, p.safety_limits.max_steer_rate_radps);
  m.tracker.wheelbase_m = c.vehicle.wheelbase_m;
  m.tracker.max_steer_rad = std::min(m.tracker.max_steer_rad, p.safety_limits.max_steer_rad);
  m.travel_speed_mps = std::min(c.mission.travel_speed_mps, p.safety_limits.max_speed_mps[0]);
  m.approach_speed_mps = std::min(c.mission.approach_speed_mps, p.safety_limits.max_speed_mps[1]);
  m.insertion_speed_mps = std::min(c.mission.insertion_speed_mps, p.safety_limits.max_speed_mps[2]);
  m.tracker.max_speed_mps = std::min(m.tracker.max_speed_mps, m.approach_speed_mps);
  m.max_lift_mps = std::min(m.max_lift_mps, p.safety_limits.max_lift_mps);
  m.bed_prior.nominal_height_m = c.mission.nominal_bed_height_m;
  m.vertical_left_y_m = p.mounts[kLeftLidar].y_m;
  m.vertical_right_y_m = p.mounts[kRightLidar].y_m;
  // The tine LIDAR's plane below the tine top: where its mount says.
  m.scan_plane_below_tine_top_m = -p.mounts[kTineLidar].z_m;
  return m;
}

perception::ScanProcessorConfig scan_processor_config(
    const std::array<geometry::Mount, kMaxLidars>& mounts) {
  perception::ScanProcessorConfig c;
  c.mounts = mounts;
  return c;
}

}  // namespace forklift::app
