#pragma once
// When the supervisor may tell systemd "still alive": at half the watchdog interval, and only if
// the loop completed cycles since the last ping. A hung or dead loop thread then stops the pings
// and systemd restarts the daemon, even though the supervising thread itself is fine. Pure.
#include <cstdint>

namespace forklift::app {

class WatchdogGate {
 public:
  // interval_s: the watchdog interval systemd asked for (0 = no watchdog: never ping).
  explicit WatchdogGate(double interval_s) : interval_s_(interval_s) {}

  // True when a ping is due at now_s with the loop's heartbeat counter at `heartbeat`; the caller
  // then sends WATCHDOG=1.
  bool should_ping(double now_s, std::uint64_t heartbeat) {
    if (interval_s_ <= 0.0 || now_s < next_s_ || heartbeat == last_heartbeat_) return false;
    last_heartbeat_ = heartbeat;
    next_s_ = now_s + interval_s_ / 2.0;
    return true;
  }

 private:
  double interval_s_;
  double next_s_ = 0.0;
  std::uint64_t last_heartbeat_ = 0;
};

}  // namespace forklift::app
