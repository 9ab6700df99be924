#pragma once
// What every libFuzzer target here shares: a failed invariant traps (a finding, with the input
// kept as the reproducer), and the input as text.
#include <cstddef>
#include <cstdint>
#include <string>

namespace forklift::fuzz {

inline void check(bool condition) {
  if (!condition) __builtin_trap();
}

inline std::string text_of(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace forklift::fuzz
