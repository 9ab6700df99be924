#include "record/frame_file.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace forklift::record {
namespace {

constexpr std::string_view kMagic = "FLTEST01";

std::vector<std::uint8_t> bytes_of(std::string_view text) {
  return {text.begin(), text.end()};
}

// The magic then records of 0, 1, 5 and 300 bytes; `ends` gets each record's end offset.
std::vector<std::uint8_t> small_file(std::vector<std::size_t>* ends = nullptr) {
  std::vector<std::uint8_t> file = bytes_of(kMagic);
  for (const std::size_t n : {0, 1, 5, 300}) {
    std::vector<std::uint8_t> payload(n);
    for (std::size_t i = 0; i < n; ++i) {
      payload[i] = static_cast<std::uint8_t>(i * 7 + n);
    }
    append_frame(file, payload);
    if (ends != nullptr) {
      ends->push_back(file.size());
    }
  }
  return file;
}

// What must hold for any input: the accounting adds up and every frame lies inside the file.
void expect_consistent(std::span<const std::uint8_t> file, const FrameScan& scan) {
  ASSERT_LE(scan.good_bytes, file.size());
  if (scan.corrupt) {
    EXPECT_EQ(scan.corrupt_at, scan.good_bytes);
    EXPECT_EQ(scan.torn_tail_bytes, 0U);
  } else if (!scan.bad_magic) {
    EXPECT_EQ(scan.good_bytes + scan.torn_tail_bytes, file.size());
  }
  for (const auto& frame : scan.frames) {
    EXPECT_GE(frame.data(), file.data());
    EXPECT_LE(frame.data() + frame.size(), file.data() + scan.good_bytes);
  }
}

TEST(RecordFrameFile, AppendsLengthCrcAndPayloadLittleEndian) {
  std::vector<std::uint8_t> out = {0xAA};
  append_frame(out, bytes_of("abc"));
  // zlib's crc32("abc") is 0x352441C2.
  const std::vector<std::uint8_t> expected = {0xAA, 3,    0,    0,   0,   0xC2,
                                              0x41, 0x24, 0x35, 'a', 'b', 'c'};
  EXPECT_EQ(out, expected);
}

TEST(RecordFrameFile, ReadsEveryWholeRecordBack) {
  const std::vector<std::uint8_t> file = small_file();
  const FrameScan scan = scan_frames(file, kMagic);
  EXPECT_FALSE(scan.bad_magic);
  EXPECT_FALSE(scan.corrupt);
  EXPECT_EQ(scan.good_bytes, file.size());
  EXPECT_EQ(scan.torn_tail_bytes, 0U);
  ASSERT_EQ(scan.frames.size(), 4U);
  EXPECT_EQ(scan.frames[0].size(), 0U);
  EXPECT_EQ(scan.frames[1].size(), 1U);
  EXPECT_EQ(scan.frames[2].size(), 5U);
  ASSERT_EQ(scan.frames[3].size(), 300U);
  EXPECT_EQ(scan.frames[3][299], static_cast<std::uint8_t>(299 * 7 + 300));
}

TEST(RecordFrameFile, AFileCutAtAnyOffsetIsWholeRecordsAndATornTail) {
  std::vector<std::size_t> ends;
  const std::vector<std::uint8_t> file = small_file(&ends);
  for (std::size_t cut = 0; cut <= file.size(); ++cut) {
    const std::span<const std::uint8_t> part(file.data(), cut);
    const FrameScan scan = scan_frames(part, kMagic);
    std::size_t whole = 0;
    std::size_t good = std::min(cut, kMagic.size());
    for (const std::size_t end : ends) {
      if (end <= cut) {
        ++whole;
        good = end;
      }
    }
    if (cut < kMagic.size()) {
      good = 0;
    }
    SCOPED_TRACE(cut);
    EXPECT_FALSE(scan.bad_magic);
    EXPECT_FALSE(scan.corrupt);
    EXPECT_EQ(scan.frames.size(), whole);
    EXPECT_EQ(scan.good_bytes, good);
    EXPECT_EQ(scan.torn_tail_bytes, cut - good);
  }
}

TEST(RecordFrameFile, ACrcMismatchStopsTheReadingAtThatRecord) {
  std::vector<std::size_t> ends;
  std::vector<std::uint8_t> file = small_file(&ends);
  file[ends[1] + kFrameHeaderBytes + 2] ^= 0x10;  // a payload byte of the third record
  const FrameScan scan = scan_frames(file, kMagic);
  EXPECT_TRUE(scan.corrupt);
  EXPECT_EQ(scan.corrupt_at, ends[1]);
  EXPECT_EQ(scan.good_bytes, ends[1]);
  EXPECT_EQ(scan.frames.size(), 2U);
  EXPECT_EQ(scan.torn_tail_bytes, 0U);
}

TEST(RecordFrameFile, AnAbsurdLengthIsCorruptButTheLargestLengthIsOnlyTorn) {
  std::vector<std::uint8_t> file = bytes_of(kMagic);
  append_frame(file, bytes_of("ok"));
  const std::size_t second = file.size();
  const auto too_long = static_cast<std::uint32_t>(kMaxFramePayloadBytes + 1);
  for (int i = 0; i < 4; ++i) {
    file.push_back(static_cast<std::uint8_t>(too_long >> (8 * i)));
  }
  file.insert(file.end(), {0, 0, 0, 0, 1, 2, 3});
  FrameScan scan = scan_frames(file, kMagic);
  EXPECT_TRUE(scan.corrupt);
  EXPECT_EQ(scan.corrupt_at, second);
  EXPECT_EQ(scan.frames.size(), 1U);

  file[second] = 0;  // now exactly kMaxFramePayloadBytes, of which 3 bytes were written
  scan = scan_frames(file, kMagic);
  EXPECT_FALSE(scan.corrupt);
  EXPECT_EQ(scan.good_bytes, second);
  EXPECT_EQ(scan.torn_tail_bytes, kFrameHeaderBytes + 3);
}

TEST(RecordFrameFile, AnotherMagicIsRefusedButAShortAgreeingOneIsTorn) {
  std::vector<std::uint8_t> file = small_file();
  file[0] = 'X';
  FrameScan scan = scan_frames(file, kMagic);
  EXPECT_TRUE(scan.bad_magic);
  EXPECT_TRUE(scan.frames.empty());
  EXPECT_EQ(scan.good_bytes, 0U);

  scan = scan_frames(bytes_of("FLT"), kMagic);
  EXPECT_FALSE(scan.bad_magic);
  EXPECT_EQ(scan.torn_tail_bytes, 3U);
  EXPECT_TRUE(scan_frames(bytes_of("FLX"), kMagic).bad_magic);

  scan = scan_frames({}, kMagic);
  EXPECT_FALSE(scan.bad_magic);
  EXPECT_EQ(scan.torn_tail_bytes, 0U);
}

TEST(RecordFrameFile, AnEmptyMagicReadsRecordsFromTheFirstByte) {
  std::vector<std::uint8_t> file;
  append_frame(file, bytes_of("one"));
  append_frame(file, bytes_of("two"));
  const FrameScan scan = scan_frames(file, "");
  ASSERT_EQ(scan.frames.size(), 2U);
  EXPECT_EQ(std::string(scan.frames[1].begin(), scan.frames[1].end()), "two");
}

TEST(RecordFrameFile, AppendingNeverShrinksTheCallersBuffer) {
  std::vector<std::uint8_t> out;
  out.reserve(4096);
  const std::size_t capacity = out.capacity();
  append_frame(out, bytes_of("payload"));
  out.clear();
  append_frame(out, bytes_of("payload"));
  EXPECT_EQ(out.capacity(), capacity);
}

TEST(RecordFrameFile, AnyBytesAtAllAreReadWithoutFault) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> byte(0, 255);
  // Noise, with and without the magic in front.
  for (int round = 0; round < 2000; ++round) {
    std::vector<std::uint8_t> file;
    if (round % 2 == 0) {
      file = bytes_of(kMagic);
    }
    const auto n = static_cast<std::size_t>(rng() % 64);
    for (std::size_t i = 0; i < n; ++i) {
      file.push_back(static_cast<std::uint8_t>(byte(rng)));
    }
    // Small lengths now and then, so that some noise gets past the length check.
    if (file.size() > 9 && round % 3 == 0) {
      file[8] = static_cast<std::uint8_t>(rng() % 16);
    }
    if (file.size() > 12 && round % 3 == 0) {
      file[9] = file[10] = file[11] = 0;
    }
    expect_consistent(file, scan_frames(file, kMagic));
  }
  // Every byte of a good file changed, then every cut of that damaged file.
  const std::vector<std::uint8_t> good = small_file();
  for (std::size_t at = 0; at < good.size(); ++at) {
    std::vector<std::uint8_t> file = good;
    file[at] = static_cast<std::uint8_t>(file[at] ^ (1U << (at % 8)));
    expect_consistent(file, scan_frames(file, kMagic));
    for (std::size_t cut = 0; cut <= file.size(); cut += 7) {
      const std::span<const std::uint8_t> part(file.data(), cut);
      expect_consistent(part, scan_frames(part, kMagic));
    }
  }
}

}  // namespace
}  // namespace forklift::record
