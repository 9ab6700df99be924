#pragma once
// What forkliftd does every cycle on the loop thread, as one step function with explicit time:
// read the vehicle link, take queued operator commands, update odometry, let the safety
// supervisor turn the request into the command frames, send them, publish the status. No
// allocation, no locks, no formatting: logs go out as plain events.
#include <atomic>
#include <cstdint>

#include "app/lidar_set.hpp"
#include "control/bench_commander.hpp"
#include "core/event_log.hpp"
#include "core/spsc_ring.hpp"
#include "core/triple_buffer.hpp"
#include "estimation/odometry.hpp"
#include "safety/supervisor.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::app {

struct ControlLoopParams {
  control::BenchLimits limits{};
  safety::Limits safety_limits{};
  safety::Timeouts safety_timeouts{};
  double wheelbase_m = 1.6;
  double heel_offset_m = 0.45;      // drive axle centre to tine heel, along +x
  double shutdown_timeout_s = 5.0;  // longest wait for standstill when shutting down
};

enum class LoopPhase : std::uint8_t { kRunning, kStopping, kStopped };
const char* to_string(LoopPhase phase);

// The loop's latest state, published every cycle for the status command. Plain data.
struct LoopStatus {
  double stamp_s = 0.0;
  std::uint64_t cycle = 0;
  LoopPhase phase = LoopPhase::kRunning;
  safety::State safety_state = safety::State::kLatched;
  safety::Reason safety_reason = safety::Reason::kStartup;
  bool relay_enable = false;
  bool beacon = false;
  bool mast_inhibited = false;
  std::uint64_t clamped = 0;
  std::uint64_t late_cycles = 0;
  bool enable_sent = false;
  vehicle::VehicleFeedback feedback{};
  vehicle::LinkHealth health{};
  hal::CanBusStats bus{};
  estimation::Pose2 odometry{};
  double odometry_distance_m = 0.0;
  control::Setpoint setpoint{};
  double jog_remaining_s = 0.0;
  std::uint64_t operator_commands = 0;
  std::uint64_t commands_dropped = 0;  // operator commands refused because the queue was full
  std::array<LidarLoopState, kMaxLidars> lidars{};
};

class ControlLoop {
 public:
  // `lidars` may be null (no LIDAR configured); it must outlive the loop otherwise.
  ControlLoop(vehicle::VehicleLink& link, const ControlLoopParams& params, core::EventLog& log,
              LidarSet* lidars = nullptr);

  // Loop thread. `late`: this cycle missed its deadline (the executor skipped ahead).
  void step(double now_s, std::uint64_t cycle, bool late = false);

  // Command-server thread (the only producer). False when the queue is full.
  bool push_command(const control::OperatorCommand& command);
  // Any thread: bring the truck to a controlled stop, disable it, then report stopped().
  void request_shutdown() { shutdown_requested_.store(true, std::memory_order_release); }
  [[nodiscard]] bool stopped() const { return stopped_.load(std::memory_order_acquire); }
  // The status reader side (one reader thread).
  const LoopStatus& read_status() { return status_.read(); }

 private:
  void take_commands(double now_s, bool& reset);
  void log_transitions(double now_s, const safety::Output& out);

  vehicle::VehicleLink& link_;
  LidarSet* lidars_;
  ControlLoopParams params_;
  core::EventLog& log_;
  control::BenchCommander bench_;
  estimation::Odometry odometry_;
  safety::Supervisor supervisor_;
  core::SpscRing<control::OperatorCommand, 64> commands_;
  core::TripleBuffer<LoopStatus> status_;
  std::atomic<bool> shutdown_requested_{false};
  std::atomic<bool> stopped_{false};

  double last_wheel_rx_s_ = 0.0;
  double shutdown_started_s_ = 0.0;
  int disable_cycles_left_ = 0;
  LoopPhase phase_ = LoopPhase::kRunning;
  safety::State last_state_ = safety::State::kLatched;
  vehicle::Mode last_mode_ = vehicle::Mode::kManual;
  std::uint64_t operator_commands_ = 0;
  std::uint64_t late_cycles_ = 0;
  std::uint64_t last_rejected_ = 0;
  double last_reject_log_s_ = 0.0;
};

}  // namespace forklift::app
