// The Hokuyo driver against the simulated device of src/sim (two independent SCIP
// implementations): over an in-memory stream on a virtual clock, with the device's clock 100 ppm
// fast and its 24-bit timer wrapping, every scan's capture time stays within 1 ms of the
// simulator's truth for 10 simulated minutes.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "hal/fake/stream_pair.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "hokuyo/scan_pool.hpp"
#include "hokuyo/session.hpp"
#include "sim/sim_hokuyo.hpp"

namespace forklift {
namespace {

TEST(HokuyoAgainstSimulator, CaptureTimesWithinOneMillisecondOverTenMinutes) {
  hal::VirtualClock clock(500.0);
  hal::StreamPair pair;
  std::unique_ptr<hal::ByteStream> device_end = pair.take_a();
  std::unique_ptr<hal::ByteStream> driver_end = pair.take_b();

  sim::SimHokuyoParams params;
  params.drift_ppm = 100.0;
  params.timer_offset_ms = (1U << 24) - 300'000;  // the timer wraps five minutes in
  sim::SimHokuyo device(
      params,
      [](double /*stamp*/, std::uint64_t index, hokuyo::Scan& out) {
        for (std::size_t i = 0; i < out.count; ++i) {
          out.ranges_m[i] = 2.0F + 0.001F * static_cast<float>((i + index) % 100);
          out.codes[i] = hokuyo::RangeCode::kValid;
        }
      },
      clock.now());
  std::map<std::uint32_t, double> truth;  // sensor timer value -> true capture time of step 0
  device.set_scan_observer(
      [&](const hokuyo::Scan& s) { truth[s.sensor_timestamp_ms] = s.stamp_s; });

  hokuyo::ScanPool<8> pool;
  hokuyo::SessionConfig config;
  hokuyo::Session session(
      config,
      [&]() -> Result<std::unique_ptr<hal::ByteStream>> {
        if (!driver_end) return Error{ErrorCode::kDisconnected, 0, "already taken"};
        return std::move(driver_end);
      },
      pool);

  std::array<std::uint8_t, 4096> buf{};
  double worst_ms = 0.0;
  std::uint64_t compared = 0;
  bool wrapped = false;
  std::uint32_t previous_raw = 0;
  const double start = clock.now();
  for (double t = start; t < start + 600.0; t += 0.0005) {
    clock.set(t);
    for (;;) {  // host -> device
      auto n = device_end->read(buf);
      if (!n.ok() || *n == 0) break;
      device.receive(std::span<const std::uint8_t>(buf.data(), *n), t);
    }
    device.step(t);
    if (!device.output().empty()) {  // device -> host
      const std::string& out = device.output();
      auto n = device_end->write(std::span<const std::uint8_t>(
          reinterpret_cast<const std::uint8_t*>(out.data()), out.size()));
      if (n.ok()) device.consume_output(*n);
    }
    session.step(t);
    while (const hokuyo::Scan* scan = pool.front()) {
      const auto it = truth.find(scan->sensor_timestamp_ms);
      if (it != truth.end() && t - start > 2.0) {
        worst_ms = std::max(worst_ms, std::fabs(scan->stamp_s - it->second) * 1e3);
        ++compared;
      }
      wrapped = wrapped || scan->sensor_timestamp_ms < previous_raw;
      previous_raw = scan->sensor_timestamp_ms;
      pool.release();
    }
  }
  EXPECT_TRUE(wrapped);
  EXPECT_GT(compared, 20000U);  // 40 Hz for 10 minutes, less the scans each re-sync costs
  EXPECT_LT(worst_ms, 1.0);
  EXPECT_NEAR(session.status().clock.drift_ppm(), 100.0, 5.0);
  ::testing::Test::RecordProperty("worst_capture_error_ms", std::to_string(worst_ms));
  std::printf("scans compared %llu, worst capture-time error %.3f ms, drift %.1f ppm\n",
              static_cast<unsigned long long>(compared), worst_ms,
              session.status().clock.drift_ppm());
}

}  // namespace
}  // namespace forklift
