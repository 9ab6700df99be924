#pragma once
// Moves scans from a sensor's I/O thread to their consumer without copying 20 KB per scan: N
// preallocated Scans and two wait-free rings of slot indices (free: consumer -> producer, ready:
// producer -> consumer). The producer side is the Session's ScanSink; when the consumer holds
// every slot the session decodes into its scratch buffer and counts the scan as dropped.
#include <array>
#include <cstdint>
#include <memory>

#include "hal/utility/spsc_ring.hpp"
#include "hokuyo/session.hpp"

namespace forklift::hokuyo {

template <std::size_t N = 8>
class ScanPool final : public ScanSink {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "N must be a power of two");

 public:
  ScanPool() : slots_(std::make_unique<std::array<Scan, N>>()) {
    for (std::size_t i = 0; i < N; ++i) (void)free_.try_push(static_cast<std::uint16_t>(i));
  }

  // Producer (the session).
  Scan* acquire() override {
    std::uint16_t index = 0;
    return free_.try_pop(index) ? &(*slots_)[index] : nullptr;
  }
  void publish(Scan& scan) override {
    (void)ready_.try_push(static_cast<std::uint16_t>(&scan - slots_->data()));
  }

  // Consumer: the oldest published scan (nullptr if none); release() hands it back.
  const Scan* front() {
    const std::uint16_t* index = ready_.front();
    return index == nullptr ? nullptr : &(*slots_)[*index];
  }
  void release() {
    std::uint16_t index = 0;
    if (ready_.try_pop(index)) (void)free_.try_push(index);
  }
  [[nodiscard]] std::size_t ready() const { return ready_.size(); }

 private:
  std::unique_ptr<std::array<Scan, N>> slots_;
  hal::SpscRing<std::uint16_t, N> free_;
  hal::SpscRing<std::uint16_t, N> ready_;
};

}  // namespace forklift::hokuyo
