#pragma once
// Tells the service manager how the daemon is doing (sd_notify in hal/linux). Called from the
// main or supervisor thread only; the loop thread never notifies.
#include <string_view>

namespace forklift::hal {

class Notifier {
 public:
  virtual ~Notifier() = default;
  virtual void ready() = 0;
  virtual void status(std::string_view text) = 0;
  virtual void watchdog() = 0;
  virtual void stopping() = 0;
  // The watchdog interval the manager asked for, in seconds; 0 when there is none.
  [[nodiscard]] virtual double watchdog_interval_s() const = 0;
};

}  // namespace forklift::hal
