#pragma once
// The simulated devices of a configuration (URLs "sim:NAME"), as they would exist outside the
// daemon: the truck's drive-by-wire gateway and model on the other end of an in-process fake CAN
// bus, stepped by their own fixed-rate thread, and a simulated Hokuyo per "sim:" LIDAR, serving
// SCIP 2.0 on a loopback TCP port and scanning the scenario's scene from where the simulated
// truck's carriage is. The daemon talks to them only through the HAL: vehicle_bus(), and the
// real TCP transport to lidar_url(name), exactly as to a real truck and real sensors.
#include <memory>
#include <nlohmann/json.hpp>

#include "app/config.hpp"
#include "core/event_log.hpp"
#include "core/loop_executor.hpp"
#include "hal/clock.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/fake_gpio_chip.hpp"
#include "hal/utility/triple_buffer.hpp"
#include "sim/lidar_model.hpp"
#include "sim/pallet_world.hpp"
#include "sim/ray_caster.hpp"
#include "sim/scenario.hpp"
#include "sim/scene.hpp"
#include "sim/sim_hokuyo_server.hpp"
#include "sim/sim_mast_sensor.hpp"
#include "sim/sim_truck.hpp"

namespace forklift::app {

// What the simulation thread publishes for status readers.
struct SimTruckSnapshot {
  sim::ForkliftState truck{};
  sim::DbwGatewayStatus gateway{};
  bool has_pallet = false;
  geometry::Pose2 pallet{};  // ground truth of the simulated pallet
  double pallet_z_m = 0.0;
  bool carried = false;
  bool contact = false;  // the tines or the truck touched it, or the truck bed
};

class SimWorld {
 public:
  explicit SimWorld(const Config& config);
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  // The daemon's endpoint on the fake vehicle bus.
  hal::CanBus& vehicle_bus() { return *daemon_endpoint_; }
  // tcp://127.0.0.1:PORT of the simulated Hokuyo `name` (tine, left, right); "" if none.
  [[nodiscard]] std::string lidar_url(const std::string& name) const;
  core::EventLog& log() { return log_; }
  // Where the simulated truck starts (the scenario's [start], tine heel): the site frame the
  // daemon's odometry starts in.
  [[nodiscard]] geometry::Pose2 start_pose() const {
    return {scenario_.start.x_m, scenario_.start.y_m, scenario_.start.yaw_rad};
  }

  // The simulated safety lines ([gpio] with sim: URLs): one fake chip, a line each.
  static constexpr std::size_t kEstopLine = 0;
  static constexpr std::size_t kRelayLine = 1;
  static constexpr std::size_t kBeaconLine = 2;
  static constexpr std::size_t kHornLine = 3;
  hal::FakeGpioChip& gpio() { return gpio_; }
  // The simulated mast/load sensor's URL: Modbus TCP on loopback (sim:mast) or Modbus RTU on the
  // pty's slave side (sim:mast-rtu); "" when not configured.
  [[nodiscard]] std::string mast_sensor_url() const;

  void start();
  void stop();

  // Fault injection from the command server: {"endpoint": "forkliftd"|"truck"|"bus", "drop": p,
  // "delay_s": s, "corrupt": p, "stuck": b, "bus_off": b, "clear": true, "estop": b,
  // "override": b, "manual": b, "actuator_fault": b, "estop_button": b (the GPIO e-stop chain),
  // "mast_sensor": "none"|"silent"|"exception", "lidar_stall_s": s with "lidar": NAME}. Returns
  // the server's answer.
  nlohmann::json apply_fault(const nlohmann::json& request);
  // Ground truth of the simulated truck (one reader thread: the command server).
  nlohmann::json status_json();

 private:
  void step(double now_s);

  struct SimLidar {
    std::string name;
    sim::Mount mount;
    std::unique_ptr<hal::TripleBuffer<sim::CarriagePose>> pose;  // read by its server thread
    std::unique_ptr<sim::LidarModel> model;
    std::unique_ptr<sim::SimHokuyoServer> server;
  };

  sim::Scenario scenario_;  // first: the truck's start pose comes from it
  hal::MonotonicClock clock_;
  hal::FakeCanBus bus_;
  std::unique_ptr<hal::CanBus> daemon_endpoint_;
  std::unique_ptr<hal::CanBus> truck_endpoint_;
  sim::SimTruck truck_;
  core::EventLog log_;
  hal::TripleBuffer<SimTruckSnapshot> snapshot_;
  std::unique_ptr<sim::PalletWorld> world_;
  std::vector<SimLidar> lidars_;
  hal::FakeGpioChip gpio_{4};
  bool estop_closed_reads_low_ = false;
  hal::TripleBuffer<mast_sensor::MastValues> mast_values_;  // read by the sensor's server thread
  std::unique_ptr<sim::SimMastSensorServer> mast_sensor_;
  core::LoopExecutor executor_;
  vehicle::Mode last_mode_ = vehicle::Mode::kReady;
  bool started_ = false;
};

}  // namespace forklift::app
