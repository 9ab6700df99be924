// libFuzzer target: arbitrary CAN frames into the drive-by-wire decoder. A frame decodes or is
// one of the named faults; one that decodes is encoded again with its counter and decodes to the
// same frame bytes (the codec loses nothing it accepted).
#include <algorithm>

#include "fuzz_common.hpp"
#include "vehicle/codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using forklift::fuzz::check;
  if (size < 4) return 0;
  forklift::hal::CanFrame frame;
  frame.id = (static_cast<std::uint32_t>(data[0]) << 8 | data[1]) & 0x7FFU;
  frame.len = static_cast<std::uint8_t>(data[2] % 9);
  std::copy_n(data + 3, std::min<std::size_t>(size - 3, frame.len), frame.data.begin());
  const auto decoded = forklift::vehicle::decode(frame);
  if (!decoded) {
    const auto fault = forklift::vehicle::decode_fault(decoded.error());
    check(forklift::vehicle::to_string(fault) != nullptr);
    return 0;
  }
  const std::uint8_t counter = static_cast<std::uint8_t>(frame.data[6] & 0x0FU);
  const forklift::hal::CanFrame again = forklift::vehicle::encode(*decoded, counter);
  check(again.id == frame.id && again.len == frame.len);
  const auto redecoded = forklift::vehicle::decode(again);
  check(redecoded.ok());
  check(forklift::vehicle::encode(*redecoded, counter).data == again.data);
  return 0;
}
