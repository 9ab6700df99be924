#include "sim/forklift_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace forklift::sim {
namespace {

double clamp_abs(double value, double limit) {
  return std::clamp(value, -limit, limit);
}

// Moves `value` towards `target` by at most `max_step`.
double approach(double value, double target, double max_step) {
  return value + clamp_abs(target - value, max_step);
}

double sign(double value) {
  return value < 0.0 ? -1.0 : 1.0;
}

}  // namespace

ForkliftModel::ForkliftModel(const ForkliftModelParams& params, std::uint64_t seed)
    : params_(params), rng_(seed) {
  state_.mast_height_m = params_.min_height_m;
  state_.tilt_rad = std::clamp(0.0, params_.min_tilt_rad, params_.max_tilt_rad);
  step_sensors();
}

void ForkliftModel::set_pose(double x_m, double y_m, double yaw_rad) {
  state_.x_m = x_m;
  state_.y_m = y_m;
  state_.yaw_rad = yaw_rad;
}

void ForkliftModel::set_mast(double height_m, double tilt_rad) {
  state_.mast_height_m = std::clamp(height_m, params_.min_height_m, params_.max_height_m);
  state_.tilt_rad = std::clamp(tilt_rad, params_.min_tilt_rad, params_.max_tilt_rad);
}

double ForkliftModel::turning_radius_m(double steering_angle_rad) const {
  const double t = std::tan(steering_angle_rad);
  if (t == 0.0) return std::numeric_limits<double>::infinity();
  return params_.wheelbase_m / t;
}

void ForkliftModel::step(double dt_s, const ActuatorInputs& inputs) {
  const double dt = std::isfinite(dt_s) ? std::max(dt_s, 0.0) : 0.0;
  step_steering(dt, inputs.steering_angle_rad);
  const double distance = step_traction(dt, inputs);
  step_pose(distance, dt);
  step_mast(dt, inputs);
  state_.time_s += dt;
  step_sensors();
}

void ForkliftModel::step_steering(double dt_s, double command_rad) {
  const double target =
      clamp_abs(std::isfinite(command_rad) ? command_rad : 0.0, params_.max_steering_angle_rad);
  const double error = target - state_.steering_angle_rad;
  if (std::abs(error) <= params_.steering_dead_band_rad) return;
  // The lag's exact step response, then the actuator's rate limit.
  const double tau = params_.steering_time_constant_s;
  const double wanted = tau > 0.0 ? error * (1.0 - std::exp(-dt_s / tau)) : error;
  state_.steering_angle_rad += clamp_abs(wanted, params_.max_steering_rate_radps * dt_s);
}

double ForkliftModel::step_traction(double dt_s, const ActuatorInputs& inputs) {
  const double v0 = state_.speed_mps;
  const double brake = std::isfinite(inputs.brake) ? std::clamp(inputs.brake, 0.0, 1.0) : 1.0;
  const bool braking = !inputs.enabled || brake > 0.0;
  double v1 = v0;
  double distance = 0.0;

  if (braking) {
    // Traction cut: constant deceleration to standstill, exact within the step so the stopping
    // distance is v^2 / (2 a) to rounding.
    double decel = brake * params_.service_brake_decel_mps2;
    if (!inputs.enabled) decel = std::max(decel, params_.controlled_stop_decel_mps2);
    const double speed = std::abs(v0);
    if (decel <= 0.0 || dt_s <= 0.0) {
      distance = v0 * dt_s;
    } else if (speed <= decel * dt_s) {
      v1 = 0.0;
      distance = 0.5 * v0 * (speed / decel);
    } else {
      v1 = v0 - sign(v0) * decel * dt_s;
      distance = 0.5 * (v0 + v1) * dt_s;
    }
  } else if (dt_s > 0.0) {
    const double command = std::isfinite(inputs.speed_mps) ? inputs.speed_mps : 0.0;
    const double target =
        std::clamp(command, -params_.max_reverse_speed_mps, params_.max_forward_speed_mps);
    // Exact first-order response over the step, then the acceleration limits on the change.
    const double first_order =
        target + (v0 - target) * std::exp(-dt_s / params_.speed_time_constant_s);
    const double change = first_order - v0;
    const bool slowing = v0 != 0.0 && change * v0 < 0.0;
    const double limit =
        (slowing ? params_.max_deceleration_mps2 : params_.max_acceleration_mps2) * dt_s;
    v1 = v0 + clamp_abs(change, limit);
    distance = 0.5 * (v0 + v1) * dt_s;
  }

  state_.speed_mps = v1;
  state_.acceleration_mps2 = dt_s > 0.0 ? (v1 - v0) / dt_s : 0.0;
  state_.braking = braking;
  return distance;
}

void ForkliftModel::step_pose(double wheel_distance_m, double dt_s) {
  if (params_.slip_sigma > 0.0 && dt_s > 0.0) {
    // Exact discretisation of a first-order (Ornstein-Uhlenbeck) process around the mean.
    const double phi = std::exp(-dt_s / params_.slip_time_constant_s);
    const double deviation = state_.slip - params_.slip_ratio;
    state_.slip = params_.slip_ratio + phi * deviation +
                  params_.slip_sigma * std::sqrt(1.0 - phi * phi) * normal();
  } else {
    state_.slip = params_.slip_ratio;
  }
  const double distance_m = wheel_distance_m * (1.0 - state_.slip);
  state_.ground_speed_mps = state_.speed_mps * (1.0 - state_.slip);
  const double a = params_.load_distance_m;
  const double yaw0 = state_.yaw_rad;
  const double curvature = std::tan(state_.steering_angle_rad) / params_.wheelbase_m;
  const double dyaw = distance_m * curvature;
  const double yaw1 = yaw0 + dyaw;

  // The drive axle centre moves along an arc of the current curvature; the tine heel is rigidly
  // a metres ahead of it.
  double axle_x = state_.x_m - a * std::cos(yaw0);
  double axle_y = state_.y_m - a * std::sin(yaw0);
  if (std::abs(dyaw) > 1e-9) {
    axle_x += (std::sin(yaw1) - std::sin(yaw0)) / curvature;
    axle_y += (std::cos(yaw0) - std::cos(yaw1)) / curvature;
  } else {
    const double mid = yaw0 + 0.5 * dyaw;
    axle_x += distance_m * std::cos(mid);
    axle_y += distance_m * std::sin(mid);
  }

  // Side slip: the axle also creeps across its heading, in proportion to the distance.
  const double side = distance_m * std::tan(params_.side_slip_rad);
  const double mid_yaw = yaw0 + 0.5 * dyaw;
  axle_x -= side * std::sin(mid_yaw);
  axle_y += side * std::cos(mid_yaw);

  state_.yaw_rad = std::remainder(yaw1, 2.0 * std::numbers::pi);
  state_.x_m = axle_x + a * std::cos(yaw1);
  state_.y_m = axle_y + a * std::sin(yaw1);
  state_.yaw_rate_radps = state_.ground_speed_mps * curvature;
  state_.odometer_m += std::abs(distance_m);
  state_.wheel_travel_m += wheel_distance_m;
}

void ForkliftModel::step_mast(double dt_s, const ActuatorInputs& inputs) {
  const double lift_command =
      std::isfinite(inputs.lift_velocity_mps) ? inputs.lift_velocity_mps : 0.0;
  const double lift =
      std::clamp(lift_command, -params_.max_lower_speed_mps, params_.max_lift_speed_mps);
  const double h0 = state_.mast_height_m;
  const double h1 = std::clamp(h0 + lift * dt_s, params_.min_height_m, params_.max_height_m);
  state_.mast_height_m = h1;
  state_.lift_velocity_mps = dt_s > 0.0 ? (h1 - h0) / dt_s : 0.0;

  const double tilt_command = std::isfinite(inputs.tilt_rad) ? inputs.tilt_rad : state_.tilt_rad;
  const double tilt_target = std::clamp(tilt_command, params_.min_tilt_rad, params_.max_tilt_rad);
  state_.tilt_rad = approach(state_.tilt_rad, tilt_target, params_.max_tilt_rate_radps * dt_s);
}

void ForkliftModel::step_sensors() {
  state_.encoder_count =
      static_cast<std::int64_t>(std::floor(state_.wheel_travel_m * params_.encoder_counts_per_m));
  state_.measured_yaw_rate_radps = state_.yaw_rate_radps + params_.yaw_rate_bias_radps +
                                   params_.yaw_rate_noise_sigma_radps * normal();
}

// Box-Muller on the engine's raw output: the standard distributions are implementation-defined,
// and a trajectory must be the same on every standard library for a given seed.
double ForkliftModel::normal() {
  if (has_spare_normal_) {
    has_spare_normal_ = false;
    return spare_normal_;
  }
  constexpr double kScale = 1.0 / 9007199254740992.0;                    // 2^-53
  const double u1 = (static_cast<double>(rng_() >> 11) + 1.0) * kScale;  // (0, 1]
  const double u2 = static_cast<double>(rng_() >> 11) * kScale;          // [0, 1)
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * std::numbers::pi * u2;
  spare_normal_ = radius * std::sin(angle);
  has_spare_normal_ = true;
  return radius * std::cos(angle);
}

}  // namespace forklift::sim
