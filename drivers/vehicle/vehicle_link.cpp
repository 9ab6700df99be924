#include "vehicle/vehicle_link.hpp"

#include <type_traits>

namespace forklift::vehicle {

void VehicleLink::poll(double now_s) {
  // Bounded: a babbling bus cannot hold the loop longer than this many frames per cycle.
  constexpr int kMaxPerPoll = 256;
  for (int i = 0; i < kMaxPerPoll; ++i) {
    auto event = bus_.receive();
    if (!event.ok() || !event->has_value()) return;
    const hal::CanEvent& ev = **event;
    if (ev.type == hal::CanEvent::Type::kError) {
      ++health_.bus_errors;
      if (ev.error.kind == hal::CanErrorKind::kBusOff) health_.bus_off = true;
      if (ev.error.kind == hal::CanErrorKind::kRestarted) health_.bus_off = false;
      // Error passive and TX timeouts are warnings: the bus still carries frames, and if too
      // few get through the feedback timeout stops the truck. They are counted and logged.
      if (ev.error.kind == hal::CanErrorKind::kControllerProblem) ++health_.controller_problems;
      if (ev.error.kind == hal::CanErrorKind::kTxTimeout) ++health_.tx_timeouts;
      continue;
    }
    ++health_.rx_frames;
    // A bus-off controller takes no part in the bus: receiving proves it is back, even when the
    // "restarted" error frame was lost (receive overflow).
    health_.bus_off = false;
    accept(ev.frame, now_s);
  }
}

void VehicleLink::accept(const hal::CanFrame& frame, double now_s) {
  auto decoded = decode(frame);
  if (!decoded.ok()) {
    switch (decode_fault(decoded.error())) {
      case DecodeFault::kBadCrc:
        ++health_.bad_crc;
        break;
      case DecodeFault::kWrongLength:
        ++health_.wrong_length;
        break;
      case DecodeFault::kOutOfRange:
        ++health_.out_of_range;
        break;
      case DecodeFault::kUnknownId:
      case DecodeFault::kNone:
        ++health_.unknown_id;
        break;
    }
    return;
  }
  const Message& message = *decoded;
  const std::uint32_t id = message_id(message);
  const CounterCheck* check = counters_.find(id);
  const std::uint64_t lost_before = check != nullptr ? check->lost_frames() : 0;
  const CounterVerdict verdict = counters_.check(id, message_counter(message));
  if (!accepted(verdict)) {
    ++health_.repeated_counter;
    return;
  }
  if (check != nullptr) health_.lost_frames += check->lost_frames() - lost_before;
  const double rx_s = frame.stamp_s > 0.0 ? frame.stamp_s : now_s;
  std::visit(
      [&](const auto& msg) {
        using T = std::decay_t<decltype(msg)>;
        if constexpr (std::is_same_v<T, WheelReport>) {
          feedback_.wheel = msg;
          feedback_.wheel_rx_s = rx_s;
        } else if constexpr (std::is_same_v<T, SteeringReport>) {
          feedback_.steering = msg;
          feedback_.steering_rx_s = rx_s;
        } else if constexpr (std::is_same_v<T, YawRateReport>) {
          feedback_.yaw = msg;
          feedback_.yaw_rx_s = rx_s;
        } else if constexpr (std::is_same_v<T, MastReport>) {
          feedback_.mast = msg;
          feedback_.mast_rx_s = rx_s;
        } else if constexpr (std::is_same_v<T, SystemState>) {
          feedback_.system = msg;
          feedback_.system_rx_s = rx_s;
        } else {
          ++health_.foreign_commands;
          return;
        }
        ++health_.accepted;
      },
      message);
}

Result<void> VehicleLink::send(const CommandSet& commands) {
  Result<void> first = ok();
  const auto put = [&](const hal::CanFrame& frame) {
    auto sent = bus_.send(frame);
    if (!sent.ok()) {
      ++health_.tx_failed;
      if (sent.error().code == ErrorCode::kBusOff) health_.bus_off = true;
      if (first.ok()) first = sent;
    }
  };
  put(encode(commands.heartbeat, heartbeat_counter_.next()));
  put(encode(commands.drive, drive_counter_.next()));
  put(encode(commands.steering, steering_counter_.next()));
  put(encode(commands.mast, mast_counter_.next()));
  return first;
}

}  // namespace forklift::vehicle
