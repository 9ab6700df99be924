#pragma once
// The simulated truck's drive-by-wire gateway: the truck side of drivers/vehicle/forklift.dbc on a
// hal::CanBus. Each step it drains the command frames, validates them (CRC, length, range, rolling
// counter per id), runs the mode machine (MANUAL / READY / ACTIVE / FAULT, the enable edge, the
// 100 ms command timeout, e-stop and operator override), applies the accepted commands to the
// ForkliftModel, advances the model to the step's time and sends the feedback frames at their DBC
// cycle times. Allocation-free per step; docs/sim-truck.md describes the rules.
//
// Threading: step() and status() belong to the thread that steps the truck. The fault-injection
// inputs (e-stop, override, manual key, actuator fault) are atomics and may be set from any thread.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "hal/can_bus.hpp"
#include "sim/forklift_model.hpp"
#include "vehicle/codec.hpp"
#include "vehicle/messages.hpp"

namespace forklift::sim {

struct DbwGatewayParams {
  // Every command stream (steering, drive, mast, heartbeat) must have delivered a valid frame
  // within this time, or an ACTIVE truck drops to READY and stops (reason COMMAND_TIMEOUT).
  double command_timeout_s = 0.1;
  // Leaky count of rejected command frames (+1 per rejection, -1 per accepted frame, floor 0);
  // reaching the limit drops an ACTIVE truck to READY with reason BAD_CRC or BAD_COUNTER.
  std::uint32_t invalid_frame_limit = 5;
  // Bound on the frames one step drains; the rest wait for the next step.
  std::size_t max_frames_per_step = 64;
};

// The four command streams of the DBC, in id order (0x100 .. 0x103).
enum class CommandStream : std::uint8_t { kSteering = 0, kDrive = 1, kMast = 2, kHeartbeat = 3 };
inline constexpr std::size_t kCommandStreams = 4;

struct DbwGatewayStatus {
  double now_s = 0.0;  // time of the last step
  vehicle::Mode mode = vehicle::Mode::kReady;
  vehicle::Reason reason = vehicle::Reason::kCommandTimeout;

  // Inputs and latches.
  bool estop = false;
  bool override_active = false;
  bool override_latched = false;
  bool manual_mode = false;
  bool actuator_fault = false;  // the injected fault is present now
  bool fault_latched = false;   // a fault happened; needs clear once gone
  bool enable_armed = false;    // heartbeat enable = 0 seen while READY: a 1 now activates

  // Command freshness. Never-seen streams have last_valid_s = -infinity.
  std::array<double, kCommandStreams> last_valid_s{};
  double last_command_age_s = 0.0;  // age of the oldest stream (what the timeout watches)

  // The last stop: the moment the truck left ACTIVE (brake applied), its speed and odometer then,
  // and the moment it stood still. NaN until the first stop.
  double stop_started_s = 0.0;
  double stop_start_speed_mps = 0.0;
  double stop_start_odometer_m = 0.0;
  double standstill_s = 0.0;
  bool braking = false;  // the model is decelerating on the brake or the controlled stop

  // Frame accounting.
  std::uint64_t events_received = 0;  // frames and error events taken from the bus
  std::uint64_t commands_accepted = 0;
  std::uint64_t rejected_bad_crc = 0;
  std::uint64_t rejected_repeated_counter = 0;
  std::uint64_t rejected_malformed = 0;  // command ids with a wrong length or out-of-range value
  std::uint64_t ignored_frames = 0;      // ids that are not commands (unknown or feedback)
  std::uint64_t lost_frames = 0;         // counter jumps: command frames that never arrived
  std::uint64_t bus_errors = 0;
  std::uint64_t receive_errors = 0;  // receive() itself failed
  std::uint64_t frames_sent = 0;
  std::uint64_t send_failures = 0;
  std::uint32_t invalid_score = 0;
  std::uint64_t activations = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t invalid_trips = 0;  // ACTIVE dropped by the leaky count
  bool filters_installed = false;

  // The last accepted command of each stream and what is applied to the model now.
  vehicle::SteeringCommand steering{};
  vehicle::DriveCommand drive{};
  vehicle::MastCommand mast{};
  vehicle::ControllerHeartbeat heartbeat{};
  ActuatorInputs applied{};
};

class DbwGateway {
 public:
  // The bus and the model must outlive the gateway. Installs receive filters for the command ids
  // (frames with other ids are still ignored in software when the bus cannot filter).
  DbwGateway(hal::CanBus& bus, const DbwGatewayParams& params, ForkliftModel& model);
  DbwGateway(const DbwGateway&) = delete;
  DbwGateway& operator=(const DbwGateway&) = delete;

  // One cycle at time now_s (seconds, monotonic; the first call only sets the time base): advance
  // the model by now_s - previous now_s under the inputs chosen last cycle, take the frames
  // received since, decide the mode and the inputs for the next interval, send the feedback frames
  // that are due. Call at 100 Hz or faster (the fastest DBC cycle is 10 ms).
  void step(double now_s);

  [[nodiscard]] const DbwGatewayStatus& status() const { return status_; }
  [[nodiscard]] const ForkliftModel& model() const { return model_; }
  [[nodiscard]] const DbwGatewayParams& params() const { return params_; }

  // Fault injection; effective at the next step.
  void set_estop(bool pressed) { estop_.store(pressed, std::memory_order_relaxed); }
  void set_operator_override(bool active) { override_.store(active, std::memory_order_relaxed); }
  void set_manual_mode(bool manual) { manual_.store(manual, std::memory_order_relaxed); }
  void set_actuator_fault(bool fault) { fault_.store(fault, std::memory_order_relaxed); }

 private:
  struct Feedback {
    std::uint32_t id = 0;
    double period_s = 0.0;
    double next_due_s = 0.0;
    vehicle::RollingCounter counter{};
  };

  void drain(double now_s);
  void accept(const hal::CanFrame& frame, double now_s);
  void accept_heartbeat(const vehicle::ControllerHeartbeat& heartbeat, double now_s);
  void reject(vehicle::Reason reason);
  void clear_latches();
  void update_mode(double now_s);
  void activate();
  void deactivate(double now_s, vehicle::Reason latched);
  [[nodiscard]] bool streams_fresh(double now_s) const;
  [[nodiscard]] double oldest_command_age(double now_s) const;
  void choose_inputs();
  void send_feedback(double now_s);
  [[nodiscard]] hal::CanFrame feedback_frame(std::uint32_t id, std::uint8_t counter) const;

  hal::CanBus& bus_;
  DbwGatewayParams params_;
  ForkliftModel& model_;
  DbwGatewayStatus status_{};
  std::array<vehicle::CounterCheck, kCommandStreams> counters_{};
  std::array<Feedback, 5> feedback_{};
  vehicle::Reason latched_reason_ = vehicle::Reason::kNone;
  vehicle::Reason last_invalid_reason_ = vehicle::Reason::kBadCrc;
  bool started_ = false;
  double previous_now_s_ = 0.0;

  std::atomic<bool> estop_{false};
  std::atomic<bool> override_{false};
  std::atomic<bool> manual_{false};
  std::atomic<bool> fault_{false};
};

}  // namespace forklift::sim
