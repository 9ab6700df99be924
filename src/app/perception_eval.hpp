#pragma once
// How well the perception detectors work on simulated scans: renders single scans of randomized
// scenarios with the scene simulator (src/sim) and runs the pallet and truck-bed detectors
// (src/perception) on them. Lives in app/ because it uses both layers (sim must not depend on
// perception). `forkliftctl sim eval-perception` prints its report.
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "perception/pallet_detector.hpp"
#include "sim/scenario.hpp"
#include "sim/scene_conditions.hpp"

namespace forklift::app {

struct PerceptionEvalOptions {
  int trials = 200;
  std::uint64_t seed = 1;
  perception::FaceEstimator estimator = perception::FaceEstimator::kEdgeFind;
  bool use_voi = true;        // false: every face in the scan is searched (no gesture)
  double voi_offset_m = 0.2;  // gesture error: the VOI centre lies within this of the face centre
  double voi_radius_m = 1.0;
  // Pallet placement relative to the tine lidar, overriding the scenario's pallet pose (ground
  // pallets only): range drawn from range_m, bearing within +-bearing_deg of the lidar's axis,
  // yaw within +-yaw_deg of the line of sight.
  std::optional<std::array<double, 2>> range_m;
  double bearing_deg = 20.0;
  double yaw_deg = 25.0;
  std::string pallet;           // "", "epal", "epal-short", "gma", "block": override the type
  double scan_height_m = 0.07;  // the tine scan plane above the pallet's support
  bool extrinsic = true;        // keep the scenario's extrinsic sensor error
  // Truck beds: edge distance ahead of the vertical lidars drawn from truck_range_m (overrides),
  // heading within +-truck_yaw_deg, height from truck_height_m; the lidars sit
  // truck_sensor_height_m above the ground.
  std::optional<std::array<double, 2>> truck_range_m;
  double truck_yaw_deg = 10.0;
  std::optional<std::array<double, 2>> truck_height_m;
  double truck_sensor_height_m = 1.0;
  std::string out_scans;  // when set, every rendered tine scan is written here (JSON Lines + voi)
  // Conditions of a real yard (sim/scene_conditions.hpp), each evaluated on its own over every
  // trial; empty: the scenario as it is, and the report has no "conditions".
  std::vector<sim::SceneCondition> conditions;
};

// The report (docs/perception.md describes every field).
nlohmann::json run_perception_eval(const sim::Scenario& base, const PerceptionEvalOptions& options);
// One line per condition of a report made with conditions: detection rates (all, 1-5 m, 5-8 m),
// the 1-5 m lateral and yaw p95 with the yaw bound, false positives, other pallets found, and
// the most common miss.
std::string conditions_table(const nlohmann::json& report);

}  // namespace forklift::app
