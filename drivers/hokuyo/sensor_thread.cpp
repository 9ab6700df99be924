#include "hokuyo/sensor_thread.hpp"

namespace forklift::hokuyo {

void SensorThread::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { run(); });
}

void SensorThread::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void SensorThread::run() {
  while (running_.load(std::memory_order_acquire)) {
    // poll_s bounds how late a timeout (reply, stall, resync) is noticed when nothing arrives.
    session_.wait_for_input(poll_s_);
    session_.step(clock_.now());
    status_.write(session_.status());
  }
}

}  // namespace forklift::hokuyo
