// Cost of the simulated LIDARs: one full UTM-30LX scan (1081 rays) of the scenario scenes, for the
// tine sensor facing a pallet and a vertical sensor facing a truck, and the three sensors of a
// 40 Hz tick. docs/sim-scene.md quotes the figures.
#include <benchmark/benchmark.h>

#include <memory>

#include "hokuyo/scan.hpp"
#include "sim/lidar_model.hpp"
#include "sim/scenario.hpp"
#include "sim/scene.hpp"

namespace {

using namespace forklift::sim;

struct Fixture {
  Scenario scenario;
  Scene scene;
  std::unique_ptr<RayCaster> caster;
  std::unique_ptr<LidarModel> tine, left, right;
  std::unique_ptr<forklift::hokuyo::Scan> scan = std::make_unique<forklift::hokuyo::Scan>();
  CarriagePose pose;

  // The scenes of config/scenarios/ground_epal.toml and truck_pickup.toml.
  explicit Fixture(bool truck) {
    scenario = parse_scenario(truck ? "[pallet]\nx = 7.2\ny = 0.3\nyaw_deg = 3\non = \"truck\"\n"
                                      "load_height = 0.9\n[truck]\nx = 7.0\n"
                                    : "[pallet]\nx = 6.0\ny = 0.4\nyaw_deg = 8\n",
                              "bench");
    scenario.noise.dropout = 0.005;
    scenario.noise.mixed_pixels = true;
    scene = build_scene(scenario);
    caster = std::make_unique<RayCaster>(scene);
    tine = std::make_unique<LidarModel>(*caster, scenario.noise, 0);
    left = std::make_unique<LidarModel>(*caster, scenario.noise, 1);
    right = std::make_unique<LidarModel>(*caster, scenario.noise, 2);
    pose.mast_height_m = 0.1;
  }
};

void BM_TineScanEpal(benchmark::State& state) {
  Fixture f(false);
  const Eigen::Isometry3d s = sensor_in_site(f.pose, f.scenario.mounts.tine);
  std::uint64_t k = 0;
  for (auto _ : state) {
    f.tine->render(s, k++, *f.scan);
    benchmark::DoNotOptimize(f.scan->ranges_m[540]);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 1081);
}
BENCHMARK(BM_TineScanEpal);

void BM_VerticalScanTruck(benchmark::State& state) {
  Fixture f(true);
  f.pose.x_m = 4.0;
  const Eigen::Isometry3d s = sensor_in_site(f.pose, f.scenario.mounts.left);
  std::uint64_t k = 0;
  for (auto _ : state) {
    f.left->render(s, k++, *f.scan);
    benchmark::DoNotOptimize(f.scan->ranges_m[540]);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 1081);
}
BENCHMARK(BM_VerticalScanTruck);

// One 25 ms tick of the three sensors in the truck scene (pallet, bed, undercarriage, wheels).
void BM_ThreeSensorsTruck(benchmark::State& state) {
  Fixture f(true);
  f.pose.x_m = 4.0;
  f.pose.mast_height_m = 1.3;
  std::uint64_t k = 0;
  for (auto _ : state) {
    f.tine->render(sensor_in_site(f.pose, f.scenario.mounts.tine), k, *f.scan);
    f.left->render(sensor_in_site(f.pose, f.scenario.mounts.left), k, *f.scan);
    f.right->render(sensor_in_site(f.pose, f.scenario.mounts.right), k, *f.scan);
    ++k;
    benchmark::DoNotOptimize(f.scan->ranges_m[540]);
  }
  // Share of one core at 40 Hz = 40 * time per iteration.
  state.counters["core_share_at_40Hz"] =
      benchmark::Counter(static_cast<double>(state.iterations()) / 40.0,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ThreeSensorsTruck);

void BM_SingleRay(benchmark::State& state) {
  Fixture f(true);
  const Ray ray{Eigen::Vector3d(4.0, 0.5, 1.0), Eigen::Vector3d(1, 0, 0.1).normalized()};
  for (auto _ : state) benchmark::DoNotOptimize(f.caster->cast(ray, 30.0));
}
BENCHMARK(BM_SingleRay);

}  // namespace
