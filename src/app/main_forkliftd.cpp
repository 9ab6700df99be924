// forkliftd: the controller daemon. Parses the command line, loads the configuration and hands
// over to Daemon. Exit codes (CONTRACTS.md): 0 success, 1 runtime failure, 2 bad arguments or
// configuration.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <optional>

#include "app/config.hpp"
#include "app/daemon.hpp"
#include "app/duration.hpp"
#include "app/logging.hpp"
#include "forklift_version.hpp"
#include "sim/scenario.hpp"

int main(int argc, char** argv) {
  using namespace forklift;
  CLI::App cli{"forkliftd: controller daemon of an autonomous forklift", "forkliftd"};
  std::string config_path;
  std::string run_for_text;
  std::string stats_json;
  std::string log_level;
  std::string record_dir;
  cli.set_version_flag("--version", std::string("forkliftd ") + kVersion);
  cli.add_option("--config", config_path, "configuration file (TOML)")->required();
  cli.add_option("--run-for", run_for_text,
                 "run this long (e.g. 10s), then stop the truck and exit 0");
  cli.add_option("--stats-json", stats_json, "write the loop statistics here at exit");
  cli.add_option("--record", record_dir,
                 "record scans, CAN frames and the loop's decisions into this directory "
                 "(docs/recording.md; overrides [record] dir)");
  cli.add_option("--log-level", log_level,
                 "trace, debug, info, warn, error, critical, off (overrides the configuration)");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = cli.exit(e);
    return code == 0 ? 0 : 2;
  }

  std::optional<double> run_for_s;
  app::Config config;
  try {
    if (!run_for_text.empty()) run_for_s = app::parse_duration_s(run_for_text);
    config = app::load_config(config_path);
    if (!log_level.empty()) config.log.level = log_level;
    if (!record_dir.empty()) config.record.dir = record_dir;
    app::init_logging(config.log.level);
  } catch (const app::ConfigError& e) {
    std::cerr << e.what() << '\n';
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "forkliftd: error: " << e.what() << '\n';
    return 2;
  }

  int code = 1;
  try {
    app::Daemon daemon(config);
    code = daemon.run(run_for_s, stats_json);
  } catch (const app::ConfigError& e) {
    std::cerr << e.what() << '\n';
    code = 2;
  } catch (const sim::ScenarioError& e) {  // the scenario named by [sim] scenario
    std::cerr << e.what() << '\n';
    code = 2;
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    std::cerr << "forkliftd: error: " << e.what() << '\n';
    code = 1;
  }
  app::shutdown_logging();
  return code;
}
