// forkliftctl status / jog / mast / stop: requests to the running daemon.
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "app/command_server.hpp"
#include "forkliftctl/commands.hpp"
#include "forkliftctl/status_text.hpp"

namespace forkliftctl {

namespace {

using nlohmann::json;

// Sends a command; prints the daemon's refusal and returns 1 if it said no.
int command(const std::string& socket, const json& body) {
  const json reply = forklift::app::send_request(socket, body);
  if (!reply.value("ok", false)) {
    std::cerr << "forkliftctl: forkliftd refused: " << reply.value("error", "no reason given")
              << '\n';
    return 1;
  }
  return 0;
}

}  // namespace

void add_daemon_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals) {
  auto json_flag = std::make_shared<bool>(false);
  auto* status = app.add_subcommand("status", "state, loop statistics and device health");
  status->add_flag("--json", *json_flag, "print the status as JSON");
  registry.on(status, [&globals, json_flag] {
    const json reply = forklift::app::send_request(globals.socket, {{"cmd", "status"}});
    if (!reply.value("ok", false)) {
      std::cerr << "forkliftctl: " << reply.value("error", "status failed") << '\n';
      return 1;
    }
    std::cout << (*json_flag ? reply["status"].dump(2) + "\n" : status_text(reply["status"]));
    return 0;
  });

  struct Jog {
    double speed = 0.0;
    double steer_deg = 0.0;
    std::optional<double> for_s;
    std::string mode = "travel";
  };
  auto jog_args = std::make_shared<Jog>();
  auto* jog = app.add_subcommand("jog", "drive at a speed and steering angle for a while (bench)");
  jog->add_option("--speed", jog_args->speed, "m/s, negative = reverse")->required();
  jog->add_option("--steer", jog_args->steer_deg, "rear steering angle, degrees, positive left")
      ->required();
  jog->add_option("--for", jog_args->for_s, "seconds (default: bench.default_duration_s)");
  jog->add_option("--mode", jog_args->mode,
                  "speed limits: travel, approach or insertion (the last two need the tine LIDAR)")
      ->check(CLI::IsMember({"travel", "approach", "insertion"}));
  registry.on(jog, [&globals, jog_args] {
    json body = {{"cmd", "jog"},
                 {"speed_mps", jog_args->speed},
                 {"steer_deg", jog_args->steer_deg},
                 {"mode", jog_args->mode}};
    if (jog_args->for_s) body["for_s"] = *jog_args->for_s;
    return command(globals.socket, body);
  });

  struct Mast {
    std::optional<double> lift;
    std::optional<double> tilt_deg;
    std::optional<double> for_s;
  };
  auto mast_args = std::make_shared<Mast>();
  auto* mast = app.add_subcommand("mast", "move the mast: lift velocity and/or tilt target");
  mast->add_option("--lift", mast_args->lift, "lift velocity, m/s, positive raises");
  mast->add_option("--tilt", mast_args->tilt_deg, "tilt target, degrees, positive forward");
  mast->add_option("--for", mast_args->for_s, "seconds the lift velocity holds");
  registry.on(mast, [&globals, mast_args] {
    if (!mast_args->lift && !mast_args->tilt_deg) {
      std::cerr << "forkliftctl: mast needs --lift and/or --tilt\n";
      return 2;
    }
    json body = {{"cmd", "mast"}};
    if (mast_args->lift) body["lift_mps"] = *mast_args->lift;
    if (mast_args->tilt_deg) body["tilt_deg"] = *mast_args->tilt_deg;
    if (mast_args->for_s) body["for_s"] = *mast_args->for_s;
    return command(globals.socket, body);
  });

  // Missions (CONTRACTS.md): pickup --from ground|truck --voi X,Y,R [--frame site|truck], place
  // --on ..., abort.
  struct Directive {
    std::string support = "ground";
    std::string voi;
    std::string frame = "site";
  };
  const auto add_directive = [&](const char* name, const char* support_flag, const char* help) {
    auto args = std::make_shared<Directive>();
    auto* cmd = app.add_subcommand(name, help);
    cmd->add_option(support_flag, args->support, "ground or truck")
        ->check(CLI::IsMember({"ground", "truck"}))
        ->required();
    cmd->add_option("--voi", args->voi, "volume of interest X,Y,R in metres")->required();
    cmd->add_option("--frame", args->frame,
                    "frame of the VOI: site (default) or truck (the truck's frame now)")
        ->check(CLI::IsMember({"site", "truck"}));
    const std::string key = std::string(support_flag).substr(2);
    registry.on(cmd, [&globals, args, name, key] {
      double x = 0.0, y = 0.0, r = 0.0;
      char c1 = 0, c2 = 0;
      std::istringstream in(args->voi);
      if (!(in >> x >> c1 >> y >> c2 >> r) || c1 != ',' || c2 != ',' || !(r > 0.0)) {
        std::cerr << "forkliftctl: --voi must be X,Y,R with R > 0\n";
        return 2;
      }
      const json reply = forklift::app::send_request(
          globals.socket,
          {{"cmd", name}, {key, args->support}, {"voi", {x, y, r}}, {"frame", args->frame}});
      if (!reply.value("ok", false)) {
        std::cerr << "forkliftctl: forkliftd refused: " << reply.value("error", "no reason given")
                  << '\n';
        return 1;
      }
      return 0;
    });
  };
  add_directive("pickup", "--from", "pick up the pallet in a volume of interest");
  add_directive("place", "--on", "set the carried pallet down in a volume of interest");
  auto* abort = app.add_subcommand(
      "abort", "end the mission: controlled stop, tines kept still");
  registry.on(abort, [&globals] { return command(globals.socket, {{"cmd", "abort"}}); });

  auto* stop = app.add_subcommand("stop", "stop every motion now (the truck brakes and holds)");
  registry.on(stop, [&globals] { return command(globals.socket, {{"cmd", "stop"}}); });

  auto* reset = app.add_subcommand(
      "reset", "clear a latched safety stop once its cause is gone (e-stop released, ...)");
  registry.on(reset, [&globals] { return command(globals.socket, {{"cmd", "reset"}}); });
}

}  // namespace forkliftctl
