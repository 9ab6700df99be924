#pragma once
// The drive-by-wire messages as plain structs, one per frame of forklift.dbc. Units are in the
// field names; angles follow CONTRACTS.md (radians, right-handed, REP 103). The codec (codec.hpp)
// turns them into frames and back; docs/vehicle-protocol.md describes the behaviour behind the
// bits.
//
// Every struct carries `counter` (the 4-bit rolling counter the frame arrived with; encode() takes
// the counter to send as an argument and ignores this field) and `stamp_s` (the frame's receive
// time, host monotonic seconds; 0 for messages built to send).
#include <cstdint>
#include <variant>

namespace forklift::vehicle {

// ---- Commands: FORKLIFTD -> TRUCK, 100 Hz each ------------------------------------------------

// Rear-wheel steering angle. Positive turns the truck counter-clockwise (left) when driving
// forward.
struct SteeringCommand {
  static constexpr std::uint32_t kId = 0x100;
  bool enable = false;
  bool clear = false;
  double angle_rad = 0.0;  // [-1.6, 1.6], 0.0001 rad resolution
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

enum class Direction : std::uint8_t { kNeutral = 0, kForward = 1, kReverse = 2 };

// Traction: a speed magnitude, a direction and a service-brake request.
struct DriveCommand {
  static constexpr std::uint32_t kId = 0x101;
  bool enable = false;
  bool clear = false;
  Direction direction = Direction::kNeutral;
  double speed_mps = 0.0;    // magnitude, [0, 5], 0.001 m/s resolution
  double brake_ratio = 0.0;  // 0 = released, 1 = full service brake, 0.004 resolution
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

// Mast: lift velocity (positive raises the carriage) and a tilt target angle about the vehicle y
// axis (right-handed: positive tilts the mast top forward, tine tips down).
struct MastCommand {
  static constexpr std::uint32_t kId = 0x102;
  bool enable = false;
  bool clear = false;
  double lift_velocity_mps = 0.0;  // [-0.6, 0.6], 0.001 m/s resolution
  double tilt_angle_rad = 0.0;     // target, [-0.2, 0.1], 0.0001 rad resolution
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

enum class ControllerState : std::uint8_t {
  kStarting = 0,
  kRunning = 1,
  kStopping = 2,
  kFault = 3
};

// The controller's heartbeat. Its `enable` is the master enable: the truck goes ACTIVE only on its
// 0 -> 1 edge while it reports READY. Its `clear` clears latched conditions (override, timeout).
struct ControllerHeartbeat {
  static constexpr std::uint32_t kId = 0x103;
  bool enable = false;
  bool clear = false;
  ControllerState state = ControllerState::kStarting;
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

// ---- Feedback: TRUCK -> FORKLIFTD --------------------------------------------------------------

// Drive wheel, 100 Hz. Signed speed: positive forward.
struct WheelReport {
  static constexpr std::uint32_t kId = 0x200;
  double speed_mps = 0.0;           // [-10, 10], 0.001 m/s resolution
  std::uint32_t encoder_ticks = 0;  // free-running count, wraps at 2^32
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

// Steering, 100 Hz: the measured angle and an echo of the last accepted command.
struct SteeringReport {
  static constexpr std::uint32_t kId = 0x201;
  double angle_rad = 0.0;            // measured, [-1.7, 1.7]
  double commanded_angle_rad = 0.0;  // echo, [-1.6, 1.6]
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

// Yaw rate of the chassis, 100 Hz. Positive counter-clockwise seen from above.
struct YawRateReport {
  static constexpr std::uint32_t kId = 0x202;
  double yaw_rate_radps = 0.0;  // [-3.2, 3.2], 0.0001 rad/s resolution
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

// Mast, 50 Hz.
struct MastReport {
  static constexpr std::uint32_t kId = 0x210;
  double height_m = 0.0;           // tine top above the ground, [0, 8], 1 mm resolution
  double tilt_angle_rad = 0.0;     // measured, same sign as MastCommand, [-0.3, 0.3]
  double lift_velocity_mps = 0.0;  // measured, [-1, 1]
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

enum class Mode : std::uint8_t {
  kManual = 0,  // the operator drives (key switch, override latched, e-stop): commands ignored
  kReady = 1,   // autonomous mode possible, waiting for the enable edge
  kActive = 2,  // following commands
  kFault = 3,   // truck-side fault; needs clear after the cause is gone
};

// Why the truck is not ACTIVE (kNone while ACTIVE). See docs/vehicle-protocol.md.
enum class Reason : std::uint8_t {
  kNone = 0,
  kWaitEnableEdge = 1,   // READY, enable has not gone 0 -> 1 since
  kCommandTimeout = 2,   // no valid command for 100 ms (latched until the next enable edge)
  kBadCrc = 3,           // command frames failed their CRC
  kBadCounter = 4,       // command frames repeated or skipped counters
  kEstop = 5,            // an emergency stop is pressed
  kOverrideActive = 6,   // the operator is using a control now
  kOverrideLatched = 7,  // the operator used a control; needs clear
  kManualMode = 8,       // key switch in manual
  kActuatorFault = 9,    // steering, traction or hydraulics reported a fault
};
inline constexpr std::uint8_t kReasonMax = 9;

// System state, 20 Hz.
struct SystemState {
  static constexpr std::uint32_t kId = 0x220;
  Mode mode = Mode::kManual;
  bool estop = false;
  bool override_active = false;
  bool override_latched = false;
  Reason reason = Reason::kWaitEnableEdge;
  double last_command_age_s = 0.0;  // age of the last valid command, 1 ms resolution, saturates
                                    // at 65.535 s (= none seen)
  std::uint8_t counter = 0;
  double stamp_s = 0.0;
};

using Message = std::variant<SteeringCommand, DriveCommand, MastCommand, ControllerHeartbeat,
                             WheelReport, SteeringReport, YawRateReport, MastReport, SystemState>;

const char* to_string(Direction direction);
const char* to_string(ControllerState state);
const char* to_string(Mode mode);
const char* to_string(Reason reason);

}  // namespace forklift::vehicle
