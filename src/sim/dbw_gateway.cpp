#include "sim/dbw_gateway.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <variant>

namespace forklift::sim {
namespace {

using vehicle::Mode;
using vehicle::Reason;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kNever = -std::numeric_limits<double>::infinity();
// Times are sums of float steps: a frame due at t or a 100 ms age reached at t must count at t.
constexpr double kTimeEpsilon = 1e-9;
constexpr double kAgeSaturation_s = 65.535;

constexpr std::uint32_t kFirstCommandId = vehicle::SteeringCommand::kId;
constexpr std::array<std::uint32_t, 5> kFeedbackIds = {
    vehicle::WheelReport::kId, vehicle::SteeringReport::kId, vehicle::YawRateReport::kId,
    vehicle::MastReport::kId, vehicle::SystemState::kId};

static_assert(vehicle::DriveCommand::kId == kFirstCommandId + 1);
static_assert(vehicle::MastCommand::kId == kFirstCommandId + 2);
static_assert(vehicle::ControllerHeartbeat::kId == kFirstCommandId + 3);

bool is_command_id(std::uint32_t id) {
  return id >= kFirstCommandId && id < kFirstCommandId + kCommandStreams;
}

std::size_t stream_index(std::uint32_t id) {
  return id - kFirstCommandId;
}

double signed_speed(const vehicle::DriveCommand& drive) {
  switch (drive.direction) {
    case vehicle::Direction::kForward:
      return drive.speed_mps;
    case vehicle::Direction::kReverse:
      return -drive.speed_mps;
    case vehicle::Direction::kNeutral:
      break;
  }
  return 0.0;
}

}  // namespace

DbwGateway::DbwGateway(hal::CanBus& bus, const DbwGatewayParams& params, ForkliftModel& model)
    : bus_(bus), params_(params), model_(model) {
  status_.last_valid_s.fill(kNever);
  status_.last_command_age_s = std::numeric_limits<double>::infinity();
  status_.stop_started_s = kNan;
  status_.stop_start_speed_mps = kNan;
  status_.stop_start_odometer_m = kNan;
  status_.standstill_s = kNan;

  for (std::size_t i = 0; i < feedback_.size(); ++i) {
    feedback_[i].id = kFeedbackIds[i];
    const vehicle::MessageInfo* info = vehicle::find_message(kFeedbackIds[i]);
    // The catalog carries the DBC's GenMsgCycleTime; 10 ms if it ever lacks one.
    const std::uint16_t cycle_ms = info != nullptr && info->cycle_ms > 0 ? info->cycle_ms : 10;
    feedback_[i].period_s = static_cast<double>(cycle_ms) / 1000.0;
  }

  // 0x100 .. 0x103 share every bit above the lowest two.
  const std::array<hal::CanFilter, 1> filters = {hal::CanFilter{kFirstCommandId, 0x7FC}};
  status_.filters_installed = bus_.set_filters(filters).ok();
  choose_inputs();
}

void DbwGateway::step(double now_s) {
  if (!started_) {
    started_ = true;
    previous_now_s_ = now_s;
    for (Feedback& f : feedback_) f.next_due_s = now_s;
  }
  const double dt = std::max(0.0, now_s - previous_now_s_);
  previous_now_s_ = std::max(previous_now_s_, now_s);
  status_.now_s = now_s;

  model_.step(dt, status_.applied);
  const ForkliftState& s = model_.state();
  if (!std::isnan(status_.stop_started_s) && std::isnan(status_.standstill_s) &&
      s.speed_mps == 0.0) {
    status_.standstill_s = now_s;
  }

  update_mode(now_s);
  drain(now_s);
  update_mode(now_s);
  choose_inputs();
  send_feedback(now_s);
}

void DbwGateway::drain(double now_s) {
  for (std::size_t n = 0; n < params_.max_frames_per_step; ++n) {
    auto received = bus_.receive();
    if (!received.ok()) {
      ++status_.receive_errors;
      return;
    }
    if (!received->has_value()) return;
    const hal::CanEvent& event = **received;
    ++status_.events_received;
    if (event.type == hal::CanEvent::Type::kError) {
      ++status_.bus_errors;
      continue;
    }
    accept(event.frame, now_s);
  }
}

void DbwGateway::accept(const hal::CanFrame& frame, double now_s) {
  if (frame.extended || !is_command_id(frame.id)) {
    ++status_.ignored_frames;
    return;
  }
  auto decoded = vehicle::decode(frame);
  if (!decoded.ok()) {
    if (vehicle::decode_fault(decoded.error()) == vehicle::DecodeFault::kBadCrc) {
      ++status_.rejected_bad_crc;
    } else {
      ++status_.rejected_malformed;
    }
    reject(Reason::kBadCrc);
    return;
  }

  const std::size_t stream = stream_index(frame.id);
  vehicle::CounterCheck& counter = counters_[stream];
  const std::uint64_t lost_before = counter.lost_frames();
  if (!vehicle::accepted(counter.check(vehicle::message_counter(*decoded)))) {
    ++status_.rejected_repeated_counter;
    reject(Reason::kBadCounter);
    return;
  }
  status_.lost_frames += counter.lost_frames() - lost_before;
  ++status_.commands_accepted;
  if (status_.invalid_score > 0) --status_.invalid_score;
  status_.last_valid_s[stream] = now_s;

  bool clear = false;
  std::visit(
      [&](const auto& msg) {
        using T = std::decay_t<decltype(msg)>;
        if constexpr (std::is_same_v<T, vehicle::SteeringCommand>) {
          status_.steering = msg;
          clear = msg.clear;
        } else if constexpr (std::is_same_v<T, vehicle::DriveCommand>) {
          status_.drive = msg;
          clear = msg.clear;
        } else if constexpr (std::is_same_v<T, vehicle::MastCommand>) {
          status_.mast = msg;
          clear = msg.clear;
        } else if constexpr (std::is_same_v<T, vehicle::ControllerHeartbeat>) {
          status_.heartbeat = msg;
          clear = msg.clear;
        }
      },
      *decoded);
  if (clear) clear_latches();
  if (stream == static_cast<std::size_t>(CommandStream::kHeartbeat)) {
    accept_heartbeat(status_.heartbeat, now_s);
  }
}

void DbwGateway::accept_heartbeat(const vehicle::ControllerHeartbeat& heartbeat, double now_s) {
  // A controller that reports a fault has given up driving: stop, as if it had disabled.
  const bool enable = heartbeat.enable && heartbeat.state != vehicle::ControllerState::kFault;
  if (!enable) {
    if (status_.mode == Mode::kActive) deactivate(now_s, Reason::kNone);
    if (status_.mode == Mode::kReady) status_.enable_armed = true;
    return;
  }
  // The 0 -> 1 edge: only an enable seen after a 0 seen while READY, and only with every command
  // stream alive, so the truck never activates on stale setpoints. The edge is used up either way.
  if (status_.mode == Mode::kReady && status_.enable_armed && streams_fresh(now_s) &&
      status_.invalid_score < params_.invalid_frame_limit) {
    activate();
  }
  status_.enable_armed = false;
}

void DbwGateway::reject(Reason reason) {
  last_invalid_reason_ = reason;
  ++status_.invalid_score;
}

void DbwGateway::clear_latches() {
  if (!override_.load(std::memory_order_relaxed)) status_.override_latched = false;
  if (!fault_.load(std::memory_order_relaxed)) status_.fault_latched = false;
  latched_reason_ = Reason::kNone;
}

void DbwGateway::update_mode(double now_s) {
  status_.estop = estop_.load(std::memory_order_relaxed);
  status_.manual_mode = manual_.load(std::memory_order_relaxed);
  status_.override_active = override_.load(std::memory_order_relaxed);
  status_.actuator_fault = fault_.load(std::memory_order_relaxed);
  if (status_.override_active) status_.override_latched = true;
  if (status_.actuator_fault) status_.fault_latched = true;
  status_.last_command_age_s = oldest_command_age(now_s);

  // Conditions that take the truck away from the controller, most severe first.
  Mode blocked_mode = Mode::kReady;
  Reason blocked_reason = Reason::kNone;
  if (status_.estop) {
    blocked_mode = Mode::kManual;
    blocked_reason = Reason::kEstop;
  } else if (status_.manual_mode) {
    blocked_mode = Mode::kManual;
    blocked_reason = Reason::kManualMode;
  } else if (status_.fault_latched) {
    blocked_mode = Mode::kFault;
    blocked_reason = Reason::kActuatorFault;
  } else if (status_.override_active) {
    blocked_mode = Mode::kManual;
    blocked_reason = Reason::kOverrideActive;
  } else if (status_.override_latched) {
    blocked_mode = Mode::kManual;
    blocked_reason = Reason::kOverrideLatched;
  }

  if (blocked_reason != Reason::kNone) {
    if (status_.mode == Mode::kActive) deactivate(now_s, Reason::kNone);
    status_.mode = blocked_mode;
    status_.reason = blocked_reason;
    status_.enable_armed = false;
    return;
  }

  if (status_.mode == Mode::kActive) {
    if (status_.last_command_age_s + kTimeEpsilon >= params_.command_timeout_s) {
      ++status_.timeouts;
      deactivate(now_s, Reason::kCommandTimeout);
    } else if (status_.invalid_score >= params_.invalid_frame_limit) {
      ++status_.invalid_trips;
      deactivate(now_s, last_invalid_reason_);
    } else {
      status_.reason = Reason::kNone;
      return;
    }
  }

  status_.mode = Mode::kReady;
  if (latched_reason_ != Reason::kNone) {
    status_.reason = latched_reason_;
  } else if (!streams_fresh(now_s)) {
    status_.reason = Reason::kCommandTimeout;
  } else {
    status_.reason = Reason::kWaitEnableEdge;
  }
}

void DbwGateway::activate() {
  status_.mode = Mode::kActive;
  status_.reason = Reason::kNone;
  latched_reason_ = Reason::kNone;
  ++status_.activations;
}

void DbwGateway::deactivate(double now_s, Reason latched) {
  const ForkliftState& s = model_.state();
  status_.mode = Mode::kReady;
  status_.reason = latched != Reason::kNone ? latched : Reason::kWaitEnableEdge;
  status_.enable_armed = false;
  latched_reason_ = latched;
  status_.stop_started_s = now_s;
  status_.stop_start_speed_mps = s.speed_mps;
  status_.stop_start_odometer_m = s.odometer_m;
  status_.standstill_s = s.speed_mps == 0.0 ? now_s : kNan;
}

bool DbwGateway::streams_fresh(double now_s) const {
  return oldest_command_age(now_s) + kTimeEpsilon < params_.command_timeout_s;
}

double DbwGateway::oldest_command_age(double now_s) const {
  double oldest = now_s;
  for (const double t : status_.last_valid_s) oldest = std::min(oldest, t);
  return now_s - oldest;  // +infinity while a stream was never seen
}

void DbwGateway::choose_inputs() {
  const ForkliftState& s = model_.state();
  ActuatorInputs in;
  // Holding means aiming at where the actuator already is.
  in.steering_angle_rad = s.steering_angle_rad;
  in.tilt_rad = s.tilt_rad;
  in.lift_velocity_mps = 0.0;

  if (status_.mode == Mode::kActive) {
    const vehicle::DriveCommand& drive = status_.drive;
    in.enabled = drive.enable;
    in.speed_mps = signed_speed(drive);
    in.brake = drive.brake_ratio;
    if (status_.steering.enable) in.steering_angle_rad = status_.steering.angle_rad;
    if (status_.mast.enable) {
      in.lift_velocity_mps = status_.mast.lift_velocity_mps;
      in.tilt_rad = status_.mast.tilt_angle_rad;
    }
  } else {
    // Traction off: the model's controlled stop. An e-stop is a full service-brake stop.
    in.enabled = false;
    in.brake = status_.estop ? 1.0 : 0.0;
  }
  status_.applied = in;
  status_.braking = (!in.enabled || in.brake > 0.0) && s.speed_mps != 0.0;
}

void DbwGateway::send_feedback(double now_s) {
  for (Feedback& f : feedback_) {
    if (now_s + kTimeEpsilon < f.next_due_s) continue;
    const hal::CanFrame frame = feedback_frame(f.id, f.counter.next());
    if (bus_.send(frame).ok()) {
      ++status_.frames_sent;
    } else {
      ++status_.send_failures;
    }
    f.next_due_s += f.period_s;
    // After a stall, resume the cadence from now instead of sending a burst of stale reports.
    if (f.next_due_s <= now_s) f.next_due_s = now_s + f.period_s;
  }
}

hal::CanFrame DbwGateway::feedback_frame(std::uint32_t id, std::uint8_t counter) const {
  const ForkliftState& s = model_.state();
  switch (id) {
    case vehicle::WheelReport::kId: {
      vehicle::WheelReport m;
      m.speed_mps = s.speed_mps;
      // Two's-complement wrap: the DBC's free-running 32-bit count.
      m.encoder_ticks = static_cast<std::uint32_t>(s.encoder_count);
      return vehicle::encode(m, counter);
    }
    case vehicle::SteeringReport::kId: {
      vehicle::SteeringReport m;
      m.angle_rad = s.steering_angle_rad;
      m.commanded_angle_rad = status_.steering.angle_rad;
      return vehicle::encode(m, counter);
    }
    case vehicle::YawRateReport::kId: {
      vehicle::YawRateReport m;
      m.yaw_rate_radps = s.measured_yaw_rate_radps;
      return vehicle::encode(m, counter);
    }
    case vehicle::MastReport::kId: {
      vehicle::MastReport m;
      m.height_m = s.mast_height_m;
      m.tilt_angle_rad = s.tilt_rad;
      m.lift_velocity_mps = s.lift_velocity_mps;
      return vehicle::encode(m, counter);
    }
    default:
      break;
  }
  vehicle::SystemState m;
  m.mode = status_.mode;
  m.estop = status_.estop;
  m.override_active = status_.override_active;
  m.override_latched = status_.override_latched;
  m.reason = status_.reason;
  m.last_command_age_s = std::min(status_.last_command_age_s, kAgeSaturation_s);
  return vehicle::encode(m, counter);
}

}  // namespace forklift::sim
