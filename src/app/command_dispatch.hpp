#pragma once
// The command socket's motion and mission requests handed to the control loop: the checks the
// daemon makes against the loop's state (a latched supervisor refuses motion, a mission needs its
// LIDARs, one mission at a time), then the loop's queues. Runs on the command server's thread. The
// daemon's handler and the command fuzz target both go through here, so what is fuzzed is what
// serves the socket.
#include <nlohmann/json.hpp>
#include <optional>

#include "app/config.hpp"
#include "app/control_loop.hpp"

namespace forklift::app {

// jog, mast, stop, reset, pickup, place, abort, calibrate: the reply ({"ok": ...}), or nullopt for
// any other command. A bad field throws (std::invalid_argument, nlohmann::json::exception), which
// the server answers as an error.
std::optional<nlohmann::json> dispatch_control_request(const nlohmann::json& request,
                                                       ControlLoop& control,
                                                       const BenchSection& bench);

}  // namespace forklift::app
