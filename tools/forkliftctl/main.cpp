// forkliftctl: the command line of forkliftd (CONTRACTS.md). Talks to the daemon over its Unix
// socket, and runs device tools (CAN monitor and stream check, a standalone simulated truck).
// Exit codes: 0 success, 1 runtime failure, 2 bad arguments.
#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>
#include <optional>

#include "app/command_server.hpp"
#include "forklift_version.hpp"
#include "forkliftctl/can_tools.hpp"
#include "forkliftctl/status_text.hpp"

namespace {

using nlohmann::json;
using forklift::app::default_socket_path;
using forklift::app::send_request;
using forklift::app::SocketSide;

int request(const std::string& socket, const json& body, bool print_json) {
  const json reply = send_request(socket, body);
  if (!reply.value("ok", false)) {
    std::cerr << "forkliftctl: forkliftd refused: " << reply.value("error", "no reason given")
              << '\n';
    return 1;
  }
  if (print_json) std::cout << reply.dump() << '\n';
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{"forkliftctl: command line of forkliftd", "forkliftctl"};
  cli.set_version_flag("--version", std::string("forkliftctl ") + forklift::kVersion);
  cli.require_subcommand(1);
  std::string socket;
  cli.add_option("--socket", socket, "forkliftd's command socket (default: the daemon's 'auto' path)");

  bool status_json = false;
  auto* status = cli.add_subcommand("status", "state, loop statistics and device health");
  status->add_flag("--json", status_json, "print the raw JSON");

  double speed = 0.0;
  double steer_deg = 0.0;
  std::optional<double> jog_for;
  auto* jog = cli.add_subcommand("jog", "drive at a speed and steering angle for a while (bench test)");
  jog->add_option("--speed", speed, "m/s, negative = reverse")->required();
  jog->add_option("--steer", steer_deg, "rear steering angle, degrees, positive turns left")
      ->required();
  jog->add_option("--for", jog_for, "seconds (default: the daemon's bench.default_duration_s)");

  std::optional<double> lift;
  std::optional<double> tilt_deg;
  std::optional<double> mast_for;
  auto* mast = cli.add_subcommand("mast", "move the mast: lift velocity and/or tilt target");
  auto* lift_opt = mast->add_option("--lift", lift, "lift velocity, m/s, positive raises");
  auto* tilt_opt = mast->add_option("--tilt", tilt_deg, "tilt target, degrees, positive forward");
  mast->add_option("--for", mast_for, "seconds the lift velocity holds");
  (void)lift_opt;
  (void)tilt_opt;

  cli.add_subcommand("stop", "stop every motion now (the truck brakes and holds)");

  auto* can = cli.add_subcommand("can", "CAN tools, decoded with the project's DBC");
  can->require_subcommand(1);
  std::string iface;
  std::uint64_t monitor_count = 0;
  double monitor_seconds = 0.0;
  auto* monitor = can->add_subcommand("monitor", "print decoded frames from a SocketCAN interface");
  monitor->add_option("--iface", iface, "e.g. can0, vcan0")->required();
  monitor->add_option("--count", monitor_count, "stop after this many frames (0 = never)");
  monitor->add_option("--seconds", monitor_seconds, "stop after this long (0 = never)");
  std::string log_file;
  auto* check = can->add_subcommand(
      "check", "check a candump log: every DBC frame's CRC and rolling counter (exit 1 if not clean)");
  check->add_option("--log", log_file, "candump output (-L or default format)")->required();

  auto* sim = cli.add_subcommand("sim", "simulated devices");
  sim->require_subcommand(1);
  std::string truck_can;
  std::uint64_t truck_seed = 1;
  double truck_seconds = 0.0;
  auto* truck = sim->add_subcommand(
      "truck", "run the simulated truck (drive-by-wire gateway + model) on a SocketCAN interface");
  truck->add_option("--can", truck_can, "socketcan:IFACE")->required();
  truck->add_option("--seed", truck_seed, "noise seed");
  truck->add_option("--seconds", truck_seconds, "stop after this long (0 = until SIGINT/SIGTERM)");

  std::string fault_endpoint = "forkliftd";
  std::optional<double> fault_drop;
  std::optional<double> fault_delay;
  std::optional<double> fault_corrupt;
  std::optional<bool> fault_stuck;
  std::optional<bool> fault_bus_off;
  std::optional<bool> fault_estop;
  std::optional<bool> fault_override;
  bool fault_clear = false;
  auto* fault = sim->add_subcommand(
      "fault", "inject a fault into the daemon's simulated devices (sim.toml): the vehicle bus "
               "or the truck");
  fault->add_option("--endpoint", fault_endpoint,
                    "whose frames: forkliftd (default), truck, or bus (every sender)");
  fault->add_option("--drop", fault_drop, "probability of dropping each frame (1 = cut)");
  fault->add_option("--delay", fault_delay, "seconds added to every frame's delivery");
  fault->add_option("--corrupt", fault_corrupt, "probability of corrupting one byte of a frame");
  fault->add_option("--stuck", fault_stuck, "repeat the last frame instead of new ones (true/false)");
  fault->add_option("--bus-off", fault_bus_off, "the endpoint's controller goes bus-off (true/false)");
  fault->add_option("--estop", fault_estop, "press / release the truck's e-stop (true/false)");
  fault->add_option("--override", fault_override, "operator override on the truck (true/false)");
  fault->add_flag("--clear", fault_clear, "clear every injected fault first");

  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = cli.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (socket.empty()) socket = default_socket_path(SocketSide::kClient);

  try {
    if (status->parsed()) {
      const json reply = send_request(socket, {{"cmd", "status"}});
      if (!reply.value("ok", false)) {
        std::cerr << "forkliftctl: " << reply.value("error", "status failed") << '\n';
        return 1;
      }
      if (status_json) {
        std::cout << reply["status"].dump(2) << '\n';
      } else {
        std::cout << forkliftctl::status_text(reply["status"]);
      }
      return 0;
    }
    if (jog->parsed()) {
      json body = {{"cmd", "jog"}, {"speed_mps", speed}, {"steer_deg", steer_deg}};
      if (jog_for) body["for_s"] = *jog_for;
      return request(socket, body, false);
    }
    if (mast->parsed()) {
      if (!lift && !tilt_deg) {
        std::cerr << "forkliftctl: mast needs --lift and/or --tilt\n";
        return 2;
      }
      json body = {{"cmd", "mast"}};
      if (lift) body["lift_mps"] = *lift;
      if (tilt_deg) body["tilt_deg"] = *tilt_deg;
      if (mast_for) body["for_s"] = *mast_for;
      return request(socket, body, false);
    }
    if (cli.got_subcommand("stop")) return request(socket, {{"cmd", "stop"}}, false);
    if (monitor->parsed()) return forkliftctl::can_monitor(iface, monitor_count, monitor_seconds);
    if (check->parsed()) return forkliftctl::can_check(log_file);
    if (fault->parsed()) {
      json body = {{"cmd", "sim_fault"}, {"endpoint", fault_endpoint}, {"clear", fault_clear}};
      if (fault_drop) body["drop"] = *fault_drop;
      if (fault_delay) body["delay_s"] = *fault_delay;
      if (fault_corrupt) body["corrupt"] = *fault_corrupt;
      if (fault_stuck) body["stuck"] = *fault_stuck;
      if (fault_bus_off) body["bus_off"] = *fault_bus_off;
      if (fault_estop) body["estop"] = *fault_estop;
      if (fault_override) body["override"] = *fault_override;
      return request(socket, body, false);
    }
    if (truck->parsed()) return forkliftctl::sim_truck(truck_can, truck_seed, truck_seconds);
  } catch (const std::exception& e) {
    std::cerr << "forkliftctl: error: " << e.what() << '\n';
    return 1;
  }
  return 2;
}
