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
  // Inputs with edge events: how many edges arrived since the last call, without waiting, so a
  // pulse shorter than the reader's period is still seen. kNotSupported where there are none.
  virtual Result<std::size_t> take_edges(std::size_t /*index*/) {
    return Error{ErrorCode::kNotSupported, 0, "this GPIO line has no edge events"};
  }
};

}  // namespace forklift::hal
