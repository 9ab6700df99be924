// The full single-scan pallet detector on 1081-step scans (with and without a VOI, both face
// estimators) and the truck-bed detector on a pair of vertical scans.
#include <benchmark/benchmark.h>

#include "bench_perception_scenes.hpp"
#include "perception/pallet_detector.hpp"
#include "perception/truck_detector.hpp"

namespace {

using namespace forklift;

void BM_PalletDetect(benchmark::State& state, perception::FaceEstimator estimator) {
  const double range = static_cast<double>(state.range(0));
  // The tine lidar sits 1.1 m ahead of the heel at y = 0.264: the face is `range` ahead of it.
  const auto scenario = bench::bench_scenario(range + 1.1, 0.264, 8.0, false);
  const auto scan = bench::bench_scan(scenario, scenario.mounts.tine, 0.095, 0);
  perception::PalletDetectorConfig config;
  config.estimator = estimator;
  perception::PalletDetector detector(config);
  const perception::Voi voi{range, 0.05, 1.0};
  bool detected = false;
  for (auto _ : state) {
    const auto d = detector.detect(*scan, voi);
    detected = d.detected;
    benchmark::DoNotOptimize(d);
  }
  state.counters["detected"] = detected ? 1.0 : 0.0;
}
BENCHMARK_CAPTURE(BM_PalletDetect, edgefind, perception::FaceEstimator::kEdgeFind)
    ->Arg(1)
    ->Arg(3)
    ->Arg(5)
    ->Arg(8)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PalletDetect, hough, perception::FaceEstimator::kHough)
    ->Arg(1)
    ->Arg(3)
    ->Arg(5)
    ->Arg(8)
    ->Unit(benchmark::kMicrosecond);

void BM_PalletDetectAll(benchmark::State& state) {
  const double range = static_cast<double>(state.range(0));
  const auto scenario = bench::bench_scenario(range + 1.1, 0.264, 8.0, false);
  const auto scan = bench::bench_scan(scenario, scenario.mounts.tine, 0.095, 0);
  perception::PalletDetector detector;
  std::size_t found = 0;
  for (auto _ : state) {
    const auto all = detector.detect_all(*scan);
    found = all.size();
    benchmark::DoNotOptimize(all);
  }
  state.counters["found"] = static_cast<double>(found);
}
BENCHMARK(BM_PalletDetectAll)->Arg(3)->Unit(benchmark::kMicrosecond);

void BM_TruckDetect(benchmark::State& state) {
  const auto scenario = bench::bench_scenario(4.0, 0.0, 0.0, true);
  const double mast = 0.5;  // vertical lidars 0.5 m above the tines: 1.0 m above the ground
  const auto left = bench::bench_scan(scenario, scenario.mounts.left, mast, 1);
  const auto right = bench::bench_scan(scenario, scenario.mounts.right, mast, 2);
  perception::TruckDetectorConfig config;
  config.left = {0.0, 0.55, mast + 0.5, 0.0, true};
  config.right = {0.0, -0.55, mast + 0.5, 0.0, true};
  perception::TruckDetector detector(config);
  bool detected = false;
  for (auto _ : state) {
    const auto d = detector.detect(*left, *right);
    detected = d.detected;
    benchmark::DoNotOptimize(d);
  }
  state.counters["detected"] = detected ? 1.0 : 0.0;
}
BENCHMARK(BM_TruckDetect)->Unit(benchmark::kMicrosecond);

}  // namespace
