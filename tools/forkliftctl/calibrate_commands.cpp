// forkliftctl calibrate tine-lidar: the daemon drives a short calibration manoeuvre in front of a
// pallet (mission::Action::kCalibrate), fits the tine LIDAR's mounting from its own detections and
// odometry, and applies it; this command follows it and, with --write, puts the result into the
// configuration file ([lidar.tine] mount_y_m and mount_yaw_deg, comments kept).
#include <fmt/format.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include "app/command_server.hpp"
#include "app/config.hpp"
#include "app/config_edit.hpp"
#include "forkliftctl/commands.hpp"

namespace forkliftctl {

namespace {
using nlohmann::json;
}

void add_calibrate_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals) {
  CLI::App* group = command_group(app, "calibrate", "calibrate a sensor from the truck's own data");
  struct Options {
    std::string voi;
    std::string from = "ground";
    std::string write;
    double timeout_s = 180.0;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = group->add_subcommand(
      "tine-lidar",
      "fit the tine LIDAR's mounting (yaw, lateral offset): the truck drives arcs and a short "
      "straight approach in front of the pallet in the VOI (on a level floor without slip)");
  cmd->add_option("--voi", o->voi, "the target pallet's volume of interest X,Y,R (site frame)")
      ->required();
  cmd->add_option("--from", o->from, "ground or truck")->check(CLI::IsMember({"ground", "truck"}));
  cmd->add_option("--write", o->write,
                  "configuration file to write the calibrated mount into (the one forkliftd runs)");
  cmd->add_option("--timeout", o->timeout_s, "seconds to wait for the manoeuvre and the fit")
      ->check(CLI::PositiveNumber);
  registry.on(cmd, [&globals, o] {
    double x = 0.0, y = 0.0, r = 0.0;
    char c1 = 0, c2 = 0;
    std::istringstream in(o->voi);
    if (!(in >> x >> c1 >> y >> c2 >> r) || c1 != ',' || c2 != ',' || !(r > 0.0)) {
      std::cerr << "forkliftctl: --voi must be X,Y,R with R > 0\n";
      return 2;
    }
    if (!o->write.empty()) {
      try {
        (void)forklift::app::load_config(o->write);  // it must be a configuration to begin with
      } catch (const forklift::app::ConfigError& e) {
        std::cerr << e.what() << '\n';
        return 2;
      }
    }
    const json reply = forklift::app::send_request(
        globals.socket,
        {{"cmd", "calibrate"}, {"lidar", "tine"}, {"from", o->from}, {"voi", {x, y, r}}});
    if (!reply.value("ok", false)) {
      std::cerr << "forkliftctl: forkliftd refused: " << reply.value("error", "no reason given")
                << '\n';
      return 1;
    }
    // Follow the mission until it ends.
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration<double>(o->timeout_s);
    json m;
    json status;
    std::string last;
    for (;;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const json s = forklift::app::send_request(globals.socket, {{"cmd", "status"}});
      if (!s.value("ok", false)) continue;
      status = s["status"];
      m = status["mission"];
      const std::string state = m.value("state", "");
      const std::string line = state + " " + m.value("phase", "");
      if (line != last) {
        std::cerr << "calibrate: " << line << '\n';
        last = line;
      }
      if (state == "done" || state == "failed" || state == "aborted") break;
      if (std::chrono::steady_clock::now() > deadline) {
        (void)forklift::app::send_request(globals.socket, {{"cmd", "abort"}});
        std::cerr << "forkliftctl: calibration timed out after " << o->timeout_s << " s (aborted)\n";
        return 1;
      }
    }
    if (m.value("state", "") != "done" || !m.contains("calibration")) {
      std::cerr << "forkliftctl: calibration failed: "
                << (m.contains("failure") ? m["failure"].value("reason", "?") : m.value("state", ""))
                << '\n';
      return 1;
    }
    const json& c = m["calibration"];
    std::cout << fmt::format(
        "tine LIDAR: yaw correction {:+.3f} deg (sigma {:.3f}), lateral {:+.1f} mm (sigma {:.1f}) "
        "from {} detections ({} rejected)\n",
        c["delta_yaw_deg"].get<double>(), c["delta_yaw_sigma_deg"].get<double>(),
        1000.0 * c["delta_y_m"].get<double>(), 1000.0 * c["delta_y_sigma_m"].get<double>(),
        c["used"].get<int>(), c["rejected"].get<int>());
    if (!c.value("observable", false)) {
      std::cerr << "forkliftctl: not observable well enough (yaw "
                << (c.value("yaw_observable", false) ? "ok" : "not") << ", lateral "
                << (c.value("lateral_observable", false) ? "ok" : "not")
                << "): nothing applied or written; repeat on a level floor\n";
      return 1;
    }
    const json& mount = status["mission"]["tine_mount"];
    std::cout << fmt::format("applied: mount y {:.6f} m, yaw {:.4f} deg\n",
                             mount["y_m"].get<double>(), mount["yaw_deg"].get<double>());
    if (!o->write.empty()) {
      std::string diff;
      const forklift::Result<void> w = forklift::app::set_lidar_mount_keys(
          o->write, "tine", mount["y_m"].get<double>(), mount["yaw_deg"].get<double>(), &diff);
      if (!w.ok()) {
        std::cerr << "forkliftctl: cannot write " << o->write << ": " << w.error().what << '\n';
        return 1;
      }
      std::cout << "written to " << o->write << ":\n" << diff;
    }
    return 0;
  });
}

}  // namespace forkliftctl
