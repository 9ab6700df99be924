#include "control/approach_planner.hpp"

#include <cmath>

namespace forklift::control {

geometry::Pose2 pre_insertion_axle(const ApproachRequest& r) {
  return geometry::ahead(r.line.origin, r.pre_insertion_along_m);
}

bool law_reaches(const ApproachRequest& r, double& lateral_m, double& heading_rad) {
  SteeringLaw law(r.geometry, r.gains);
  law.reset(0.0);
  constexpr double kDt = 0.02;
  const double v = r.check_speed_mps;
  geometry::Pose2 axle = r.start_axle;
  double steer = 0.0;
  // Long enough for any start the sites allow (50 m of driving), and never past the target: the
  // manoeuvre's goal, or the pre-insertion pose for a start already past that goal.
  const double until = r.converged_by_along_m == 0.0
                           ? r.pre_insertion_along_m
                           : std::max(r.pre_insertion_along_m, r.converged_by_along_m);
  const int max_steps = static_cast<int>(50.0 / (v * kDt));
  for (int i = 0; i < max_steps; ++i) {
    const geometry::Point2 local = geometry::inverse_transform(r.line.origin, {axle.x_m, axle.y_m});
    if (local.x_m >= until) {
      const LineTracking e = track_error(axle, r.geometry.lead_m, r.line);
      lateral_m = e.lateral_m;
      heading_rad = e.heading_rad;
      return std::abs(e.lateral_m) <= r.arrive_lateral_m &&
             std::abs(e.heading_rad) <= r.arrive_heading_rad;
    }
    const LineTracking e = track_error(axle, r.geometry.lead_m, r.line);
    // Heading away from the line's direction by more than a right angle: the law turns the truck
    // round in a loop that a site has no room for.
    if (std::abs(e.heading_rad) > 0.5 * M_PI + 0.3) break;
    steer = law.steer(e, v, steer, kDt);
    const double ds = v * kDt;
    const double dyaw = ds * std::tan(steer) / r.geometry.wheelbase_m;
    const double mid = axle.yaw_rad + 0.5 * dyaw;
    axle.x_m += ds * std::cos(mid);
    axle.y_m += ds * std::sin(mid);
    axle.yaw_rad = geometry::wrap_angle(axle.yaw_rad + dyaw);
  }
  const LineTracking e = track_error(axle, r.geometry.lead_m, r.line);
  lateral_m = e.lateral_m;
  heading_rad = e.heading_rad;
  return false;
}

void plan_approach(const ApproachRequest& r, ApproachPlan& out) {
  out.id = r.id;
  out.path.count = 0;
  out.reason = "";
  if (r.allow_direct && law_reaches(r, out.lateral_at_arrival_m, out.heading_at_arrival_rad)) {
    out.kind = ApproachKind::kDirect;
    return;
  }
  ReedsSheppOptions options;
  options.turning_radius_m = r.turning_radius_m;
  if (!plan_reeds_shepp(r.start_axle, pre_insertion_axle(r), options, out.path).ok()) {
    out.kind = ApproachKind::kFailed;
    out.reason = "no manoeuvre to the pre-insertion pose";
    return;
  }
  out.kind = ApproachKind::kManoeuvre;
}

}  // namespace forklift::control
