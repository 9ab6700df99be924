#pragma once
#include <cstddef>

namespace forklift::hal {

// Alignment that keeps data written by different threads on different cache lines. 64 bytes on the
// x86-64 and Cortex-A cores we target; std::hardware_destructive_interference_size would make the
// layout depend on compiler flags (GCC warns about exactly that), so it is fixed here.
inline constexpr std::size_t kCacheLine = 64;

}  // namespace forklift::hal
