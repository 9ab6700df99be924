// DUALSOLVE / DISTFIND / EDGEFIND on sizes the detector sees: a VOI of ~100-400 points and a
// whole 1081-step scan; both selections of Algorithm 1.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "bench_perception_scenes.hpp"
#include "perception/closest_edge.hpp"
#include "perception/scan_points.hpp"

namespace {

using namespace forklift;
using perception::Vec2;

std::vector<Vec2> random_points(std::size_t n) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::vector<Vec2> x;
  for (std::size_t i = 0; i < n; ++i) x.emplace_back(u(rng), u(rng));
  return x;
}

void BM_DualSolve(benchmark::State& state, perception::Selection selection) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const double nu = static_cast<double>(state.range(1));
  const auto x = random_points(n);
  perception::EdgeWorkspace ws(n);
  const Vec2 a{0.8, 0.6};
  for (auto _ : state) {
    auto s = perception::dual_solve(nu, a, x, ws, selection);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
}
BENCHMARK_CAPTURE(BM_DualSolve, paper, perception::Selection::kPaper)
    ->Args({100, 3})
    ->Args({400, 3})
    ->Args({1081, 3})
    ->Args({1081, 6})
    ->Args({1081, 20})
    ->Args({1081, 200});
BENCHMARK_CAPTURE(BM_DualSolve, nth_element, perception::Selection::kNthElement)
    ->Args({100, 3})
    ->Args({400, 3})
    ->Args({1081, 3})
    ->Args({1081, 6})
    ->Args({1081, 20})
    ->Args({1081, 200});

void BM_DistFind(benchmark::State& state) {
  const auto x = random_points(static_cast<std::size_t>(state.range(0)));
  perception::EdgeWorkspace ws(x.size());
  for (auto _ : state) benchmark::DoNotOptimize(perception::dist_find(3.0, Vec2{1.0, 0.0}, x, ws));
}
BENCHMARK(BM_DistFind)->Arg(100)->Arg(400)->Arg(1081);

// EDGEFIND over the points of a real (simulated) scan inside the volume of interest.
void BM_EdgeFind(benchmark::State& state, perception::Selection selection) {
  const double range = static_cast<double>(state.range(0));
  const auto scenario = bench::bench_scenario(range + 1.1, 0.264, 5.0, false);
  const auto scan = bench::bench_scan(scenario, scenario.mounts.tine, 0.095, 0);
  perception::ScanConverter conv;
  auto pts = conv.convert(*scan);
  std::vector<Vec2> buf(hokuyo::kMaxSteps);
  std::vector<std::uint16_t> steps(hokuyo::kMaxSteps);
  perception::PointSet voi{buf, steps, 0};
  perception::cull_to_voi(pts, {range, 0.0, 1.0}, voi);
  perception::EdgeWorkspace ws(hokuyo::kMaxSteps);
  perception::EdgeSweep sweep{3.0, -0.8, 0.8, 24, selection};
  for (auto _ : state) benchmark::DoNotOptimize(perception::edge_find(sweep, voi.view(), ws));
  state.counters["points"] = static_cast<double>(voi.size);
}
BENCHMARK_CAPTURE(BM_EdgeFind, paper, perception::Selection::kPaper)->Arg(1)->Arg(3)->Arg(6);
BENCHMARK_CAPTURE(BM_EdgeFind, nth_element, perception::Selection::kNthElement)
    ->Arg(1)
    ->Arg(3)
    ->Arg(6);

}  // namespace
