#pragma once
// The scripted device on its own thread, in real time, behind a TCP listener (re-accepting after a
// disconnect) or on a given stream such as a pty master.
#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

#include "hal/clock.hpp"
#include "hal/linux/tcp_stream.hpp"
#include "scripted_device.hpp"

namespace forklift::hokuyo::testing {

class DeviceThread {
 public:
  explicit DeviceThread(DeviceOptions options = {}) : device_(clock_, std::move(options)) {}
  ~DeviceThread() { stop(); }
  void serve_tcp(hal::TcpListener listener) {
    listener_ = std::make_unique<hal::TcpListener>(std::move(listener));
    start();
  }
  void serve(std::unique_ptr<hal::ByteStream> stream) {
    device_.attach(std::move(stream));
    start();
  }
  void stop() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }
  ScriptedDevice& device() { return device_; }

 private:
  void start() {
    running_ = true;
    thread_ = std::thread([this] {
      while (running_) {
        if (!device_.attached() && listener_) {
          auto accepted = listener_->accept(0.01);
          if (accepted) device_.attach(std::move(accepted).value());
        }
        device_.step();
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      device_.detach();
    });
  }
  hal::MonotonicClock clock_;
  ScriptedDevice device_;
  std::unique_ptr<hal::TcpListener> listener_;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace forklift::hokuyo::testing
