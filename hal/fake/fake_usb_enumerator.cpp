#include "hal/fake/fake_usb_enumerator.hpp"

#include <algorithm>

namespace forklift::hal {

Result<std::vector<UsbDeviceInfo>> FakeUsbEnumerator::list(std::uint16_t vendor_id) {
  std::lock_guard lock(mutex_);
  ++list_calls_;
  if (failing_) return Error{ErrorCode::kIo, 0, "usb enumeration failed (injected)"};
  std::vector<UsbDeviceInfo> out;
  std::copy_if(devices_.begin(), devices_.end(), std::back_inserter(out),
               [&](const UsbDeviceInfo& d) { return d.vendor_id == vendor_id; });
  return out;
}

void FakeUsbEnumerator::plug(UsbDeviceInfo device) {
  std::lock_guard lock(mutex_);
  devices_.push_back(std::move(device));
}

std::size_t FakeUsbEnumerator::unplug(std::string_view serial) {
  std::lock_guard lock(mutex_);
  return std::erase_if(devices_, [&](const UsbDeviceInfo& d) { return d.serial == serial; });
}

void FakeUsbEnumerator::set_devices(std::vector<UsbDeviceInfo> devices) {
  std::lock_guard lock(mutex_);
  devices_ = std::move(devices);
}

void FakeUsbEnumerator::set_failing(bool failing) {
  std::lock_guard lock(mutex_);
  failing_ = failing;
}

std::size_t FakeUsbEnumerator::list_calls() const {
  std::lock_guard lock(mutex_);
  return list_calls_;
}

}  // namespace forklift::hal
