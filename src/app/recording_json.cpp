#include "app/recording_json.hpp"

#include <string>

namespace forklift::app {

using nlohmann::json;

namespace {

json pose_json(const geometry::Pose2& p) {
  return json::array({p.x_m, p.y_m, p.yaw_rad});
}
geometry::Pose2 pose_from(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}
json mount_json(const geometry::Mount& m) {
  return json::array({m.x_m, m.y_m, m.z_m, m.roll_rad, m.pitch_rad, m.yaw_rad});
}
geometry::Mount mount_from(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>(),
          j.at(3).get<double>(), j.at(4).get<double>(), j.at(5).get<double>()};
}

json feedback_json(const vehicle::VehicleFeedback& f) {
  return {{"wheel", {f.wheel.speed_mps, f.wheel.encoder_ticks, f.wheel_rx_s}},
          {"steering", {f.steering.angle_rad, f.steering.commanded_angle_rad, f.steering_rx_s}},
          {"yaw", {f.yaw.yaw_rate_radps, f.yaw_rx_s}},
          {"mast", {f.mast.height_m, f.mast.tilt_angle_rad, f.mast.lift_velocity_mps, f.mast_rx_s}},
          {"system",
           {static_cast<int>(f.system.mode), f.system.estop, f.system.override_active,
            static_cast<int>(f.system.reason), f.system_rx_s}}};
}

vehicle::VehicleFeedback feedback_from(const json& j) {
  vehicle::VehicleFeedback f;
  const json& w = j.at("wheel");
  f.wheel.speed_mps = w.at(0).get<double>();
  f.wheel.encoder_ticks = w.at(1).get<std::uint32_t>();
  f.wheel_rx_s = w.at(2).get<double>();
  const json& s = j.at("steering");
  f.steering.angle_rad = s.at(0).get<double>();
  f.steering.commanded_angle_rad = s.at(1).get<double>();
  f.steering_rx_s = s.at(2).get<double>();
  const json& y = j.at("yaw");
  f.yaw.yaw_rate_radps = y.at(0).get<double>();
  f.yaw_rx_s = y.at(1).get<double>();
  const json& m = j.at("mast");
  f.mast.height_m = m.at(0).get<double>();
  f.mast.tilt_angle_rad = m.at(1).get<double>();
  f.mast.lift_velocity_mps = m.at(2).get<double>();
  f.mast_rx_s = m.at(3).get<double>();
  const json& sys = j.at("system");
  f.system.mode = static_cast<vehicle::Mode>(sys.at(0).get<int>());
  f.system.estop = sys.at(1).get<bool>();
  f.system.override_active = sys.at(2).get<bool>();
  f.system.reason = static_cast<vehicle::Reason>(sys.at(3).get<int>());
  f.system_rx_s = sys.at(4).get<double>();
  return f;
}

json setpoint_json(const control::Setpoint& s) {
  return {{"speed_mps", s.speed_mps}, {"steer_rad", s.steer_rad},
          {"lift_mps", s.lift_mps},   {"tilt_rad", s.tilt_rad},
          {"motion", s.motion},       {"mode", static_cast<int>(s.mode)}};
}

mission::Action action_from(const std::string& s) {
  if (s == "place") {
    return mission::Action::kPlace;
  }
  if (s == "calibrate") {
    return mission::Action::kCalibrate;
  }
  if (s == "pickup") {
    return mission::Action::kPickup;
  }
  throw std::runtime_error("unknown mission action '" + s + "'");
}

json plan_request_json(const control::ApproachRequest& r) {
  return {{"id", r.id},
          {"start_axle", pose_json(r.start_axle)},
          {"line", pose_json(r.line.origin)},
          {"pre_insertion_along_m", r.pre_insertion_along_m},
          {"converged_by_along_m", r.converged_by_along_m},
          {"turning_radius_m", r.turning_radius_m},
          {"allow_direct", r.allow_direct}};
}

}  // namespace

json start_to_json(const RecordingStart& s) {
  json mounts = json::array();
  for (const geometry::Mount& m : s.mounts) {
    mounts.push_back(mount_json(m));
  }
  return {{"t", "start"},
          {"layout", 1},
          {"run", s.run},
          {"source", s.source},
          {"config_path", s.config_path},
          {"config_text", s.config_text},
          {"initial_pose", pose_json(s.initial_pose)},
          {"mounts", mounts},
          {"controller", s.controller}};
}

RecordingStart start_from_json(const json& j) {
  RecordingStart s;
  if (j.at("layout").get<int>() != 1) {
    throw std::runtime_error("recording layout " + j.at("layout").dump() +
                             " is not the one this build reads (1)");
  }
  s.run = j.at("run").get<std::uint64_t>();
  s.source = j.at("source").get<std::string>();
  s.config_path = j.at("config_path").get<std::string>();
  s.config_text = j.at("config_text").get<std::string>();
  s.initial_pose = pose_from(j.at("initial_pose"));
  for (std::size_t i = 0; i < kMaxLidars; ++i) {
    s.mounts[i] = mount_from(j.at("mounts").at(i));
  }
  s.controller = j.at("controller").get<std::string>();
  return s;
}

json request_to_json(const perception::PerceptionRequest& r) {
  json j = {{"generation", r.generation},
            {"pallet", r.pallet},
            {"voi", {r.voi_site.x_m, r.voi_site.y_m, r.voi_radius_m}},
            {"has_yaw", r.has_yaw},
            {"yaw", {r.yaw_site_rad, r.yaw_half_span_rad}},
            {"truck", r.truck},
            {"bed_prior",
             {r.bed_prior.height_min_m, r.bed_prior.height_max_m, r.bed_prior.distance_min_m,
              r.bed_prior.distance_max_m, r.bed_prior.yaw_rad, r.bed_prior.yaw_tolerance_rad}},
            {"vehicle", pose_json(r.vehicle)},
            {"mast", {r.mast.height_m, r.mast.tilt_rad}}};
  if (r.bed_prior.gesture) {
    j["gesture"] = {r.bed_prior.gesture->x(), r.bed_prior.gesture->y()};
  }
  return j;
}

perception::PerceptionRequest request_from_json(const json& j) {
  perception::PerceptionRequest r;
  r.generation = j.at("generation").get<std::uint32_t>();
  r.pallet = j.at("pallet").get<bool>();
  r.voi_site = {j.at("voi").at(0).get<double>(), j.at("voi").at(1).get<double>()};
  r.voi_radius_m = j.at("voi").at(2).get<double>();
  r.has_yaw = j.at("has_yaw").get<bool>();
  r.yaw_site_rad = j.at("yaw").at(0).get<double>();
  r.yaw_half_span_rad = j.at("yaw").at(1).get<double>();
  r.truck = j.at("truck").get<bool>();
  const json& b = j.at("bed_prior");
  r.bed_prior.height_min_m = b.at(0).get<double>();
  r.bed_prior.height_max_m = b.at(1).get<double>();
  r.bed_prior.distance_min_m = b.at(2).get<double>();
  r.bed_prior.distance_max_m = b.at(3).get<double>();
  r.bed_prior.yaw_rad = b.at(4).get<double>();
  r.bed_prior.yaw_tolerance_rad = b.at(5).get<double>();
  if (j.contains("gesture")) {
    r.bed_prior.gesture =
        perception::Vec2{j.at("gesture").at(0).get<double>(), j.at("gesture").at(1).get<double>()};
  }
  r.vehicle = pose_from(j.at("vehicle"));
  r.mast = {j.at("mast").at(0).get<double>(), j.at("mast").at(1).get<double>()};
  return r;
}

json event_to_json(const perception::PerceptionEvent& e) {
  json j = {{"slot", e.slot},
            {"scan", e.scan_counter},
            {"stamp_s", e.stamp_s},
            {"generation", e.generation}};
  if (e.pallet_tried) {
    const perception::PalletDetection& p = e.pallet;
    j["pallet"] = {{"detected", p.detected},
                   {"reason", p.reason},
                   {"pose", {p.x_m, p.y_m, p.yaw_rad}},
                   {"width_m", p.width_m},
                   {"slots", {p.left.center_m, p.left.width_m, p.right.center_m, p.right.width_m}},
                   {"type", p.classification.type},
                   {"sigma", {p.sigma_lateral_m, p.sigma_depth_m, p.sigma_yaw_rad}},
                   {"quality", p.quality},
                   {"face_points", p.face_points},
                   {"capture_s", e.pallet_capture_s}};
  }
  if (e.truck_tried) {
    const perception::TruckDetection& t = e.truck;
    const auto side = [](const perception::TruckSide& s) {
      return json{{"ok", s.ok},
                  {"reason", s.reason},
                  {"distance_m", s.distance_m},
                  {"height_m", s.height_m},
                  {"point", {s.point.x(), s.point.y()}}};
    };
    j["truck"] = {{"detected", t.detected},        {"reason", t.reason},
                  {"height_m", t.height_m},        {"edge", {t.x_m, t.y_m, t.yaw_rad}},
                  {"left", side(t.left)},          {"right", side(t.right)},
                  {"capture_s", e.truck_capture_s}};
  }
  return j;
}

json cycle_to_json(const CycleRecord& r) {
  json events = json::array();
  for (std::size_t i = 0; i < r.events; ++i) {
    events.push_back({r.event_slot[i], r.event_scan[i]});
  }
  json j = {{"t", "cycle"},
            {"cycle", r.cycle},
            {"now_s", r.now_s},
            {"late", r.late},
            {"feedback", feedback_json(r.feedback)},
            {"events", events},
            {"stepped", r.mission_stepped},
            {"safety_normal", r.safety_normal},
            {"load_kg", r.load_kg},
            {"plan_arrived", r.plan_arrived},
            {"calibration_arrived", r.calibration_arrived},
            {"state", mission::to_string(r.state)},
            {"phase", mission::to_string(r.phase)},
            {"failure", r.failure},
            {"missions", r.missions},
            {"active", r.active},
            {"heartbeat_s", r.heartbeat_s},
            {"setpoint", setpoint_json(r.mission_setpoint)},
            {"perception", request_to_json(r.perception)},
            {"odometry", pose_json(r.odometry)},
            {"safety", {safety::to_string(r.safety_state), safety::to_string(r.safety_reason)}},
            {"sent",
             {r.sent.heartbeat.enable, r.sent.drive.speed_mps, r.sent.drive.brake_ratio,
              r.sent.steering.angle_rad, r.sent.mast.lift_velocity_mps}}};
  if (r.plan_requested) {
    j["plan_request"] = plan_request_json(r.plan_request);
  }
  if (r.calibration_requested) {
    j["calibration_requested"] = true;
  }
  if (r.pallet_estimate) {
    j["pallet"] = pose_json(r.pallet);
  }
  return j;
}

CycleRecord cycle_from_json(const json& j) {
  CycleRecord r;
  r.cycle = j.at("cycle").get<std::uint64_t>();
  r.now_s = j.at("now_s").get<double>();
  r.late = j.at("late").get<bool>();
  r.feedback = feedback_from(j.at("feedback"));
  const json& events = j.at("events");
  r.events = static_cast<std::uint8_t>(std::min(events.size(), CycleRecord::kMaxEvents));
  for (std::size_t i = 0; i < r.events; ++i) {
    r.event_slot[i] = events.at(i).at(0).get<std::uint8_t>();
    r.event_scan[i] = events.at(i).at(1).get<std::uint64_t>();
  }
  r.mission_stepped = j.at("stepped").get<bool>();
  r.safety_normal = j.at("safety_normal").get<bool>();
  r.load_kg = j.at("load_kg").get<double>();
  r.plan_arrived = j.at("plan_arrived").get<std::uint32_t>();
  r.calibration_arrived = j.at("calibration_arrived").get<bool>();
  return r;
}

json decisions_of(const json& cycle) {
  json d = json::object();
  for (const char* key :
       {"state", "phase", "failure", "missions", "active", "heartbeat_s", "setpoint", "perception",
        "odometry", "plan_request", "calibration_requested", "pallet"}) {
    if (cycle.contains(key)) {
      d[key] = cycle.at(key);
    }
  }
  return d;
}

json mission_call_to_json(const MissionCall& c) {
  json j = {{"t", "call"},
            {"cycle", c.cycle},
            {"now_s", c.now_s},
            {"kind", c.kind == MissionCall::Kind::kStart ? "start" : "abort"},
            {"accepted", c.accepted},
            {"why", c.why}};
  if (c.kind == MissionCall::Kind::kStart) {
    j["directive"] = {
        {"action", mission::to_string(c.directive.action)},
        {"support", mission::to_string(c.directive.support)},
        {"voi", {c.directive.voi.x_m, c.directive.voi.y_m, c.directive.voi_radius_m}}};
  }
  return j;
}

MissionCall mission_call_from_json(const json& j) {
  MissionCall c;
  c.cycle = j.at("cycle").get<std::uint64_t>();
  c.now_s = j.at("now_s").get<double>();
  const std::string kind = j.at("kind").get<std::string>();
  if (kind != "start" && kind != "abort") {
    throw std::runtime_error("unknown call kind '" + kind + "'");
  }
  c.kind = kind == "start" ? MissionCall::Kind::kStart : MissionCall::Kind::kAbort;
  c.accepted = j.at("accepted").get<bool>();
  if (c.kind == MissionCall::Kind::kStart) {
    const json& d = j.at("directive");
    c.directive.action = action_from(d.at("action").get<std::string>());
    c.directive.support = d.at("support").get<std::string>() == "truck" ? mission::Support::kTruck
                                                                        : mission::Support::kGround;
    c.directive.voi = {d.at("voi").at(0).get<double>(), d.at("voi").at(1).get<double>()};
    c.directive.voi_radius_m = d.at("voi").at(2).get<double>();
  }
  return c;
}

json operator_command_to_json(std::uint64_t cycle, double now_s,
                              const control::OperatorCommand& c) {
  static constexpr const char* kKinds[] = {"jog", "mast", "stop", "reset"};
  json j = {{"t", "command"},
            {"cycle", cycle},
            {"now_s", now_s},
            {"kind", kKinds[static_cast<std::size_t>(c.kind) & 3U]}};
  if (c.kind == control::OperatorCommand::Kind::kJog) {
    j["speed_mps"] = c.speed_mps;
    j["steer_rad"] = c.steer_rad;
    j["mode"] = static_cast<int>(c.mode);
    j["duration_s"] = c.duration_s;
  } else if (c.kind == control::OperatorCommand::Kind::kMast) {
    if (c.has_lift) {
      j["lift_mps"] = c.lift_mps;
    }
    if (c.has_tilt) {
      j["tilt_rad"] = c.tilt_rad;
    }
    j["duration_s"] = c.duration_s;
  }
  return j;
}

}  // namespace forklift::app
