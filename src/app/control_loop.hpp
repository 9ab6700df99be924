#pragma once
// What forkliftd does every cycle on the loop thread, as one step function with explicit time:
// read the vehicle link, take queued operator commands, update odometry, let the safety
// supervisor turn the request into the command frames, send them, publish the status. No
// allocation, no locks, no formatting: logs go out as plain events.
#include <atomic>
#include <cstdint>

#include "app/autonomy.hpp"
#include "app/lidar_set.hpp"
#include "app/loop_recording.hpp"
#include "control/approach_planner.hpp"
#include "control/bench_commander.hpp"
#include "core/event_log.hpp"
#include "estimation/odometry.hpp"
#include "estimation/pose_history.hpp"
#include "estop/estop_input.hpp"
#include "estop/safety_outputs.hpp"
#include "hal/utility/spsc_ring.hpp"
#include "hal/utility/triple_buffer.hpp"
#include "mast_sensor/poller.hpp"
#include "mission/mission.hpp"
#include "safety/supervisor.hpp"
#include "vehicle/bus_off_policy.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::app {

struct ControlLoopParams {
  control::BenchLimits limits{};
  safety::Limits safety_limits{};
  safety::Timeouts safety_timeouts{};
  double wheelbase_m = 1.6;
  double heel_offset_m = 0.45;  // drive axle centre to tine heel, along +x
  // Odometry from the encoder and the gyro when the truck reports them (its wheelbase and heel
  // offset are the two above).
  double encoder_counts_per_m = 1000.0;
  bool use_gyro = true;
  // Where the three LIDARs are on the carriage, as calibrated: detections are placed with these.
  std::array<geometry::Mount, kMaxLidars> mounts{};
  mission::MissionConfig mission{};
  // Where the truck stands in the site frame when the loop starts (the tine heel): odometry
  // starts there.
  geometry::Pose2 initial_pose{};
  double shutdown_timeout_s = 5.0;  // longest wait for standstill when shutting down
  double horn_s = 0.5;              // the horn sounds this long when the truck becomes engaged
  vehicle::BusOffPolicyConfig bus_off{};
};

// Autonomy's share of the loop's parameters (replay builds the same autonomy from them).
AutonomyParams autonomy_params(const ControlLoopParams& params);

// The safety devices the loop reads and drives every tick; each may be absent (nullptr). Without
// an e-stop input the truck's own chain is the only e-stop; without the mast sensor the mast is
// judged from the truck's CAN feedback alone. Everything here must outlive the loop.
struct SafetyIo {
  estop::EstopInput* estop = nullptr;
  estop::EnableRelay* relay = nullptr;
  estop::OutputLine* beacon = nullptr;
  estop::OutputLine* horn = nullptr;
  mast_sensor::MastSensorPoller* mast_sensor = nullptr;  // present = required by the supervisor
};

// What the loop saw of the safety devices this tick (plain data, part of the status).
struct SafetyIoStatus {
  bool estop_configured = false;
  estop::EstopStatus estop{};
  bool relay_configured = false;
  bool relay_line = false;  // the level on the relay line now (toggles in pulsed mode)
  std::uint64_t relay_write_errors = 0;
  bool relay_failed = false;  // the last relay write failed: treated as an open e-stop chain
  bool beacon_configured = false;
  bool horn_configured = false;
  bool horn = false;
  std::uint64_t output_write_errors = 0;  // beacon and horn
  bool mast_sensor_configured = false;
  mast_sensor::MastSensorSample mast_sensor{};
  double mast_sensor_age_s = -1.0;  // age of the last good reading; < 0 = never one
  bool mast_sensor_fresh = false;   // a healthy reading no older than the supervisor's limit
};

enum class LoopPhase : std::uint8_t { kRunning, kStopping, kStopped };
const char* to_string(LoopPhase phase);

// A mission directive from the command server.
struct MissionCommand {
  enum class Kind : std::uint8_t { kStart, kAbort };
  Kind kind = Kind::kAbort;
  mission::Directive directive{};
};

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
  double safety_since_s = 0.0;  // loop time the safety state last changed
  SafetyIoStatus io{};
  std::uint64_t clamped = 0;
  std::uint64_t late_cycles = 0;
  bool enable_sent = false;
  vehicle::CommandSet sent{};  // the commands given to the link this tick
  vehicle::VehicleFeedback feedback{};
  vehicle::LinkHealth health{};
  hal::CanBusStats bus{};
  bool bus_off_held = false;  // what the supervisor sees (BusOffPolicy), not the controller
  std::uint64_t bus_off_episodes = 0;
  bool bus_off_flapping = false;
  estimation::Pose2 odometry{};
  double odometry_distance_m = 0.0;
  Eigen::Matrix3d odometry_covariance = Eigen::Matrix3d::Zero();
  double gyro_bias_radps = 0.0;
  mission::MissionStatus mission{};
  bool mission_active = false;
  std::uint64_t pallet_detections = 0;  // single-scan detections placed in the site frame
  std::uint64_t bed_detections = 0;
  // Tine scans searched without a detection, and the newest one's reason, face width and slots
  // (the classifier's rejection, when it got that far): what a campaign trace shows.
  std::uint64_t pallet_misses = 0;
  const char* last_pallet_miss = "";
  perception::Rejection last_pallet_rejection{};
  perception::PalletFeatures last_pallet_miss_features{};
  std::uint64_t unplaced_detections = 0;  // no pose in the history for their capture time
  geometry::Mount tine_mount{};           // as the loop places detections now
  control::Setpoint setpoint{};
  double jog_remaining_s = 0.0;
  std::uint64_t operator_commands = 0;
  std::uint64_t commands_dropped = 0;  // operator commands refused because the queue was full
  std::array<LidarLoopState, kMaxLidars> lidars{};
};

class ControlLoop {
 public:
  // `lidars` may be null (no LIDAR configured), `planner` too (missions then fail to plan); both
  // must outlive the loop otherwise.
  ControlLoop(vehicle::VehicleLink& link, const ControlLoopParams& params, core::EventLog& log,
              LidarFeed* lidars = nullptr, const SafetyIo& io = {},
              control::PlannerPort* planner = nullptr);

  // Before the first step: every tick, mission call and operator command goes to `recorder`
  // from then on (it must outlive the loop).
  void record_to(LoopRecorderPort* recorder) { recorder_ = recorder; }

  // Loop thread. `late`: this cycle missed its deadline (the executor skipped ahead).
  void step(double now_s, std::uint64_t cycle, bool late = false);

  // Command-server thread (the only producer). False when the queue is full.
  bool push_command(const control::OperatorCommand& command);
  bool push_mission(const MissionCommand& command);
  // Test-only fault: the mission stops being stepped (its last output held), as a hung mission
  // would; the supervisor must stop the truck on the missing heartbeat.
  void stall_mission(bool stalled) { mission_stalled_.store(stalled, std::memory_order_relaxed); }
  // Any thread: bring the truck to a controlled stop, disable it, then report stopped().
  void request_shutdown() { shutdown_requested_.store(true, std::memory_order_release); }
  [[nodiscard]] bool stopped() const { return stopped_.load(std::memory_order_acquire); }
  // The status reader side (one reader thread).
  const LoopStatus& read_status() { return status_.read(); }

 private:
  void take_commands(double now_s, std::uint64_t cycle, bool& reset);
  void abort_mission(double now_s, std::uint64_t cycle, const char* why);
  void log_mission(double now_s);
  void record_cycle(double now_s, std::uint64_t cycle, bool late,
                    const vehicle::VehicleFeedback& fb,
                    std::span<const perception::PerceptionEvent> events,
                    const MissionTickInputs& mi, bool stepped, const safety::Output& out,
                    const vehicle::CommandSet& commands);
  void log_transitions(double now_s, const safety::Output& out);
  // Reads the e-stop input and the mast sensor into the supervisor's inputs.
  void read_safety_inputs(double now_s, safety::Inputs& in);
  // Drives the relay, beacon and horn from the supervisor's verdict.
  void write_safety_outputs(double now_s, const safety::Output& out, bool stopped);

  vehicle::VehicleLink& link_;
  LidarFeed* lidars_;
  SafetyIo io_;
  SafetyIoStatus io_status_;
  ControlLoopParams params_;
  core::EventLog& log_;
  control::BenchCommander bench_;
  Autonomy autonomy_;
  control::PlannerPort* planner_;
  LoopRecorderPort* recorder_ = nullptr;
  safety::Supervisor supervisor_;
  vehicle::BusOffPolicy bus_off_;
  hal::SpscRing<control::OperatorCommand, 64> commands_;
  hal::SpscRing<MissionCommand, 16> missions_;
  std::atomic<bool> mission_stalled_{false};
  mission::MissionOutputs mission_out_{};
  bool safety_normal_ = false;
  mission::State last_mission_state_ = mission::State::kIdle;
  CycleRecord record_{};  // built in place: a few kilobytes, not on the loop's stack
  hal::TripleBuffer<LoopStatus> status_;
  std::atomic<bool> shutdown_requested_{false};
  std::atomic<bool> stopped_{false};

  double shutdown_started_s_ = 0.0;
  int disable_cycles_left_ = 0;
  LoopPhase phase_ = LoopPhase::kRunning;
  safety::State last_state_ = safety::State::kLatched;
  safety::Reason last_reason_ = safety::Reason::kStartup;
  double state_since_s_ = 0.0;
  bool last_estop_pressed_ = true;
  bool was_engaged_ = false;
  double horn_until_s_ = 0.0;
  vehicle::Mode last_mode_ = vehicle::Mode::kManual;
  std::uint64_t operator_commands_ = 0;
  std::uint64_t late_cycles_ = 0;
  std::uint64_t last_rejected_ = 0;
  double last_reject_log_s_ = 0.0;
  std::uint64_t last_can_warnings_ = 0;
  double last_can_warning_log_s_ = 0.0;
};

}  // namespace forklift::app
