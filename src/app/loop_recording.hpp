#pragma once
// What the loop and the perception stage hand a recording (forkliftd --record, docs/recording.md):
// plain records, copied into the recorder's rings on the producing thread and written out on the
// recorder's own. Each record holds what replay needs to re-run perception, the filters and the
// mission (app/replay.hpp) and the decisions it compares against.
#include <array>
#include <cstdint>

#include "app/lidar_set.hpp"
#include "control/approach_planner.hpp"
#include "control/bench_commander.hpp"
#include "mast_sensor/poller.hpp"
#include "mission/mission.hpp"
#include "perception/scan_processor.hpp"
#include "safety/supervisor.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::app {

// One loop tick: the inputs autonomy took (besides the scans, which are recorded on their own and
// named here by sensor slot and scan counter) and what it decided.
struct CycleRecord {
  std::uint64_t cycle = 0;
  double now_s = 0.0;
  bool late = false;
  vehicle::VehicleFeedback feedback{};
  static constexpr std::size_t kMaxEvents = 16;
  std::uint8_t events = 0;
  std::array<std::uint8_t, kMaxEvents> event_slot{};
  std::array<std::uint64_t, kMaxEvents> event_scan{};
  // Autonomy's other inputs.
  bool mission_stepped = true;  // false while the test-only mission stall holds
  bool safety_normal = false;
  double load_kg = -1.0;
  std::uint32_t plan_arrived = 0;    // id of the plan the planner delivered this tick; 0: none
  bool calibration_arrived = false;  // a fit (or its failure) arrived this tick
  // Decisions.
  mission::State state = mission::State::kIdle;
  mission::Phase phase = mission::Phase::kNone;
  const char* failure = "";  // static string
  std::uint32_t missions = 0;
  bool active = false;
  double heartbeat_s = -1.0;
  control::Setpoint mission_setpoint{};
  perception::PerceptionRequest perception{};
  bool plan_requested = false;
  control::ApproachRequest plan_request{};
  bool calibration_requested = false;
  geometry::Pose2 odometry{};
  bool pallet_estimate = false;
  geometry::Pose2 pallet{};
  // The supervisor and what went to the truck (recorded, not replayed).
  safety::State safety_state = safety::State::kLatched;
  safety::Reason safety_reason = safety::Reason::kStartup;
  vehicle::CommandSet sent{};
  bool mast_sensor_configured = false;
  mast_sensor::MastSensorSample mast_sensor{};
};

// A call into the mission from outside its step, in the order the loop made them within a tick
// (before that tick's step): a directive, an abort by the operator, a stop command or shutdown.
struct MissionCall {
  enum class Kind : std::uint8_t { kStart, kAbort };
  std::uint64_t cycle = 0;
  double now_s = 0.0;
  Kind kind = Kind::kAbort;
  mission::Directive directive{};
  bool accepted = false;  // a start the mission refused (one already running) changes nothing
  const char* why = "";   // static: "operator abort", "stop command", "shutdown", "directive"
};

// Allocation-free, non-blocking sinks (a full ring drops and counts; it never waits).
class LoopRecorderPort {
 public:
  LoopRecorderPort() = default;
  virtual ~LoopRecorderPort() = default;
  LoopRecorderPort(const LoopRecorderPort&) = delete;
  LoopRecorderPort& operator=(const LoopRecorderPort&) = delete;
  LoopRecorderPort(LoopRecorderPort&&) = delete;
  LoopRecorderPort& operator=(LoopRecorderPort&&) = delete;
  // Loop thread.
  virtual void cycle(const CycleRecord& record) = 0;
  virtual void mission_call(const MissionCall& call) = 0;
  virtual void operator_command(std::uint64_t cycle, double now_s,
                                const control::OperatorCommand& command) = 0;
  // The thread that runs perception (the perception stage's, or the loop's in lock-step runs):
  // every scan in processing order, with the request it was processed under and the result.
  virtual void scan(std::size_t slot, const hokuyo::Scan& scan,
                    const perception::PerceptionRequest& request,
                    const perception::PerceptionEvent& event) = 0;
};

}  // namespace forklift::app
