#pragma once
// How the truck gets to its pre-insertion (or pre-placement) pose. Seed 000's law converges going
// forward only from starts its curvature bound allows (MIT's failures began beyond 3 m lateral),
// so the planner first simulates the law on the truck's kinematics from the start, along the
// target line, with the steering's angle and rate limits: if the controlled point is on the line,
// aligned, by the time it reaches the pre-insertion distance, the approach is direct. Otherwise
// it plans a Reeds-Shepp manoeuvre (reversing allowed) to the pre-insertion pose, which the path
// tracker follows before the law takes over. Allocates (OMPL): runs off the loop thread.
#include <cstdint>

#include <span>

#include "control/reeds_shepp.hpp"
#include "estimation/mount_calibration.hpp"
#include "control/steering.hpp"
#include "geometry/pose2.hpp"

namespace forklift::control {

struct ApproachRequest {
  std::uint32_t id = 0;
  geometry::Pose2 start_axle;  // the drive-axle centre now, site frame
  // The target line (e.g. the pallet's slot line, origin on the face, yaw into the pallet) and
  // where along it the pre-insertion pose of the axle lies (negative: before the origin).
  ReferenceLine line;
  double pre_insertion_along_m = -3.0;
  // Where along the line (of the axle) the law must have converged when going direct (nearer
  // than the manoeuvre's goal: the law has the whole approach to settle). 0: the same as
  // pre_insertion_along_m.
  double converged_by_along_m = 0.0;
  // The law's check: gains, geometry, the speed it is simulated at, and what counts as arrived.
  SteeringGeometry geometry;
  SteeringLawGains gains;
  double check_speed_mps = 0.5;
  // Nearly on the line: the fine law does the rest on the last metres.
  double arrive_lateral_m = 0.03;
  double arrive_heading_rad = 0.03;
  double turning_radius_m = 1.5;  // of the manoeuvre
  bool allow_direct = true;       // false: always plan a manoeuvre
};

enum class ApproachKind : std::uint8_t { kDirect, kManoeuvre, kFailed };

struct ApproachPlan {
  std::uint32_t id = 0;
  ApproachKind kind = ApproachKind::kFailed;
  const char* reason = "";  // kFailed: why
  Path path;                // kManoeuvre: to the pre-insertion pose
  // The law's simulated arrival (kDirect) or the manoeuvre's length.
  double lateral_at_arrival_m = 0.0;
  double heading_at_arrival_rad = 0.0;
};

// The pre-insertion pose of the drive axle for a request.
geometry::Pose2 pre_insertion_axle(const ApproachRequest& request);

// Simulates the steering law from the start (forward at check_speed_mps, the controlled point
// `geometry.lead_m` ahead of the axle) until the axle reaches the pre-insertion distance along the
// line or gives up. True when it arrives within the tolerances; the arrival errors are written.
bool law_reaches(const ApproachRequest& request, double& lateral_m, double& heading_rad);

// The whole decision: direct, a manoeuvre, or a failure with its reason.
void plan_approach(const ApproachRequest& request, ApproachPlan& out);

}  // namespace forklift::control

namespace forklift::control {

// Where the mission's planning requests go: a planner thread in the daemon, an inline planner on
// virtual time in the campaign runner and the tests. Both sides are the loop thread.
class PlannerPort {
 public:
  virtual ~PlannerPort() = default;
  // Hands a request over; false when the planner is still busy with the previous one.
  virtual bool submit(const ApproachRequest& request) = 0;
  // A finished plan, once (nullptr otherwise). It stays valid until the second submit after it,
  // so the mission can track its path while asking for the next one.
  virtual const ApproachPlan* poll() = 0;
  // The other job that must not run on the loop: a mount calibration's fit. The observations
  // stay valid until its answer; false when busy.
  virtual bool submit_calibration(std::span<const estimation::MountObservation> observations,
                                  const geometry::Mount& nominal) = 0;
  // The fit's answer, once: the result (nullptr while none) or, with `error` set, why it failed.
  virtual const estimation::MountCalibration* poll_calibration(const char*& error) = 0;
};

}  // namespace forklift::control
