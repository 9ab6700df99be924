#include "perception/scan_processor.hpp"

#include <cmath>

namespace forklift::perception {

ScanProcessor::ScanProcessor(const ScanProcessorConfig& config)
    : config_(config), pallet_(config.pallet), truck_(config.truck) {}

VerticalLidarMount ScanProcessor::vertical_mount(const geometry::Mount& mount,
                                                 const geometry::MastState& mast) {
  const Eigen::Isometry3d t =
      geometry::carriage_in_vehicle(mast) * geometry::mount_transform(mount);
  VerticalLidarMount v;
  v.x_m = t.translation().x();
  v.y_m = t.translation().y();
  v.z_m = t.translation().z();
  const Eigen::Vector3d forward = t.linear().col(0);  // the sensor's angle 0
  const Eigen::Vector3d up_side = t.linear().col(1);  // the sensor's +90 deg
  v.pitch_rad = std::asin(std::clamp(forward.z(), -1.0, 1.0));
  v.angle_up = up_side.z() >= 0.0;
  return v;
}

void ScanProcessor::process(std::size_t slot, const hokuyo::Scan& scan,
                            const PerceptionRequest& request, PerceptionEvent& out) {
  out = PerceptionEvent{};
  out.slot = slot;
  out.scan_counter = scan.scan_counter;
  out.stamp_s = scan.stamp_s;
  out.publish_s = scan.publish_s;
  out.generation = request.generation;
  if (slot == kTineSlot && request.pallet) detect_pallet(scan, request, out);
  if ((slot == kLeftSlot || slot == kRightSlot) && request.truck) {
    detect_truck(slot, scan, request, out);
  }
}

void ScanProcessor::detect_pallet(const hokuyo::Scan& scan, const PerceptionRequest& request,
                                  PerceptionEvent& out) {
  const Eigen::Isometry3d sensor =
      geometry::sensor_in_site(request.vehicle, request.mast, config_.mounts[kTineSlot]);
  // The VOI's centre at the sensor's height, in the sensor frame: a disc in its scan plane.
  const Eigen::Vector3d centre = sensor.inverse() * Eigen::Vector3d(request.voi_site.x_m,
                                                                    request.voi_site.y_m,
                                                                    sensor.translation().z());
  Voi voi{centre.x(), centre.y(), request.voi_radius_m};
  if (request.has_yaw) {
    // The site yaw in the sensor frame: less the heading of the sensor's x axis.
    const Eigen::Vector3d x_axis = sensor.linear().col(0);
    voi.has_normal = true;
    voi.normal_rad = request.yaw_site_rad - std::atan2(x_axis.y(), x_axis.x());
    voi.normal_half_span_rad = request.yaw_half_span_rad;
  }
  const PointSet points = converter_.convert(scan);
  out.pallet_tried = true;
  out.pallet = pallet_.detect_points(points, voi, scan.angle_increment_rad);
  // The capture time of the face centre's beam (a sweep takes 18.75 ms of a 25 ms period).
  double capture = scan.stamp_s;
  if (out.pallet.detected && scan.angle_increment_rad != 0.0) {
    const double bearing = std::atan2(out.pallet.y_m, out.pallet.x_m);
    const double index = (bearing - scan.angle_min_rad) / scan.angle_increment_rad;
    if (index >= 0.0 && index < static_cast<double>(scan.count)) capture = scan.time_of(0) + index * scan.time_increment_s;
  }
  out.pallet_capture_s = capture;
}

void ScanProcessor::detect_truck(std::size_t slot, const hokuyo::Scan& scan,
                                 const PerceptionRequest& request, PerceptionEvent& out) {
  const std::size_t side = slot == kLeftSlot ? 0 : 1;
  vertical_[side] = scan;
  have_vertical_[side] = true;
  const std::size_t other = 1 - side;
  if (!have_vertical_[other] ||
      std::abs(vertical_[other].stamp_s - scan.stamp_s) > config_.pair_window_s) {
    return;
  }
  truck_.reconfigure(vertical_mount(config_.mounts[kLeftSlot], request.mast),
                     vertical_mount(config_.mounts[kRightSlot], request.mast), request.bed_prior);
  out.truck_tried = true;
  out.truck = truck_.detect(vertical_[0], vertical_[1]);
  out.truck_capture_s = 0.5 * (vertical_[0].stamp_s + vertical_[1].stamp_s) +
                        0.5 * static_cast<double>(scan.count) * scan.time_increment_s;
  have_vertical_ = {false, false};
}

}  // namespace forklift::perception
