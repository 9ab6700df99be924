#pragma once
// A GPIO chip in memory: the test (or the simulated world) drives the inputs and reads what the
// daemon wrote to the outputs. Every line can be both; a "stuck" fault pins what read() returns,
// as a broken e-stop contact or a shorted wire would. Lock-free, callable from any thread.
#include <atomic>
#include <cstddef>
#include <memory>
#include <optional>

#include "hal/gpio_lines.hpp"

namespace forklift::hal {

class FakeGpioChip final : public GpioLines {
 public:
  explicit FakeGpioChip(std::size_t lines);

  // GpioLines (the daemon's side). Out-of-range indices give kInvalidArgument.
  Result<bool> read(std::size_t index) override;
  Result<void> write(std::size_t index, bool value) override;
  [[nodiscard]] std::size_t size() const override { return count_; }
  // Every change of an input made by set_input() is an edge, as the kernel would queue it.
  Result<std::size_t> take_edges(std::size_t index) override;

  // The world's side; indices out of range are ignored / read as false.
  void set_input(std::size_t index, bool value);
  [[nodiscard]] bool output(std::size_t index) const;
  // std::nullopt clears the fault.
  void set_stuck(std::size_t index, std::optional<bool> value);
  // How often write() was called on the line (to see a light blinking, a relay toggled).
  [[nodiscard]] std::size_t write_count(std::size_t index) const;

 private:
  // 0 = free, 1 = stuck low, 2 = stuck high.
  struct Line {
    std::atomic<bool> input{false};
    std::atomic<bool> output{false};
    std::atomic<int> stuck{0};
    std::atomic<std::size_t> writes{0};
    std::atomic<std::size_t> edges{0};
  };
  std::size_t count_;
  std::unique_ptr<Line[]> lines_;
};

}  // namespace forklift::hal
