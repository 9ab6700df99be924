#include "hokuyo/transport.hpp"

#include <filesystem>
#include <system_error>

#include "hal/linux/serial_stream.hpp"
#include "hal/linux/tcp_stream.hpp"

namespace forklift::hokuyo {

Result<std::string> find_usb_tty(hal::UsbEnumerator& usb, std::string_view serial,
                                 const std::string& sysfs_root, const std::string& dev_root) {
  auto devices = usb.list(kHokuyoUsbVendor);
  if (!devices) return devices.error();
  const hal::UsbDeviceInfo* match = nullptr;
  for (const hal::UsbDeviceInfo& d : *devices) {
    if (d.serial == serial) match = &d;
  }
  if (match == nullptr) {
    return Error{ErrorCode::kNotFound, 0, "no Hokuyo with that USB serial number is plugged in"};
  }
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path devices_dir = fs::path(sysfs_root) / "bus" / "usb" / "devices";
  const std::string prefix = match->port_path + ":";
  for (const fs::directory_entry& iface : fs::directory_iterator(devices_dir, ec)) {
    const std::string name = iface.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    for (const fs::directory_entry& tty : fs::directory_iterator(iface.path() / "tty", ec)) {
      return (fs::path(dev_root) / tty.path().filename()).string();
    }
  }
  return Error{ErrorCode::kNotFound, 0,
               "the Hokuyo is plugged in but has no tty (is the cdc_acm driver bound?)"};
}

StreamFactory make_stream_factory(const SensorUrl& url, TransportOptions options) {
  switch (url.kind) {
    case SensorUrl::Kind::kTcp:
      return [host = url.host, port = url.port,
              timeout = options.connect_timeout_s]() -> Result<std::unique_ptr<hal::ByteStream>> {
        auto s = hal::TcpStream::connect(host, port, timeout);
        if (!s) return s.error();
        return std::unique_ptr<hal::ByteStream>(std::move(s).value());
      };
    case SensorUrl::Kind::kSerial:
      return [path = url.path, baud = url.baud]() -> Result<std::unique_ptr<hal::ByteStream>> {
        auto s = hal::SerialStream::open(path, baud);
        if (!s) return s.error();
        return std::unique_ptr<hal::ByteStream>(std::move(s).value());
      };
    case SensorUrl::Kind::kUsb:
      return [serial = url.serial, baud = url.baud,
              options]() -> Result<std::unique_ptr<hal::ByteStream>> {
        if (options.usb == nullptr) {
          return Error{ErrorCode::kNotSupported, 0, "usb:// needs a USB enumerator"};
        }
        auto tty = find_usb_tty(*options.usb, serial, options.sysfs_root, options.dev_root);
        if (!tty) return tty.error();
        auto s = hal::SerialStream::open(*tty, baud);
        if (!s) return s.error();
        return std::unique_ptr<hal::ByteStream>(std::move(s).value());
      };
  }
  return {};
}

}  // namespace forklift::hokuyo
