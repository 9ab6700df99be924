#pragma once
// The device side of SCIP 2.0: how a Hokuyo frames its replies (reference/hokuyo-scip.md). Written
// independently of drivers/hokuyo's decoder on purpose: the simulated device then checks the
// driver instead of sharing its mistakes. Pure functions appending to a string.
#include <cstdint>
#include <string>
#include <string_view>

namespace forklift::sim::scip {

// (sum of the bytes & 0x3f) + 0x30.
char checksum(std::string_view bytes);
// `chars` (2, 3 or 4) groups of 6 bits, most significant first, each + 0x30.
void append_encoded(std::string& out, std::uint32_t value, int chars);
// content + its checksum + LF.
void append_line(std::string& out, std::string_view content);
// KEY:value;S LF, the checksum covering "KEY:value".
void append_parameter(std::string& out, std::string_view key, std::string_view value);
// An encoded data block cut into lines of 64 characters, each with its checksum and LF.
void append_data_block(std::string& out, std::string_view encoded);

}  // namespace forklift::sim::scip
