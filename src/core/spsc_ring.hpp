#pragma once
// Bounded wait-free single-producer single-consumer ring. Storage is inline (no allocation), the
// two indices live on their own cache lines, and each side caches the other's index so the common
// case touches only its own line (the rigtorp/SPSCQueue design). A push into a full ring fails and
// is counted instead of blocking: the producer is usually the loop thread.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <new>
#include <optional>
#include <type_traits>

namespace forklift::core {

inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t Capacity>
class SpscRing {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "Capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T> || std::is_nothrow_move_assignable_v<T>,
                "elements are moved between threads by assignment");

 public:
  // Producer side. Returns false (and counts a drop) when the ring is full.
  bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == Capacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == Capacity) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head & kMask] = value;
    head_.store(head + 1, std::memory_order_release);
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

  std::optional<T> try_pop() noexcept {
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

  // Approximate when called while the other side is active.
  [[nodiscard]] std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  static constexpr std::size_t capacity() noexcept { return Capacity; }
  // Pushes refused because the ring was full.
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }

 private:
  static constexpr std::size_t kMask = Capacity - 1;

  alignas(kCacheLine) std::atomic<std::size_t> head_{0};  // written by the producer
  alignas(kCacheLine) std::size_t tail_cache_ = 0;        // producer's copy of tail_
  std::atomic<std::uint64_t> dropped_{0};                 // written by the producer
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};  // written by the consumer
  alignas(kCacheLine) std::size_t head_cache_ = 0;        // consumer's copy of head_
  alignas(kCacheLine) std::array<T, Capacity> slots_{};
};

}  // namespace forklift::core
