#pragma once
// The shortest manoeuvre between two poses of the drive-axle centre for a truck that drives both
// ways with a minimum turning radius: a Reeds-Shepp path (reference/closed-loop.md), computed by
// OMPL's ReedsSheppStateSpace and sampled into a fixed-size Path that PathTracker follows. The
// path is of the drive-axle centre A, the point that moves like a unicycle (control/steering.hpp);
// the vehicle frame (tine heel) is geometry::ahead(A, heel offset).
//
// OMPL is an implementation detail of reeds_shepp.cpp: nothing here includes it, so the layers
// above see only these plain structs.
#include <array>
#include <cstddef>
#include <cstdint>

#include "geometry/pose2.hpp"
#include "hal/result.hpp"

namespace forklift::control {

// Enough for 100 m at the default 5 cm step; a Path is about 100 kB.
inline constexpr std::size_t kMaxPathSamples = 2048;

struct PathSample {
  geometry::Pose2 pose;  // of the drive-axle centre, site frame; yaw is the truck's heading
  double s_m = 0.0;      // arc length travelled from the start, increasing along the path
  // Signed curvature of the path in the direction of travel: the yaw change per metre travelled
  // (d yaw / d s_m), positive when the curve bends left as seen by someone travelling along it.
  // Reversing, this is minus the curvature the steering sets (tan(steer) / L), so the steering
  // angle that follows it is atan(L * direction * curvature_1pm).
  double curvature_1pm = 0.0;
  // Of the motion from this sample to the next (+1 forward, -1 reverse); the last sample keeps
  // the last motion's. A cusp is a sample whose direction differs from the previous one's: the
  // truck stops exactly there and leaves it the other way.
  std::int8_t direction = 1;
};

// Fixed size so that a planner thread can hand it to the loop without allocating.
struct Path {
  std::array<PathSample, kMaxPathSamples> samples{};
  std::size_t count = 0;
  double length_m = 0.0;  // = samples[count - 1].s_m
  int cusps = 0;          // changes of direction
};

struct ReedsSheppOptions {
  double turning_radius_m = 1.5;  // of the drive-axle centre; steer = atan(wheelbase / radius)
  double step_m = 0.05;           // largest spacing of the samples along the path
};

// Samples the shortest Reeds-Shepp path from `start_axle` to `goal_axle` (poses of the drive-axle
// centre) into `out`: samples at most step_m apart, every segment's ends (so every cusp) among
// them, the first exactly at the start and the last exactly at the goal. Fails with
// kInvalidArgument on a non-finite pose, a non-positive or non-finite radius or step, or a path
// that needs more than kMaxPathSamples samples; `out` is then empty (count 0). Allocates (OMPL's
// states): plan off the control loop's thread.
Result<void> plan_reeds_shepp(const geometry::Pose2& start_axle, const geometry::Pose2& goal_axle,
                              const ReedsSheppOptions& options, Path& out);

}  // namespace forklift::control
