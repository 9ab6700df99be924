#pragma once
// Scans for the perception benchmarks, rendered by the scene simulator (src/sim): a pallet face
// a few metres ahead of the tine lidar, and the left/right vertical scans of a truck bed.
#include <memory>
#include <string>

#include "hokuyo/scan.hpp"
#include "sim/lidar_model.hpp"
#include "sim/ray_caster.hpp"
#include "sim/scene.hpp"

namespace forklift::bench {

inline sim::Scenario bench_scenario(double pallet_x, double pallet_y, double yaw_deg, bool truck) {
  // With a truck, the pallet stands on its bed 0.2 m in from the edge at pallet_x.
  std::string text =
      "[pallet]\ntype = \"epal\"\nx = " + std::to_string(truck ? pallet_x + 0.2 : pallet_x) +
      "\ny = " + std::to_string(pallet_y) + "\nyaw_deg = " + std::to_string(yaw_deg) +
      (truck ? "\non = \"truck\"" : "\non = \"ground\"") +
      "\n[noise]\nrange_sigma_m = 0.01\ndropout = 0.005\n"
      "mixed_pixels = true\nseed = 3\n";
  if (truck) {
    text += "[truck]\nbed_height = 1.25\nx = " + std::to_string(pallet_x) + "\ny = 0.0\n";
    text += "[[clutter]]\nx = 14.0\ny = 0.0\nlength = 0.3\nwidth = 8.0\nheight = 2.5\n";
  } else {
    text += "[[clutter]]\nx = " + std::to_string(pallet_x + 3.0) +
            "\ny = 0.0\nlength = 0.3\nwidth = 8.0\nheight = 2.5\n";
  }
  return sim::parse_scenario(text, "bench");
}

// One noisy scan of `scenario` from the sensor `mount` with the carriage at `mast_height_m`.
inline std::unique_ptr<hokuyo::Scan> bench_scan(const sim::Scenario& scenario,
                                                const sim::Mount& mount, double mast_height_m,
                                                std::uint32_t sensor) {
  const sim::Scene scene = sim::build_scene(scenario);
  const sim::RayCaster caster(scene);
  const sim::LidarModel model(caster, scenario.noise, sensor);
  auto scan = std::make_unique<hokuyo::Scan>();
  model.render(sim::sensor_in_site({0.0, 0.0, 0.0, mast_height_m, 0.0}, mount), 0, *scan);
  return scan;
}

}  // namespace forklift::bench
