#include "app/control_loop.hpp"

#include <cmath>

namespace forklift::app {

using vehicle::Mode;

const char* to_string(LoopPhase phase) {
  switch (phase) {
    case LoopPhase::kRunning: return "running";
    case LoopPhase::kStopping: return "stopping";
    case LoopPhase::kStopped: return "stopped";
  }
  return "unknown";
}

const char* to_string(HoldReason reason) {
  switch (reason) {
    case HoldReason::kNone: return "none";
    case HoldReason::kNoFeedbackYet: return "no feedback yet";
    case HoldReason::kFeedbackLost: return "feedback lost";
    case HoldReason::kTruckNotReady: return "truck not ready";
    case HoldReason::kTruckDropped: return "truck left active mode";
    case HoldReason::kOperatorStop: return "operator stop";
    case HoldReason::kShutdown: return "shutdown";
  }
  return "unknown";
}

ControlLoop::ControlLoop(vehicle::VehicleLink& link, const ControlLoopParams& params,
                         core::EventLog& log)
    : link_(link),
      params_(params),
      log_(log),
      bench_(params.limits),
      odometry_(params.wheelbase_m, params.heel_offset_m) {}

bool ControlLoop::push_command(const control::OperatorCommand& command) {
  return commands_.try_push(command);
}

void ControlLoop::hold(HoldReason reason, double now_s) {
  if (hold_ != reason && reason != HoldReason::kNone) {
    log_.post(now_s, core::LogLevel::kWarn, "holding the truck still: reason code {}",
              static_cast<int>(reason));
  }
  hold_ = reason;
  bench_.cancel();
}

void ControlLoop::take_commands(double now_s) {
  control::OperatorCommand command;
  while (commands_.try_pop(command)) {
    ++operator_commands_;
    if (phase_ != LoopPhase::kRunning) continue;  // shutting down: nothing new starts
    if (command.kind == control::OperatorCommand::Kind::kStop) {
      hold(HoldReason::kOperatorStop, now_s);
      continue;
    }
    // A motion command is the operator's request to (re-)engage after any hold.
    engage_wanted_ = true;
    if (hold_ == HoldReason::kOperatorStop || hold_ == HoldReason::kTruckDropped ||
        hold_ == HoldReason::kFeedbackLost) {
      hold_ = HoldReason::kNone;
    }
    bench_.apply(command, now_s);
  }
}

void ControlLoop::watch_truck(double now_s) {
  const vehicle::VehicleFeedback& fb = link_.feedback();
  const bool any_feedback = fb.system_rx_s > 0.0 && fb.wheel_rx_s > 0.0;
  if (!any_feedback) {
    if (now_s - start_s_ > params_.startup_grace_s) {
      if (hold_ != HoldReason::kFeedbackLost) hold(HoldReason::kFeedbackLost, now_s);
    } else {
      hold_ = HoldReason::kNoFeedbackYet;
    }
    return;
  }
  const bool stale = now_s - fb.system_rx_s > params_.feedback_timeout_s + 0.05 ||
                     now_s - fb.wheel_rx_s > params_.feedback_timeout_s;
  if (stale) {
    if (hold_ != HoldReason::kFeedbackLost) {
      hold(HoldReason::kFeedbackLost, now_s);
      engage_wanted_ = false;
    }
    return;
  }
  if (hold_ == HoldReason::kNoFeedbackYet) hold_ = HoldReason::kNone;
  const Mode mode = fb.system.mode;
  if (last_mode_ == Mode::kActive && mode != Mode::kActive && enable_sent_) {
    log_.post(now_s, core::LogLevel::kWarn, "truck left active mode: mode {} reason {}",
              static_cast<int>(mode), static_cast<int>(fb.system.reason));
    engage_wanted_ = false;
    hold(HoldReason::kTruckDropped, now_s);
  } else if (mode != Mode::kActive && mode != Mode::kReady) {
    if (hold_ == HoldReason::kNone) hold(HoldReason::kTruckNotReady, now_s);
  } else if (hold_ == HoldReason::kTruckNotReady) {
    hold_ = HoldReason::kNone;
  }
  if (mode != last_mode_) {
    log_.post(now_s, core::LogLevel::kInfo, "truck mode {} -> {} (reason {})",
              static_cast<int>(last_mode_), static_cast<int>(mode),
              static_cast<int>(fb.system.reason));
  }
  last_mode_ = mode;
}

vehicle::CommandSet ControlLoop::build_commands(double now_s, const control::Setpoint& setpoint) {
  const vehicle::VehicleFeedback& fb = link_.feedback();
  // The truck activates on a 0 -> 1 edge of enable while READY. If it still reports READY well
  // after an edge (its state report comes at 20 Hz), send 0 once and make a new edge.
  constexpr double kEdgeRetryS = 0.3;
  const Mode mode = fb.system.mode;
  const bool want = engage_wanted_ && phase_ != LoopPhase::kStopped && disable_cycles_left_ == 0 &&
                    (mode == Mode::kReady || mode == Mode::kActive);
  bool enable = false;
  if (want && !enable_sent_) {
    enable = true;
    edge_s_ = now_s;
  } else if (want) {
    enable = !(mode == Mode::kReady && now_s - edge_s_ > kEdgeRetryS);
  }
  enable_sent_ = enable;

  const bool moving = setpoint.motion && hold_ == HoldReason::kNone && phase_ == LoopPhase::kRunning;
  vehicle::CommandSet out;
  out.heartbeat.enable = enable;
  out.heartbeat.state = phase_ == LoopPhase::kRunning ? vehicle::ControllerState::kRunning
                                                      : vehicle::ControllerState::kStopping;
  out.steering.enable = enable;
  out.steering.angle_rad = setpoint.steer_rad;
  out.drive.enable = enable;
  if (moving && setpoint.speed_mps != 0.0) {
    out.drive.direction =
        setpoint.speed_mps > 0.0 ? vehicle::Direction::kForward : vehicle::Direction::kReverse;
    out.drive.speed_mps = std::fabs(setpoint.speed_mps);
    out.drive.brake_ratio = 0.0;
  } else {
    out.drive.direction = vehicle::Direction::kNeutral;
    out.drive.speed_mps = 0.0;
    out.drive.brake_ratio = 1.0;
  }
  out.mast.enable = enable;
  out.mast.lift_velocity_mps = hold_ == HoldReason::kNone && phase_ == LoopPhase::kRunning
                                   ? setpoint.lift_mps
                                   : 0.0;
  out.mast.tilt_angle_rad = setpoint.tilt_rad;
  return out;
}

void ControlLoop::step(double now_s, std::uint64_t cycle) {
  if (start_s_ < 0.0) start_s_ = now_s;
  link_.poll(now_s);
  const vehicle::VehicleFeedback& fb = link_.feedback();
  if (fb.wheel_rx_s > last_wheel_rx_s_) {
    odometry_.update(fb.wheel_rx_s, fb.wheel.speed_mps, fb.steering.angle_rad);
    last_wheel_rx_s_ = fb.wheel_rx_s;
  }
  const std::uint64_t rejected = link_.health().rejected();
  if (rejected != last_rejected_) {
    if (last_rejected_ == 0 || cycle % 100 == 0) {
      log_.post(now_s, core::LogLevel::kWarn, "vehicle link: {} malformed or stale frames so far",
                static_cast<double>(rejected));
    }
    last_rejected_ = rejected;
  }

  take_commands(now_s);
  watch_truck(now_s);

  if (phase_ == LoopPhase::kRunning && shutdown_requested_.load(std::memory_order_acquire)) {
    phase_ = LoopPhase::kStopping;
    shutdown_started_s_ = now_s;
    hold(HoldReason::kShutdown, now_s);
    log_.post(now_s, core::LogLevel::kInfo, "shutdown: bringing the truck to a stop");
  }
  if (phase_ == LoopPhase::kStopping) {
    const bool still = std::fabs(fb.wheel.speed_mps) < params_.standstill_mps;
    if (!still) {
      standstill_since_s_ = -1.0;
    } else if (standstill_since_s_ < 0.0) {
      standstill_since_s_ = now_s;
    }
    const bool settled = standstill_since_s_ >= 0.0 && now_s - standstill_since_s_ >= 0.2;
    if (settled || now_s - shutdown_started_s_ > params_.shutdown_timeout_s) {
      if (!settled) {
        log_.post(now_s, core::LogLevel::kError, "shutdown: no standstill after {} s",
                  params_.shutdown_timeout_s);
      }
      phase_ = LoopPhase::kStopped;
      disable_cycles_left_ = 10;  // keep sending enable=0 with the brake for a few cycles
    }
  }

  const control::Setpoint setpoint = bench_.setpoint(now_s);
  const vehicle::CommandSet commands = build_commands(now_s, setpoint);
  if (!link_.send(commands).ok() && link_.health().tx_failed == 1) {
    log_.post(now_s, core::LogLevel::kError, "vehicle link: a command frame could not be sent");
  }
  if (phase_ == LoopPhase::kStopped) {
    if (disable_cycles_left_ > 0) --disable_cycles_left_;
    if (disable_cycles_left_ == 0) stopped_.store(true, std::memory_order_release);
  }

  LoopStatus& s = status_.back();
  s.stamp_s = now_s;
  s.cycle = cycle;
  s.phase = phase_;
  s.hold = hold_;
  s.engage_wanted = engage_wanted_;
  s.enable_sent = enable_sent_;
  s.feedback = fb;
  s.health = link_.health();
  s.bus = link_.bus_stats();
  s.odometry = odometry_.pose();
  s.odometry_distance_m = odometry_.distance_m();
  s.setpoint = setpoint;
  s.jog_remaining_s = bench_.jog_remaining_s(now_s);
  s.operator_commands = operator_commands_;
  s.commands_dropped = commands_.dropped();
  status_.publish();
}

}  // namespace forklift::app
