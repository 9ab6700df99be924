#include "hal/linux/sd_notifier.hpp"

#include <systemd/sd-daemon.h>

#include <cstdint>
#include <string>

namespace forklift::hal {

SdNotifier::SdNotifier() {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_interval_s_ = static_cast<double>(usec) * 1e-6;
}

// sd_notify returns 0 without NOTIFY_SOCKET and a negative errno on failure; neither is worth
// more than ignoring: the daemon must run the same with or without a service manager.
void SdNotifier::ready() {
  (void)sd_notify(0, "READY=1");
}

void SdNotifier::status(std::string_view text) {
  std::string message = "STATUS=";
  message.append(text);
  // One line: a newline would start another KEY=VALUE assignment in the notification.
  for (std::size_t i = 7; i < message.size(); ++i) {
    if (message[i] == '\n') message[i] = ' ';
  }
  (void)sd_notify(0, message.c_str());
}

void SdNotifier::watchdog() {
  (void)sd_notify(0, "WATCHDOG=1");
}

void SdNotifier::stopping() {
  (void)sd_notify(0, "STOPPING=1");
}

}  // namespace forklift::hal
