#include "control/steering.hpp"

#include <algorithm>
#include <cmath>

namespace forklift::control {

LineTracking track_error(const geometry::Pose2& axle, double lead_m, const ReferenceLine& line) {
  const geometry::Pose2 point = geometry::ahead(axle, lead_m);
  const geometry::Point2 local =
      geometry::inverse_transform(line.origin, {point.x_m, point.y_m});
  return {local.y_m, geometry::wrap_angle(axle.yaw_rad - line.origin.yaw_rad), local.x_m};
}

double SteeringLaw::steer(const LineTracking& e, double /*speed_mps*/,
                          double /*measured_steer_rad*/, double dt_s) {
  const double wanted = -(gains_.k_y * std::atan(e.lateral_m) + gains_.k_theta * e.heading_rad);
  const double clamped = std::clamp(wanted, -geometry_.max_steer_rad, geometry_.max_steer_rad);
  const double step = geometry_.max_steer_rate_radps * std::max(dt_s, 0.0);
  last_ += std::clamp(clamped - last_, -step, step);
  return last_;
}

}  // namespace forklift::control
