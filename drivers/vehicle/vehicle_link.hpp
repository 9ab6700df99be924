#pragma once
// The daemon's end of the drive-by-wire link on one CanBus: drains and validates feedback frames
// (CRC, length, range, rolling counter per id) into the latest value of each report, and sends a
// full command set with its own rolling counters. Malformed frames are counted by kind, never
// acted on. Allocation-free: runs on the loop thread.
#include <cstdint>

#include "hal/can_bus.hpp"
#include "hal/result.hpp"
#include "vehicle/codec.hpp"
#include "vehicle/messages.hpp"

namespace forklift::vehicle {

// Latest accepted report of each kind; *_rx_s is its host receive time (0 = never received).
struct VehicleFeedback {
  WheelReport wheel{};
  SteeringReport steering{};
  YawRateReport yaw{};
  MastReport mast{};
  SystemState system{};
  double wheel_rx_s = 0.0;
  double steering_rx_s = 0.0;
  double yaw_rx_s = 0.0;
  double mast_rx_s = 0.0;
  double system_rx_s = 0.0;
};

struct LinkHealth {
  std::uint64_t rx_frames = 0;  // everything received, valid or not
  std::uint64_t accepted = 0;   // feedback frames that updated the latest values
  std::uint64_t bad_crc = 0;
  std::uint64_t wrong_length = 0;
  std::uint64_t out_of_range = 0;
  std::uint64_t unknown_id = 0;
  std::uint64_t repeated_counter = 0;     // stale or replayed: rejected
  std::uint64_t lost_frames = 0;          // counter jumps: frames that never arrived
  std::uint64_t foreign_commands = 0;     // command frames from another sender on the bus
  std::uint64_t bus_errors = 0;           // controller error events, all kinds
  std::uint64_t controller_problems = 0;  // error passive / warning: the bus still works
  std::uint64_t tx_timeouts = 0;
  std::uint64_t tx_failed = 0;  // command frames the bus refused (dropped / bus-off)
  bool bus_off = false;
  // Sum of the rejections above: a change tells the loop "malformed data seen".
  [[nodiscard]] std::uint64_t rejected() const {
    return bad_crc + wrong_length + out_of_range + unknown_id + repeated_counter;
  }
};

// What the loop sends every cycle.
struct CommandSet {
  ControllerHeartbeat heartbeat{};
  SteeringCommand steering{};
  DriveCommand drive{};
  MastCommand mast{};
};

class VehicleLink {
 public:
  explicit VehicleLink(hal::CanBus& bus) : bus_(bus) {}

  // Drains every frame and event waiting on the bus. now_s stamps frames the bus did not stamp.
  void poll(double now_s);
  // Encodes and sends the four command frames, each with its next rolling counter. Returns the
  // first error (the other frames are still tried: a refused steering frame must not stop the
  // brake request from going out).
  Result<void> send(const CommandSet& commands);

  [[nodiscard]] const VehicleFeedback& feedback() const { return feedback_; }
  [[nodiscard]] const LinkHealth& health() const { return health_; }
  [[nodiscard]] hal::CanBusStats bus_stats() const { return bus_.stats(); }

 private:
  void accept(const hal::CanFrame& frame, double now_s);

  hal::CanBus& bus_;
  VehicleFeedback feedback_{};
  LinkHealth health_{};
  CounterTracker counters_{};
  RollingCounter heartbeat_counter_{};
  RollingCounter steering_counter_{};
  RollingCounter drive_counter_{};
  RollingCounter mast_counter_{};
};

}  // namespace forklift::vehicle
