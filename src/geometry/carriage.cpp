#include "geometry/carriage.hpp"

#include <cmath>

namespace forklift::geometry {

Eigen::Isometry3d carriage_in_vehicle(const MastState& mast) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(mast.tilt_rad, Eigen::Vector3d::UnitY()));
  t.translate(Eigen::Vector3d(0.0, 0.0, mast.height_m));
  return t;
}

Eigen::Isometry3d mount_transform(const Mount& m) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(m.x_m, m.y_m, m.z_m));
  t.rotate(Eigen::AngleAxisd(m.yaw_rad, Eigen::Vector3d::UnitZ()));
  t.rotate(Eigen::AngleAxisd(m.pitch_rad, Eigen::Vector3d::UnitY()));
  t.rotate(Eigen::AngleAxisd(m.roll_rad, Eigen::Vector3d::UnitX()));
  return t;
}

Eigen::Isometry3d vehicle_in_site(const Pose2& v) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(v.x_m, v.y_m, 0.0));
  t.rotate(Eigen::AngleAxisd(v.yaw_rad, Eigen::Vector3d::UnitZ()));
  return t;
}

Eigen::Isometry3d sensor_in_site(const Pose2& vehicle, const MastState& mast, const Mount& mount) {
  return vehicle_in_site(vehicle) * carriage_in_vehicle(mast) * mount_transform(mount);
}

PlacedDetection place_in_site(const Eigen::Isometry3d& sensor, const Pose2& d) {
  const Eigen::Vector3d p = sensor * Eigen::Vector3d(d.x_m, d.y_m, 0.0);
  const Eigen::Vector3d dir =
      sensor.linear() * Eigen::Vector3d(std::cos(d.yaw_rad), std::sin(d.yaw_rad), 0.0);
  return {{p.x(), p.y(), std::atan2(dir.y(), dir.x())}, p.z()};
}

}  // namespace forklift::geometry
