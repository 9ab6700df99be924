#pragma once
// Reading what candump records, and checking a recorded stream against the protocol: every frame
// of forklift.dbc must pass its CRC and advance its rolling counter. Used by `forkliftctl can
// check` and by the SocketCAN kernel test to prove the daemon's frames are right on a real bus.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "hal/can_bus.hpp"

namespace forklift::vehicle {

// One line of `candump -L` ("(1700000000.123456) vcan0 100#0102030405060708") or of the default
// candump format ("  vcan0  100   [8]  01 02 03 04 05 06 07 08"). std::nullopt if neither.
std::optional<hal::CanFrame> parse_candump_line(std::string_view line);

struct IdCheck {
  std::uint64_t frames = 0;
  std::uint64_t bad_crc = 0;         // or wrong length / out of range: did not decode
  std::uint64_t repeated_counter = 0;
  std::uint64_t counter_jumps = 0;   // frames missing between two seen
};

struct StreamCheck {
  std::map<std::uint32_t, IdCheck> by_id;  // ids of forklift.dbc only
  std::uint64_t foreign_frames = 0;         // ids the DBC does not define
  [[nodiscard]] bool clean() const;         // no bad CRC, repeat or jump on any id
};

// Feeds frames in bus order.
class StreamChecker {
 public:
  void add(const hal::CanFrame& frame);
  [[nodiscard]] const StreamCheck& result() const { return result_; }

 private:
  StreamCheck result_;
  std::map<std::uint32_t, std::uint8_t> last_counter_;
};

}  // namespace forklift::vehicle
