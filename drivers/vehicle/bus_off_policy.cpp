#include "vehicle/bus_off_policy.hpp"

#include <algorithm>

namespace forklift::vehicle {

BusOffPolicy::BusOffPolicy(BusOffPolicyConfig config) : config_(config) {
  config_.max_episodes = std::clamp<std::uint32_t>(config_.max_episodes, 1, kBusOffHistory);
}

bool BusOffPolicy::step(bool controller_off, double now_s) {
  if (controller_off && !was_off_) {
    starts_[episodes_ % kBusOffHistory] = now_s;
    ++episodes_;
  }
  was_off_ = controller_off;
  if (controller_off) last_off_s_ = now_s;
  if (episodes_ == 0) return false;

  std::uint32_t recent = 0;
  const auto known = static_cast<std::uint32_t>(std::min<std::uint64_t>(episodes_, kBusOffHistory));
  for (std::uint32_t i = 0; i < known; ++i) {
    if (now_s - starts_[i] <= config_.window_s) ++recent;
  }
  // Once flapping, the hold lasts until window_s after the bus was last off, even though the
  // episodes that caused it leave the window earlier.
  flapping_ =
      recent >= config_.max_episodes || (flapping_ && now_s - last_off_s_ < config_.window_s);
  if (controller_off) return true;
  return now_s - last_off_s_ < (flapping_ ? config_.window_s : config_.stable_s);
}

}  // namespace forklift::vehicle
