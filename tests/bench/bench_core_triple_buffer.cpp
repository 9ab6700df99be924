// TripleBuffer: the writer's publish and the reader's read, clean (nothing new) and fresh.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>

#include "core/loop_stats.hpp"
#include "hal/utility/triple_buffer.hpp"

namespace {

using forklift::core::LoopStatsSnapshot;
using forklift::hal::TripleBuffer;

void BM_TripleBuffer_WriteU64(benchmark::State& state) {
  auto buffer = std::make_unique<TripleBuffer<std::uint64_t>>();
  std::uint64_t v = 0;
  for (auto _ : state) buffer->write(v++);
  benchmark::DoNotOptimize(buffer->read());
}
BENCHMARK(BM_TripleBuffer_WriteU64);

void BM_TripleBuffer_ReadClean(benchmark::State& state) {
  auto buffer = std::make_unique<TripleBuffer<std::uint64_t>>(7);
  for (auto _ : state) benchmark::DoNotOptimize(buffer->read());
}
BENCHMARK(BM_TripleBuffer_ReadClean);

void BM_TripleBuffer_WriteThenReadFresh(benchmark::State& state) {
  auto buffer = std::make_unique<TripleBuffer<std::uint64_t>>();
  std::uint64_t v = 0;
  for (auto _ : state) {
    buffer->write(v++);
    benchmark::DoNotOptimize(buffer->read());
  }
}
BENCHMARK(BM_TripleBuffer_WriteThenReadFresh);

// What the loop executor publishes every cycle.
void BM_TripleBuffer_WriteLoopStatsSnapshot(benchmark::State& state) {
  auto buffer = std::make_unique<TripleBuffer<LoopStatsSnapshot>>();
  LoopStatsSnapshot s;
  for (auto _ : state) {
    ++s.cycles;
    buffer->write(s);
  }
  benchmark::DoNotOptimize(buffer->read());
  state.counters["bytes"] = sizeof(LoopStatsSnapshot);
}
BENCHMARK(BM_TripleBuffer_WriteLoopStatsSnapshot);

void BM_TripleBuffer_ReadFreshLoopStatsSnapshotCopy(benchmark::State& state) {
  auto buffer = std::make_unique<TripleBuffer<LoopStatsSnapshot>>();
  LoopStatsSnapshot s;
  for (auto _ : state) {
    ++s.cycles;
    buffer->write(s);
    LoopStatsSnapshot copy = buffer->read();
    benchmark::DoNotOptimize(copy);
  }
}
BENCHMARK(BM_TripleBuffer_ReadFreshLoopStatsSnapshotCopy);

}  // namespace
