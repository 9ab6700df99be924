#pragma once
// Where the sensors are: the chain vehicle frame -> carriage (mast height and tilt) -> sensor
// (its mounting pose on the carriage). The simulator renders scans with it and the estimators
// place detections with it, so the two cannot disagree about the mechanism; what they do differ in
// is the mounting error, which the simulator adds and the estimators must calibrate.
//
// Frames (CONTRACTS.md, docs/sim-scene.md): the vehicle frame has its origin on the ground below
// the tine heel, x along the tines. The mast tilts about the vehicle frame's y axis at the ground
// (positive tilt: mast top forward, tine tips down); the carriage frame is then mast_height up the
// tilted mast, origin at the tine heel on the tines' top surface. A sensor's mount is its pose in
// the carriage frame: R = Rz(yaw) Ry(pitch) Rx(roll), sensor angle 0 along its own +x.
#include <Eigen/Geometry>

#include "geometry/pose2.hpp"

namespace forklift::geometry {

struct Mount {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rad = 0.0;
};

// What the mast reports: tine top above the ground and tilt.
struct MastState {
  double height_m = 0.05;
  double tilt_rad = 0.0;
};

// The carriage frame in the vehicle frame.
Eigen::Isometry3d carriage_in_vehicle(const MastState& mast);
// The sensor frame in the carriage frame.
Eigen::Isometry3d mount_transform(const Mount& mount);
// The vehicle frame (a planar pose on the ground) as a 3D transform in the site frame.
Eigen::Isometry3d vehicle_in_site(const Pose2& vehicle);
// The sensor frame in the site frame.
Eigen::Isometry3d sensor_in_site(const Pose2& vehicle, const MastState& mast, const Mount& mount);

// A horizontal-plane detection (a point and a direction in the sensor's x-y plane) carried into
// the site frame: the point, its height above the ground there, and the direction's heading.
struct PlacedDetection {
  Pose2 pose;  // x, y and the heading of the detection's direction, site frame
  double z_m = 0.0;
};
PlacedDetection place_in_site(const Eigen::Isometry3d& sensor_in_site, const Pose2& in_sensor);

}  // namespace forklift::geometry
