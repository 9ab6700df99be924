// SpscRing: push+pop on one thread (the cost of the operations themselves) and a producer/consumer
// pair on two threads (throughput including cache-line transfers).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>
#include <thread>

#include "hal/utility/spsc_ring.hpp"

namespace {

using forklift::hal::SpscRing;

void BM_SpscRing_PushPopSameThread(benchmark::State& state) {
  auto ring = std::make_unique<SpscRing<std::uint64_t, 1024>>();
  std::uint64_t value = 0;
  std::uint64_t out = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ring->try_push(value++));
    benchmark::DoNotOptimize(ring->try_pop(out));
  }
  benchmark::DoNotOptimize(out);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SpscRing_PushPopSameThread);

// A 64-byte element (about a LogEvent or a small scan header).
struct Payload64 {
  std::uint64_t words[8];
};

void BM_SpscRing_PushPopSameThread64B(benchmark::State& state) {
  auto ring = std::make_unique<SpscRing<Payload64, 1024>>();
  Payload64 in{};
  Payload64 out{};
  for (auto _ : state) {
    ++in.words[0];
    benchmark::DoNotOptimize(ring->try_push(in));
    benchmark::DoNotOptimize(ring->try_pop(out));
  }
  benchmark::DoNotOptimize(out);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SpscRing_PushPopSameThread64B);

// Items per second through the ring with the producer on this thread and the consumer on another.
// Both sides spin (no yield) as a dedicated pair of cores would; on a loaded 2-core machine the
// figure mostly measures the scheduler.
void BM_SpscRing_TwoThreadThroughput(benchmark::State& state) {
  constexpr std::uint64_t kItems = 1 << 20;
  std::uint64_t checksum = 0;
  for (auto _ : state) {
    auto ring = std::make_unique<SpscRing<std::uint64_t, 1024>>();
    std::uint64_t sum = 0;
    std::thread consumer([&] {
      std::uint64_t v = 0;
      for (std::uint64_t n = 0; n < kItems;) {
        if (ring->try_pop(v)) {
          sum += v;
          ++n;
        }
      }
    });
    for (std::uint64_t i = 0; i < kItems;) {
      if (ring->try_push(i)) ++i;
    }
    consumer.join();
    checksum += sum;
  }
  benchmark::DoNotOptimize(checksum);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kItems));
}
BENCHMARK(BM_SpscRing_TwoThreadThroughput)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
