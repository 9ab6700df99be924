#pragma once
// systemd notification through libsystemd. Without NOTIFY_SOCKET in the environment (not started
// by systemd as Type=notify) every call is a no-op, which is what sd_notify itself does.
#include <string_view>

#include "hal/notifier.hpp"

namespace forklift::hal {

class SdNotifier final : public Notifier {
 public:
  // Reads WATCHDOG_USEC / WATCHDOG_PID once (sd_watchdog_enabled).
  SdNotifier();

  void ready() override;
  void status(std::string_view text) override;
  void watchdog() override;
  void stopping() override;
  [[nodiscard]] double watchdog_interval_s() const override { return watchdog_interval_s_; }

 private:
  double watchdog_interval_s_ = 0.0;
};

// For tools and tests that run outside any service manager.
class NullNotifier final : public Notifier {
 public:
  void ready() override {}
  void status(std::string_view /*text*/) override {}
  void watchdog() override {}
  void stopping() override {}
  [[nodiscard]] double watchdog_interval_s() const override { return 0.0; }
};

}  // namespace forklift::hal
