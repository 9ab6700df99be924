#include "hal/utility/source_error.hpp"

namespace forklift::hal {

namespace {
std::uint32_t at_least_one(std::uint32_t n) {
  return n == 0 ? 1 : n;
}
}  // namespace

SourceError::SourceError(std::string file, std::uint32_t line, std::uint32_t column,
                         const std::string& message)
    : std::runtime_error(file + ":" + std::to_string(at_least_one(line)) + ":" +
                         std::to_string(at_least_one(column)) + ": error: " + message),
      file_(std::move(file)),
      line_(at_least_one(line)),
      column_(at_least_one(column)) {}

}  // namespace forklift::hal
