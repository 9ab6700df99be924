#pragma once
// Durations on command lines: "10s", "250ms", "2m", "1.5" (seconds). Throws std::invalid_argument.
#include <string>

namespace forklift::app {

double parse_duration_s(const std::string& text);

}  // namespace forklift::app
