// What forkliftd --record costs the producing threads: one tick's record copied into the
// recorder's ring (the loop), one CAN frame (the loop, through RecordingCanBus) and one scan with
// its request and result (the perception stage). The writer's side (formatting, the disk) runs on
// its own thread and is excluded: the ring is drained outside the timed region.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>

#include "app/recorder.hpp"

namespace {

namespace fs = std::filesystem;
using forklift::app::CycleRecord;
using forklift::app::Recorder;

struct BenchDir {
  BenchDir() {
    std::string pattern = (fs::temp_directory_path() / "bench-record-XXXXXX").string();
    path = ::mkdtemp(pattern.data());
  }
  ~BenchDir() { fs::remove_all(path); }
  BenchDir(const BenchDir&) = delete;
  BenchDir& operator=(const BenchDir&) = delete;
  std::string path;
};

// The writer's work between batches, untimed: the rings hold 32 scans, 256 ticks, 2048 frames.
template <typename Push>
void batched(benchmark::State& state, Recorder& rec, int batch, Push push) {
  int n = 0;
  for (auto _ : state) {
    push();
    if (++n == batch) {
      state.PauseTiming();
      rec.drain();
      n = 0;
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_RecordTick(benchmark::State& state) {
  BenchDir dir;
  Recorder rec(dir.path, {});
  auto tick = std::make_unique<CycleRecord>();
  tick->events = 3;
  batched(state, rec, 200, [&] {
    ++tick->cycle;
    rec.cycle(*tick);
  });
  if (rec.stats().dropped != 0) state.SkipWithError("the ring overflowed");
}
// Fixed iteration counts: the untimed drains write every record to disk (a scan is ~10 kB).
BENCHMARK(BM_RecordTick)->Iterations(50000);

void BM_RecordCanFrame(benchmark::State& state) {
  BenchDir dir;
  Recorder rec(dir.path, {});
  forklift::hal::CanFrame frame;
  frame.id = 0x200;
  frame.len = 8;
  batched(state, rec, 1000, [&] { rec.can_frame(frame, false, 1.0); });
  if (rec.stats().dropped != 0) state.SkipWithError("the ring overflowed");
}
BENCHMARK(BM_RecordCanFrame)->Iterations(200000);

void BM_RecordScan(benchmark::State& state) {
  BenchDir dir;
  Recorder rec(dir.path, {});
  auto scan = std::make_unique<forklift::hokuyo::Scan>();
  scan->count = 1081;
  scan->has_intensity = true;
  const forklift::perception::PerceptionRequest request;
  auto event = std::make_unique<forklift::perception::PerceptionEvent>();
  batched(state, rec, 30, [&] {
    ++scan->scan_counter;
    rec.scan(0, *scan, request, *event);
  });
  if (rec.stats().dropped != 0) state.SkipWithError("the ring overflowed");
}
BENCHMARK(BM_RecordScan)->Iterations(3000);

}  // namespace
