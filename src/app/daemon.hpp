#pragma once
// forkliftd as an object: builds the devices from the configuration, runs the control loop on the
// fixed-rate executor, serves forkliftctl, talks to systemd, and shuts down through a controlled
// stop. The main thread supervises: signals, --run-for, READY and the watchdog.
#include <optional>
#include <string>

#include "app/config.hpp"

namespace forklift::app {

class Daemon {
 public:
  explicit Daemon(Config config);
  // Runs until SIGINT/SIGTERM or for run_for_s; writes the loop statistics to stats_json_path
  // (if not empty) and prints them. Returns the process exit code.
  int run(std::optional<double> run_for_s, const std::string& stats_json_path);

 private:
  Config config_;
};

}  // namespace forklift::app
