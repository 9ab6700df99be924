// GLPK's simplex on the same LP (1) that DISTFIND solves (compare with BM_DistFind).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "glpk_lp.hpp"

namespace {

void BM_GlpkPrimalLp(benchmark::State& state) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::vector<double> d(static_cast<std::size_t>(state.range(0)));
  for (double& v : d) v = 0.8 * u(rng) + 0.6 * u(rng);
  for (auto _ : state) {
    benchmark::DoNotOptimize(forklift::perception::testing::glpk_primal(d, 3.0, false));
  }
}
BENCHMARK(BM_GlpkPrimalLp)->Arg(100)->Arg(400)->Arg(1081)->Unit(benchmark::kMicrosecond);

}  // namespace
