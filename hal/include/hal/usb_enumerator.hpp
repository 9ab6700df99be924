#pragma once
// Lists USB devices (to find a Hokuyo by serial number and map it to its tty). libusb in
// hal/linux; a scripted list in hal/fake. Used off the loop thread only.
#include <cstdint>
#include <string>
#include <vector>

#include "hal/result.hpp"

namespace forklift::hal {

struct UsbDeviceInfo {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;
  std::uint8_t bus = 0;
  std::string port_path;  // e.g. "1-2.3", the sysfs name of the device
};

class UsbEnumerator {
 public:
  virtual ~UsbEnumerator() = default;
  virtual Result<std::vector<UsbDeviceInfo>> list(std::uint16_t vendor_id) = 0;
};

}  // namespace forklift::hal
