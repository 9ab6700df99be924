#pragma once
// Latest-value exchange between one writer and one reader, wait-free on both sides: three slots
// and one atomic byte holding the index of the "middle" slot plus a fresh bit. The writer fills its
// back slot and swaps it with the middle; the reader swaps the middle for its front slot when the
// fresh bit is set. Neither side ever waits or sees a torn value (HadrienG2/triple-buffer).
//
// Memory ordering (valid on weak models such as aarch64): both swaps are acq_rel exchanges on the
// one atomic. The writer's release publishes the slot it just filled; the reader's acquire makes
// that content visible before it reads. In the other direction the reader's release hands back the
// slot it was reading, and the writer's acquire orders its next write into that slot after the
// reader's last read of it. Only the reader clears the fresh bit, so once the reader has seen it
// set the exchange that follows always returns the newest slot.
#include <array>
#include <atomic>
#include <cstdint>

#include "hal/utility/cache_line.hpp"

namespace forklift::hal {

template <typename T>
class TripleBuffer {
 public:
  TripleBuffer() = default;
  explicit TripleBuffer(const T& initial) {
    for (Slot& slot : slots_) slot.value = initial;
  }

  // Writer side: publish a new latest value.
  void write(const T& value) noexcept {
    slots_[back_].value = value;
    publish();
  }

  // Writer side, in place: fill the back slot through the reference, then publish(). The back slot
  // holds an older value (not necessarily the last one written), so overwrite every field.
  T& back() noexcept { return slots_[back_].value; }
  void publish() noexcept {
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndexMask;
  }

  // Reader side: the latest published value (or the initial one). Sets *fresh when it changed
  // since the previous read. The reference stays valid until the next read().
  const T& read(bool* fresh = nullptr) noexcept {
    const bool is_fresh = (middle_.load(std::memory_order_relaxed) & kFresh) != 0;
    if (is_fresh) {
      const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = previous & kIndexMask;
    }
    if (fresh != nullptr) *fresh = is_fresh;
    return slots_[front_].value;
  }

 private:
  static constexpr std::uint8_t kFresh = 0x4;
  static constexpr std::uint8_t kIndexMask = 0x3;
  static_assert(std::atomic<std::uint8_t>::is_always_lock_free);

  // One cache line (or more) per slot: the writer filling one slot must not slow the reader of
  // another through false sharing.
  struct alignas(kCacheLine) Slot {
    T value{};
  };

  std::array<Slot, 3> slots_{};
  alignas(kCacheLine) std::uint8_t back_ = 0;                // writer only
  alignas(kCacheLine) std::atomic<std::uint8_t> middle_{1};  // shared
  alignas(kCacheLine) std::uint8_t front_ = 2;               // reader only
};

}  // namespace forklift::hal
