#include "app/duration.hpp"

#include <cmath>
#include <stdexcept>

namespace forklift::app {

double parse_duration_s(const std::string& text) {
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    throw std::invalid_argument("not a duration: '" + text + "' (use e.g. 10s, 250ms, 2m)");
  }
  const std::string unit = text.substr(used);
  double scale = 0.0;
  if (unit.empty() || unit == "s") {
    scale = 1.0;
  } else if (unit == "ms") {
    scale = 1e-3;
  } else if (unit == "m" || unit == "min") {
    scale = 60.0;
  } else if (unit == "h") {
    scale = 3600.0;
  } else {
    throw std::invalid_argument("unknown duration unit '" + unit + "' in '" + text + "'");
  }
  const double seconds = value * scale;
  if (!std::isfinite(seconds) || seconds < 0.0) {
    throw std::invalid_argument("duration must be finite and >= 0: '" + text + "'");
  }
  return seconds;
}

}  // namespace forklift::app
