#pragma once
// A set of GPIO lines on one chip (e-stop input, light outputs). Implemented with libgpiod 1.6
// (hal/linux) and by the fake chip (hal/fake).
#include <cstddef>

#include "hal/result.hpp"

namespace forklift::hal {

class GpioLines {
 public:
  virtual ~GpioLines() = default;
  // `index` is the position in the list of lines this object was opened with.
  virtual Result<bool> read(std::size_t index) = 0;
  virtual Result<void> write(std::size_t index, bool value) = 0;
  [[nodiscard]] virtual std::size_t size() const = 0;
};

}  // namespace forklift::hal
