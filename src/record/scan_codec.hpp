#pragma once
// One hokuyo::Scan as compact bytes, the payload of one record of a scan file
// (docs/recording.md, "Scan files"). Only the first `count` steps are stored, so a scan costs what
// the sensor measured, not the struct's fixed 1081-step storage.
//
// Layout version 1, every field little-endian, floats stored by their bit pattern (so NaN, the
// sensor's "no return", and every other value come back bit for bit):
//
//   offset size  field
//        0   u8  layout version (1)
//        1   u8  slot (the recorder's sensor slot, < 256)
//        2   u8  echoes (1..3)
//        3   u8  flags: bit 0 has_intensity; bits 1..7 zero
//        4  u32  sensor_id
//        8  u64  scan_counter
//       16  f64  stamp_s, publish_s, time_increment_s, angle_min_rad, angle_increment_rad,
//                range_min_m, range_max_m (in this order, 8 bytes each)
//       72  u32  sensor_timestamp_ms
//       76  u16  first_step
//       78  u16  count (<= hokuyo::kMaxSteps)
//       80  u64  errors: checksum, malformed, dropped, resyncs, timeouts, reconnects, status_errors
//      136  f32  ranges_m[count]
//           u8   codes[count] (hokuyo::RangeCode, 0..5)
//           f32  intensities[count]               only if has_intensity
//           f32  extra_echoes_m[count][echoes-1]  only if echoes > 1 (step-major)
//
// Size: 136 + count * (5 + 4 * has_intensity + 4 * (echoes - 1)) bytes; a 1081-step scan with
// intensity and one echo is 9865. Decoding gives every entry the encoding did not carry (steps at
// and beyond `count`, intensities without has_intensity, echoes beyond `echoes`) the value of a
// default-constructed Scan: zero (RangeCode::kValid for codes).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "hal/result.hpp"
#include "hokuyo/scan.hpp"

namespace forklift::record {

// The magic of a scan file (frame_file.hpp): records each holding one encoded scan.
inline constexpr std::string_view kScanFileMagic = "FLSCANS1";
inline constexpr std::uint8_t kScanLayoutVersion = 1;
inline constexpr std::size_t kScanHeaderBytes = 136;

// Bytes encode_scan() appends for a scan of this shape.
[[nodiscard]] std::size_t encoded_scan_size(std::size_t count, bool has_intensity,
                                            std::size_t echoes);

// Appends the encoding of `scan` to `out` (callers reuse `out`: its capacity is never reduced).
// `slot` must be below 256. A scan the driver built is always inside the layout's bounds; one
// that is not (count above kMaxSteps, echoes 0 or above kMaxEchoes) is encoded clamped into them
// rather than read past its arrays.
void encode_scan(std::size_t slot, const hokuyo::Scan& scan, std::vector<std::uint8_t>& out);

// Decodes one encoded scan into `scan` and returns its slot. Anything inconsistent (short buffer,
// unknown version or flags, count above kMaxSteps, echoes 0 or above kMaxEchoes, a code outside
// RangeCode, trailing bytes) is ErrorCode::kMalformed with a static reason, and leaves `scan`
// untouched.
Result<std::size_t> decode_scan(std::span<const std::uint8_t> bytes, hokuyo::Scan& scan);

}  // namespace forklift::record
