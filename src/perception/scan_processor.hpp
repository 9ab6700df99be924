#pragma once
// The perception stage's work on one scan, with no threads and no I/O: which detector a scan goes
// to, the volume of interest carried from the site frame into the sensor's, and the capture time
// of what was found. The daemon runs it on its perception thread between the sensor pools and the
// loop; the campaign runner calls it inline on virtual time. Either way the loop receives the same
// PerceptionEvents and places them in the site frame with its pose history (the pose of the truck
// when the scan was taken, not when it arrived). Allocation-free after construction.
#include <array>
#include <cstdint>
#include <optional>

#include "geometry/carriage.hpp"
#include "geometry/pose2.hpp"
#include "hokuyo/scan.hpp"
#include "perception/pallet_detector.hpp"
#include "perception/truck_detector.hpp"

namespace forklift::perception {

inline constexpr std::size_t kSensorSlots = 3;  // tine, left, right (app/lidar_set.hpp)
inline constexpr std::size_t kTineSlot = 0;
inline constexpr std::size_t kLeftSlot = 1;
inline constexpr std::size_t kRightSlot = 2;

// What the mission wants perception to look for, published by the loop every tick.
struct PerceptionRequest {
  std::uint32_t generation = 0;  // changes when the mission starts looking for something new
  bool pallet = false;           // pallet faces in the tine LIDAR's scans
  geometry::Point2 voi_site;     // the volume of interest (site frame)
  double voi_radius_m = 1.0;
  // The face's expected direction into the pallet (site frame), when known: only faces within
  // yaw_half_span_rad of it are searched (perception/scan_points.hpp, Voi::has_normal).
  bool has_yaw = false;
  double yaw_site_rad = 0.0;
  double yaw_half_span_rad = 0.35;
  bool truck = false;  // the truck bed in the vertical LIDARs' scans
  TruckPrior bed_prior;  // in the vehicle frame of `vehicle` (the detector's frame)
  // Where the truck and its mast were when the request was made: the VOI is carried into the
  // sensor frame with this (a few centimetres of motion since then do not matter to a VOI).
  geometry::Pose2 vehicle;
  geometry::MastState mast;
};

// What the loop receives for every scan: at least its arrival (sensor freshness for the
// supervisor), and what was detected in it.
struct PerceptionEvent {
  std::size_t slot = kTineSlot;
  std::uint64_t scan_counter = 0;
  double stamp_s = 0.0;    // capture time of the scan's first step
  double publish_s = 0.0;  // when the driver published it
  std::uint32_t generation = 0;  // of the request it was processed for
  bool pallet_tried = false;
  PalletDetection pallet;      // sensor frame
  double pallet_capture_s = 0.0;  // capture time of the face centre's step
  bool truck_tried = false;
  TruckDetection truck;        // vehicle frame at truck_capture_s
  double truck_capture_s = 0.0;
};

struct ScanProcessorConfig {
  std::array<geometry::Mount, kSensorSlots> mounts{};  // on the carriage, as believed (calibrated)
  PalletDetectorConfig pallet{};
  TruckDetectorConfig truck{};
  // The left and right scans are paired for the bed when their captures are this close.
  double pair_window_s = 0.03;
};

class ScanProcessor {
 public:
  explicit ScanProcessor(const ScanProcessorConfig& config);

  // One scan from sensor slot `slot` under the current request; fills `out`.
  void process(std::size_t slot, const hokuyo::Scan& scan, const PerceptionRequest& request,
               PerceptionEvent& out);

  [[nodiscard]] const ScanProcessorConfig& config() const { return config_; }

  // A vertical LIDAR's mount as the truck detector takes it: position in the vehicle frame (with
  // the carriage at `mast`) and the elevation of the sensor's angle 0. Pure; exposed for tests.
  static VerticalLidarMount vertical_mount(const geometry::Mount& mount,
                                           const geometry::MastState& mast);

 private:
  void detect_pallet(const hokuyo::Scan& scan, const PerceptionRequest& request,
                     PerceptionEvent& out);
  void detect_truck(std::size_t slot, const hokuyo::Scan& scan, const PerceptionRequest& request,
                    PerceptionEvent& out);

  ScanProcessorConfig config_;
  PalletDetector pallet_;
  TruckDetector truck_;
  ScanConverter converter_;
  // The newest vertical scan of each side, waiting for its partner.
  std::array<hokuyo::Scan, 2> vertical_{};
  std::array<bool, 2> have_vertical_{};
};

}  // namespace forklift::perception
