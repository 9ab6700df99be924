#include "record/frame_file.hpp"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <limits>

namespace forklift::record {
namespace {

std::uint32_t crc32_of(std::span<const std::uint8_t> bytes) {
  // zlib takes a uInt length; payloads are bounded by kMaxFramePayloadBytes, far below it.
  static_assert(kMaxFramePayloadBytes <= std::numeric_limits<uInt>::max());
  const uLong crc = crc32(crc32(0L, Z_NULL, 0), bytes.data(), static_cast<uInt>(bytes.size()));
  return static_cast<std::uint32_t>(crc);
}

void put_u32(std::uint8_t* at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) {
    at[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}

std::uint32_t get_u32(const std::uint8_t* at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= static_cast<std::uint32_t>(at[i]) << (8 * i);
  }
  return v;
}

bool starts_with(std::span<const std::uint8_t> bytes, std::string_view text) {
  const std::size_t n = std::min(bytes.size(), text.size());
  return n == 0 || std::memcmp(bytes.data(), text.data(), n) == 0;
}

}  // namespace

void append_frame(std::vector<std::uint8_t>& out, std::span<const std::uint8_t> payload) {
  const std::size_t at = out.size();
  out.resize(at + kFrameHeaderBytes + payload.size());
  std::uint8_t* const header = out.data() + at;
  put_u32(header, static_cast<std::uint32_t>(payload.size()));
  put_u32(header + 4, crc32_of(payload));
  std::copy(payload.begin(), payload.end(), header + kFrameHeaderBytes);
}

FrameScan scan_frames(std::span<const std::uint8_t> file, std::string_view magic) {
  FrameScan scan;
  if (!starts_with(file, magic)) {
    scan.bad_magic = true;
    return scan;
  }
  if (file.size() < magic.size()) {
    scan.torn_tail_bytes = file.size();
    return scan;
  }
  std::size_t at = magic.size();
  while (at < file.size()) {
    const std::size_t left = file.size() - at;
    if (left < kFrameHeaderBytes) {
      break;
    }
    const std::size_t length = get_u32(file.data() + at);
    if (length > kMaxFramePayloadBytes) {
      scan.corrupt = true;
      break;
    }
    if (left - kFrameHeaderBytes < length) {
      break;
    }
    const auto payload = file.subspan(at + kFrameHeaderBytes, length);
    if (crc32_of(payload) != get_u32(file.data() + at + 4)) {
      scan.corrupt = true;
      break;
    }
    scan.frames.push_back(payload);
    at += kFrameHeaderBytes + length;
  }
  scan.good_bytes = at;
  if (scan.corrupt) {
    scan.corrupt_at = at;
  } else {
    scan.torn_tail_bytes = file.size() - at;
  }
  return scan;
}

}  // namespace forklift::record
