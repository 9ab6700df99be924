// Per-cycle statistics cost: what the loop thread pays to record lateness and execution time.
#include <benchmark/benchmark.h>

#include <cstddef>
#include <random>
#include <vector>

#include "core/loop_stats.hpp"

namespace {

using forklift::core::LatencyHistogram;
using forklift::core::LatencyStats;
using forklift::core::RunningStats;

// Log-uniform samples from 0.5 us to 2 s, so every bucket (overflow included) gets hits.
std::vector<double> samples() {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> exponent(-0.3, 6.3);
  std::vector<double> v(4096);
  for (double& x : v) x = std::pow(10.0, exponent(rng));
  return v;
}

void BM_LatencyHistogram_Add(benchmark::State& state) {
  const std::vector<double> v = samples();
  LatencyHistogram h;
  std::size_t i = 0;
  for (auto _ : state) {
    h.add(v[i++ & 4095]);
  }
  benchmark::DoNotOptimize(h.count());
}
BENCHMARK(BM_LatencyHistogram_Add);

void BM_RunningStats_Add(benchmark::State& state) {
  const std::vector<double> v = samples();
  RunningStats s;
  std::size_t i = 0;
  for (auto _ : state) {
    s.add(v[i++ & 4095]);
  }
  benchmark::DoNotOptimize(s.mean());
}
BENCHMARK(BM_RunningStats_Add);

void BM_LatencyStats_AddAndSummary(benchmark::State& state) {
  const std::vector<double> v = samples();
  LatencyStats s;
  std::size_t i = 0;
  for (auto _ : state) {
    s.add(v[i++ & 4095]);
    benchmark::DoNotOptimize(s.summary());
  }
}
BENCHMARK(BM_LatencyStats_AddAndSummary);

void BM_LatencyHistogram_Percentile(benchmark::State& state) {
  LatencyHistogram h;
  for (double x : samples()) h.add(x);
  for (auto _ : state) benchmark::DoNotOptimize(h.percentile(99.0));
}
BENCHMARK(BM_LatencyHistogram_Percentile);

}  // namespace
