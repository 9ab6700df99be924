#pragma once
// The safety supervisor: the only code that turns a motion request into the vehicle commands that
// go on the bus. Small, pure and stepped with explicit time, so every decision can be tested on
// virtual time. Every tick it
//   1. checks the freshness of each input it depends on (vehicle feedback, the LIDARs the current
//      mode needs, the command source's heartbeat, the mast sensor, the loop's own timing);
//   2. watches the e-stop input and what the truck reports (e-stop, override, faults, bus-off);
//   3. on any fault: a controlled stop (speed ramped to zero at stop_decel, then the brake held,
//      the mast kept still), the reason reported, and motion refused until an explicit reset with
//      every cause gone; the truck then needs a fresh enable edge;
//   4. otherwise clamps the request to the limits of the mode: speed, acceleration, steering angle
//      and rate, mast range and rates, no mast motion above a speed, no driving with a raised load.
// docs/safety.md lists every input, limit, reaction and time bound.
#include <array>
#include <cstdint>

#include "vehicle/messages.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::safety {

// Why the supervisor is stopping or refusing motion. kNone = healthy.
enum class Reason : std::uint8_t {
  kNone,
  kStartup,            // no vehicle feedback yet
  kFeedbackLost,       // wheel or system-state reports stale
  kLidarLost,          // a LIDAR the mode needs is stale
  kCommandSourceLost,  // the command source stopped its heartbeat
  kLoopOverruns,       // too many late cycles in the recent window
  kEstop,              // the e-stop chain input (GPIO) is open
  kTruckEstop,         // the truck reports its own e-stop
  kOverride,           // the operator took a control (truck reports override)
  kTruckFault,         // the truck reports FAULT or MANUAL, or left ACTIVE on its own
  kBusOff,             // the CAN controller went bus-off
  kShutdown,           // the daemon is stopping
};
const char* to_string(Reason reason);

// Which set of speed limits applies (the mission chooses; bench commands use kTravel).
enum class SpeedMode : std::uint8_t { kTravel, kApproach, kInsertion };
inline constexpr std::size_t kSpeedModes = 3;
inline constexpr std::size_t kMaxLidars = 3;

struct Limits {
  std::array<double, kSpeedModes> max_speed_mps{1.5, 0.5, 0.2};  // travel, approach, insertion
  double max_accel_mps2 = 0.8;
  double max_decel_mps2 = 1.2;   // of the request when slowing on purpose
  double stop_decel_mps2 = 1.0;  // of the controlled stop
  double standstill_mps = 0.02;  // below this, a stop is complete: brake held
  double max_steer_rad = 1.22;
  double max_steer_rate_radps = 0.8;
  double min_height_m = 0.05;
  double max_height_m = 3.5;
  double max_lift_mps = 0.3;
  double min_tilt_rad = -0.17;
  double max_tilt_rad = 0.087;
  double max_tilt_rate_radps = 0.07;
  double mast_motion_max_speed_mps = 0.3;  // no lift or tilt while faster than this
  double travel_height_m = 0.5;            // with a load above this: no driving, but ...
  double raised_load_speed_mps = 0.2;      // ... creeping in insertion mode (onto, off a bed)
  double load_present_kg = 50.0;
  double crawl_speed_mps = 0.2;  // mast sensor lost: drive only this fast, load low
};

struct Timeouts {
  double feedback_s = 0.02;      // wheel report: two of its 10 ms periods
  double system_state_s = 0.1;   // system state: two of its 50 ms periods
  double startup_grace_s = 1.0;  // not used: waiting for the first feedback is never a fault
  double lidar_s = 0.075;        // three scan periods at 40 Hz
  double command_source_s = 0.2;
  double mast_sensor_s = 0.5;
  std::uint32_t late_cycles_window = 100;  // cycles
  std::uint32_t late_cycles_limit = 5;     // late cycles in the window that stop the truck
};

// One freshness-checked input: its last good time and whether the current mode needs it.
struct Freshness {
  bool required = false;
  double last_s = -1.0;  // < 0: never received
};

struct Inputs {
  double now_s = 0.0;
  bool cycle_late = false;  // this tick woke or finished late (loop timing)
  const vehicle::VehicleFeedback* feedback = nullptr;  // required
  bool bus_off = false;
  std::array<Freshness, kMaxLidars> lidars{};
  Freshness command_source{};
  Freshness mast_sensor{};       // required -> a stale sensor inhibits the mast, limits speed
  double load_mass_kg = 0.0;     // from the mast sensor
  bool estop_pressed = false;    // debounced e-stop chain input (fail-safe: unknown = pressed)
  bool reset_requested = false;  // forkliftctl reset (an edge: true for one tick)
  bool shutdown = false;
};

// What the command source asks for.
struct Request {
  bool engage = false;  // the source wants the truck enabled (the enable edge is made here)
  bool motion = false;  // false = stand still with the brake
  SpeedMode mode = SpeedMode::kTravel;
  double speed_mps = 0.0;  // signed
  double steer_rad = 0.0;
  double lift_mps = 0.0;
  double tilt_rad = 0.0;  // target
};

enum class State : std::uint8_t {
  kNormal,    // following the (clamped) request
  kStopping,  // controlled stop in progress
  kLatched,   // stopped; motion refused until reset
};
const char* to_string(State state);

struct Output {
  vehicle::CommandSet commands{};
  State state = State::kLatched;
  Reason reason = Reason::kStartup;  // the first cause of the current stop / latch
  bool relay_enable = false;         // autonomy-enable relay: only while healthy and engaged
  bool beacon = false;               // the truck may move autonomously
  bool mast_inhibited = false;
  bool speed_limited = false;  // the request was clamped this tick
};

class Supervisor {
 public:
  Supervisor(const Limits& limits, const Timeouts& timeouts);

  Output step(const Inputs& in, const Request& request);

  [[nodiscard]] State state() const { return state_; }
  [[nodiscard]] Reason reason() const { return reason_; }
  // Ticks whose request was clamped by a limit.
  [[nodiscard]] std::uint64_t clamped() const { return clamped_; }

  // Frame ids the daemon may transmit (the command frames of forklift.dbc).
  static bool transmit_allowed(std::uint32_t id);

 private:
  Reason check_faults(const Inputs& in);
  void fault(Reason reason);
  bool count_late(bool late);

  Limits limits_;
  Timeouts timeouts_;
  State state_ = State::kLatched;
  Reason reason_ = Reason::kStartup;
  double last_now_s_ = -1.0;
  double speed_cmd_ = 0.0;  // last commanded signed speed (ramps)
  double steer_cmd_ = 0.0;
  double tilt_cmd_ = 0.0;
  bool enable_sent_ = false;
  bool edge_pending_ = false;  // after a reset, the enable must go 0 before 1
  double edge_s_ = 0.0;
  bool was_active_ = false;
  std::array<std::uint8_t, 128> late_{};  // ring of the last window's late flags
  std::uint32_t late_index_ = 0;
  std::uint32_t late_count_ = 0;
  std::uint64_t clamped_ = 0;
};

}  // namespace forklift::safety
