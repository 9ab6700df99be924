// forkliftctl sim truck / sim fault.
#include <iostream>
#include <memory>
#include <optional>

#include "app/command_server.hpp"
#include "forkliftctl/can_tools.hpp"
#include "forkliftctl/commands.hpp"

namespace forkliftctl {

void add_sim_truck_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals) {
  CLI::App* sim = command_group(app, "sim", "simulated devices");

  struct Truck {
    std::string can;
    std::uint64_t seed = 1;
    double seconds = 0.0;
  };
  auto t = std::make_shared<Truck>();
  auto* truck = sim->add_subcommand(
      "truck", "run the simulated truck (drive-by-wire gateway + model) on a SocketCAN interface");
  truck->add_option("--can", t->can, "socketcan:IFACE")->required();
  truck->add_option("--seed", t->seed, "noise seed");
  truck->add_option("--seconds", t->seconds, "stop after this long (0 = until SIGINT/SIGTERM)");
  registry.on(truck, [t] { return sim_truck(t->can, t->seed, t->seconds); });

  struct Fault {
    std::string endpoint = "forkliftd";
    std::optional<double> drop, delay, corrupt;
    std::optional<bool> stuck, bus_off, estop, override_active, estop_button;
    std::optional<std::string> mast_sensor, lidar, can_error;
    std::optional<double> lidar_stall_s;
    bool clear = false;
  };
  auto f = std::make_shared<Fault>();
  auto* fault = sim->add_subcommand(
      "fault", "inject a fault into the running daemon's simulated devices (sim.toml)");
  fault->add_option("--endpoint", f->endpoint,
                    "whose frames: forkliftd (default), truck, or bus (every sender)");
  fault->add_option("--drop", f->drop, "probability of dropping each frame (1 = cut the stream)");
  fault->add_option("--delay", f->delay, "seconds added to every frame's delivery");
  fault->add_option("--corrupt", f->corrupt, "probability of corrupting one byte of a frame");
  fault->add_option("--stuck", f->stuck, "repeat the last frame instead of new ones (true/false)");
  fault->add_option("--bus-off", f->bus_off, "the endpoint goes bus-off (true/false)");
  fault->add_option("--estop", f->estop, "press / release the truck's e-stop (true/false)");
  fault->add_option("--override", f->override_active, "operator override (true/false)");
  fault->add_option("--estop-button", f->estop_button,
                    "press / release a button of the e-stop chain on forkliftd's GPIO input");
  fault
      ->add_option("--mast-sensor", f->mast_sensor,
                   "the simulated Modbus mast sensor: none, silent (answers nothing), exception")
      ->check(CLI::IsMember({"none", "silent", "exception"}));
  fault
      ->add_option("--can-error", f->can_error,
                   "the endpoint's controller reports one error frame: error-passive, tx-timeout")
      ->check(CLI::IsMember({"error-passive", "tx-timeout"}));
  fault->add_option("--lidar-stall", f->lidar_stall_s,
                    "seconds the simulated LIDAR (--lidar) goes silent");
  fault->add_option("--lidar", f->lidar,
                    "which LIDAR --lidar-stall stalls: tine (default), left, "
                    "right");
  fault->add_flag("--clear", f->clear, "clear every injected fault first");
  registry.on(fault, [&globals, f] {
    nlohmann::json body = {{"cmd", "sim_fault"}, {"endpoint", f->endpoint}, {"clear", f->clear}};
    if (f->drop) body["drop"] = *f->drop;
    if (f->delay) body["delay_s"] = *f->delay;
    if (f->corrupt) body["corrupt"] = *f->corrupt;
    if (f->stuck) body["stuck"] = *f->stuck;
    if (f->bus_off) body["bus_off"] = *f->bus_off;
    if (f->estop) body["estop"] = *f->estop;
    if (f->override_active) body["override"] = *f->override_active;
    if (f->estop_button) body["estop_button"] = *f->estop_button;
    if (f->mast_sensor) body["mast_sensor"] = *f->mast_sensor;
    if (f->lidar_stall_s) body["lidar_stall_s"] = *f->lidar_stall_s;
    if (f->lidar) body["lidar"] = *f->lidar;
    if (f->can_error) body["can_error"] = *f->can_error;
    const nlohmann::json reply = forklift::app::send_request(globals.socket, body);
    if (!reply.value("ok", false)) {
      std::cerr << "forkliftctl: forkliftd refused: " << reply.value("error", "no reason") << '\n';
      return 1;
    }
    return 0;
  });
}

}  // namespace forkliftctl
