#pragma once
// Polls the mast/load sensor on its own I/O thread and hands the latest reading to the loop.
//
// Each cycle reads the register block with up to `attempts` requests (each bounded by the
// client's response timeout), then sleeps to the next period. Timeouts, CRC errors, exception
// responses and anything else are counted separately. The result of every cycle is published
// through a TripleBuffer, so the loop's latest() never waits, never allocates and never sees a torn
// sample. Staleness is the age of the last good reading: the supervisor compares it with its own
// limit, so a dead sensor, a hung thread and a broken cable all look the same to it.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <limits>
#include <mutex>
#include <thread>

#include "hal/clock.hpp"
#include "hal/modbus_client.hpp"
#include "hal/result.hpp"
#include "hal/utility/triple_buffer.hpp"
#include "mast_sensor/register_map.hpp"

namespace forklift::mast_sensor {

struct PollerConfig {
  RegisterMap map;
  LoadCalibration calibration;
  double rate_hz = 20.0;
  int attempts = 2;  // requests per cycle before the cycle counts as failed
};

Result<void> validate(const PollerConfig& config);

struct MastSensorSample {
  MastSensorReading reading;  // the last good reading (valid when has_reading)
  bool has_reading = false;
  bool last_cycle_ok = false;
  double last_cycle_s = 0.0;  // when the last cycle finished
  std::uint64_t cycles = 0;
  std::uint64_t requests = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t exceptions = 0;
  std::uint64_t other_errors = 0;
  std::uint32_t consecutive_failed_cycles = 0;
  std::uint8_t last_exception = 0;             // Modbus exception code, 0 if none yet
  ErrorCode last_error = ErrorCode::kTimeout;  // meaningful when !last_cycle_ok
};

// Age of the last good reading at now_s; +infinity when there never was one.
inline double reading_age_s(const MastSensorSample& sample, double now_s) {
  return sample.has_reading ? now_s - sample.reading.stamp_s
                            : std::numeric_limits<double>::infinity();
}

class MastSensorPoller {
 public:
  // The client and the clock must outlive the poller; the config must pass validate().
  MastSensorPoller(hal::ModbusClient& client, const hal::Clock& clock, const PollerConfig& config)
      : client_(client), clock_(clock), config_(config) {}
  ~MastSensorPoller() { stop(); }
  MastSensorPoller(const MastSensorPoller&) = delete;
  MastSensorPoller& operator=(const MastSensorPoller&) = delete;

  void start();
  void stop();  // returns within one response timeout per remaining attempt

  // One cycle (attempts, counting, publishing) on the caller's thread: what the thread runs, and
  // what a lock-step test calls instead of start(). Returns whether the cycle got a reading.
  bool poll_once();

  // The loop thread (one reader): the latest published sample, wait-free. `fresh` tells whether a
  // cycle finished since the previous call.
  const MastSensorSample& latest(bool* fresh = nullptr) { return published_.read(fresh); }

 private:
  void run();

  hal::ModbusClient& client_;
  const hal::Clock& clock_;
  PollerConfig config_;
  MastSensorSample sample_;  // the I/O thread's working copy
  hal::TripleBuffer<MastSensorSample> published_;
  std::atomic<bool> running_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::thread thread_;
};

}  // namespace forklift::mast_sensor
