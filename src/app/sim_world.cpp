#include "app/sim_world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace forklift::app {

namespace {

sim::Scenario scenario_of(const Config& config) {
  return config.sim.scenario.empty() ? sim::Scenario{} : sim::load_scenario(config.sim.scenario);
}

sim::SimTruckConfig truck_config(const Config& config, const sim::Scenario& scenario) {
  sim::SimTruckConfig c;
  c.seed = config.sim_truck.seed;
  const sim::DynamicsSpec& d = scenario.dynamics;
  c.model.slip_ratio = d.slip_ratio;
  c.model.slip_sigma = d.slip_sigma;
  c.model.side_slip_rad = d.side_slip_rad;
  c.model.steering_time_constant_s = d.steering_lag_s;
  c.model.steering_dead_band_rad = d.steering_dead_band_rad;
  c.model.yaw_rate_bias_radps = d.gyro_bias_radps;
  c.model.yaw_rate_noise_sigma_radps = d.gyro_noise_radps;
  c.model.encoder_counts_per_m = d.encoder_counts_per_m;
  c.start_x_m = scenario.start.x_m;
  c.start_y_m = scenario.start.y_m;
  c.start_yaw_rad = scenario.start.yaw_rad;
  return c;
}

core::LoopConfig sim_loop_config(const Config& config) {
  core::LoopConfig c;
  c.rate_hz = config.sim_truck.rate_hz;
  c.name = "fl-sim-truck";
  // Half a period off the grid: the daemon's loop wakes on whole multiples of its period, and the
  // simulated truck should not wake at the same moments (at the default 100 Hz / 200 Hz never).
  c.phase_s = 0.5 / c.rate_hz;
  return c;
}

}  // namespace

SimWorld::SimWorld(const Config& config)
    : scenario_(scenario_of(config)),
      bus_(clock_, hal::FakeCanBusOptions{.max_endpoints = 3, .seed = config.sim_truck.seed}),
      daemon_endpoint_(bus_.connect("forkliftd")),
      truck_endpoint_(bus_.connect("truck")),
      truck_(*truck_endpoint_, truck_config(config, scenario_)),
      world_(std::make_unique<sim::PalletWorld>(scenario_)),
      executor_(sim_loop_config(config)) {
  for (const LidarSection& l : config.lidars) {
    if (l.url != "sim:" + l.name) continue;
    SimLidar lidar;
    lidar.name = l.name;
    lidar.mount = l.name == "tine"   ? scenario_.mounts.tine
                  : l.name == "left" ? scenario_.mounts.left
                                     : scenario_.mounts.right;
    const sim::ForkliftState& start = truck_.state();
    lidar.pose = std::make_unique<hal::TripleBuffer<sim::CarriagePose>>(sim::CarriagePose{
        start.x_m, start.y_m, start.yaw_rad, start.mast_height_m, start.tilt_rad});
    const auto sensor_id = static_cast<std::uint32_t>(lidars_.size());
    lidar.model = std::make_unique<sim::LidarModel>(world_->caster(), scenario_.noise, sensor_id);
    sim::SimHokuyoParams params;
    params.serial = "H00000" + std::to_string(10 + sensor_id);
    hal::TripleBuffer<sim::CarriagePose>* pose = lidar.pose.get();
    const sim::Mount mount = lidar.mount;
    auto device = std::make_unique<sim::SimHokuyo>(
        params,
        sim::scene_scan_source(*lidar.model,
                               [pose, mount](double /*host_time_s*/) {
                                 return sim::sensor_in_site(pose->read(), mount);
                               }),
        clock_.now());
    auto server = sim::SimHokuyoServer::listen_tcp(std::move(device), clock_, "127.0.0.1", 0);
    if (!server.ok()) {
      throw std::runtime_error("cannot start the simulated Hokuyo " + l.name + ": " +
                               server.error().what);
    }
    lidar.server = std::move(server.value());
    lidars_.push_back(std::move(lidar));
  }

  // The e-stop chain starts closed (released): a healthy truck with nobody on a button.
  estop_closed_reads_low_ = config.gpio.estop_closed_reads_low;
  gpio_.set_input(kEstopLine, !estop_closed_reads_low_);

  if (simulated_mast_sensor(config.mast_sensor.url)) {
    const sim::ForkliftState& start = truck_.state();
    mast_values_.write(sim::mast_values_from(start, 0.0));
    sim::SimMastSensorConfig mast;
    mast.map = config.mast_sensor.poller.map;
    mast.calibration = config.mast_sensor.poller.calibration;
    const sim::MastValuesSource source = [this] { return mast_values_.read(); };
    auto server = config.mast_sensor.url == "sim:mast-rtu"
                      ? sim::SimMastSensorServer::open_rtu_pty(mast, source)
                      : sim::SimMastSensorServer::listen_tcp(mast, source, "127.0.0.1", 0);
    if (!server.ok()) {
      throw std::runtime_error(std::string("cannot start the simulated mast sensor: ") +
                               server.error().what);
    }
    mast_sensor_ = std::move(server.value());
  }
}

std::string SimWorld::mast_sensor_url() const {
  if (!mast_sensor_) return "";
  if (!mast_sensor_->pty_path().empty()) {
    return "modbus-rtu://" + mast_sensor_->pty_path() + "?baud=19200&slave=1";
  }
  return "modbus-tcp://127.0.0.1:" + std::to_string(mast_sensor_->port()) + "?unit=1";
}

std::string SimWorld::lidar_url(const std::string& name) const {
  for (const SimLidar& l : lidars_) {
    if (l.name == name) return "tcp://127.0.0.1:" + std::to_string(l.server->port());
  }
  return "";
}

SimWorld::~SimWorld() {
  stop();
}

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
  const sim::ForkliftState& truck = truck_.state();
  // The pallet: pushed, carried or set down by the tines (the LIDARs see it where it is).
  world_->step(truck, now_s);
  for (SimLidar& l : lidars_) {
    l.pose->write(sim::CarriagePose{truck.x_m, truck.y_m, truck.yaw_rad, truck.mast_height_m,
                                    truck.tilt_rad});
  }
  // The sensor module measures the same mast the truck reports on CAN, and what the tines carry.
  if (mast_sensor_) mast_values_.write(sim::mast_values_from(truck, world_->load_kg()));
  SimTruckSnapshot& snap = snapshot_.back();
  snap.truck = truck_.state();
  snap.gateway = status;
  snap.pallet = world_->pallet_pose();
  snap.pallet_z_m = world_->pallet_z_m();
  snap.has_pallet = world_->has_pallet();
  snap.carried = world_->state() == sim::PalletState::kCarried;
  snap.contact = world_->first_contact().has_value() || world_->first_truck_contact().has_value();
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
    if (!(p >= 0.0 && p <= 1.0))
      throw std::invalid_argument(std::string(key) + " must be in [0, 1]");
    return p;
  };
  if (r.value("clear", false)) {
    bus_.clear_faults();
    gpio_.set_input(kEstopLine, !estop_closed_reads_low_);
    if (mast_sensor_) (void)mast_sensor_->set_fault(sim::MastSensorFault::kNone);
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
  if (r.contains("can_error")) {
    const std::string kind = r["can_error"].get<std::string>();
    if (kind != "error-passive" && kind != "tx-timeout") {
      throw std::invalid_argument("can_error must be error-passive or tx-timeout");
    }
    bus_.inject_error(endpoint, kind == "error-passive" ? hal::CanErrorKind::kControllerProblem
                                                        : hal::CanErrorKind::kTxTimeout);
  }
  if (r.contains("estop")) truck_.gateway().set_estop(r["estop"].get<bool>());
  if (r.contains("override")) truck_.gateway().set_operator_override(r["override"].get<bool>());
  if (r.contains("manual")) truck_.gateway().set_manual_mode(r["manual"].get<bool>());
  if (r.contains("estop_button")) {
    const bool pressed = r["estop_button"].get<bool>();
    // Pressed opens the chain; the line reads the open level of the configured wiring.
    gpio_.set_input(kEstopLine, pressed == estop_closed_reads_low_);
  }
  if (r.contains("mast_sensor")) {
    if (!mast_sensor_) return {{"ok", false}, {"error", "no simulated mast sensor configured"}};
    const std::string fault = r["mast_sensor"].get<std::string>();
    if (fault == "none") {
      (void)mast_sensor_->set_fault(sim::MastSensorFault::kNone);
    } else if (fault == "silent") {
      (void)mast_sensor_->set_fault(sim::MastSensorFault::kSilent);
    } else if (fault == "exception") {
      (void)mast_sensor_->set_fault(sim::MastSensorFault::kException);
    } else {
      throw std::invalid_argument("mast_sensor must be none, silent or exception");
    }
  }
  if (r.contains("lidar_stall_s")) {
    const std::string name = r.value("lidar", std::string("tine"));
    const double seconds = r["lidar_stall_s"].get<double>();
    if (!(seconds > 0.0)) throw std::invalid_argument("lidar_stall_s must be > 0");
    const auto it = std::find_if(lidars_.begin(), lidars_.end(),
                                 [&](const SimLidar& l) { return l.name == name; });
    if (it == lidars_.end()) return {{"ok", false}, {"error", "no simulated LIDAR '" + name + "'"}};
    it->server->post([seconds](sim::SimHokuyo& d, double now) { d.stall(now, seconds); });
  }
  if (r.contains("actuator_fault"))
    truck_.gateway().set_actuator_fault(r["actuator_fault"].get<bool>());
  return {{"ok", true}};
}

nlohmann::json SimWorld::status_json() {
  const SimTruckSnapshot& s = snapshot_.read();
  const sim::DbwGatewayStatus& g = s.gateway;
  const auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  using geometry::kRadToDeg;
  nlohmann::json lidars = nlohmann::json::object();
  for (const SimLidar& l : lidars_) {
    const sim::SimHokuyoServerStats st = l.server->stats();
    lidars[l.name] = {{"port", l.server->port()},
                      {"state", sim::to_string(st.state)},
                      {"connections", st.connections},
                      {"scans_sent", st.scans_sent},
                      {"bytes_out", st.bytes_out}};
  }
  nlohmann::json mast = nullptr;
  if (mast_sensor_) {
    const sim::SimMastSensorStats st = mast_sensor_->stats();
    mast = {{"port", mast_sensor_->port()}, {"requests", st.requests},
            {"replies", st.replies},        {"exceptions", st.exceptions},
            {"ignored", st.ignored},        {"connections", st.connections}};
  }
  nlohmann::json pallet = nullptr;
  if (s.has_pallet) {
    pallet = {
        {"x_m", s.pallet.x_m}, {"y_m", s.pallet.y_m},  {"yaw_deg", s.pallet.yaw_rad * kRadToDeg},
        {"z_m", s.pallet_z_m}, {"carried", s.carried}, {"contact", s.contact}};
  }
  return {{"hokuyos", lidars},
          {"pallet", pallet},
          {"mast_sensor", mast},
          {"gpio",
           {{"estop_input", gpio_.read(kEstopLine).value()},
            {"relay", gpio_.output(kRelayLine)},
            {"relay_writes", gpio_.write_count(kRelayLine)},
            {"beacon", gpio_.output(kBeaconLine)},
            {"horn", gpio_.output(kHornLine)}}},
          {"truck",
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
            // The gateway times out on its oldest stream: a reaction is measured from this one.
            {"oldest_valid_command_s",
             finite_or_null(*std::min_element(g.last_valid_s.begin(), g.last_valid_s.end()))},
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
