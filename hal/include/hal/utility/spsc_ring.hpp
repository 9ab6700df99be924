#pragma once
// Bounded wait-free single-producer single-consumer ring. Storage is inline (no allocation), the
// two indices live on their own cache lines, and each side caches the other's index so the common
// case touches only its own line (the rigtorp/SPSCQueue design). A push into a full ring fails and
// is counted instead of blocking: the producer is usually the loop thread.
//
// Memory ordering (valid on weak models such as aarch64, not only x86): the producer writes a slot
// and then release-stores head_; the consumer acquire-loads head_ before reading the slot, so it
// sees the whole element. The consumer reads (moves out of) a slot and then release-stores tail_;
// the producer acquire-loads tail_ before overwriting that slot, so the overwrite cannot race with
// the read. Each side loads its own index relaxed because only it writes that index. The indices
// count up without wrapping at Capacity (a power of two divides 2^64), so full is head - tail ==
// Capacity and all Capacity slots are usable.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <type_traits>
#include <utility>

#include "hal/utility/cache_line.hpp"

namespace forklift::hal {

template <typename T, std::size_t Capacity>
class SpscRing {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "Capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T> || std::is_nothrow_move_assignable_v<T>,
                "elements are moved between threads by assignment");

 public:
  // Producer side. Returns false (and counts a drop) when the ring is full.
  bool try_push(const T& value) noexcept requires std::is_nothrow_copy_assignable_v<T> {
    T* slot = claim();
    if (slot == nullptr) return false;
    *slot = value;
    commit();
    return true;
  }
  bool try_push(T&& value) noexcept {
    T* slot = claim();
    if (slot == nullptr) return false;
    *slot = std::move(value);
    commit();
    return true;
  }

  // Consumer side. Returns false when the ring is empty.
  bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = std::move(slots_[tail & kMask]);
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  std::optional<T> try_pop() noexcept requires std::is_nothrow_default_constructible_v<T> {
    T value;
    if (!try_pop(value)) return std::nullopt;
    return value;
  }

  // Consumer side: the element try_pop() would return, without removing it; nullptr if empty.
  const T* front() noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return nullptr;
    }
    return &slots_[tail & kMask];
  }

  // Approximate when called while the other side is active, but always within [0, Capacity]:
  // tail_ is read first, and head_ (read later) can only be ahead of any earlier tail_.
  [[nodiscard]] std::size_t size() const noexcept {
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    const std::size_t head = head_.load(std::memory_order_acquire);
    const std::size_t used = head - tail;
    return used > Capacity ? Capacity : used;
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  static constexpr std::size_t capacity() noexcept { return Capacity; }
  // Pushes refused because the ring was full.
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr std::size_t kMask = Capacity - 1;
  static_assert(std::atomic<std::size_t>::is_always_lock_free);
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free);

  // Producer side: the free slot at head_, or nullptr (drop counted) when the ring is full.
  T* claim() noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == Capacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == Capacity) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        return nullptr;
      }
    }
    return &slots_[head & kMask];
  }
  void commit() noexcept {
    head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  alignas(kCacheLine) std::atomic<std::size_t> head_{0};  // written by the producer
  alignas(kCacheLine) std::size_t tail_cache_ = 0;        // producer's copy of tail_
  std::atomic<std::uint64_t> dropped_{0};                 // written by the producer
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};  // written by the consumer
  alignas(kCacheLine) std::size_t head_cache_ = 0;        // consumer's copy of head_
  alignas(kCacheLine) std::array<T, Capacity> slots_{};
};

}  // namespace forklift::hal
