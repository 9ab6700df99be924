// Cost of a manoeuvre: planning one Reeds-Shepp path with OMPL and sampling it every 5 cm (off the
// loop thread), and one PathTracker step (on it, every 10 ms).
#include <benchmark/benchmark.h>

#include <memory>
#include <numbers>

#include "control/path_tracker.hpp"
#include "control/reeds_shepp.hpp"

namespace {

using forklift::control::Path;
using forklift::control::PathTracker;
using forklift::control::PathTrackerConfig;
using forklift::control::plan_reeds_shepp;
using forklift::geometry::Pose2;

constexpr double kPi = std::numbers::pi;

// The goals of the unit tests' manoeuvres, from the origin.
const Pose2 kGoals[] = {
    {3.0, 0.0, 0.0},     // 0: straight ahead, 61 samples
    {3.0, 4.0, 0.0},     // 1: 4 m to the side, one S-bend
    {0.0, 1.0, 0.0},     // 2: parallel shift, two cusps
    {0.0, 0.0, kPi},     // 3: turn on the spot, two cusps
    {40.0, -25.0, 2.0},  // 4: across the site, ~1000 samples
};

void BM_PlanReedsShepp(benchmark::State& state) {
  const Pose2 goal = kGoals[state.range(0)];
  auto path = std::make_unique<Path>();
  for (auto _ : state) {
    const auto r = plan_reeds_shepp({0.0, 0.0, 0.0}, goal, {}, *path);
    benchmark::DoNotOptimize(r.ok());
    benchmark::DoNotOptimize(path->count);
  }
  state.counters["samples"] = static_cast<double>(path->count);
  state.counters["length_m"] = path->length_m;
}
BENCHMARK(BM_PlanReedsShepp)->DenseRange(0, 4);

// One tracking step on a 4 m S-bend, the truck 2 cm off the path midway (window search,
// feed-forward window, steering preview and speed profile all at work).
void BM_PathTrackerStep(benchmark::State& state) {
  auto path = std::make_unique<Path>();
  if (!plan_reeds_shepp({0.0, 0.0, 0.0}, kGoals[1], {}, *path).ok()) {
    state.SkipWithError("no path");
    return;
  }
  const Pose2 on_path = path->samples[path->count / 2].pose;
  const Pose2 truck{on_path.x_m, on_path.y_m + 0.02, on_path.yaw_rad};
  PathTracker tracker{PathTrackerConfig{}};
  for (auto _ : state) {
    // start() every time so the progress stays put; it is a few assignments.
    tracker.start(*path);
    benchmark::DoNotOptimize(tracker.step(truck, 0.5, 0.0, 0.01));
  }
}
BENCHMARK(BM_PathTrackerStep);

}  // namespace
