// Decode time of one full UTM-30LX scan (1081 steps) through the byte-at-a-time SCIP decoder:
// MD (ranges) and ME (ranges + intensities), straight into a preallocated Scan.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "hokuyo/scip_decoder.hpp"

namespace {

using forklift::hokuyo::Scan;
using forklift::hokuyo::scip::checksum;
using forklift::hokuyo::scip::Decoder;
using forklift::hokuyo::scip::encode_value;
using forklift::hokuyo::scip::Event;

std::string enc(std::uint32_t value, std::size_t width) {
  std::string s(width, '0');
  (void)encode_value(value, {s.data(), s.size()});
  return s;
}

std::string full_scan(bool intensity) {
  std::string data;
  for (std::uint32_t i = 0; i < 1081; ++i) {
    data += enc(500 + i * 37 % 29000, 3);
    if (intensity) data += enc(i * 13 % 9000, 3);
  }
  const std::string ts = enc(1234567, 4);
  std::string out = std::string(intensity ? "ME" : "MD") + "0000108001000;F0001\n99b\n" + ts +
                    checksum(ts) + "\n";
  for (std::size_t pos = 0; pos < data.size(); pos += 64) {
    const std::string chunk = data.substr(pos, 64);
    out += chunk + checksum(chunk) + "\n";
  }
  return out + "\n";
}

void decode(benchmark::State& state, bool intensity) {
  const std::string bytes = full_scan(intensity);
  auto scan = std::make_unique<Scan>();
  Decoder decoder;
  decoder.set_scan_target(scan.get());
  std::size_t scans = 0;
  for (auto _ : state) {
    for (const char c : bytes) {
      if (decoder.feed(static_cast<std::uint8_t>(c)) == Event::kScan) ++scans;
    }
    benchmark::DoNotOptimize(scan->ranges_m[1080]);
  }
  if (scans != static_cast<std::size_t>(state.iterations()))
    state.SkipWithError("scan not decoded");
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
  state.counters["bytes_per_scan"] = static_cast<double>(bytes.size());
}

void BM_HokuyoDecodeMdScan(benchmark::State& state) {
  decode(state, false);
}
void BM_HokuyoDecodeMeScan(benchmark::State& state) {
  decode(state, true);
}
BENCHMARK(BM_HokuyoDecodeMdScan);
BENCHMARK(BM_HokuyoDecodeMeScan);

}  // namespace
