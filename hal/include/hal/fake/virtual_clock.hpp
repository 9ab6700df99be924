#pragma once
// A clock that moves only when told to: the campaign runner and tests step it in lock-step with
// the simulation. Thread-safe: any thread may read it while one thread (or several) advances it.
#include <atomic>

#include "hal/clock.hpp"

namespace forklift::hal {

class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(double start_s = 0.0) : now_s_(start_s) {}

  [[nodiscard]] double now() const override { return now_s_.load(std::memory_order_acquire); }
  void set(double t_s) { now_s_.store(t_s, std::memory_order_release); }
  // Returns the new time.
  double advance(double dt_s) { return now_s_.fetch_add(dt_s, std::memory_order_acq_rel) + dt_s; }

 private:
  std::atomic<double> now_s_;
};

}  // namespace forklift::hal
