#include "perception/scan_points.hpp"

#include <cmath>

namespace forklift::perception {

ScanConverter::ScanConverter()
    : rays_(hokuyo::kMaxSteps), points_(hokuyo::kMaxSteps), steps_(hokuyo::kMaxSteps) {}

PointSet ScanConverter::convert(const hokuyo::Scan& scan) {
  const std::size_t n = std::min<std::size_t>(scan.count, hokuyo::kMaxSteps);
  if (n != count_ || scan.angle_min_rad != angle_min_ ||
      scan.angle_increment_rad != angle_increment_) {
    for (std::size_t i = 0; i < n; ++i) {
      const double a = scan.angle_of(i);
      rays_[i] = Vec2{std::cos(a), std::sin(a)};
    }
    count_ = n;
    angle_min_ = scan.angle_min_rad;
    angle_increment_ = scan.angle_increment_rad;
  }
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!scan.in_range(i)) continue;
    points_[k] = rays_[i] * static_cast<double>(scan.ranges_m[i]);
    steps_[k] = static_cast<std::uint16_t>(i);
    ++k;
  }
  return PointSet{points_, steps_, k};
}

std::size_t cull_to_voi(const PointSet& in, const Voi& voi, PointSet& out) {
  const Vec2 c{voi.x_m, voi.y_m};
  const double r2 = voi.radius_m * voi.radius_m;
  std::size_t k = 0;
  for (std::size_t i = 0; i < in.size && k < out.points.size(); ++i) {
    if ((in.points[i] - c).squaredNorm() <= r2) {
      out.points[k] = in.points[i];
      out.steps[k] = in.steps[i];
      ++k;
    }
  }
  out.size = k;
  return k;
}

}  // namespace forklift::perception
