// forkliftctl: the command line of forkliftd (CONTRACTS.md). Talks to the daemon over its Unix
// socket and runs device tools. Exit codes: 0 success, 1 runtime failure, 2 bad arguments.
#include <CLI/CLI.hpp>
#include <iostream>

#include "app/command_server.hpp"
#include "forklift_version.hpp"
#include "forkliftctl/commands.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"forkliftctl: command line of forkliftd", "forkliftctl"};
  cli.set_version_flag("--version", std::string("forkliftctl ") + forklift::kVersion);
  cli.require_subcommand(1);
  forkliftctl::Globals globals;
  cli.add_option("--socket", globals.socket,
                 "forkliftd's command socket (default: the same 'auto' path the daemon uses)");

  forkliftctl::CommandRegistry registry;
  forkliftctl::add_daemon_commands(cli, registry, globals);
  forkliftctl::add_can_commands(cli, registry);
  forkliftctl::add_sim_truck_commands(cli, registry, globals);
  forkliftctl::add_sim_hokuyo_commands(cli, registry);
  forkliftctl::add_gpio_commands(cli, registry);
  forkliftctl::add_modbus_commands(cli, registry);
  forkliftctl::add_sim_mast_sensor_commands(cli, registry);
  forkliftctl::add_lidar_commands(cli, registry);
  forkliftctl::add_detect_commands(cli, registry);
  forkliftctl::add_eval_perception_commands(cli, registry);
  forkliftctl::add_campaign_commands(cli, registry);
  forkliftctl::add_calibrate_commands(cli, registry, globals);
  forkliftctl::add_demo_commands(cli, registry, globals);
  forkliftctl::add_replay_commands(cli, registry);

  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = cli.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (globals.socket.empty()) {
    globals.socket = forklift::app::default_socket_path(forklift::app::SocketSide::kClient);
  }
  const auto* run = registry.chosen();
  if (run == nullptr) {
    std::cerr << cli.help();
    return 2;
  }
  try {
    return (*run)();
  } catch (const std::exception& e) {
    std::cerr << "forkliftctl: error: " << e.what() << '\n';
    return 1;
  }
}
