#include "hokuyo/sensor_url.hpp"

#include <algorithm>
#include <charconv>
#include <tuple>

#include "hal/utility/url_query.hpp"

namespace forklift::hokuyo {

namespace {

// "?baud=N" (the only option these schemes know), through the query parser every device URL
// shares.
Result<int> parse_query(std::string_view query, int fallback) {
  int baud = fallback;
  auto r = hal::for_each_url_option(
      query, [&baud](std::string_view key, std::string_view value) -> Result<void> {
        if (key != "baud")
          return invalid_argument("unknown URL option: the only option is ?baud=N");
        int v = 0;
        const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
        if (value.empty() || ec != std::errc{} || ptr != value.data() + value.size() || v <= 0) {
          return invalid_argument("baud must be a positive whole number, e.g. ?baud=115200");
        }
        baud = v;
        return {};
      });
  if (!r.ok()) return r.error();
  return baud;
}

}  // namespace

std::string SensorUrl::to_string() const {
  switch (kind) {
    case Kind::kTcp: {
      const bool v6 = host.find(':') != std::string::npos;
      return "tcp://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
    }
    case Kind::kSerial:
      return "serial://" + path;
    case Kind::kUsb:
      return "usb://" + serial;
  }
  return {};
}

Result<SensorUrl> parse_sensor_url(std::string_view url) {
  const std::size_t sep = url.find("://");
  if (sep == std::string_view::npos) {
    return invalid_argument(
        "not a URL: expected tcp://HOST[:PORT], serial:///dev/ttyACM0 or usb://SERIAL");
  }
  const std::string_view scheme = url.substr(0, sep);
  std::string_view rest = url.substr(sep + 3);
  std::string_view query;
  std::tie(rest, query) = hal::split_url_query(rest);
  SensorUrl out;
  if (scheme == "tcp") {
    out.kind = SensorUrl::Kind::kTcp;
    if (!query.empty()) return invalid_argument("tcp:// URLs take no options");
    if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
    std::string_view host = rest;
    std::string_view port;
    if (!rest.empty() && rest.front() == '[') {
      const std::size_t close = rest.find(']');
      if (close == std::string_view::npos)
        return invalid_argument("IPv6 address without its closing ']'");
      host = rest.substr(1, close - 1);
      const std::string_view after = rest.substr(close + 1);
      if (!after.empty()) {
        if (after.front() != ':')
          return invalid_argument("expected ':PORT' after the IPv6 address");
        port = after.substr(1);
        if (port.empty()) return invalid_argument("empty port after ':'");
      }
    } else if (const std::size_t colon = rest.rfind(':'); colon != std::string_view::npos) {
      host = rest.substr(0, colon);
      port = rest.substr(colon + 1);
      if (port.empty()) return invalid_argument("empty port after ':'");
    }
    if (host.empty())
      return invalid_argument("tcp:// URL without a host: expected tcp://HOST[:PORT]");
    if (host.find('/') != std::string_view::npos)
      return invalid_argument("tcp:// URLs have no path");
    if (!port.empty()) {
      unsigned value = 0;
      const auto [ptr, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
      if (ec != std::errc{} || ptr != port.data() + port.size() || value == 0 || value > 65535) {
        return invalid_argument("port must be a number from 1 to 65535");
      }
      out.port = static_cast<std::uint16_t>(value);
    }
    out.host = std::string(host);
    return out;
  }
  if (scheme == "serial") {
    out.kind = SensorUrl::Kind::kSerial;
    if (rest.empty() || rest.front() != '/') {
      return invalid_argument(
          "serial:// needs an absolute device path, e.g. serial:///dev/ttyACM0");
    }
    auto baud = parse_query(query, out.baud);
    if (!baud) return baud.error();
    out.baud = *baud;
    out.path = std::string(rest);
    return out;
  }
  if (scheme == "usb") {
    out.kind = SensorUrl::Kind::kUsb;
    if (rest.empty())
      return invalid_argument("usb:// needs the sensor's USB serial number, e.g. usb://H1234567");
    const bool ok = std::all_of(rest.begin(), rest.end(), [](char c) {
      return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
             c == '-' || c == '_' || c == '.';
    });
    if (!ok)
      return invalid_argument("a USB serial number has only letters, digits, '-', '_' and '.'");
    auto baud = parse_query(query, out.baud);
    if (!baud) return baud.error();
    out.baud = *baud;
    out.serial = std::string(rest);
    return out;
  }
  return invalid_argument("unknown URL scheme: a Hokuyo is tcp://, serial:// or usb://");
}

}  // namespace forklift::hokuyo
