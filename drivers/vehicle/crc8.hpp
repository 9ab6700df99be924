#pragma once
// CRC-8 SAE J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF (the CRC catalogue's
// CRC-8/SAE-J1850, check value 0x4B for "123456789"). Table-driven; the table is built at compile
// time from the polynomial.
#include <array>
#include <cstdint>
#include <span>

namespace forklift::vehicle {

namespace crc8_detail {
constexpr std::array<std::uint8_t, 256> make_table() {
  std::array<std::uint8_t, 256> table{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned crc = i;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80U) != 0 ? ((crc << 1U) ^ 0x1DU) : (crc << 1U);
    }
    table[i] = static_cast<std::uint8_t>(crc & 0xFFU);
  }
  return table;
}
inline constexpr std::array<std::uint8_t, 256> kTable = make_table();
}  // namespace crc8_detail

inline constexpr std::uint8_t kCrc8Init = 0xFF;
inline constexpr std::uint8_t kCrc8XorOut = 0xFF;

// Incremental form: state starts at kCrc8Init, the result is state ^ kCrc8XorOut.
constexpr std::uint8_t crc8_update(std::uint8_t state, std::uint8_t byte) {
  return crc8_detail::kTable[static_cast<std::uint8_t>(state ^ byte)];
}

constexpr std::uint8_t crc8_sae_j1850(std::span<const std::uint8_t> bytes) {
  std::uint8_t state = kCrc8Init;
  for (const std::uint8_t byte : bytes) {
    state = crc8_update(state, byte);
  }
  return static_cast<std::uint8_t>(state ^ kCrc8XorOut);
}

// Bit-at-a-time reference, kept to check the table in the tests.
std::uint8_t crc8_sae_j1850_bitwise(std::span<const std::uint8_t> bytes);

}  // namespace forklift::vehicle
