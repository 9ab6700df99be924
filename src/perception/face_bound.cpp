#include "perception/face_bound.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace forklift::perception {

LineBound line_fit_bound(std::span<const FaceRay> rays, double sigma_m) {
  LineBound b;
  b.points = static_cast<int>(rays.size());
  double sw = 0.0, sws = 0.0;
  for (const FaceRay& r : rays) {
    const double sp = sigma_m * r.cos_incidence;  // perpendicular noise
    const double w = 1.0 / (sp * sp);
    sw += w;
    sws += w * r.s_m;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (rays.size() < 2 || !(sw > 0.0) || !std::isfinite(sw)) {
    b.sigma_yaw_rad = b.sigma_offset_m = kInf;
    return b;
  }
  const double mean = sws / sw;
  double spread = 0.0, sws2 = 0.0;  // sum w (s - mean)^2, sum w s^2
  for (const FaceRay& r : rays) {
    const double sp = sigma_m * r.cos_incidence;
    const double w = 1.0 / (sp * sp);
    spread += w * (r.s_m - mean) * (r.s_m - mean);
    sws2 += w * r.s_m * r.s_m;
  }
  if (!(spread > 0.0)) {
    b.sigma_yaw_rad = b.sigma_offset_m = kInf;
    return b;
  }
  b.sigma_yaw_rad = 1.0 / std::sqrt(spread);
  // det J = sw * sws2 - sws^2 = sw * spread.
  b.sigma_offset_m = std::sqrt(sws2 / (sw * spread));
  return b;
}

double face_spacing(double centre_x, double centre_y, double nx, double ny, double increment_rad) {
  const double r = std::hypot(centre_x, centre_y);
  if (r <= 0.0) return 0.0;
  const double incidence = std::abs(nx * centre_x + ny * centre_y) / r;
  return r * std::abs(increment_rad) / std::max(0.25, incidence);
}

}  // namespace forklift::perception
