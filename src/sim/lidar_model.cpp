#include "sim/lidar_model.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include "geometry/pose2.hpp"

namespace forklift::sim {

namespace {

using geometry::kDegToRad;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Sub-stream tags, so the extrinsic draw never shares numbers with a scan's.
constexpr std::uint64_t kExtrinsicStream = 0xe7711c5ULL;

}  // namespace

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  return splitmix(splitmix(splitmix(seed) ^ a) ^ b);
}

double LidarGeometry::angle_of_step(int step) const {
  return static_cast<double>(step - afrt) * 2.0 * std::numbers::pi / static_cast<double>(ares);
}

Eigen::Isometry3d carriage_in_site(const CarriagePose& p) {
  return geometry::vehicle_in_site({p.x_m, p.y_m, p.yaw_rad}) *
         geometry::carriage_in_vehicle({p.mast_height_m, p.tilt_rad});
}

Eigen::Isometry3d sensor_in_site(const CarriagePose& pose, const Mount& mount) {
  return carriage_in_site(pose) * mount_transform(mount);
}

LidarModel::LidarModel(const RayCaster& caster, const NoiseSpec& noise, std::uint32_t sensor_id,
                       LidarGeometry geometry)
    : caster_(caster), noise_(noise), sensor_id_(sensor_id), geometry_(geometry) {
  std::mt19937_64 rng(mix_seed(noise.seed, kExtrinsicStream, sensor_id));
  std::normal_distribution<double> normal(0.0, 1.0);
  const double yaw = normal(rng) * noise.extrinsic_yaw_sigma_deg * kDegToRad;
  const double pitch = normal(rng) * noise.extrinsic_pitch_sigma_deg * kDegToRad;
  const double roll = normal(rng) * noise.extrinsic_roll_sigma_deg * kDegToRad;
  Eigen::Vector3d offset;
  for (int i = 0; i < 3; ++i) offset[i] = normal(rng) * noise.extrinsic_offset_sigma_m;
  extrinsic_error_ = mount_transform(Mount{offset.x(), offset.y(), offset.z(), roll, pitch, yaw});
  beams_.reserve(geometry_.steps());
  for (int step = geometry_.amin; step <= geometry_.amax; ++step) {
    const double a = geometry_.angle_of_step(step);
    beams_.emplace_back(std::cos(a), std::sin(a), 0.0);
  }
}

void LidarModel::cast_all(const Eigen::Isometry3d& pose, hokuyo::Scan& out, float* signal) const {
  const std::uint16_t n = geometry_.steps();
  out.sensor_id = sensor_id_;
  out.first_step = geometry_.amin;
  out.count = n;
  out.angle_min_rad = geometry_.angle_of_step(geometry_.amin);
  out.angle_increment_rad = 2.0 * std::numbers::pi / geometry_.ares;
  out.time_increment_s = geometry_.scan_period_s / geometry_.ares;
  out.range_min_m = geometry_.dmin_m;
  out.range_max_m = geometry_.dmax_m;
  out.has_intensity = true;
  out.echoes = 1;
  const Eigen::Matrix3d r = pose.linear();
  const Eigen::Vector3d origin = pose.translation();
  // The whole scan at one instant from one origin: a fan (the objects' poses read once, objects
  // the beam passes far from skipped with a sphere test). The beams lie in the sensor's x-y plane,
  // so the fan is planar and tests only the parts the scan plane cuts.
  const RayCaster::Fan fan(caster_, origin, r.col(2));
  for (std::uint16_t i = 0; i < n; ++i) {
    const Ray ray{origin, r * beams_[i]};
    const Hit hit = fan.cast(ray.direction, noise_.max_range_m);
    out.extra_echoes_m[i] = {kNaN, kNaN};
    if (signal) signal[i] = 0.0f;
    if (!hit.hit()) {
      out.ranges_m[i] = kNaN;
      out.codes[i] = hokuyo::RangeCode::kNoObject;
      out.intensities[i] = 0.0f;
    } else if (hit.distance_m < noise_.near_limit_m) {
      out.ranges_m[i] = kNaN;
      out.codes[i] = hokuyo::RangeCode::kTooNear;
      out.intensities[i] = 0.0f;
    } else {
      out.ranges_m[i] = static_cast<float>(hit.distance_m);
      out.codes[i] = hokuyo::RangeCode::kValid;
      // A diffuse surface: brighter when near and seen face-on.
      const double cos_incidence = std::abs(hit.normal.dot(ray.direction));
      const double strength = hit.reflectivity * cos_incidence / (1.0 + 0.1 * hit.distance_m);
      out.intensities[i] = static_cast<float>(std::round(200.0 + 9000.0 * strength));
      if (signal) signal[i] = static_cast<float>(strength);
    }
  }
}

void LidarModel::render_truth(const Eigen::Isometry3d& sensor_pose, hokuyo::Scan& out) const {
  cast_all(sensor_pose, out);
}

void LidarModel::render(const Eigen::Isometry3d& sensor_pose, std::uint64_t scan_index,
                        hokuyo::Scan& out) const {
  std::array<float, hokuyo::kMaxSteps> signal{};
  cast_all(sensor_pose * extrinsic_error_, out, signal.data());
  const std::uint16_t n = out.count;
  // Counter-based randomness: every (scan, step, purpose) has its own numbers, so a beam's noise
  // does not depend on which other beams hit something, and only beams that need noise pay.
  const std::uint64_t base = mix_seed(noise_.seed, sensor_id_, scan_index);
  const auto uniform = [base](std::uint64_t step, std::uint64_t purpose) {
    return static_cast<double>(splitmix(base ^ (step * 8u + purpose)) >> 11) * 0x1.0p-53;
  };

  if (noise_.mixed_pixels && n > 1) {
    // A beam straddling a depth edge averages the near and the far surface: one of the two beams
    // next to each edge returns a range between them. Decided on the noise-free ranges.
    std::array<float, hokuyo::kMaxSteps> mixed = out.ranges_m;
    for (std::uint16_t i = 0; i + 1 < n; ++i) {
      if (!out.valid(i) || !out.valid(i + 1u)) continue;
      const float a = out.ranges_m[i];
      const float b = out.ranges_m[i + 1u];
      if (std::abs(a - b) < noise_.mixed_pixel_min_jump_m) continue;
      if (uniform(i, 0) >= noise_.mixed_pixel_probability) continue;
      const std::size_t which = uniform(i, 1) < 0.5 ? i : i + 1u;
      mixed[which] = static_cast<float>(std::min(a, b) + uniform(i, 2) * std::abs(a - b));
    }
    out.ranges_m = mixed;
  }
  for (std::uint16_t i = 0; i < n; ++i) {
    // Sunlight and dust: a spurious range short of whatever the beam would have hit. Drawn from
    // purposes of their own (6, 7), so the other noise of a beam does not change with it.
    if (noise_.spurious_returns > 0.0 && uniform(i, 6) < noise_.spurious_returns) {
      const double far = out.valid(i) ? out.ranges_m[i] : noise_.max_range_m;
      out.ranges_m[i] = static_cast<float>(
          noise_.near_limit_m + uniform(i, 7) * std::max(0.0, far - noise_.near_limit_m));
      out.codes[i] = hokuyo::RangeCode::kValid;
      out.intensities[i] = 300.0f;
      continue;
    }
    if (!out.valid(i)) continue;
    // Purposes 0-7 of a step are taken; the weak-return draw uses a step number no scan has.
    constexpr std::uint64_t kBeyondAnyStep = 1u << 20;
    const bool weak = noise_.weak_return_signal > 0.0 &&
                      uniform(kBeyondAnyStep + i, 0) * noise_.weak_return_signal > signal[i];
    if (weak || (noise_.dropout > 0.0 && uniform(i, 3) < noise_.dropout)) {
      out.ranges_m[i] = kNaN;
      out.codes[i] = hokuyo::RangeCode::kNoObject;
      out.intensities[i] = 0.0f;
      continue;
    }
    const double sigma = out.ranges_m[i] < 10.0f ? noise_.range_sigma_m : noise_.range_sigma_far_m;
    if (sigma <= 0.0) continue;
    // Box-Muller from two of the step's numbers.
    const double g = std::sqrt(-2.0 * std::log(1.0 - uniform(i, 4))) *
                     std::cos(2.0 * std::numbers::pi * uniform(i, 5));
    const double r = std::max(static_cast<double>(out.range_min_m), out.ranges_m[i] + g * sigma);
    out.ranges_m[i] = static_cast<float>(r);
  }
}

}  // namespace forklift::sim
