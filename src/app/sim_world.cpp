#include "app/sim_world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace forklift::app {

namespace {

core::LoopConfig sim_loop_config(const Config& config) {
  core::LoopConfig c;
  c.rate_hz = config.sim_truck.rate_hz;
  return c;
}

}  // namespace

SimWorld::SimWorld(const Config& config)
    : bus_(clock_, hal::FakeCanBusOptions{.max_endpoints = 3, .seed = config.sim_truck.seed}),
      daemon_endpoint_(bus_.connect("forkliftd")),
      truck_endpoint_(bus_.connect("truck")),
      truck_(*truck_endpoint_, sim::SimTruckConfig{.seed = config.sim_truck.seed}),
      executor_(sim_loop_config(config)) {}

SimWorld::~SimWorld() { stop(); }

void SimWorld::start() {
  if (started_) return;
  started_ = true;
  (void)executor_.start([this](const core::Tick& tick) { step(tick.wake_s); });
}

void SimWorld::stop() {
  if (!started_) return;
  executor_.request_stop();
  executor_.join();
  started_ = false;
}

void SimWorld::step(double now_s) {
  truck_.step(now_s);
  const sim::DbwGatewayStatus& status = truck_.status();
  if (status.mode != last_mode_) {
    log_.post(now_s, core::LogLevel::kInfo, "sim truck: mode {} -> {} (reason {})",
              static_cast<int>(last_mode_), static_cast<int>(status.mode),
              static_cast<int>(status.reason));
    last_mode_ = status.mode;
  }
  SimTruckSnapshot& snap = snapshot_.back();
  snap.truck = truck_.state();
  snap.gateway = status;
  snapshot_.publish();
}

nlohmann::json SimWorld::apply_fault(const nlohmann::json& r) {
  const std::string which = r.value("endpoint", "forkliftd");
  std::size_t endpoint = hal::FakeCanBus::kBusWide;
  if (which != "bus") {
    const auto index = bus_.index_of(which);
    if (!index) return {{"ok", false}, {"error", "no endpoint '" + which + "' on the vehicle bus"}};
    endpoint = *index;
  }
  const auto probability = [&](const char* key) {
    const double p = r[key].get<double>();
    if (!(p >= 0.0 && p <= 1.0)) throw std::invalid_argument(std::string(key) + " must be in [0, 1]");
    return p;
  };
  if (r.value("clear", false)) {
    bus_.clear_faults();
    truck_.gateway().set_estop(false);
    truck_.gateway().set_operator_override(false);
    truck_.gateway().set_manual_mode(false);
    truck_.gateway().set_actuator_fault(false);
  }
  if (r.contains("drop")) bus_.set_drop_probability(endpoint, probability("drop"));
  if (r.contains("corrupt")) bus_.set_corrupt_probability(endpoint, probability("corrupt"));
  if (r.contains("delay_s")) {
    const double d = r["delay_s"].get<double>();
    if (!(d >= 0.0 && d < 10.0)) throw std::invalid_argument("delay_s must be in [0, 10)");
    bus_.set_delay(endpoint, d);
  }
  if (r.contains("stuck")) bus_.set_stuck(endpoint, r["stuck"].get<bool>());
  if (r.contains("bus_off")) bus_.set_bus_off(endpoint, r["bus_off"].get<bool>());
  if (r.contains("estop")) truck_.gateway().set_estop(r["estop"].get<bool>());
  if (r.contains("override")) truck_.gateway().set_operator_override(r["override"].get<bool>());
  if (r.contains("manual")) truck_.gateway().set_manual_mode(r["manual"].get<bool>());
  if (r.contains("actuator_fault")) truck_.gateway().set_actuator_fault(r["actuator_fault"].get<bool>());
  return {{"ok", true}};
}

nlohmann::json SimWorld::status_json() {
  const SimTruckSnapshot& s = snapshot_.read();
  const sim::DbwGatewayStatus& g = s.gateway;
  const auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  constexpr double kRadToDeg = 180.0 / M_PI;
  return {{"truck",
           {{"x_m", s.truck.x_m},
            {"y_m", s.truck.y_m},
            {"yaw_deg", s.truck.yaw_rad * kRadToDeg},
            {"speed_mps", s.truck.speed_mps},
            {"steer_deg", s.truck.steering_angle_rad * kRadToDeg},
            {"mast_height_m", s.truck.mast_height_m},
            {"tilt_deg", s.truck.tilt_rad * kRadToDeg},
            {"odometer_m", s.truck.odometer_m},
            {"braking", g.braking},
            {"mode", vehicle::to_string(g.mode)},
            {"reason", vehicle::to_string(g.reason)},
            {"sim_time_s", g.now_s},
            {"last_command_age_s", finite_or_null(g.last_command_age_s)},
            {"last_valid_command_s",
             finite_or_null(*std::max_element(g.last_valid_s.begin(), g.last_valid_s.end()))},
            {"stop_started_s", finite_or_null(g.stop_started_s)},
            {"stop_start_speed_mps", finite_or_null(g.stop_start_speed_mps)},
            {"stop_start_odometer_m", finite_or_null(g.stop_start_odometer_m)},
            {"standstill_s", finite_or_null(g.standstill_s)},
            {"timeouts", g.timeouts},
            {"activations", g.activations},
            {"commands_accepted", g.commands_accepted},
            {"rejected_bad_crc", g.rejected_bad_crc},
            {"rejected_repeated_counter", g.rejected_repeated_counter},
            {"rejected_malformed", g.rejected_malformed},
            {"lost_frames", g.lost_frames},
            {"frames_sent", g.frames_sent}}}};
}

}  // namespace forklift::app
