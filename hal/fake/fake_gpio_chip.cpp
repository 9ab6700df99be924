#include "hal/fake/fake_gpio_chip.hpp"

namespace forklift::hal {

FakeGpioChip::FakeGpioChip(std::size_t lines)
    : count_(lines), lines_(std::make_unique<Line[]>(lines)) {}

Result<bool> FakeGpioChip::read(std::size_t index) {
  if (index >= count_) return invalid_argument("gpio line index out of range");
  const Line& line = lines_[index];
  const int stuck = line.stuck.load(std::memory_order_acquire);
  if (stuck != 0) return stuck == 2;
  return line.input.load(std::memory_order_acquire);
}

Result<void> FakeGpioChip::write(std::size_t index, bool value) {
  if (index >= count_) return invalid_argument("gpio line index out of range");
  lines_[index].output.store(value, std::memory_order_release);
  lines_[index].writes.fetch_add(1, std::memory_order_relaxed);
  return ok();
}

void FakeGpioChip::set_input(std::size_t index, bool value) {
  if (index >= count_) return;
  if (lines_[index].input.exchange(value, std::memory_order_acq_rel) != value) {
    lines_[index].edges.fetch_add(1, std::memory_order_acq_rel);
  }
}

Result<std::size_t> FakeGpioChip::take_edges(std::size_t index) {
  if (index >= count_) return invalid_argument("gpio line index out of range");
  return lines_[index].edges.exchange(0, std::memory_order_acq_rel);
}

bool FakeGpioChip::output(std::size_t index) const {
  return index < count_ && lines_[index].output.load(std::memory_order_acquire);
}

void FakeGpioChip::set_stuck(std::size_t index, std::optional<bool> value) {
  if (index >= count_) return;
  lines_[index].stuck.store(value ? (*value ? 2 : 1) : 0, std::memory_order_release);
}

std::size_t FakeGpioChip::write_count(std::size_t index) const {
  return index < count_ ? lines_[index].writes.load(std::memory_order_relaxed) : 0;
}

}  // namespace forklift::hal
