#include "app/command_parsing.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>

#include "geometry/pose2.hpp"

namespace forklift::app {

namespace {
using geometry::kDegToRad;
}  // namespace

control::OperatorCommand operator_command(const nlohmann::json& r, const BenchSection& bench) {
  const auto number = [&](const char* key) -> std::optional<double> {
    if (!r.contains(key)) return std::nullopt;
    if (!r[key].is_number())
      throw std::invalid_argument(std::string("'") + key + "' must be a number");
    const double v = r[key].get<double>();
    if (!std::isfinite(v)) throw std::invalid_argument(std::string("'") + key + "' must be finite");
    return v;
  };
  control::OperatorCommand c;
  const std::string cmd = r["cmd"].get<std::string>();
  const double duration = number("for_s").value_or(bench.default_duration_s);
  if ((cmd == "jog" || cmd == "mast") && (duration <= 0.0 || duration > bench.max_duration_s)) {
    throw std::invalid_argument("'for_s' must be in (0, " + std::to_string(bench.max_duration_s) +
                                "] s");
  }
  c.duration_s = duration;
  if (cmd == "jog") {
    c.kind = control::OperatorCommand::Kind::kJog;
    const auto speed = number("speed_mps");
    const auto steer = number("steer_deg");
    if (!speed || !steer) throw std::invalid_argument("jog needs speed_mps and steer_deg");
    c.speed_mps = *speed;
    c.steer_rad = *steer * kDegToRad;
    const std::string mode = r.value("mode", std::string("travel"));
    if (mode == "approach") {
      c.mode = control::JogMode::kApproach;
    } else if (mode == "insertion") {
      c.mode = control::JogMode::kInsertion;
    } else if (mode != "travel") {
      throw std::invalid_argument("'mode' must be travel, approach or insertion");
    }
  } else if (cmd == "mast") {
    c.kind = control::OperatorCommand::Kind::kMast;
    if (auto lift = number("lift_mps")) {
      c.has_lift = true;
      c.lift_mps = *lift;
    }
    if (auto tilt = number("tilt_deg")) {
      c.has_tilt = true;
      c.tilt_rad = *tilt * kDegToRad;
    }
    if (!c.has_lift && !c.has_tilt) throw std::invalid_argument("mast needs lift_mps or tilt_deg");
  } else if (cmd == "reset") {
    c.kind = control::OperatorCommand::Kind::kReset;
  } else {
    c.kind = control::OperatorCommand::Kind::kStop;
  }
  return c;
}

mission::Directive mission_directive(const nlohmann::json& r, const geometry::Pose2& vehicle) {
  mission::Directive d;
  const std::string cmd = r["cmd"].get<std::string>();
  d.action = cmd == "pickup"      ? mission::Action::kPickup
             : cmd == "calibrate" ? mission::Action::kCalibrate
                                  : mission::Action::kPlace;
  if (cmd == "calibrate" && r.value("lidar", std::string("tine")) != "tine") {
    throw std::invalid_argument("only the tine LIDAR can be calibrated ('lidar': \"tine\")");
  }
  const char* support_key = cmd == "place" ? "on" : "from";
  const std::string support = r.value(support_key, std::string("ground"));
  if (support != "ground" && support != "truck") {
    throw std::invalid_argument(std::string("'") + support_key + "' must be ground or truck");
  }
  d.support = support == "truck" ? mission::Support::kTruck : mission::Support::kGround;
  if (!r.contains("voi") || !r["voi"].is_array() || r["voi"].size() != 3) {
    throw std::invalid_argument("'voi' must be [x, y, r] (metres)");
  }
  std::array<double, 3> v{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!r["voi"][i].is_number()) throw std::invalid_argument("'voi' must be [x, y, r] (metres)");
    v[i] = r["voi"][i].get<double>();
    if (!std::isfinite(v[i])) throw std::invalid_argument("'voi' must be finite");
  }
  if (!(v[2] > 0.0 && v[2] <= 5.0)) throw std::invalid_argument("'voi' radius must be in (0, 5] m");
  const std::string frame = r.value("frame", std::string("site"));
  if (frame != "site" && frame != "truck") {
    throw std::invalid_argument("'frame' must be site or truck");
  }
  geometry::Point2 centre{v[0], v[1]};
  if (frame == "truck") centre = geometry::transform(vehicle, centre);
  d.voi = centre;
  d.voi_radius_m = v[2];
  return d;
}

}  // namespace forklift::app
