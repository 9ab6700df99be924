#pragma once
// The query of a device URL ("serial:///dev/ttyACM0?baud=115200",
// "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3"): split off, then KEY=VALUE items joined by '&'.
// One parser for every device URL, so they all accept and refuse the same shapes.
#include <string_view>
#include <utility>

#include "hal/result.hpp"

namespace forklift::hal {

inline constexpr char kMalformedQueryText[] = "URL options are KEY=VALUE pairs joined by '&'";

// {before '?', after '?'}; the query is empty when there is no '?'.
inline std::pair<std::string_view, std::string_view> split_url_query(std::string_view rest) {
  const std::size_t q = rest.find('?');
  if (q == std::string_view::npos) return {rest, {}};
  return {rest.substr(0, q), rest.substr(q + 1)};
}

// Calls `option(key, value)` (returning Result<void>) for each item of `query`, in order; stops
// at the first error. An item without '=' or with an empty key is kMalformedQueryText.
template <typename Option>
Result<void> for_each_url_option(std::string_view query, Option&& option) {
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      return invalid_argument(kMalformedQueryText);
    }
    if (auto r = option(item.substr(0, eq), item.substr(eq + 1)); !r.ok()) return r;
  }
  return {};
}

}  // namespace forklift::hal
