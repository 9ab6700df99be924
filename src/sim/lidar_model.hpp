#pragma once
// A simulated UTM-30LX: renders one hokuyo::Scan of the scene for a sensor at any 3D pose, with
// the scenario's noise model (Gaussian range noise, dropouts, mixed pixels at depth edges, a
// fixed extrinsic error of the sensor, the UTM range error codes for no return and too near).
// Deterministic: a scan depends only on the noise seed, the sensor id, the scan index and the
// pose. render() does not allocate.
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "hokuyo/scan.hpp"
#include "sim/ray_caster.hpp"
#include "sim/scenario.hpp"

namespace forklift::sim {

// The scan geometry of a UTM-30LX (what PP reports).
struct LidarGeometry {
  std::uint16_t amin = 0;     // first step
  std::uint16_t amax = 1080;  // last step
  std::uint16_t afrt = 540;   // front step (sensor +x)
  std::uint16_t ares = 1440;  // steps per revolution
  double scan_period_s = 0.025;
  double dmin_m = 0.023;
  double dmax_m = 60.0;

  [[nodiscard]] std::uint16_t steps() const { return static_cast<std::uint16_t>(amax - amin + 1); }
  [[nodiscard]] double angle_of_step(int step) const;
};

// The forklift's pose and mast state, which carry the carriage and all three sensors.
struct CarriagePose {
  double x_m = 0.0;  // vehicle frame origin (ground below the tine heel) in the site frame
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double mast_height_m = 0.05;  // tine top above the ground
  double tilt_rad = 0.0;        // positive forward: tine tips down
};

// The carriage frame in the site frame (geometry/carriage.hpp: the mast tilts about the vehicle
// frame's y axis at the ground, then the carriage is mast_height up the mast).
Eigen::Isometry3d carriage_in_site(const CarriagePose& pose);
using geometry::mount_transform;
// The nominal sensor frame in the site frame.
Eigen::Isometry3d sensor_in_site(const CarriagePose& pose, const Mount& mount);

class LidarModel {
 public:
  // The caster must outlive the model (several sensors share one caster).
  LidarModel(const RayCaster& caster, const NoiseSpec& noise, std::uint32_t sensor_id,
             LidarGeometry geometry = {});

  // Scan number `scan_index` as seen from the nominal `sensor_pose` (site frame); the model's
  // extrinsic error is applied on top. Fills ranges, codes and intensities of every step, the
  // angles and the range limits; stamps are the caller's.
  void render(const Eigen::Isometry3d& sensor_pose, std::uint64_t scan_index,
              hokuyo::Scan& out) const;
  // The same without any noise or extrinsic error (ground truth for tests and drawings).
  void render_truth(const Eigen::Isometry3d& sensor_pose, hokuyo::Scan& out) const;

  // The real sensor pose relative to the nominal one.
  [[nodiscard]] const Eigen::Isometry3d& extrinsic_error() const { return extrinsic_error_; }
  [[nodiscard]] const LidarGeometry& geometry() const { return geometry_; }
  [[nodiscard]] std::uint32_t sensor_id() const { return sensor_id_; }

 private:
  // `signal`, when given, receives each step's return signal (NoiseSpec::weak_return_signal).
  void cast_all(const Eigen::Isometry3d& pose, hokuyo::Scan& out, float* signal = nullptr) const;

  const RayCaster& caster_;
  NoiseSpec noise_;
  std::uint32_t sensor_id_;
  LidarGeometry geometry_;
  Eigen::Isometry3d extrinsic_error_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector3d> beams_;  // per step, sensor frame
};

// Mixes a seed with two more numbers into one well-spread 64-bit seed (splitmix64 finaliser).
std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b);

}  // namespace forklift::sim
