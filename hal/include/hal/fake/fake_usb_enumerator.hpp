#pragma once
// A scripted USB device list: tests plug and unplug devices while the code under test lists them.
// Guarded by a mutex: enumeration runs off the loop thread.
#include <mutex>
#include <string_view>
#include <vector>

#include "hal/usb_enumerator.hpp"

namespace forklift::hal {

class FakeUsbEnumerator final : public UsbEnumerator {
 public:
  FakeUsbEnumerator() = default;
  explicit FakeUsbEnumerator(std::vector<UsbDeviceInfo> devices) : devices_(std::move(devices)) {}

  // The devices with that vendor id, in plug order.
  Result<std::vector<UsbDeviceInfo>> list(std::uint16_t vendor_id) override;

  void plug(UsbDeviceInfo device);
  // Removes every device with that serial number; returns how many were removed.
  std::size_t unplug(std::string_view serial);
  void set_devices(std::vector<UsbDeviceInfo> devices);
  // While set, list() fails with kIo (libusb_init or a hub gone wrong).
  void set_failing(bool failing);
  [[nodiscard]] std::size_t list_calls() const;

 private:
  mutable std::mutex mutex_;
  std::vector<UsbDeviceInfo> devices_;
  bool failing_ = false;
  std::size_t list_calls_ = 0;
};

}  // namespace forklift::hal
