#include "mast_sensor/poller.hpp"

#include <array>
#include <chrono>

#include "hal/modbus_errors.hpp"

namespace forklift::mast_sensor {

Result<void> validate(const PollerConfig& config) {
  if (auto r = validate(config.map, config.calibration); !r) return r;
  if (!(config.rate_hz > 0.0 && config.rate_hz <= 1000.0)) {
    return invalid_argument("mast sensor poll rate must be in (0, 1000] Hz");
  }
  if (config.attempts < 1 || config.attempts > 10) {
    return invalid_argument("mast sensor attempts must be 1..10");
  }
  return ok();
}

bool MastSensorPoller::poll_once() {
  std::array<std::uint16_t, 125> regs{};
  const std::span<std::uint16_t> block(regs.data(), config_.map.count);
  bool good = false;
  for (int attempt = 0; attempt < config_.attempts && !good; ++attempt) {
    ++sample_.requests;
    const Result<void> r = config_.map.kind == RegisterKind::kInput
                               ? client_.read_input_registers(config_.map.first, block)
                               : client_.read_holding_registers(config_.map.first, block);
    if (!r) {
      const Error& e = r.error();
      sample_.last_error = e.code;
      switch (hal::classify_modbus_error(e)) {
        case hal::ModbusFailure::kTimeout:
          ++sample_.timeouts;
          break;
        case hal::ModbusFailure::kCrc:
          ++sample_.crc_errors;
          break;
        case hal::ModbusFailure::kException:
          ++sample_.exceptions;
          sample_.last_exception = hal::modbus_exception_code(e);
          break;
        case hal::ModbusFailure::kOther:
          ++sample_.other_errors;
          break;
      }
      continue;
    }
    auto reading = decode_mast_registers(block, config_.map, config_.calibration, clock_.now());
    if (!reading) {
      ++sample_.other_errors;
      sample_.last_error = reading.error().code;
      continue;
    }
    sample_.reading = *reading;
    sample_.has_reading = true;
    good = true;
  }
  ++sample_.cycles;
  sample_.last_cycle_ok = good;
  sample_.last_cycle_s = clock_.now();
  sample_.consecutive_failed_cycles = good ? 0 : sample_.consecutive_failed_cycles + 1;
  published_.write(sample_);
  return good;
}

void MastSensorPoller::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
}

void MastSensorPoller::stop() {
  {
    const std::lock_guard<std::mutex> lock(wake_mutex_);
    if (!running_.exchange(false)) return;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void MastSensorPoller::run() {
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / config_.rate_hz));
  auto next = Clock::now();
  while (running_.load()) {
    poll_once();
    next += period;
    const auto now = Clock::now();
    // After a slow cycle (timeouts) start a fresh schedule instead of bursting to catch up.
    if (next < now) next = now;
    std::unique_lock<std::mutex> lock(wake_mutex_);
    wake_.wait_until(lock, next, [this] { return !running_.load(); });
  }
}

}  // namespace forklift::mast_sensor
