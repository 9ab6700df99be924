#pragma once
// What forkliftd does every cycle on the loop thread, as one step function with explicit time:
// read the vehicle link, take queued operator commands, update odometry, decide the setpoint and
// the enable bit, guard it (feedback freshness, shutdown), send the command frames, publish the
// status. No allocation, no locks, no formatting: logs go out as plain events.
#include <atomic>
#include <cstdint>

#include "control/bench_commander.hpp"
#include "core/event_log.hpp"
#include "core/spsc_ring.hpp"
#include "core/triple_buffer.hpp"
#include "estimation/odometry.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::app {

struct ControlLoopParams {
  control::BenchLimits limits{};
  double wheelbase_m = 1.6;
  double heel_offset_m = 0.45;      // drive axle centre to tine heel, along +x
  double feedback_timeout_s = 0.1;  // no wheel or system-state report this long -> stop
  double startup_grace_s = 1.0;     // time allowed for the first feedback after start
  double shutdown_timeout_s = 5.0;  // longest wait for standstill when shutting down
  double standstill_mps = 0.01;
};

enum class LoopPhase : std::uint8_t { kRunning, kStopping, kStopped };
const char* to_string(LoopPhase phase);

// Why the loop is holding the truck still (kNone = it follows the operator's commands).
enum class HoldReason : std::uint8_t {
  kNone,
  kNoFeedbackYet,
  kFeedbackLost,   // a report went stale: controlled stop, re-engage needs a new command
  kTruckNotReady,  // the truck is not READY/ACTIVE (manual, fault, e-stop, override)
  kTruckDropped,   // the truck left ACTIVE on its own (timeout, fault): needs a new command
  kOperatorStop,
  kShutdown,
};
const char* to_string(HoldReason reason);

// The loop's latest state, published every cycle for the status command. Plain data.
struct LoopStatus {
  double stamp_s = 0.0;
  std::uint64_t cycle = 0;
  LoopPhase phase = LoopPhase::kRunning;
  HoldReason hold = HoldReason::kNoFeedbackYet;
  bool engage_wanted = false;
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
};

class ControlLoop {
 public:
  ControlLoop(vehicle::VehicleLink& link, const ControlLoopParams& params, core::EventLog& log);

  // Loop thread.
  void step(double now_s, std::uint64_t cycle);

  // Command-server thread (the only producer). False when the queue is full.
  bool push_command(const control::OperatorCommand& command);
  // Any thread: bring the truck to a controlled stop, disable it, then report stopped().
  void request_shutdown() { shutdown_requested_.store(true, std::memory_order_release); }
  [[nodiscard]] bool stopped() const { return stopped_.load(std::memory_order_acquire); }
  // The status reader side (one reader thread).
  const LoopStatus& read_status() { return status_.read(); }

 private:
  void take_commands(double now_s);
  void watch_truck(double now_s);
  vehicle::CommandSet build_commands(double now_s, const control::Setpoint& setpoint);
  void hold(HoldReason reason, double now_s);

  vehicle::VehicleLink& link_;
  ControlLoopParams params_;
  core::EventLog& log_;
  control::BenchCommander bench_;
  estimation::Odometry odometry_;
  core::SpscRing<control::OperatorCommand, 64> commands_;
  core::TripleBuffer<LoopStatus> status_;
  std::atomic<bool> shutdown_requested_{false};
  std::atomic<bool> stopped_{false};

  double start_s_ = -1.0;
  double last_wheel_rx_s_ = 0.0;
  double standstill_since_s_ = -1.0;
  double shutdown_started_s_ = 0.0;
  double edge_s_ = 0.0;
  int disable_cycles_left_ = 0;
  LoopPhase phase_ = LoopPhase::kRunning;
  HoldReason hold_ = HoldReason::kNoFeedbackYet;
  bool engage_wanted_ = true;  // the daemon engages at start; after a drop only a command does
  bool enable_sent_ = false;
  vehicle::Mode last_mode_ = vehicle::Mode::kManual;
  std::uint64_t operator_commands_ = 0;
  std::uint64_t last_rejected_ = 0;
};

}  // namespace forklift::app
