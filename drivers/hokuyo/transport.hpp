#pragma once
// Turns a SensorUrl into the StreamFactory a Session reconnects through. usb:// is resolved at
// every (re)connect: the USB device is looked up by serial number and mapped to its tty through
// sysfs, so a sensor replugged into another port (another ttyACMn) is found again by polling at
// the session's backoff rate.
#include <string>
#include <string_view>

#include "hal/result.hpp"
#include "hal/usb_enumerator.hpp"
#include "hokuyo/sensor_url.hpp"
#include "hokuyo/session.hpp"

namespace forklift::hokuyo {

struct TransportOptions {
  double connect_timeout_s = 1.0;     // TCP connect
  hal::UsbEnumerator* usb = nullptr;  // required for usb:// (must outlive the factory)
  std::string sysfs_root = "/sys";    // tests point these at a fake tree
  std::string dev_root = "/dev";
};

// The tty (dev_root/ttyACMn) of the Hokuyo with USB serial `serial`: the enumerator gives its
// sysfs port path (e.g. 1-2.3); the CDC-ACM interface directory sysfs_root/bus/usb/devices/
// 1-2.3:1.0/tty/ names the tty. kNotFound when it is not plugged in or has no tty.
Result<std::string> find_usb_tty(hal::UsbEnumerator& usb, std::string_view serial,
                                 const std::string& sysfs_root, const std::string& dev_root);

StreamFactory make_stream_factory(const SensorUrl& url, TransportOptions options);

}  // namespace forklift::hokuyo
