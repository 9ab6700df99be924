#pragma once
// Device URLs of a Hokuyo (ARCHITECTURE.md): tcp://HOST[:PORT] (UTM-30LX-EW, default port 10940),
// serial:///dev/ttyACM0[?baud=N] (USB CDC-ACM or a pty; the rate is irrelevant over USB),
// usb://SERIAL[?baud=N] (found by its USB serial number, vendor 0x15d1, mapped to its tty).
#include <cstdint>
#include <string>
#include <string_view>

#include "hal/result.hpp"

namespace forklift::hokuyo {

inline constexpr std::uint16_t kDefaultTcpPort = 10940;
inline constexpr std::uint16_t kHokuyoUsbVendor = 0x15d1;

struct SensorUrl {
  enum class Kind : std::uint8_t { kTcp, kSerial, kUsb };
  Kind kind = Kind::kTcp;
  std::string host;  // tcp (IPv6 without brackets)
  std::uint16_t port = kDefaultTcpPort;
  std::string path;    // serial
  std::string serial;  // usb
  int baud = 115200;   // serial, usb

  [[nodiscard]] std::string to_string() const;
};

// Parses a URL; the error's `what` says what is wrong in words an operator can act on.
Result<SensorUrl> parse_sensor_url(std::string_view url);

}  // namespace forklift::hokuyo
