#pragma once
// Latest-value exchange between one writer and one reader, wait-free on both sides: three slots
// and one atomic byte holding the index of the "middle" slot plus a fresh bit. The writer fills its
// back slot and swaps it with the middle; the reader swaps the middle for its front slot when the
// fresh bit is set. Neither side ever waits or sees a torn value (HadrienG2/triple-buffer).
#include <array>
#include <atomic>
#include <cstdint>

namespace forklift::core {

template <typename T>
class TripleBuffer {
 public:
  TripleBuffer() = default;
  explicit TripleBuffer(const T& initial) { slots_.fill(initial); }

  // Writer side: publish a new latest value.
  void write(const T& value) noexcept {
    slots_[back_] = value;
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndexMask;
  }

  // Writer side, in place: fill the back slot through the reference, then publish().
  T& back() noexcept { return slots_[back_]; }
  void publish() noexcept {
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndexMask;
  }

  // Reader side: the latest published value (or the initial one). Sets *fresh when it changed
  // since the previous read.
  const T& read(bool* fresh = nullptr) noexcept {
    const bool is_fresh = (middle_.load(std::memory_order_relaxed) & kFresh) != 0;
    if (is_fresh) {
      const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = previous & kIndexMask;
    }
    if (fresh != nullptr) *fresh = is_fresh;
    return slots_[front_];
  }

 private:
  static constexpr std::uint8_t kFresh = 0x4;
  static constexpr std::uint8_t kIndexMask = 0x3;

  std::array<T, 3> slots_{};
  alignas(64) std::uint8_t back_ = 0;               // writer only
  alignas(64) std::atomic<std::uint8_t> middle_{1};  // shared
  alignas(64) std::uint8_t front_ = 2;              // reader only
};

}  // namespace forklift::core
