#pragma once
// The JSON Lines half of a recording (docs/recording.md, "loop-NNNNNN.jsonl"): one object per
// line, its kind in "t". Doubles are written with nlohmann's shortest round-trip form, so what
// replay reads back is the same value bit for bit. Pure functions; the recorder's writer thread
// and replay use them, the loop never does.
#include <nlohmann/json.hpp>

#include "app/loop_recording.hpp"

namespace forklift::app {

// The "start" line: what replay needs to build the same autonomy (the configuration's text, and
// what the run changed on top of it).
struct RecordingStart {
  // Which run of the daemon: a directory may hold several (a restarted service records on into
  // the same one). The recorder sets it (the wall clock in ns at its start) when left 0.
  std::uint64_t run = 0;
  std::string config_path;
  std::string config_text;  // empty: the built-in defaults (app::Config{})
  geometry::Pose2 initial_pose{};
  std::array<geometry::Mount, kMaxLidars> mounts{};
  std::string controller;  // "steering-law" or "mpc"
  std::string source;      // "forkliftd" or "lock-step"
};

nlohmann::json start_to_json(const RecordingStart& start);
RecordingStart start_from_json(const nlohmann::json& j);

nlohmann::json cycle_to_json(const CycleRecord& r);
// The inputs replay feeds autonomy (feedback, events, mission inputs); decisions are compared as
// JSON (decisions_of). Throws nlohmann::json::exception on a line that lacks a field.
CycleRecord cycle_from_json(const nlohmann::json& j);
// The part of a "cycle" line that replay must reproduce: the mission's state, its setpoint and
// requests, the odometry and the pallet estimate.
nlohmann::json decisions_of(const nlohmann::json& cycle);

nlohmann::json mission_call_to_json(const MissionCall& call);
MissionCall mission_call_from_json(const nlohmann::json& j);

nlohmann::json operator_command_to_json(std::uint64_t cycle, double now_s,
                                        const control::OperatorCommand& command);

nlohmann::json request_to_json(const perception::PerceptionRequest& r);
perception::PerceptionRequest request_from_json(const nlohmann::json& j);
// What perception concluded from one scan: compared field by field in replay.
nlohmann::json event_to_json(const perception::PerceptionEvent& e);

}  // namespace forklift::app
