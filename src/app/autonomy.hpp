#pragma once
// The part of the loop that turns what the truck and its sensors report into the mission's
// decisions: odometry from the wheel, steering and yaw-rate reports, the pose history that places
// every detection at its capture time, and the mission with its filters. Everything here is a
// deterministic function of its inputs (no clock, no device, no thread), which is what lets a
// recording be replayed through the very same code (app/replay.hpp) and give the same decisions.
// Allocation-free after construction: it runs on the loop thread.
#include <array>
#include <cstdint>
#include <span>

#include "app/lidar_set.hpp"
#include "app/loop_recording.hpp"
#include "control/approach_planner.hpp"
#include "estimation/odometry.hpp"
#include "estimation/pose_history.hpp"
#include "geometry/carriage.hpp"
#include "mission/mission.hpp"
#include "perception/scan_processor.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::app {

struct AutonomyParams {
  estimation::OdometryConfig odometry{};
  // Where the three LIDARs are on the carriage, as calibrated: detections are placed with these.
  std::array<geometry::Mount, kMaxLidars> mounts{};
  mission::MissionConfig mission{};
  geometry::Pose2 initial_pose{};  // the tine heel, site frame, when the loop starts
};

// What the rest of the loop hands the mission each tick besides the feedback and the detections.
struct MissionTickInputs {
  double now_s = 0.0;
  bool safety_normal = false;                   // the supervisor's verdict of the previous tick
  double load_kg = -1.0;                        // a fresh mast-sensor reading; < 0: none
  const control::ApproachPlan* plan = nullptr;  // arrived this tick
  const estimation::MountCalibration* calibration = nullptr;
  const char* calibration_error = nullptr;
};

class Autonomy {
 public:
  explicit Autonomy(const AutonomyParams& params);

  // First in every tick: odometry from the newest wheel report, then each detection of this tick
  // placed in the site frame with the pose its sensor had at capture time.
  void observe(double now_s, const vehicle::VehicleFeedback& feedback,
               std::span<const perception::PerceptionEvent> events);
  // The mission's step on what observe() took. When a calibration fit arrives that is
  // observable, the tine LIDAR's mount is corrected from then on (mount_calibrated() this tick).
  const mission::MissionOutputs& step_mission(const MissionTickInputs& in);

  [[nodiscard]] mission::Mission& mission() { return mission_; }
  [[nodiscard]] const mission::Mission& mission() const { return mission_; }
  [[nodiscard]] const mission::MissionOutputs& outputs() const { return out_; }
  [[nodiscard]] const estimation::Odometry& odometry() const { return odometry_; }
  [[nodiscard]] const geometry::Mount& tine_mount() const { return mounts_[kTineLidar]; }
  [[nodiscard]] bool mount_calibrated() const { return mount_calibrated_; }
  [[nodiscard]] std::uint64_t pallet_detections() const { return pallet_detections_; }
  [[nodiscard]] std::uint64_t bed_detections() const { return bed_detections_; }
  // Scans the pallet detector was asked about and found nothing in, and the newest one's result
  // (its reason, features and rejection; reason "" before the first).
  [[nodiscard]] std::uint64_t pallet_misses() const { return pallet_misses_; }
  [[nodiscard]] const perception::PalletDetection& last_pallet_miss() const {
    return last_pallet_miss_;
  }
  [[nodiscard]] std::uint64_t unplaced() const { return unplaced_; }

 private:
  void update_odometry(const vehicle::VehicleFeedback& fb);
  void place_detections(std::span<const perception::PerceptionEvent> events);

  std::array<geometry::Mount, kMaxLidars> mounts_;
  bool use_encoder_ = false;
  estimation::Odometry odometry_;
  estimation::PoseHistory history_;
  mission::Mission mission_;
  mission::MissionOutputs out_{};
  static constexpr std::size_t kMaxObservations = 16;
  std::array<mission::PalletObservation, kMaxObservations> pallet_obs_{};
  std::size_t pallet_obs_count_ = 0;
  std::array<estimation::BedMeasurement, kMaxObservations> bed_obs_{};
  std::size_t bed_obs_count_ = 0;
  std::uint64_t pallet_detections_ = 0;
  std::uint64_t bed_detections_ = 0;
  std::uint64_t pallet_misses_ = 0;
  perception::PalletDetection last_pallet_miss_{};
  std::uint64_t unplaced_ = 0;
  double last_wheel_rx_s_ = 0.0;
  // The newest feedback observe() took, for the mission's inputs.
  vehicle::VehicleFeedback feedback_{};
  // Standing: the wheel below kStillMps for kStillForS (the mission waits for it between moves).
  static constexpr double kStillMps = 0.005;
  static constexpr double kStillForS = 0.2;
  double still_since_s_ = 0.0;
  bool mount_calibrated_ = false;
};

// The decision half of a recorded tick, as autonomy stands after its step (`stepped`: the mission
// was stepped this tick). The loop records it; replay compares its own against it.
void record_decisions(const Autonomy& autonomy, bool stepped, CycleRecord& r);

}  // namespace forklift::app
