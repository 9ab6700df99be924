// forkliftctl can monitor / can check.
#include <memory>

#include "forkliftctl/can_tools.hpp"
#include "forkliftctl/commands.hpp"

namespace forkliftctl {

void add_can_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* can = command_group(app, "can", "CAN tools, decoded with the project's DBC");

  struct Monitor {
    std::string iface;
    std::uint64_t count = 0;
    double seconds = 0.0;
  };
  auto m = std::make_shared<Monitor>();
  auto* monitor = can->add_subcommand("monitor", "print decoded frames from a SocketCAN interface");
  monitor->add_option("--iface", m->iface, "e.g. can0, vcan0")->required();
  monitor->add_option("--count", m->count, "stop after this many frames (0 = never)");
  monitor->add_option("--seconds", m->seconds, "stop after this long (0 = never)");
  registry.on(monitor, [m] { return can_monitor(m->iface, m->count, m->seconds); });

  auto log = std::make_shared<std::string>();
  auto* check = can->add_subcommand(
      "check", "check a candump log: every DBC frame's CRC and rolling counter (exit 1 if not)");
  check->add_option("--log", *log, "candump output (-L or the default format)")->required();
  registry.on(check, [log] { return can_check(*log); });
}

}  // namespace forkliftctl
