#pragma once
// The bytes of a string, for the stream tests' writes.
#include <cstdint>
#include <span>
#include <string>

namespace forklift::hal::testing {

inline std::span<const std::uint8_t> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

}  // namespace forklift::hal::testing
