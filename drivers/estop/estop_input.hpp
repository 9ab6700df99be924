#pragma once
// The e-stop chain as the loop sees it: one GPIO input, debounced on explicit time, fail-safe.
//
// The chain is normally closed: every mushroom button and the truck's own e-stop are in series, so
// a pressed button, a cut wire or a lost connector all open it. By default the line reads 1 while
// the chain is closed (released) and 0 when it is open (pressed); kClosedReadsLow is for a wiring
// through an inverting opto-coupler. Pressing takes effect after `press_s` (0 by default: the
// first sample), releasing only after the chain stayed closed for `release_s`, so a contact
// bouncing while it is being released cannot produce a released state early. A failed read counts
// as pressed. The state starts pressed: nothing is released until a read has shown it.
//
// Between two samples the chain may open and close again (a loose wire, a button slapped and
// pulled): with edge events on the line (gpiod URL option edges=both), two or more edges since
// the last sample count that sample as pressed even though the line reads closed again.
#include <cstddef>
#include <cstdint>
#include <limits>

#include "hal/gpio_lines.hpp"

namespace forklift::estop {

struct DebounceConfig {
  double press_s = 0.0;     // raw pressed this long before the state becomes pressed
  double release_s = 0.05;  // raw released this long before the state becomes released
};

// Pure: samples in, debounced state out. Asymmetric hold times, see above.
class EstopDebouncer {
 public:
  explicit EstopDebouncer(DebounceConfig config = {}) : config_(config) {}

  // One raw sample taken at now_s (monotonic seconds); returns the debounced pressed state.
  bool step(bool raw_pressed, double now_s);
  [[nodiscard]] bool pressed() const { return pressed_; }
  // When the debounced state last changed (NaN before the first change).
  [[nodiscard]] double changed_at_s() const { return changed_at_s_; }

 private:
  DebounceConfig config_;
  bool pressed_ = true;
  bool pending_ = false;  // raw disagrees with the state since pending_since_s_
  double pending_since_s_ = 0.0;
  double changed_at_s_ = std::numeric_limits<double>::quiet_NaN();
};

enum class ChainPolarity : std::uint8_t { kClosedReadsHigh, kClosedReadsLow };

struct EstopConfig {
  std::size_t line = 0;  // index in the GpioLines
  ChainPolarity polarity = ChainPolarity::kClosedReadsHigh;
  DebounceConfig debounce;
};

struct EstopStatus {
  bool pressed = true;       // debounced, what the supervisor acts on
  bool known = false;        // a sample has confirmed the state (false: the start-up default)
  bool raw_pressed = true;   // the last sample (a failed read is pressed)
  bool read_failed = false;  // the last read failed
  double sampled_at_s = 0.0;
  double changed_at_s = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t read_errors = 0;
  std::uint64_t presses = 0;  // debounced released -> pressed transitions
  std::uint64_t pulses = 0;   // samples taken as pressed for edges seen between samples
};

class EstopInput {
 public:
  // `lines` must outlive this object.
  EstopInput(hal::GpioLines& lines, const EstopConfig& config)
      : lines_(lines), config_(config), debouncer_(config.debounce) {}

  // Loop thread, once per tick: one non-blocking read of the line, no allocation.
  const EstopStatus& update(double now_s);
  [[nodiscard]] const EstopStatus& status() const { return status_; }

 private:
  hal::GpioLines& lines_;
  EstopConfig config_;
  EstopDebouncer debouncer_;
  EstopStatus status_;
};

}  // namespace forklift::estop
