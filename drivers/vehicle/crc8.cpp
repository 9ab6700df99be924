#include "vehicle/crc8.hpp"

namespace forklift::vehicle {

std::uint8_t crc8_sae_j1850_bitwise(std::span<const std::uint8_t> bytes) {
  unsigned crc = kCrc8Init;
  for (const std::uint8_t byte : bytes) {
    crc ^= byte;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80U) != 0 ? ((crc << 1U) ^ 0x1DU) : (crc << 1U);
      crc &= 0xFFU;
    }
  }
  return static_cast<std::uint8_t>(crc ^ kCrc8XorOut);
}

}  // namespace forklift::vehicle
