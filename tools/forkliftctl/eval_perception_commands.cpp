// forkliftctl sim eval-perception: detection rate, false positives and pose errors of the
// perception detectors on simulated scans (src/app/perception_eval).
#include <iostream>
#include <memory>
#include <sstream>

#include "app/perception_eval.hpp"
#include "forkliftctl/commands.hpp"
#include "sim/scenario.hpp"

namespace forkliftctl {

namespace {

std::optional<std::array<double, 2>> parse_pair(const std::string& text, const char* flag) {
  if (text.empty()) return std::nullopt;
  std::array<double, 2> v{};
  char comma = 0;
  std::istringstream in(text);
  if (!(in >> v[0] >> comma >> v[1]) || comma != ',' || !(v[1] >= v[0])) {
    throw CLI::ValidationError(flag, "must be LO,HI with LO <= HI");
  }
  return v;
}

}  // namespace

void add_eval_perception_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* sim = command_group(app, "sim", "simulated devices");
  struct Options {
    std::string scenario, estimator = "edgefind", range, truck_range, truck_height, out;
    std::vector<std::string> conditions;
    bool table = false;
    bool json = false, no_voi = false, no_extrinsic = false;
    forklift::app::PerceptionEvalOptions eval;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = sim->add_subcommand(
      "eval-perception", "render scans of a scenario and measure the pallet and truck detectors");
  cmd->add_option("--scenario", o->scenario, "scenario TOML file")->required();
  cmd->add_option("--trials", o->eval.trials, "number of scans (trials)");
  cmd->add_option("--seed", o->eval.seed, "campaign seed");
  cmd->add_option("--estimator", o->estimator, "edgefind (default) or hough")
      ->check(CLI::IsMember({"edgefind", "hough"}));
  cmd->add_flag("--no-voi", o->no_voi, "no volume of interest: search the whole scan");
  cmd->add_option("--range", o->range, "place the pallet LO,HI m ahead of the tine lidar");
  cmd->add_option("--bearing-deg", o->eval.bearing_deg, "... within +- this bearing");
  cmd->add_option("--yaw-deg", o->eval.yaw_deg, "... yawed within +- this of the line of sight");
  cmd->add_option("--pallet", o->eval.pallet, "pallet type: epal, epal-short, gma, block")
      ->check(CLI::IsMember({"epal", "epal-short", "gma", "block"}));
  cmd->add_option("--voi-offset", o->eval.voi_offset_m, "gesture error: VOI centre offset, m");
  cmd->add_option("--voi-radius", o->eval.voi_radius_m, "VOI radius, m");
  cmd->add_flag("--no-extrinsic", o->no_extrinsic, "drop the scenario's extrinsic sensor error");
  cmd->add_option("--truck-range", o->truck_range, "place the bed edge LO,HI m ahead");
  cmd->add_option("--truck-height", o->truck_height, "bed height LO,HI m");
  cmd->add_option("--truck-yaw-deg", o->eval.truck_yaw_deg, "bed heading within +- this");
  cmd->add_option("--truck-sensor-height", o->eval.truck_sensor_height_m,
                  "height of the vertical lidars above the ground, m");
  std::string names;
  for (const auto& c : forklift::sim::scene_conditions()) {
    names += (names.empty() ? "" : ", ") + std::string(c.name);
  }
  cmd->add_option("--condition", o->conditions,
                  "evaluate under this condition of a yard, each on its own (repeatable; 'all' "
                  "for every one): " +
                      names);
  cmd->add_flag("--table", o->table, "print one line per condition instead of the JSON report");
  cmd->add_option("--out", o->out, "write every rendered tine scan to this JSON Lines file");
  cmd->add_flag("--json", o->json, "print the report as JSON (default: indented JSON)");
  registry.on(cmd, [o, names] {
    forklift::app::PerceptionEvalOptions eval = o->eval;
    eval.estimator = o->estimator == "hough" ? forklift::perception::FaceEstimator::kHough
                                             : forklift::perception::FaceEstimator::kEdgeFind;
    eval.use_voi = !o->no_voi;
    eval.extrinsic = !o->no_extrinsic;
    eval.range_m = parse_pair(o->range, "--range");
    eval.truck_range_m = parse_pair(o->truck_range, "--truck-range");
    eval.truck_height_m = parse_pair(o->truck_height, "--truck-height");
    eval.out_scans = o->out;
    for (const std::string& name : o->conditions) {
      if (name == "all") {
        for (const auto& c : forklift::sim::scene_conditions())
          eval.conditions.push_back(c.condition);
        continue;
      }
      const auto c = forklift::sim::scene_condition_from_name(name);
      if (!c) {
        std::cerr << "forkliftctl: --condition: unknown condition '" << name
                  << "' (one of: " << names << ", all)\n";
        return 2;
      }
      eval.conditions.push_back(*c);
    }
    if (o->table && eval.conditions.empty()) {
      std::cerr << "forkliftctl: --table needs --condition\n";
      return 2;
    }
    forklift::sim::Scenario scenario;
    try {
      scenario = forklift::sim::load_scenario(o->scenario);
    } catch (const std::exception& e) {
      std::cerr << e.what() << '\n';
      return 2;
    }
    const auto report = forklift::app::run_perception_eval(scenario, eval);
    if (o->table) {
      std::cout << forklift::app::conditions_table(report);
    } else {
      std::cout << (o->json ? report.dump() : report.dump(2)) << '\n';
    }
    return 0;
  });
}

}  // namespace forkliftctl
