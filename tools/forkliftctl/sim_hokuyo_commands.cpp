// forkliftctl sim hokuyo: one simulated UTM-30LX(-EW) on a TCP port or a pty, rendering the
// scenario's scene from a forklift standing at the scenario's start pose.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <iostream>
#include <memory>
#include <thread>

#include "forkliftctl/commands.hpp"
#include "hal/clock.hpp"
#include "sim/lidar_model.hpp"
#include "sim/scenario.hpp"
#include "sim/scene.hpp"
#include "sim/sim_hokuyo.hpp"
#include "sim/sim_hokuyo_server.hpp"

namespace forkliftctl {

namespace {

std::atomic<bool> g_stop{false};
void on_stop_signal(int /*signal*/) {
  g_stop.store(true);
}

struct SimHokuyoOptions {
  std::string listen = "127.0.0.1:10940";
  std::string scenario;
  bool serial_pty = false;
  std::string sensor = "tine";
  double mast_height_m = 0.1;
  double seconds = 0.0;
  double drift_ppm = 0.0;
  std::uint32_t timer_offset_ms = 0;
  double boot_time_s = 0.0;
  std::string serial_number = "H0000001";
};

int run_sim_hokuyo(const SimHokuyoOptions& o) {
  using namespace forklift::sim;
  Scenario scenario;
  try {
    if (!o.scenario.empty()) scenario = load_scenario(o.scenario);
  } catch (const ScenarioError& e) {
    std::cerr << e.what() << '\n';
    return 2;
  }
  const std::size_t colon = o.listen.rfind(':');
  int port = -1;
  try {
    if (colon != std::string::npos) port = std::stoi(o.listen.substr(colon + 1));
  } catch (const std::exception&) {
    port = -1;
  }
  if (!o.serial_pty && (port < 0 || port > 65535)) {
    std::cerr << "forkliftctl: error: --listen wants HOST:PORT, not '" << o.listen << "'\n";
    return 2;
  }
  const std::uint32_t sensor_id = o.sensor == "tine" ? 0u : o.sensor == "left" ? 1u : 2u;
  const Mount mount = sensor_id == 0   ? scenario.mounts.tine
                      : sensor_id == 1 ? scenario.mounts.left
                                       : scenario.mounts.right;

  const Scene scene = build_scene(scenario);
  const RayCaster caster(scene);
  const LidarModel model(caster, scenario.noise, sensor_id);
  CarriagePose pose{scenario.start.x_m, scenario.start.y_m, scenario.start.yaw_rad, o.mast_height_m,
                    0.0};
  const Eigen::Isometry3d sensor_pose = sensor_in_site(pose, mount);

  SimHokuyoParams params;
  params.drift_ppm = o.drift_ppm;
  params.timer_offset_ms = o.timer_offset_ms;
  params.boot_time_s = o.boot_time_s;
  params.serial = o.serial_number;
  if (o.serial_pty) {
    params.product = "SOKUIKI Sensor TOP-URG UTM-30LX";
    params.model = "UTM-30LX";
    params.link = "USB Full Speed [12 Mbps]";
  }
  forklift::hal::MonotonicClock clock;
  auto device = std::make_unique<SimHokuyo>(
      params, scene_scan_source(model, [sensor_pose](double) { return sensor_pose; }), clock.now());

  auto server = o.serial_pty ? SimHokuyoServer::open_pty(std::move(device), clock)
                             : SimHokuyoServer::listen_tcp(std::move(device), clock,
                                                           o.listen.substr(0, colon),
                                                           static_cast<std::uint16_t>(port));
  if (!server) {
    std::cerr << "forkliftctl: error: cannot serve the simulated Hokuyo: " << server.error().what
              << '\n';
    return 1;
  }
  if (o.serial_pty) {
    std::cout << (*server)->pty_path() << std::endl;
  } else {
    std::cout << "listening on " << o.listen.substr(0, colon) << ':' << (*server)->port()
              << std::endl;
  }

  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop.load()) {
    if (o.seconds > 0.0 &&
        std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(o.seconds)) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const SimHokuyoServerStats stats = (*server)->stats();
  (*server)->stop();
  std::cerr << "sim hokuyo: " << stats.connections << " connection(s), " << stats.scans_sent
            << " scan(s) sent\n";
  return 0;
}

}  // namespace

void add_sim_hokuyo_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* sim = command_group(app, "sim", "simulated devices");
  auto o = std::make_shared<SimHokuyoOptions>();
  auto* cmd = sim->add_subcommand(
      "hokuyo", "run one simulated Hokuyo UTM-30LX(-EW) speaking SCIP 2.0 on TCP or a pty");
  cmd->add_option("--listen", o->listen, "HOST:PORT to listen on (port 0 picks one)")
      ->capture_default_str();
  cmd->add_option("--scenario", o->scenario, "scenario file (default: an empty site)");
  cmd->add_flag("--serial-pty", o->serial_pty,
                "serve on a pty instead of TCP and print its path (open it as serial://PATH)");
  cmd->add_option("--sensor", o->sensor, "which mount to simulate")
      ->check(CLI::IsMember({"tine", "left", "right"}))
      ->capture_default_str();
  cmd->add_option("--mast-height", o->mast_height_m, "tine top above the ground, m")
      ->capture_default_str();
  cmd->add_option("--seconds", o->seconds, "stop after this long (0 = until SIGINT/SIGTERM)");
  cmd->add_option("--drift-ppm", o->drift_ppm, "sensor clock drift against the host");
  cmd->add_option("--timer-offset-ms", o->timer_offset_ms, "sensor timer at power-on");
  cmd->add_option("--boot-time", o->boot_time_s, "seconds of booting after power-on and RB");
  cmd->add_option("--serial-number", o->serial_number, "what VV reports as SERI")
      ->capture_default_str();
  registry.on(cmd, [o] { return run_sim_hokuyo(*o); });
}

}  // namespace forkliftctl
