#pragma once
// UsbEnumerator over libusb-1.0: lists the devices of a vendor with their serial number and sysfs
// port path ("BUS-PORT.PORT..."). The serial string needs the device opened; where permissions
// forbid that, it is read from sysfs (world-readable) instead. Off the loop thread only.
#include <memory>

#include "hal/usb_enumerator.hpp"

struct libusb_context;

namespace forklift::hal {

class LibusbEnumerator final : public UsbEnumerator {
 public:
  // kIo when libusb cannot initialise (no usbfs, e.g. in a container).
  static Result<std::unique_ptr<LibusbEnumerator>> open();
  ~LibusbEnumerator() override;
  LibusbEnumerator(const LibusbEnumerator&) = delete;
  LibusbEnumerator& operator=(const LibusbEnumerator&) = delete;

  Result<std::vector<UsbDeviceInfo>> list(std::uint16_t vendor_id) override;

 private:
  explicit LibusbEnumerator(libusb_context* context) : context_(context) {}
  libusb_context* context_;
};

}  // namespace forklift::hal
