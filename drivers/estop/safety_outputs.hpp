#pragma once
// The outputs the supervisor drives: the autonomy-enable relay, the beacon and the horn.
//
// The relay is the one that matters for safety. In kLevel mode the line is simply held at 1 while
// the supervisor says enabled. That drops the relay when the daemon stops cleanly (the destructor
// writes 0) but not reliably when it crashes: on release the kernel leaves many GPIO controllers
// driving their last value. kPulsed is for a watchdog (retriggerable monostable) relay module: the
// line toggles on every update() while enabled and the relay holds only while it sees edges, so a
// crashed or hung daemon drops it within the module's timeout. docs/devices.md has the wiring.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "hal/gpio_lines.hpp"
#include "hal/result.hpp"

namespace forklift::estop {

// One output line; writes only when the value changes (or the previous write failed), so calling
// it on every tick costs nothing while the state is steady.
class OutputLine {
 public:
  OutputLine(hal::GpioLines& lines, std::size_t index) : lines_(&lines), index_(index) {}

  Result<void> set(bool on);
  [[nodiscard]] bool on() const { return on_; }
  [[nodiscard]] std::uint64_t write_errors() const { return write_errors_; }

 private:
  hal::GpioLines* lines_;
  std::size_t index_;
  bool on_ = false;
  bool known_ = false;  // false until a write succeeded: the first set() always writes
  std::uint64_t write_errors_ = 0;
};

enum class RelayMode : std::uint8_t { kLevel, kPulsed };

class EnableRelay {
 public:
  EnableRelay(hal::GpioLines& lines, std::size_t index, RelayMode mode)
      : lines_(lines), index_(index), mode_(mode) {}
  ~EnableRelay();
  EnableRelay(const EnableRelay&) = delete;
  EnableRelay& operator=(const EnableRelay&) = delete;

  // Loop thread, every tick: `enable` is the supervisor's verdict for this tick. Disabling always
  // writes 0 at once. A write error is returned and counted; the caller treats it as a fault.
  Result<void> update(bool enable);
  [[nodiscard]] bool enabled() const { return enabled_; }
  [[nodiscard]] bool line_level() const { return level_; }
  [[nodiscard]] std::uint64_t write_errors() const { return write_errors_; }

 private:
  hal::GpioLines& lines_;
  std::size_t index_;
  RelayMode mode_;
  bool enabled_ = false;
  bool level_ = false;
  bool known_ = false;
  std::uint64_t write_errors_ = 0;
};

// Which lines are where, as device URLs (hal/linux/gpiod_lines.hpp). Empty = not fitted (beacon,
// horn); the e-stop and the relay are required.
struct SafetyGpioUrls {
  std::string estop;
  std::string relay;
  std::string beacon;
  std::string horn;
};

// The real lines, each its own request so they may sit on different chips. Index 0 in each.
struct SafetyGpio {
  std::unique_ptr<hal::GpioLines> estop;
  std::unique_ptr<hal::GpioLines> relay;
  std::unique_ptr<hal::GpioLines> beacon;  // nullptr when not fitted
  std::unique_ptr<hal::GpioLines> horn;    // nullptr when not fitted
};

// Opens the lines through libgpiod: the e-stop as an input, the outputs driven 0 from the moment
// of the request. Off the loop thread (at startup).
Result<SafetyGpio> open_safety_gpio(const SafetyGpioUrls& urls, const char* consumer = "forkliftd");

}  // namespace forklift::estop
