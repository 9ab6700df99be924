#include "estop/estop_input.hpp"

namespace forklift::estop {

bool EstopDebouncer::step(bool raw_pressed, double now_s) {
  if (raw_pressed == pressed_) {
    pending_ = false;
    return pressed_;
  }
  if (!pending_) {
    pending_ = true;
    pending_since_s_ = now_s;
  }
  const double hold_s = raw_pressed ? config_.press_s : config_.release_s;
  if (now_s - pending_since_s_ >= hold_s) {
    pressed_ = raw_pressed;
    pending_ = false;
    changed_at_s_ = now_s;
  }
  return pressed_;
}

const EstopStatus& EstopInput::update(double now_s) {
  const Result<bool> level = lines_.read(config_.line);
  status_.sampled_at_s = now_s;
  status_.read_failed = !level.ok();
  if (level.ok()) {
    const bool closed =
        config_.polarity == ChainPolarity::kClosedReadsHigh ? level.value() : !level.value();
    status_.raw_pressed = !closed;
    // Open and closed again since the last sample: the chain was open, however briefly.
    const Result<std::size_t> edges = lines_.take_edges(config_.line);
    if (closed && edges.ok() && edges.value() >= 2) {
      status_.raw_pressed = true;
      ++status_.pulses;
    }
  } else {
    ++status_.read_errors;
    status_.raw_pressed = true;
  }
  const bool was_pressed = status_.pressed;
  status_.pressed = debouncer_.step(status_.raw_pressed, now_s);
  status_.changed_at_s = debouncer_.changed_at_s();
  if (status_.pressed && !was_pressed) ++status_.presses;
  // The start-up "pressed" is a default, not a reading, until a sample agrees or it changes.
  if (status_.pressed == status_.raw_pressed) status_.known = true;
  return status_;
}

}  // namespace forklift::estop
