#pragma once
// Framed binary records that survive a power cut. A file is the caller's magic (8 bytes by
// convention, e.g. "FLSCANS1", so a reader knows what the records hold) followed by records:
//
//   u32 payload_length   little-endian, at most kMaxFramePayloadBytes
//   u32 payload_crc32    little-endian, zlib's crc32() of the payload alone
//   u8  payload[payload_length]
//
// A writer only ever appends, so a power cut or a crash can only leave the last record short: the
// reader reports that as a torn tail (its size), not as an error, and everything before it is
// still good. A CRC mismatch or an absurd length is something else (a bad sector, a file edited or
// concatenated by hand) and stops the reading there.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace forklift::record {

inline constexpr std::size_t kFrameHeaderBytes = 8;
// Far above any record this project writes (a scan is under 32 KiB); a length above it can only be
// damage, and refusing it keeps a reader from treating the rest of the file as one payload.
inline constexpr std::size_t kMaxFramePayloadBytes = std::size_t{64} << 20;

// Appends one record (header and payload) to `out`; never shrinks its capacity.
void append_frame(std::vector<std::uint8_t>& out, std::span<const std::uint8_t> payload);

struct FrameScan {
  std::vector<std::span<const std::uint8_t>> frames;  // payloads of the whole records, in order
  std::size_t good_bytes = 0;       // magic and whole records: where a writer could resume
  std::size_t torn_tail_bytes = 0;  // an incomplete last record (or magic) after good_bytes
  bool bad_magic = false;           // the file does not start with the magic: nothing was read
  bool corrupt = false;             // a record failed its CRC or had an absurd length
  std::size_t corrupt_at = 0;       // offset of that record's header (== good_bytes) when corrupt
};

// Reads every whole record of `file` (its spans point into `file`). Total on any input: a file
// shorter than the magic but agreeing with it is a torn tail, one that disagrees is bad_magic.
FrameScan scan_frames(std::span<const std::uint8_t> file, std::string_view magic);

}  // namespace forklift::record
