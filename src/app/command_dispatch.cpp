#include "app/command_dispatch.hpp"

#include <string>

#include "app/command_parsing.hpp"
#include "app/lidar_set.hpp"

namespace forklift::app {

namespace {

bool latched_by_a_fault(const LoopStatus& now) {
  return now.safety_state == safety::State::kLatched &&
         now.safety_reason != safety::Reason::kStartup;
}

nlohmann::json latched_reply(const LoopStatus& now) {
  return {{"ok", false},
          {"error", std::string("the safety supervisor is latched (") +
                        safety::to_string(now.safety_reason) +
                        "): clear the cause, then forkliftctl reset"}};
}

nlohmann::json error_reply(const char* message) {
  return {{"ok", false}, {"error", message}};
}

}  // namespace

std::optional<nlohmann::json> dispatch_control_request(const nlohmann::json& request,
                                                       ControlLoop& control,
                                                       const BenchSection& bench) {
  const std::string cmd = request["cmd"].get<std::string>();
  if (cmd == "jog" || cmd == "mast" || cmd == "stop" || cmd == "reset") {
    const LoopStatus& now = control.read_status();
    if ((cmd == "jog" || cmd == "mast") && latched_by_a_fault(now)) return latched_reply(now);
    const control::OperatorCommand c = operator_command(request, bench);
    if (c.kind == control::OperatorCommand::Kind::kJog && c.mode != control::JogMode::kTravel &&
        !now.lidars[kTineLidar].configured) {
      return error_reply("approach and insertion need the tine LIDAR ([lidar.tine])");
    }
    if (!control.push_command(c)) return error_reply("command queue full, try again");
    return nlohmann::json{{"ok", true}};
  }
  if (cmd == "pickup" || cmd == "place" || cmd == "abort" || cmd == "calibrate") {
    const LoopStatus& now = control.read_status();
    MissionCommand m;
    if (cmd == "abort") {
      m.kind = MissionCommand::Kind::kAbort;
    } else {
      if (latched_by_a_fault(now)) return latched_reply(now);
      if (now.mission_active) return error_reply("a mission is running: forkliftctl abort first");
      m.kind = MissionCommand::Kind::kStart;
      m.directive = mission_directive(request, now.odometry);
      if (m.directive.action != mission::Action::kPlace && !now.lidars[kTineLidar].configured) {
        return error_reply("a pickup or a calibration needs the tine LIDAR ([lidar.tine])");
      }
      if (m.directive.support == mission::Support::kTruck &&
          !(now.lidars[kLeftLidar].configured && now.lidars[kRightLidar].configured)) {
        return error_reply(
            "a truck-bed mission needs the vertical LIDARs ([lidar.left] and [lidar.right])");
      }
    }
    if (!control.push_mission(m)) return error_reply("command queue full, try again");
    return nlohmann::json{
        {"ok", true},
        {"voi_site", {m.directive.voi.x_m, m.directive.voi.y_m, m.directive.voi_radius_m}}};
  }
  return std::nullopt;
}

}  // namespace forklift::app
