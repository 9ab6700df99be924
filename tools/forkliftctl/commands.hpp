#pragma once
// How forkliftctl's command groups plug in: each group file adds its subcommands to the CLI11 app
// and registers what runs when one of them was given. main() parses and runs the one chosen.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace forkliftctl {

struct Globals {
  std::string socket;  // --socket, resolved to the default path after parsing when empty
};

class CommandRegistry {
 public:
  // `run` is called when `command` was parsed; its return value is the exit code.
  void on(CLI::App* command, std::function<int()> run) {
    handlers_.emplace_back(command, std::move(run));
  }
  // The handler of the deepest parsed command, or nullptr.
  [[nodiscard]] const std::function<int()>* chosen() const {
    for (const auto& [command, run] : handlers_) {
      if (command->parsed()) return &run;
    }
    return nullptr;
  }

 private:
  std::vector<std::pair<CLI::App*, std::function<int()>>> handlers_;
};

// The subcommand `name` of `parent`, created (requiring one subcommand of its own) if absent, so
// several files can add to one group such as `sim`.
inline CLI::App* command_group(CLI::App& parent, const std::string& name,
                               const std::string& description) {
  for (CLI::App* sub : parent.get_subcommands({})) {
    if (sub->get_name() == name) return sub;
  }
  CLI::App* group = parent.add_subcommand(name, description);
  group->require_subcommand(1);
  return group;
}

// The command groups (one file each).
void add_daemon_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals);
void add_can_commands(CLI::App& app, CommandRegistry& registry);
void add_sim_truck_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals);
void add_sim_hokuyo_commands(CLI::App& app, CommandRegistry& registry);
void add_gpio_commands(CLI::App& app, CommandRegistry& registry);
void add_modbus_commands(CLI::App& app, CommandRegistry& registry);
void add_sim_mast_sensor_commands(CLI::App& app, CommandRegistry& registry);
void add_lidar_commands(CLI::App& app, CommandRegistry& registry);
void add_detect_commands(CLI::App& app, CommandRegistry& registry);
void add_eval_perception_commands(CLI::App& app, CommandRegistry& registry);
void add_campaign_commands(CLI::App& app, CommandRegistry& registry);
void add_calibrate_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals);
void add_demo_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals);
void add_replay_commands(CLI::App& app, CommandRegistry& registry);

}  // namespace forkliftctl
