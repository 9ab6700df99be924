#include "control/reeds_shepp.hpp"

#include <ompl/base/ScopedState.h>
#include <ompl/base/spaces/ReedsSheppStateSpace.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace forklift::control {
namespace {

using RsSpace = ompl::base::ReedsSheppStateSpace;
using RsState = ompl::base::SE2StateSpace::StateType;

constexpr int kSegments = 5;  // a Reeds-Shepp word has at most 5 arcs and straights
// OMPL pads short words with zero-length segments; anything this short (in turning radii) is one.
constexpr double kEmptySegment = 1e-12;
// OMPL's word solvers assert on their own rounding (RS_EPS = 1e-6 on coordinates in turning radii)
// when the goal is absurdly far; no manoeuvre of a truck is 10^4 radii long.
constexpr double kMaxRadiiApart = 1e4;

bool empty_segment(const RsSpace::ReedsSheppPath& path, int i) {
  return path.type_[i] == RsSpace::RS_NOP || std::abs(path.length_[i]) < kEmptySegment;
}

// OMPL's segment lengths are signed, in turning radii: negative drives it in reverse.
std::int8_t direction_of(double length) {
  return length < 0.0 ? std::int8_t{-1} : std::int8_t{1};
}

// OMPL's RS_LEFT is the steering turning the truck left when driving forward (yaw grows with
// forward travel): the steering curvature tan(steer) / L is +1/radius. Reversing on it the yaw
// falls as the truck travels, so the path's curvature in the direction of travel flips sign.
double curvature_1pm(RsSpace::ReedsSheppPathSegmentType type, std::int8_t direction,
                     double radius_m) {
  switch (type) {
    case RsSpace::RS_LEFT:
      return direction / radius_m;
    case RsSpace::RS_RIGHT:
      return -direction / radius_m;
    default:
      return 0.0;
  }
}

// Intervals that keep a segment's samples at most step_m apart.
double intervals(double segment_m, double step_m) {
  return std::max(1.0, std::ceil(segment_m / step_m - 1e-9));
}

geometry::Pose2 pose_of(const RsState& s) {
  return {s.getX(), s.getY(), geometry::wrap_angle(s.getYaw())};
}

void set_state(RsState& s, const geometry::Pose2& p) {
  s.setXY(p.x_m, p.y_m);
  s.setYaw(p.yaw_rad);
}

// Samples needed for the whole path (as a double: a far goal must not overflow a cast).
double samples_needed(const RsSpace::ReedsSheppPath& path, double radius_m, double step_m) {
  double needed = 1.0;
  for (int i = 0; i < kSegments; ++i) {
    if (!empty_segment(path, i)) needed += intervals(std::abs(path.length_[i]) * radius_m, step_m);
  }
  return needed;
}

}  // namespace

Result<void> plan_reeds_shepp(const geometry::Pose2& start_axle, const geometry::Pose2& goal_axle,
                              const ReedsSheppOptions& options, Path& out) {
  out.count = 0;
  out.length_m = 0.0;
  out.cusps = 0;
  if (!finite(start_axle) || !finite(goal_axle)) return invalid_argument("pose is not finite");
  const double radius = options.turning_radius_m;
  const double step = options.step_m;
  if (!(std::isfinite(radius) && radius > 0.0))
    return invalid_argument("turning radius must be > 0");
  if (!(std::isfinite(step) && step > 0.0)) return invalid_argument("sample step must be > 0");
  // A path is at least as long as the straight line, so a far goal fails before OMPL sees it.
  const double apart_m = std::hypot(goal_axle.x_m - start_axle.x_m, goal_axle.y_m - start_axle.y_m);
  if (apart_m > static_cast<double>(kMaxPathSamples - 1) * step) {
    return invalid_argument("path needs more than kMaxPathSamples samples");
  }
  if (apart_m > kMaxRadiiApart * radius)
    return invalid_argument("goal too far for the turning radius");

  // The space needs no bounds: interpolation only wraps the yaw.
  const auto space = std::make_shared<RsSpace>(radius);
  ompl::base::ScopedState<ompl::base::SE2StateSpace> from(space), to(space), at(space);
  set_state(*from, start_axle);
  set_state(*to, goal_axle);
  const RsSpace::ReedsSheppPath rs = space->reedsShepp(from.get(), to.get());
  if (samples_needed(rs, radius, step) > static_cast<double>(kMaxPathSamples)) {
    return invalid_argument("path needs more than kMaxPathSamples samples");
  }

  // Walk the segments, sampling each one evenly so that its ends (the cusps among them) are
  // samples. OMPL interpolates by the fraction of the whole path's length.
  const double total = rs.length();  // in turning radii
  bool first_time = false;           // `rs` is the path: OMPL must not recompute it
  RsSpace::ReedsSheppPath path = rs;
  double done = 0.0;  // turning radii of the path sampled so far
  std::size_t n = 0;
  std::int8_t previous_direction = 0;
  out.samples[n++] = {start_axle, 0.0, 0.0, 1};
  for (int i = 0; i < kSegments; ++i) {
    if (empty_segment(rs, i)) continue;
    const double length = std::abs(rs.length_[i]);
    const std::int8_t direction = direction_of(rs.length_[i]);
    const double curvature = curvature_1pm(rs.type_[i], direction, radius);
    if (previous_direction != 0 && direction != previous_direction) ++out.cusps;
    previous_direction = direction;
    // The sample at the segment's start now knows the motion leaving it.
    out.samples[n - 1].direction = direction;
    out.samples[n - 1].curvature_1pm = curvature;
    const auto k = static_cast<std::size_t>(intervals(length * radius, step));
    for (std::size_t j = 1; j <= k; ++j) {
      const double along = done + length * static_cast<double>(j) / static_cast<double>(k);
      space->interpolate(from.get(), to.get(), along / total, first_time, path, at.get());
      out.samples[n++] = {pose_of(*at), along * radius, curvature, direction};
    }
    done += length;
  }
  // The goal itself, not OMPL's rounding of it.
  out.samples[n - 1].pose = {goal_axle.x_m, goal_axle.y_m, geometry::wrap_angle(goal_axle.yaw_rad)};
  out.count = n;
  out.length_m = out.samples[n - 1].s_m;
  return ok();
}

}  // namespace forklift::control
