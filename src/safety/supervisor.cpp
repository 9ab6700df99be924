#include "safety/supervisor.hpp"

#include <algorithm>
#include <cmath>

namespace forklift::safety {

using vehicle::Mode;

const char* to_string(Reason reason) {
  switch (reason) {
    case Reason::kNone:
      return "none";
    case Reason::kStartup:
      return "startup";
    case Reason::kFeedbackLost:
      return "vehicle feedback lost";
    case Reason::kLidarLost:
      return "lidar lost";
    case Reason::kCommandSourceLost:
      return "command source lost";
    case Reason::kLoopOverruns:
      return "loop overruns";
    case Reason::kEstop:
      return "e-stop";
    case Reason::kTruckEstop:
      return "truck e-stop";
    case Reason::kOverride:
      return "operator override";
    case Reason::kTruckFault:
      return "truck fault";
    case Reason::kBusOff:
      return "CAN bus-off";
    case Reason::kShutdown:
      return "shutdown";
  }
  return "unknown";
}

const char* to_string(State state) {
  switch (state) {
    case State::kNormal:
      return "normal";
    case State::kStopping:
      return "stopping";
    case State::kLatched:
      return "latched";
  }
  return "unknown";
}

namespace {

bool stale(const Freshness& f, double now_s, double timeout_s) {
  return f.required && (f.last_s < 0.0 || now_s - f.last_s > timeout_s);
}

// Reasons that cut speed at once instead of ramping: a person pressed a button or took a control,
// or the bus cannot carry a ramp anyway.
bool immediate(Reason reason) {
  return reason == Reason::kEstop || reason == Reason::kTruckEstop || reason == Reason::kOverride ||
         reason == Reason::kBusOff;
}

double clamp_abs(double v, double limit) {
  return std::isfinite(v) ? std::clamp(v, -limit, limit) : 0.0;
}

// Moves `from` towards `to` by at most max_step.
double step_towards(double from, double to, double max_step) {
  return from + std::clamp(to - from, -max_step, max_step);
}

}  // namespace

Supervisor::Supervisor(const Limits& limits, const Timeouts& timeouts)
    : limits_(limits), timeouts_(timeouts) {
  timeouts_.late_cycles_window = std::clamp<std::uint32_t>(
      timeouts_.late_cycles_window, 1, static_cast<std::uint32_t>(late_.size()));
}

bool Supervisor::transmit_allowed(std::uint32_t id) {
  return id == vehicle::SteeringCommand::kId || id == vehicle::DriveCommand::kId ||
         id == vehicle::MastCommand::kId || id == vehicle::ControllerHeartbeat::kId;
}

bool Supervisor::count_late(bool late) {
  const std::uint32_t slot = late_index_ % timeouts_.late_cycles_window;
  late_count_ -= late_[slot];
  late_[slot] = late ? 1 : 0;
  late_count_ += late_[slot];
  ++late_index_;
  return late_count_ >= timeouts_.late_cycles_limit;
}

Reason Supervisor::check_faults(const Inputs& in) {
  const bool too_many_late = count_late(in.cycle_late);
  if (in.shutdown) return Reason::kShutdown;
  if (in.estop_pressed) return Reason::kEstop;
  if (in.bus_off) return Reason::kBusOff;
  const vehicle::VehicleFeedback* fb = in.feedback;
  if (fb == nullptr || fb->wheel_rx_s <= 0.0 || fb->system_rx_s <= 0.0) {
    // No report of a kind yet (rx time 0 = never), or no feedback source: lost feedback. Before
    // the first feedback, step() keeps waiting in the start-up latch on this reason however long
    // it takes (the truck has not moved under our control, so no reset is needed); a grace time
    // would change nothing, so Timeouts::startup_grace_s is not used.
    return Reason::kFeedbackLost;
  }
  if (in.now_s - fb->wheel_rx_s > timeouts_.feedback_s ||
      in.now_s - fb->system_rx_s > timeouts_.system_state_s) {
    return Reason::kFeedbackLost;
  }
  if (fb->system.estop) return Reason::kTruckEstop;
  if (fb->system.override_active || fb->system.override_latched) return Reason::kOverride;
  if (fb->system.mode == Mode::kFault || fb->system.mode == Mode::kManual) {
    return Reason::kTruckFault;
  }
  // was_active_: we sent enable to an ACTIVE truck last tick; now it is not ACTIVE by itself.
  if (was_active_ && fb->system.mode != Mode::kActive) return Reason::kTruckFault;
  for (const Freshness& lidar : in.lidars) {
    if (stale(lidar, in.now_s, timeouts_.lidar_s)) return Reason::kLidarLost;
  }
  if (stale(in.command_source, in.now_s, timeouts_.command_source_s)) {
    return Reason::kCommandSourceLost;
  }
  if (too_many_late) return Reason::kLoopOverruns;
  return Reason::kNone;
}

void Supervisor::fault(Reason reason) {
  if (state_ == State::kNormal) {
    state_ = State::kStopping;
    reason_ = reason;
  }
  if (immediate(reason)) speed_cmd_ = 0.0;
}

Output Supervisor::step(const Inputs& in, const Request& request) {
  const double dt = last_now_s_ < 0.0 ? 0.0 : std::clamp(in.now_s - last_now_s_, 0.0, 0.1);
  last_now_s_ = in.now_s;
  static const vehicle::VehicleFeedback kNoFeedback{};
  const vehicle::VehicleFeedback& fb = in.feedback != nullptr ? *in.feedback : kNoFeedback;

  const Reason fault_now = check_faults(in);
  if (state_ == State::kLatched && reason_ == Reason::kStartup) {
    if (fault_now == Reason::kNone) {
      state_ = State::kNormal;
      reason_ = Reason::kNone;
    } else if (fault_now != Reason::kFeedbackLost) {
      reason_ = fault_now;  // e-stop, override, fault before the start: latched for it
    }  // kFeedbackLost: still waiting for the first wheel and system-state reports
  } else if (fault_now != Reason::kNone) {
    fault(fault_now);
  }
  if (state_ == State::kLatched && in.reset_requested && fault_now == Reason::kNone) {
    state_ = State::kNormal;
    reason_ = Reason::kNone;
    edge_pending_ = true;  // the truck needs a fresh 0 -> 1 enable edge
  }

  Output out;
  const double measured = fb.wheel.speed_mps;
  const bool mast_stale = stale(in.mast_sensor, in.now_s, timeouts_.mast_sensor_s);
  out.mast_inhibited = mast_stale || state_ != State::kNormal ||
                       std::fabs(measured) > limits_.mast_motion_max_speed_mps;

  double lift = 0.0;
  if (state_ == State::kNormal) {
    double target = request.motion ? request.speed_mps : 0.0;
    double limit = limits_.max_speed_mps[static_cast<std::size_t>(request.mode)];
    if (mast_stale) limit = std::min(limit, limits_.crawl_speed_mps);
    // A raised load: no driving, but for the creep that puts it onto a truck bed or takes it off
    // (insertion mode). An unknown load (mast sensor lost) raised: no driving at all.
    const bool raised = fb.mast.height_m > limits_.travel_height_m;
    if (raised && mast_stale) {
      limit = 0.0;
    } else if (raised && in.load_mass_kg >= limits_.load_present_kg) {
      limit = request.mode == SpeedMode::kInsertion ? std::min(limit, limits_.raised_load_speed_mps)
                                                    : 0.0;
    }
    const double clamped = clamp_abs(target, limit);
    out.speed_limited = clamped != target;
    target = clamped;
    // Acceleration limits apply to the magnitude: speeding up at max_accel, slowing at max_decel.
    const bool speeding_up =
        std::fabs(target) > std::fabs(speed_cmd_) && target * speed_cmd_ >= 0.0;
    speed_cmd_ = step_towards(speed_cmd_, target,
                              (speeding_up ? limits_.max_accel_mps2 : limits_.max_decel_mps2) * dt);

    const double steer_target = clamp_abs(request.steer_rad, limits_.max_steer_rad);
    out.speed_limited = out.speed_limited || steer_target != request.steer_rad;
    steer_cmd_ = step_towards(steer_cmd_, steer_target, limits_.max_steer_rate_radps * dt);

    if (!out.mast_inhibited) {
      lift = clamp_abs(request.lift_mps, limits_.max_lift_mps);
      // At the top no more lifting, at the bottom no more lowering (the other way stays free).
      if (fb.mast.height_m >= limits_.max_height_m) lift = std::min(lift, 0.0);
      if (fb.mast.height_m <= limits_.min_height_m) lift = std::max(lift, 0.0);
      const double tilt_target =
          std::isfinite(request.tilt_rad)
              ? std::clamp(request.tilt_rad, limits_.min_tilt_rad, limits_.max_tilt_rad)
              : tilt_cmd_;
      tilt_cmd_ = step_towards(tilt_cmd_, tilt_target, limits_.max_tilt_rate_radps * dt);
      out.speed_limited =
          out.speed_limited || lift != request.lift_mps || tilt_target != request.tilt_rad;
    }
  } else {
    // Controlled stop: ramp to zero, hold the brake, keep the mast where it is.
    speed_cmd_ = step_towards(speed_cmd_, 0.0, limits_.stop_decel_mps2 * dt);
    tilt_cmd_ = fb.mast.tilt_angle_rad;
    if (state_ == State::kStopping && speed_cmd_ == 0.0 &&
        std::fabs(measured) < limits_.standstill_mps) {
      state_ = State::kLatched;
    }
  }
  if (out.speed_limited) ++clamped_;

  // The enable edge: 1 only towards a READY/ACTIVE truck that the source wants engaged; after a
  // reset, or when the truck stays READY 0.3 s after an edge, one 0 first.
  constexpr double kEdgeRetryS = 0.3;
  const Mode mode = fb.system.mode;
  const bool may_enable = state_ != State::kLatched && request.engage &&
                          (mode == Mode::kReady || mode == Mode::kActive);
  bool enable = false;
  if (may_enable && edge_pending_) {
    edge_pending_ = false;
  } else if (may_enable && !enable_sent_) {
    enable = true;
    edge_s_ = in.now_s;
  } else if (may_enable) {
    enable = !(mode == Mode::kReady && in.now_s - edge_s_ > kEdgeRetryS);
  }
  was_active_ = enable && mode == Mode::kActive;
  enable_sent_ = enable;

  vehicle::CommandSet& c = out.commands;
  c.heartbeat.enable = enable;
  c.heartbeat.state = in.shutdown ? vehicle::ControllerState::kStopping
                                  : (state_ == State::kNormal ? vehicle::ControllerState::kRunning
                                                              : vehicle::ControllerState::kFault);
  c.steering.enable = enable;
  c.steering.angle_rad = steer_cmd_;
  c.drive.enable = enable;
  // Standing (speed 0): neutral with the brake held; moving: the direction of the sign.
  c.drive.direction = speed_cmd_ > 0.0   ? vehicle::Direction::kForward
                      : speed_cmd_ < 0.0 ? vehicle::Direction::kReverse
                                         : vehicle::Direction::kNeutral;
  c.drive.speed_mps = std::fabs(speed_cmd_);
  c.drive.brake_ratio = speed_cmd_ == 0.0 ? 1.0 : 0.0;
  c.mast.enable = enable;
  c.mast.lift_velocity_mps = lift;
  c.mast.tilt_angle_rad = tilt_cmd_;

  out.state = state_;
  out.reason = reason_;
  out.relay_enable = state_ == State::kNormal && enable;
  out.beacon = out.relay_enable;
  return out;
}

}  // namespace forklift::safety
