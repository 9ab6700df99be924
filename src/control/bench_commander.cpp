#include "control/bench_commander.hpp"

#include <algorithm>
#include <cmath>

namespace forklift::control {

namespace {
double clamp_abs(double value, double limit) {
  if (!std::isfinite(value)) return 0.0;
  return std::clamp(value, -limit, limit);
}
}  // namespace

void BenchCommander::apply(const OperatorCommand& command, double now_s) {
  const double duration = std::isfinite(command.duration_s)
                              ? std::clamp(command.duration_s, 0.0, limits_.max_duration_s)
                              : 0.0;
  switch (command.kind) {
    case OperatorCommand::Kind::kJog:
      jog_active_ = duration > 0.0;
      jog_until_s_ = now_s + duration;
      jog_speed_mps_ = clamp_abs(command.speed_mps, limits_.max_speed_mps);
      jog_steer_rad_ = clamp_abs(command.steer_rad, limits_.max_steer_rad);
      jog_mode_ = command.mode;
      break;
    case OperatorCommand::Kind::kMast:
      if (command.has_lift) {
        lift_active_ = duration > 0.0;
        lift_until_s_ = now_s + duration;
        lift_mps_ = clamp_abs(command.lift_mps, limits_.max_lift_mps);
      }
      if (command.has_tilt) tilt_rad_ = clamp_abs(command.tilt_rad, limits_.max_tilt_rad);
      break;
    case OperatorCommand::Kind::kStop:
    case OperatorCommand::Kind::kReset:  // a reset never starts motion by itself
      cancel();
      break;
  }
}

void BenchCommander::cancel() {
  jog_active_ = false;
  lift_active_ = false;
}

Setpoint BenchCommander::setpoint(double now_s) const {
  Setpoint sp;
  sp.tilt_rad = tilt_rad_;
  // The steering angle is held after a jog so the wheel does not swing back while braking.
  sp.steer_rad = jog_steer_rad_;
  if (jog_active_ && now_s < jog_until_s_) {
    sp.motion = true;
    sp.speed_mps = jog_speed_mps_;
    sp.mode = jog_mode_;
  }
  if (lift_active_ && now_s < lift_until_s_) sp.lift_mps = lift_mps_;
  return sp;
}

double BenchCommander::jog_remaining_s(double now_s) const {
  return jog_active_ ? std::max(0.0, jog_until_s_ - now_s) : 0.0;
}

}  // namespace forklift::control
