#include "hal/linux/libusb_enumerator.hpp"

#include <libusb.h>

#include <array>
#include <fstream>

namespace forklift::hal {

namespace {

std::string sysfs_serial(const std::string& port_path) {
  std::ifstream in("/sys/bus/usb/devices/" + port_path + "/serial");
  std::string serial;
  std::getline(in, serial);
  return serial;
}

}  // namespace

Result<std::unique_ptr<LibusbEnumerator>> LibusbEnumerator::open() {
  libusb_context* context = nullptr;
  if (libusb_init(&context) != 0) return Error{ErrorCode::kIo, 0, "libusb_init failed"};
  return std::unique_ptr<LibusbEnumerator>(new LibusbEnumerator(context));
}

LibusbEnumerator::~LibusbEnumerator() {
  libusb_exit(context_);
}

Result<std::vector<UsbDeviceInfo>> LibusbEnumerator::list(std::uint16_t vendor_id) {
  libusb_device** devices = nullptr;
  const ssize_t n = libusb_get_device_list(context_, &devices);
  if (n < 0) return Error{ErrorCode::kIo, 0, "libusb_get_device_list failed"};
  std::vector<UsbDeviceInfo> out;
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device* dev = devices[i];
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(dev, &desc) != 0 || desc.idVendor != vendor_id) continue;
    UsbDeviceInfo info;
    info.vendor_id = desc.idVendor;
    info.product_id = desc.idProduct;
    info.bus = libusb_get_bus_number(dev);
    std::array<std::uint8_t, 8> ports{};
    const int depth = libusb_get_port_numbers(dev, ports.data(), static_cast<int>(ports.size()));
    info.port_path = std::to_string(info.bus) + "-";
    for (int p = 0; p < depth; ++p) {
      if (p > 0) info.port_path += '.';
      info.port_path += std::to_string(ports[static_cast<std::size_t>(p)]);
    }
    libusb_device_handle* handle = nullptr;
    if (desc.iSerialNumber != 0 && libusb_open(dev, &handle) == 0) {
      std::array<unsigned char, 128> text{};
      const int len = libusb_get_string_descriptor_ascii(handle, desc.iSerialNumber, text.data(),
                                                         static_cast<int>(text.size()));
      if (len > 0)
        info.serial.assign(reinterpret_cast<const char*>(text.data()),
                           static_cast<std::size_t>(len));
      libusb_close(handle);
    }
    if (info.serial.empty()) info.serial = sysfs_serial(info.port_path);
    out.push_back(std::move(info));
  }
  libusb_free_device_list(devices, 1);
  return out;
}

}  // namespace forklift::hal
