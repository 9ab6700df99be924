#pragma once
// Steering towards a reference line for the rear-steered truck. The drive axle (front, under the
// mast) does not slip sideways, so its centre A moves like a unicycle: x' = v cos(yaw),
// y' = v sin(yaw), yaw' = v tan(steer) / wheelbase, with steer > 0 turning the truck left when
// driving forward (drivers/vehicle/messages.hpp). The point that must follow the line is not A but
// one rigidly `lead_m` ahead of it (the tine heel at 0.45 m, the tine tips at 1.65 m): a heading
// error moves the tips sideways by lead x error (reference/closed-loop.md).
//
// SteeringController is what the mission drives with; the seed's law (SteeringLaw) and the
// predictive controller (MpcSteering) both implement it, chosen in the configuration.
#include <cstdint>

#include "geometry/pose2.hpp"

namespace forklift::control {

// A straight reference: the line through `origin` along `origin.yaw_rad` (the direction of travel
// along it, e.g. into the pallet).
struct ReferenceLine {
  geometry::Pose2 origin;
};

// Where the controlled point stands relative to the line.
struct LineTracking {
  double lateral_m = 0.0;    // offset to the left of the line (seen along its direction)
  double heading_rad = 0.0;  // truck heading minus the line's, wrapped
  double along_m = 0.0;      // position along the line from its origin (negative: before it)
};

// The error of the point `lead_m` ahead of the axle centre at `axle` (site frame).
LineTracking track_error(const geometry::Pose2& axle, double lead_m, const ReferenceLine& line);

// The truck as the controllers see it.
struct SteeringGeometry {
  double wheelbase_m = 1.6;
  double lead_m = 1.65;                 // controlled point ahead of the drive axle
  double max_steer_rad = 1.0;           // what the controller may command
  double max_steer_rate_radps = 0.7;    // below the supervisor's 0.8 rad/s
};

class SteeringController {
 public:
  virtual ~SteeringController() = default;
  // Forget any internal state; the wheel stands at `steer_rad`.
  virtual void reset(double steer_rad) = 0;
  // One control period of dt_s: the controlled point's error, the measured signed speed and
  // steering angle. Returns the steering command (rad). Allocation-free.
  virtual double steer(const LineTracking& error, double speed_mps, double measured_steer_rad,
                       double dt_s) = 0;
  [[nodiscard]] virtual const char* name() const = 0;
};

// Seed 000, eq. 3: steer = K_y atan(e_y) + K_theta e_theta, derived for this truck. Driving
// forward with the unicycle above, a point lead d ahead moves sideways at
//   e_y' = v sin(e_theta) + d cos(e_theta) yaw',   e_theta' = v tan(steer) / L,
// so a truck left of the line (e_y > 0) must steer right: steer = -(K_y atan(e_y) + K_theta
// e_theta). Linearised per metre travelled, the closed loop is s^2 + (d K_y + K_theta)/L s + K_y/L:
// stable for any K_y, K_theta > 0 and d >= 0 (docs/closed-loop.md). It is a law for driving
// forward: reversing, the same linearisation has determinant -K_y/L whatever the sign of the
// gains, so a point ahead of the axle cannot be held on a line backwards (the path tracker steers
// reversing manoeuvres on a point behind the axle). The command is clamped and rate-limited to
// the geometry's limits.
// The defaults are for the tine tips (d = 1.65 m, L = 1.6 m): the lead already damps the heading,
// so K_theta is small; the closed loop's modes are then about -1.0 and -1.5 per metre (an error
// shrinks e-fold every 0.7-1 m travelled), where K_y = 1.2, K_theta = 2 would leave a slow mode of
// -0.36 per metre (docs/closed-loop.md).
struct SteeringLawGains {
  double k_y = 2.4;      // rad per rad of atan(e_y / 1 m)
  double k_theta = 0.1;  // rad per rad
};

class SteeringLaw final : public SteeringController {
 public:
  SteeringLaw(const SteeringGeometry& geometry, const SteeringLawGains& gains)
      : geometry_(geometry), gains_(gains) {}
  void reset(double steer_rad) override { last_ = steer_rad; }
  double steer(const LineTracking& error, double speed_mps, double measured_steer_rad,
               double dt_s) override;
  [[nodiscard]] const char* name() const override { return "steering-law"; }

 private:
  SteeringGeometry geometry_;
  SteeringLawGains gains_;
  double last_ = 0.0;
};

}  // namespace forklift::control
