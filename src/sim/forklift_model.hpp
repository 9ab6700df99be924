#pragma once
// Dynamics of a rear-steered forklift for the simulator: a kinematic bicycle with the fixed drive
// axle at the front (under the mast) and the steered wheel at the rear, first-order traction with
// acceleration limits, constant-deceleration braking, rate-limited steering, lift and tilt, and
// the sensors the drive-by-wire gateway reports (wheel encoder, yaw-rate gyro with bias and noise).
// Pure and deterministic from its seed; step() never allocates. docs/sim-truck.md has the
// equations.
//
// Sign conventions follow drivers/vehicle/messages.hpp: a positive steering angle turns the truck
// counter-clockwise (left) when driving forward (the rear wheel itself then points to the right);
// a positive tilt tilts the mast top forward (tine tips down); speeds are positive forward.
#include <cstdint>
#include <random>

namespace forklift::sim {

struct ForkliftModelParams {
  // Geometry. The vehicle frame origin is on the ground below the tine heel (CONTRACTS.md), which
  // sits load_distance_m ahead of the drive axle (the "x" of a VDI 2198 data sheet).
  double wheelbase_m = 1.6;       // drive axle to steered axle
  double load_distance_m = 0.45;  // drive axle centre to tine heel, along +x

  // Steering: the equivalent single rear wheel of the bicycle model.
  double max_steering_angle_rad = 1.3089969389957472;   // 75 deg
  double max_steering_rate_radps = 1.0471975511965976;  // 60 deg/s
  // A real steering actuator (reference/closed-loop.md): a first-order lag (0 = none) and a dead
  // band: a command closer than this to where the wheel is does not move it.
  double steering_time_constant_s = 0.0;
  double steering_dead_band_rad = 0.0;

  // Traction.
  double speed_time_constant_s = 0.4;
  double max_acceleration_mps2 = 0.8;  // speed magnitude increasing
  double max_deceleration_mps2 = 1.2;  // speed magnitude decreasing under drive control
  double max_forward_speed_mps = 2.0;
  double max_reverse_speed_mps = 1.5;
  double service_brake_decel_mps2 = 2.5;    // at brake = 1
  double controlled_stop_decel_mps2 = 1.5;  // what the truck does itself when not enabled

  // Mast. Height is the tine top above the ground; its minimum is the tine thickness.
  double min_height_m = 0.05;
  double max_height_m = 4.0;
  double max_lift_speed_mps = 0.45;
  double max_lower_speed_mps = 0.5;
  double min_tilt_rad = -0.17453292519943295;        // -10 deg: back
  double max_tilt_rad = 0.08726646259971647;         // +5 deg: forward
  double max_tilt_rate_radps = 0.06981317007977318;  // 4 deg/s

  // Ground contact. The drive wheel turns a little faster than the truck moves (longitudinal
  // slip: ground distance = wheel distance * (1 - slip)), the slip wanders around its mean (a
  // first-order random process with this sigma and time constant), and on a cross slope or loose
  // gravel the drive axle also creeps sideways at side_slip_rad to the heading. The wheel encoder
  // and the wheel-speed report measure the wheel, not the ground.
  double slip_ratio = 0.0;
  double slip_sigma = 0.0;
  double slip_time_constant_s = 1.0;
  double side_slip_rad = 0.0;

  // Sensors.
  double encoder_counts_per_m = 1000.0;
  double yaw_rate_bias_radps = 0.002;
  double yaw_rate_noise_sigma_radps = 0.005;
};

struct ActuatorInputs {
  bool enabled = false;             // false: traction cut, controlled stop
  double steering_angle_rad = 0.0;  // commanded, positive turns left when driving forward
  double speed_mps = 0.0;           // commanded, signed: positive forward, negative reverse
  double brake = 0.0;               // 0..1 of the service brake; > 0 overrides the speed command
  double lift_velocity_mps = 0.0;   // positive raises the carriage
  double tilt_rad = 0.0;            // target, positive forward
};

struct ForkliftState {
  double time_s = 0.0;  // simulated time since construction
  // Pose of the vehicle frame in the site frame.
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double speed_mps = 0.0;  // of the drive wheel, signed (what the wheel report measures)
  double ground_speed_mps = 0.0;  // of the truck over the ground (speed_mps less the slip)
  double acceleration_mps2 = 0.0;
  bool braking = false;  // the last step decelerated on the brake or the controlled stop
  double steering_angle_rad = 0.0;
  double yaw_rate_radps = 0.0;           // true
  double measured_yaw_rate_radps = 0.0;  // gyro: true + bias + noise
  double mast_height_m = 0.0;
  double lift_velocity_mps = 0.0;
  double tilt_rad = 0.0;
  double odometer_m = 0.0;         // path length of the drive axle over the ground, increasing
  double wheel_travel_m = 0.0;     // signed travel of the drive wheel (slip included)
  double slip = 0.0;               // the longitudinal slip now
  std::int64_t encoder_count = 0;  // floor(wheel_travel_m * encoder_counts_per_m)
};

class ForkliftModel {
 public:
  ForkliftModel(const ForkliftModelParams& params, std::uint64_t seed);

  // Advances the truck by dt_s (>= 0; a negative dt is treated as 0) holding the inputs constant.
  void step(double dt_s, const ActuatorInputs& inputs);

  // Places the truck (e.g. at a scenario's start pose); speed, sensors and mast are unchanged.
  void set_pose(double x_m, double y_m, double yaw_rad);
  // Sets the mast (a trial that starts with a pallet on raised tines), within its range.
  void set_mast(double height_m, double tilt_rad);

  [[nodiscard]] const ForkliftState& state() const { return state_; }
  [[nodiscard]] const ForkliftModelParams& params() const { return params_; }

  // Turning radius of the drive-axle centre for a steering angle (signed: positive = centre of
  // the turn on the left); infinite for a zero angle.
  [[nodiscard]] double turning_radius_m(double steering_angle_rad) const;

 private:
  void step_steering(double dt_s, double command_rad);
  // Returns the signed distance travelled by the drive axle during the step.
  double step_traction(double dt_s, const ActuatorInputs& inputs);
  void step_pose(double wheel_distance_m, double dt_s);
  void step_mast(double dt_s, const ActuatorInputs& inputs);
  void step_sensors();
  double normal();

  ForkliftModelParams params_;
  ForkliftState state_{};
  std::mt19937_64 rng_;
  double spare_normal_ = 0.0;
  bool has_spare_normal_ = false;
};

}  // namespace forklift::sim
