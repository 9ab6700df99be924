#pragma once
// An in-process CAN bus with several endpoints (the daemon's controller, the simulated truck's
// gateway, a monitor). A frame sent on one endpoint reaches every other endpoint, not itself, as on
// a real bus. Each endpoint is used by one thread; endpoints may be on different threads.
//
// No locks and no allocation after construction: one wait-free SPSC ring per (sender, receiver)
// pair; receive() merges the rings by delivery time (then send order). Frames are stamped with the
// bus clock: stamp_s = time of send + injected delay, the moment the frame "arrived".
//
// Fault injection, from any thread at any time, per sending endpoint or bus-wide (kBusWide; the
// bus-wide and per-endpoint settings combine: independent drop / corrupt draws, delays add):
//   set_drop_probability(ep, p)     each frame is lost with probability p (1.0 cuts the stream);
//                                   the sender is not told, as on a cut wire
//   set_delay(ep, s)                frames become visible when clock.now() >= send time + s
//   set_corrupt_probability(ep, p)  with probability p, one data byte is changed (XOR non-zero)
//   set_stuck(ep, on)               the sender repeats its last frame instead of each new one
//   set_bus_off(ep, on)             the endpoint's controller goes bus-off: its send() fails with
//                                   kBusOff, it receives nothing but one kBusOff error event;
//                                   set_bus_off(ep, false) is the restart and delivers kRestarted
//   inject_error(ep, kind)          the endpoint's controller reports an error frame of `kind`
//                                   (error passive / warning, TX timeout, protocol) once; frames
//                                   keep flowing, as they do on a real error-passive controller
// Random draws come from a per-sender generator seeded from FakeCanBusOptions::seed, so a run
// with the same seed, frames and fault settings drops and corrupts the same frames.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "hal/can_bus.hpp"
#include "hal/clock.hpp"

namespace forklift::hal {

struct FakeCanBusOptions {
  std::size_t max_endpoints = 4;  // 2..kMaxEndpoints
  std::uint64_t seed = 1;
};

// What the injected faults did, per sending endpoint.
struct FakeCanFaultCounters {
  std::uint64_t dropped = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t repeated = 0;  // frames replaced by the last one while stuck
};

class FakeCanBus {
 public:
  static constexpr std::size_t kMaxEndpoints = 8;
  static constexpr std::size_t kRingCapacity = 256;  // frames in flight per (sender, receiver)
  static constexpr std::size_t kMaxFilters = 16;
  static constexpr std::size_t kBusWide = std::numeric_limits<std::size_t>::max();

  // The clock must outlive the bus; max_endpoints is clamped to [2, kMaxEndpoints].
  explicit FakeCanBus(const Clock& clock, FakeCanBusOptions options = {});
  ~FakeCanBus();
  FakeCanBus(const FakeCanBus&) = delete;
  FakeCanBus& operator=(const FakeCanBus&) = delete;

  // Claims the next free endpoint under `name` and returns a handle to it (nullptr when every
  // endpoint is taken). The handle must not outlive the bus.
  std::unique_ptr<CanBus> connect(std::string_view name);
  // Endpoint i directly, claimed or not (0 <= i < endpoint_count()).
  CanBus& endpoint(std::size_t i);
  [[nodiscard]] std::size_t endpoint_count() const { return endpoints_.size(); }
  [[nodiscard]] std::optional<std::size_t> index_of(std::string_view name) const;

  void set_drop_probability(std::size_t endpoint, double probability);
  void set_delay(std::size_t endpoint, double delay_s);
  void set_corrupt_probability(std::size_t endpoint, double probability);
  void set_stuck(std::size_t endpoint, bool stuck);
  void set_bus_off(std::size_t endpoint, bool bus_off);
  // kBusOff / kRestarted go through set_bus_off, kRxOverflow happens when a ring overflows:
  // those kinds are ignored here.
  void inject_error(std::size_t endpoint, CanErrorKind kind);
  // Every fault off, bus-wide and on every endpoint (bus-off endpoints restart).
  void clear_faults();
  [[nodiscard]] FakeCanFaultCounters fault_counters(std::size_t endpoint) const;

  class Endpoint;
  struct Faults {
    std::atomic<double> drop_probability{0.0};
    std::atomic<double> delay_s{0.0};
    std::atomic<double> corrupt_probability{0.0};
    std::atomic<bool> stuck{false};
  };

 private:
  friend class Endpoint;
  template <typename F>
  void for_targets(std::size_t endpoint, F&& apply);

  const Clock& clock_;
  FakeCanBusOptions options_;
  Faults bus_faults_;
  std::atomic<std::uint64_t> next_seq_{0};
  std::atomic<std::size_t> claimed_{0};
  std::vector<std::unique_ptr<Endpoint>> endpoints_;
};

}  // namespace forklift::hal
