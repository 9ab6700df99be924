// forkliftctl sim mast-sensor: the simulated mast/load sensor module as a real libmodbus server,
// on TCP or on a pty (RTU), holding fixed values, for bench work on the driver and the daemon.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <iostream>
#include <memory>
#include <numbers>
#include <string>
#include <thread>

#include "forkliftctl/commands.hpp"
#include "sim/sim_mast_sensor.hpp"

namespace forkliftctl {

namespace {

std::atomic<bool> g_stop_mast{false};
void on_stop_mast_signal(int /*signal*/) {
  g_stop_mast.store(true);
}

struct SimMastOptions {
  std::string listen = "127.0.0.1:1502";
  bool rtu_pty = false;
  int unit = 1;
  double height_m = 0.1;
  double tilt_deg = 0.0;
  double load_kg = 0.0;
  int status = forklift::mast_sensor::kStatusAllGood;
  std::string fault = "none";
  int exception_code = 4;
  double seconds = 0.0;
};

int run_sim_mast(const SimMastOptions& o) {
  using namespace forklift::sim;
  const std::size_t colon = o.listen.rfind(':');
  int port = -1;
  try {
    if (colon != std::string::npos) port = std::stoi(o.listen.substr(colon + 1));
  } catch (const std::exception&) {
    port = -1;
  }
  if (!o.rtu_pty && (port < 0 || port > 65535)) {
    std::cerr << "forkliftctl: error: --listen wants HOST:PORT, not '" << o.listen << "'\n";
    return 2;
  }
  SimMastSensorConfig config;
  config.unit = o.unit;
  const forklift::mast_sensor::MastValues values{o.height_m, o.tilt_deg * std::numbers::pi / 180.0,
                                                 o.load_kg, static_cast<std::uint16_t>(o.status)};
  auto source = [values] { return values; };
  auto server = o.rtu_pty
                    ? SimMastSensorServer::open_rtu_pty(config, source)
                    : SimMastSensorServer::listen_tcp(config, source, o.listen.substr(0, colon),
                                                      static_cast<std::uint16_t>(port));
  if (!server) {
    std::cerr << "forkliftctl: error: cannot serve the simulated mast sensor: "
              << server.error().what << '\n';
    return 1;
  }
  MastSensorFault fault = MastSensorFault::kNone;
  if (o.fault == "silent") fault = MastSensorFault::kSilent;
  if (o.fault == "exception") fault = MastSensorFault::kException;
  if (o.fault == "crc") fault = MastSensorFault::kCorruptCrc;
  if (auto r = (*server)->set_fault(fault, static_cast<std::uint8_t>(o.exception_code)); !r) {
    std::cerr << "forkliftctl: error: --fault " << o.fault << ": " << r.error().what << '\n';
    return 2;
  }
  // The URL a client uses, on one line, so scripts can read it.
  if (o.rtu_pty) {
    std::cout << "modbus-rtu://" << (*server)->pty_path() << "?slave=" << o.unit << std::endl;
  } else {
    std::cout << "modbus-tcp://" << o.listen.substr(0, colon) << ':' << (*server)->port()
              << "?unit=" << o.unit << std::endl;
  }
  struct sigaction action {};
  action.sa_handler = on_stop_mast_signal;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop_mast.load()) {
    if (o.seconds > 0.0 &&
        std::chrono::steady_clock::now() - start >= std::chrono::duration<double>(o.seconds)) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const SimMastSensorStats stats = (*server)->stats();
  (*server)->stop();
  std::cerr << "sim mast-sensor: " << stats.requests << " request(s), " << stats.replies
            << " repl(ies), " << stats.exceptions << " exception(s), " << stats.ignored
            << " ignored, " << stats.corrupted << " corrupted\n";
  return 0;
}

}  // namespace

void add_sim_mast_sensor_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* sim = command_group(app, "sim", "simulated devices");
  auto o = std::make_shared<SimMastOptions>();
  auto* cmd = sim->add_subcommand(
      "mast-sensor", "run the simulated mast/load sensor (a libmodbus server) on TCP or a pty");
  cmd->add_option("--listen", o->listen, "HOST:PORT for Modbus TCP (port 0 picks one)")
      ->capture_default_str();
  cmd->add_flag("--rtu-pty", o->rtu_pty, "serve Modbus RTU on a pty instead and print its URL");
  cmd->add_option("--unit", o->unit, "slave address / unit id")
      ->check(CLI::Range(1, 247))
      ->capture_default_str();
  cmd->add_option("--height", o->height_m, "lift height, m")->capture_default_str();
  cmd->add_option("--tilt-deg", o->tilt_deg, "tilt, deg (positive = mast top forward)")
      ->capture_default_str();
  cmd->add_option("--load-kg", o->load_kg, "load on the forks, kg")->capture_default_str();
  cmd->add_option("--status", o->status, "status word")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--fault", o->fault, "injected fault")
      ->check(CLI::IsMember({"none", "silent", "exception", "crc"}))
      ->capture_default_str();
  cmd->add_option("--exception-code", o->exception_code, "code for --fault exception")
      ->check(CLI::Range(1, 11))
      ->capture_default_str();
  cmd->add_option("--seconds", o->seconds, "stop after this long (0 = until SIGINT/SIGTERM)");
  registry.on(cmd, [o] { return run_sim_mast(*o); });
}

}  // namespace forkliftctl
