#pragma once
// When the CAN controller counts as bus-off for the safety supervisor.
//
// Recovery is the controller's own (the kernel's restart-ms, see config/bench.toml): the daemon
// never restarts it, which would need CAP_NET_ADMIN and, on a faulty bus, would only make it flap.
// Back on the bus is not yet healthy: the controller must stay on for `stable_s` before the
// supervisor sees the cause gone (and so accepts a reset). A bus that went off `max_episodes`
// times within `window_s` has a wiring or termination fault rather than a glitch: it is held off
// until `window_s` has passed since it was last off. Pure, explicit time, no allocation.
#include <array>
#include <cstdint>

namespace forklift::vehicle {

struct BusOffPolicyConfig {
  double stable_s = 1.0;
  std::uint32_t max_episodes = 3;  // at most kBusOffHistory
  double window_s = 60.0;
};

inline constexpr std::uint32_t kBusOffHistory = 8;

class BusOffPolicy {
 public:
  explicit BusOffPolicy(BusOffPolicyConfig config = {});

  // One loop tick with the controller's state now; returns whether the supervisor sees bus-off.
  bool step(bool controller_off, double now_s);

  [[nodiscard]] std::uint64_t episodes() const { return episodes_; }
  // The flapping hold is in force (max_episodes within window_s).
  [[nodiscard]] bool flapping() const { return flapping_; }

 private:
  BusOffPolicyConfig config_;
  std::array<double, kBusOffHistory> starts_{};  // ring of the latest episodes' start times
  std::uint64_t episodes_ = 0;
  bool was_off_ = false;
  bool flapping_ = false;
  double last_off_s_ = 0.0;
};

}  // namespace forklift::vehicle
