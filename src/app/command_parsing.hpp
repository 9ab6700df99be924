#pragma once
// The command socket's requests into the loop's commands: pure functions of the request (and the
// truck's pose, for a VOI in its frame), no I/O. Every value is checked here, before it reaches the
// loop: a bad field is a std::invalid_argument naming it (docs/command-protocol.md); a wrong JSON
// type a nlohmann::json::exception. The server answers both as errors.
#include <nlohmann/json.hpp>

#include "app/config.hpp"
#include "control/bench_commander.hpp"
#include "geometry/pose2.hpp"
#include "mission/mission.hpp"

namespace forklift::app {

// jog, mast, stop, reset.
control::OperatorCommand operator_command(const nlohmann::json& r, const BenchSection& bench);

// pickup, place, calibrate: {"cmd", "from"|"on": "ground"|"truck", "voi": [x, y, r], "frame":
// "site"|"truck", "lidar": "tine"}. A VOI in the truck's frame is carried into the site frame with
// `vehicle`, the truck's pose now.
mission::Directive mission_directive(const nlohmann::json& r, const geometry::Pose2& vehicle);

}  // namespace forklift::app
