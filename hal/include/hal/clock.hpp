#pragma once
// Time for everything above the HAL. Seconds as double on the host monotonic clock: ns resolution
// for over 100 days of uptime, and the unit every message uses (docs/architecture.md).
namespace forklift::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  // Host monotonic time in seconds.
  [[nodiscard]] virtual double now() const = 0;
};

// CLOCK_MONOTONIC.
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] double now() const override;
};

}  // namespace forklift::hal
