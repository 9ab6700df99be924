#include "app/autonomy.hpp"

#include <cmath>

namespace forklift::app {

Autonomy::Autonomy(const AutonomyParams& params)
    : mounts_(params.mounts),
      use_encoder_(params.odometry.encoder_counts_per_m > 0.0),
      odometry_(params.odometry),
      mission_(params.mission) {
  odometry_.reset(params.initial_pose);
}

void Autonomy::update_odometry(const vehicle::VehicleFeedback& fb) {
  if (fb.wheel_rx_s <= last_wheel_rx_s_) {
    return;
  }
  estimation::OdometrySample sample;
  sample.stamp_s = fb.wheel_rx_s;
  sample.speed_mps = fb.wheel.speed_mps;
  sample.has_encoder = use_encoder_;
  sample.encoder_ticks = fb.wheel.encoder_ticks;
  sample.steer_rad = fb.steering.angle_rad;
  // The gyro's report of the same cycle (both at 100 Hz); an old one is no rate at all.
  sample.has_yaw_rate = fb.yaw_rx_s > 0.0 && std::abs(fb.wheel_rx_s - fb.yaw_rx_s) < 0.03;
  sample.yaw_rate_radps = fb.yaw.yaw_rate_radps;
  odometry_.update(sample);
  last_wheel_rx_s_ = fb.wheel_rx_s;
  history_.push({fb.wheel_rx_s, odometry_.pose(), {fb.mast.height_m, fb.mast.tilt_angle_rad}});
}

void Autonomy::place_detections(std::span<const perception::PerceptionEvent> events) {
  pallet_obs_count_ = 0;
  bed_obs_count_ = 0;
  for (const perception::PerceptionEvent& ev : events) {
    if (ev.pallet_tried && !ev.pallet.detected) {
      ++pallet_misses_;
      last_pallet_miss_ = ev.pallet;
    }
    if (ev.pallet_tried && ev.pallet.detected && pallet_obs_count_ < kMaxObservations) {
      const auto at = history_.at(ev.pallet_capture_s);
      if (!at) {
        ++unplaced_;
        continue;
      }
      const Eigen::Isometry3d sensor =
          geometry::sensor_in_site(at->vehicle, at->mast, mounts_[kTineLidar]);
      const geometry::PlacedDetection p =
          geometry::place_in_site(sensor, {ev.pallet.x_m, ev.pallet.y_m, ev.pallet.yaw_rad});
      mission::PalletObservation& o = pallet_obs_[pallet_obs_count_++];
      o.capture_s = ev.pallet_capture_s;
      o.in_sensor = {ev.pallet.x_m, ev.pallet.y_m, ev.pallet.yaw_rad};
      o.vehicle = at->vehicle;
      o.mast = at->mast;
      o.z_m = p.z_m;
      o.range_m = std::hypot(ev.pallet.x_m, ev.pallet.y_m);
      o.site = ev.pallet;
      o.site.x_m = p.pose.x_m;
      o.site.y_m = p.pose.y_m;
      o.site.yaw_rad = p.pose.yaw_rad;
      ++pallet_detections_;
    }
    // Both sides, or one: the other plane may miss a bed whose side is near the VOI.
    const bool one_side = ev.truck.left.ok != ev.truck.right.ok;
    if (ev.truck_tried && (ev.truck.detected || one_side) && bed_obs_count_ < kMaxObservations) {
      const auto at = history_.at(ev.truck_capture_s);
      if (!at) {
        ++unplaced_;
        continue;
      }
      estimation::BedMeasurement& b = bed_obs_[bed_obs_count_++];
      b.stamp_s = ev.truck_capture_s;
      b.left = geometry::transform(at->vehicle, {ev.truck.left.point.x(), ev.truck.left.point.y()});
      b.right =
          geometry::transform(at->vehicle, {ev.truck.right.point.x(), ev.truck.right.point.y()});
      b.has_left = ev.truck.left.ok;
      b.has_right = ev.truck.right.ok;
      b.height_m = ev.truck.detected
                       ? ev.truck.height_m
                       : (b.has_left ? ev.truck.left.height_m : ev.truck.right.height_m);
      b.range_m = ev.truck.detected
                      ? 0.5 * (ev.truck.left.distance_m + ev.truck.right.distance_m)
                      : (b.has_left ? ev.truck.left.distance_m : ev.truck.right.distance_m);
      ++bed_detections_;
    }
  }
}

void Autonomy::observe(double now_s, const vehicle::VehicleFeedback& feedback,
                       std::span<const perception::PerceptionEvent> events) {
  feedback_ = feedback;
  update_odometry(feedback);
  place_detections(events);
  if (std::abs(feedback.wheel.speed_mps) > kStillMps) {
    still_since_s_ = now_s;
  }
}

const mission::MissionOutputs& Autonomy::step_mission(const MissionTickInputs& in) {
  mission::MissionInputs mi;
  mi.now_s = in.now_s;
  mi.vehicle = odometry_.pose();
  mi.speed_mps = feedback_.wheel.speed_mps;
  mi.steer_rad = feedback_.steering.angle_rad;
  mi.standing = in.now_s - still_since_s_ >= kStillForS;
  mi.mast = {feedback_.mast.height_m, feedback_.mast.tilt_angle_rad};
  mi.safety_normal = in.safety_normal;
  mi.load_kg = in.load_kg;
  mi.pallets = {pallet_obs_.data(), pallet_obs_count_};
  mi.beds = {bed_obs_.data(), bed_obs_count_};
  mi.plan = in.plan;
  mi.calibration = in.calibration;
  mi.calibration_error = in.calibration_error;
  out_ = mission_.step(mi);
  mount_calibrated_ = in.calibration != nullptr && in.calibration->observable;
  // From now on detections are placed with the calibrated mount; the configuration file is
  // forkliftctl calibrate's to write.
  if (mount_calibrated_) {
    mounts_[kTineLidar] = estimation::corrected_mount(mounts_[kTineLidar], *in.calibration);
  }
  return out_;
}

void record_decisions(const Autonomy& autonomy, bool stepped, CycleRecord& r) {
  const mission::MissionStatus& m = autonomy.mission().status();
  const mission::MissionOutputs& out = autonomy.outputs();
  r.mission_stepped = stepped;
  r.state = m.state;
  r.phase = m.phase;
  r.failure = m.failure;
  r.missions = m.missions;
  r.active = out.active;
  r.heartbeat_s = out.heartbeat_s;
  r.mission_setpoint = out.setpoint;
  r.perception = out.perception;
  // Held outputs of a stalled mission ask for nothing new.
  r.plan_requested = stepped && out.plan_requested;
  r.plan_request = out.plan_request;
  r.calibration_requested = stepped && out.calibration_requested;
  r.odometry = autonomy.odometry().pose();
  r.pallet_estimate = m.pallet_estimate;
  r.pallet = m.pallet;
}

}  // namespace forklift::app
