#include "record/segment_writer.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "record/frame_file.hpp"

namespace forklift::record {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kSegmentMagic = "FLTEST01";

// A fresh directory per test, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "record_test.XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      throw std::runtime_error("mkdtemp failed");
    }
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::permissions(path_, fs::perms::owner_all, ignored);
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  TempDir(TempDir&&) = delete;
  TempDir& operator=(TempDir&&) = delete;
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string operator/(std::string_view name) const {
    return path_ + "/" + std::string(name);
  }

 private:
  std::string path_;
};

std::vector<std::uint8_t> record_of(std::size_t bytes, std::uint8_t fill) {
  std::vector<std::uint8_t> record(bytes, fill);  // not {bytes, fill}: that is two bytes
  return record;
}

std::vector<std::uint8_t> read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void touch(const std::string& path, std::size_t bytes = 0) {
  std::ofstream(path, std::ios::binary) << std::string(bytes, 'x');
}

std::vector<std::string> names_in(const TempDir& dir, std::string_view prefix = "scans",
                                  std::string_view ext = ".bin") {
  std::vector<std::string> names;
  for (const std::string& path : list_segments(dir.path(), prefix, ext)) {
    names.push_back(fs::path(path).filename().string());
  }
  return names;
}

std::vector<std::uintmax_t> sizes_in(const TempDir& dir) {
  std::vector<std::uintmax_t> sizes;
  for (const std::string& path : list_segments(dir.path(), "scans", ".bin")) {
    sizes.push_back(fs::file_size(path));
  }
  return sizes;
}

TEST(RecordSegmentWriter, StartsANewSegmentBeforeARecordWouldPassTheLimit) {
  TempDir dir;
  // 8 bytes of magic and three 10-byte records reach the 38-byte limit exactly.
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 38, 1 << 20);
  EXPECT_EQ(writer.current_path(), dir / "scans-000001.bin");
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(writer.append(record_of(10, static_cast<std::uint8_t>(i))).ok());
  }
  EXPECT_EQ(names_in(dir),
            (std::vector<std::string>{"scans-000001.bin", "scans-000002.bin", "scans-000003.bin"}));
  EXPECT_EQ(sizes_in(dir), (std::vector<std::uintmax_t>{38, 38, 18}));
  EXPECT_EQ(writer.current_path(), dir / "scans-000003.bin");
  EXPECT_EQ(writer.segments_started(), 3U);
  EXPECT_EQ(writer.bytes_written(), 3U * 8 + 7 * 10);
  EXPECT_EQ(writer.segments_deleted(), 0U);
  EXPECT_EQ(writer.write_errors(), 0U);
  const auto second = read_all(dir / "scans-000002.bin");
  EXPECT_EQ(std::string(second.begin(), second.begin() + 8), kSegmentMagic);
  EXPECT_EQ(second[8], 3);
  EXPECT_EQ(second[37], 5);
}

TEST(RecordSegmentWriter, ARecordLargerThanTheLimitGetsASegmentOfItsOwn) {
  TempDir dir;
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 30, 1 << 20);
  ASSERT_TRUE(writer.append(record_of(100, 1)).ok());  // the first segment holds nothing yet
  ASSERT_TRUE(writer.append(record_of(10, 2)).ok());
  ASSERT_TRUE(writer.append(record_of(100, 3)).ok());
  ASSERT_TRUE(writer.append(record_of(10, 4)).ok());
  EXPECT_EQ(sizes_in(dir), (std::vector<std::uintmax_t>{108, 18, 108, 18}));
}

TEST(RecordSegmentWriter, TheTotalBoundDeletesTheOldestAndKeepsTheNewest) {
  TempDir dir;
  // Segments of 8 + 2 * 10 = 28 bytes; at most 60 bytes in all: two whole segments.
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 28, 60);
  touch(dir / "loops-000001.txt", 1000);  // another prefix: not counted, not deleted
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(writer.append(record_of(10, static_cast<std::uint8_t>(i))).ok());
    std::uintmax_t total = 0;
    for (const auto size : sizes_in(dir)) {
      total += size;
    }
    EXPECT_LE(total, 60U) << "after record " << i;
  }
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"scans-000004.bin", "scans-000005.bin"}));
  EXPECT_EQ(writer.segments_deleted(), 3U);
  EXPECT_TRUE(fs::exists(dir / "loops-000001.txt"));
  const auto newest = read_all(dir / "scans-000005.bin");
  ASSERT_EQ(newest.size(), 28U);
  EXPECT_EQ(newest[8], 8);
  EXPECT_EQ(newest[27], 9);
}

TEST(RecordSegmentWriter, NeverDeletesTheCurrentSegment) {
  TempDir dir;
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 1000, 20);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(writer.append(record_of(10, 0)).ok());
  }
  EXPECT_EQ(sizes_in(dir), (std::vector<std::uintmax_t>{58}));
  EXPECT_EQ(writer.segments_deleted(), 0U);
}

TEST(RecordSegmentWriter, ContinuesAfterTheHighestIndexAndNeverOverwrites) {
  TempDir dir;
  touch(dir / "scans-000003.bin", 5);
  touch(dir / "scans-000007.bin", 5);
  touch(dir / "scans-000010.txt");  // another extension
  touch(dir / "scans-99.bin");      // not a segment name
  {
    SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 1000, 1 << 20);
    EXPECT_EQ(writer.current_path(), dir / "scans-000008.bin");
    ASSERT_TRUE(writer.append(record_of(4, 1)).ok());
  }
  SegmentWriter next(dir.path(), "scans", ".bin", kSegmentMagic, 1000, 1 << 20);
  EXPECT_EQ(next.current_path(), dir / "scans-000009.bin");
  EXPECT_EQ(fs::file_size(dir / "scans-000003.bin"), 5U);
  EXPECT_EQ(fs::file_size(dir / "scans-000007.bin"), 5U);
  EXPECT_EQ(fs::file_size(dir / "scans-000008.bin"), 12U);
  EXPECT_EQ(fs::file_size(dir / "scans-000009.bin"), 8U);
}

TEST(RecordSegmentWriter, SegmentsAlreadyThereCountTowardsTheTotal) {
  TempDir dir;
  touch(dir / "scans-000001.bin", 100);
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 1000, 150);
  ASSERT_TRUE(writer.append(record_of(30, 1)).ok());
  EXPECT_TRUE(fs::exists(dir / "scans-000001.bin"));  // 100 + 38 <= 150
  ASSERT_TRUE(writer.append(record_of(30, 1)).ok());
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"scans-000002.bin"}));
  EXPECT_EQ(writer.segments_deleted(), 1U);
}

TEST(RecordSegmentWriter, AFolderNamedLikeASegmentIsSkippedNotCountedNorDeleted) {
  TempDir dir;
  fs::create_directory(dir / "scans-000002.bin");
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 18, 40);
  EXPECT_EQ(writer.current_path(), dir / "scans-000001.bin");
  // One record per segment: 000001, then 000002 is taken, so 000003, 000004, 000005.
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(writer.append(record_of(10, 0)).ok());
  }
  EXPECT_EQ(writer.current_path(), dir / "scans-000005.bin");
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"scans-000004.bin", "scans-000005.bin"}));
  EXPECT_TRUE(fs::is_directory(dir / "scans-000002.bin"));
  EXPECT_EQ(writer.segments_deleted(), 2U);
  EXPECT_EQ(writer.delete_errors(), 0U);
}

TEST(RecordSegmentWriter, AnEmptyHeaderSuitsTextFiles) {
  TempDir dir;
  SegmentWriter writer(dir.path(), "loops", ".jsonl", "", 12, 1 << 20);
  const std::string_view line = "{\"a\": 1}\n";  // 9 bytes: one line per segment
  const std::vector<std::uint8_t> bytes(line.begin(), line.end());
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(writer.append(bytes).ok());
  }
  EXPECT_EQ(names_in(dir, "loops", ".jsonl"),
            (std::vector<std::string>{"loops-000001.jsonl", "loops-000002.jsonl"}));
  EXPECT_EQ(fs::file_size(dir / "loops-000002.jsonl"), 9U);
}

TEST(RecordSegmentWriter, ListsSegmentsByIndexAndIgnoresOtherFiles) {
  TempDir dir;
  for (const char* name :
       {"scans-000010.bin", "scans-000002.bin", "scans-1000000.bin", "scans-00001.bin",
        "scans-000003.bin.tmp", "loops-000001.bin", "scans-00000a.bin", "scans-000004.txt",
        "scans-.bin", "scans000005.bin", "xscans-000006.bin"}) {
    touch(dir / name);
  }
  fs::create_directory(dir / "scans-000001.bin");
  fs::create_symlink(dir / "scans-000002.bin", dir / "scans-000003.bin");
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"scans-000002.bin", "scans-000010.bin",
                                                     "scans-1000000.bin"}));
  EXPECT_EQ(list_segments(dir.path(), "scans", ".bin").front(), dir / "scans-000002.bin");
  EXPECT_EQ(names_in(dir, "loops"), (std::vector<std::string>{"loops-000001.bin"}));
  EXPECT_TRUE(list_segments(dir / "missing", "scans", ".bin").empty());
}

TEST(RecordSegmentWriter, AnUnusableDirectoryFailsAtConstructionNamingIt) {
  TempDir dir;
  const auto message_of = [](const std::string& path) -> std::string {
    try {
      SegmentWriter writer(path, "scans", ".bin", kSegmentMagic, 100, 1000);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(message_of(dir / "missing"), dir / "missing" + ": No such file or directory");
  touch(dir / "plain");
  EXPECT_EQ(message_of(dir / "plain"), dir / "plain" + ": Not a directory");
  if (::geteuid() == 0) {
    GTEST_SKIP() << "root writes into a read-only directory";
  }
  fs::create_directory(dir / "ro");
  fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  EXPECT_EQ(message_of(dir / "ro"), dir / "ro/scans-000001.bin" + ": Permission denied");
}

TEST(RecordSegmentWriter, ARotationIntoAReadOnlyDirectoryFailsAndTheNextAppendRecovers) {
  if (::geteuid() == 0) {
    GTEST_SKIP() << "root writes into a read-only directory";
  }
  TempDir dir;
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 28, 1 << 20);
  ASSERT_TRUE(writer.append(record_of(10, 1)).ok());
  ASSERT_TRUE(writer.append(record_of(10, 2)).ok());
  fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec);
  const auto refused = writer.append(record_of(10, 3));
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, ErrorCode::kIo);
  EXPECT_EQ(refused.error().sys_errno, EACCES);
  EXPECT_EQ(writer.write_errors(), 1U);
  EXPECT_TRUE(writer.current_path().empty());
  EXPECT_TRUE(writer.sync().ok());
  fs::permissions(dir.path(), fs::perms::owner_all);
  ASSERT_TRUE(writer.append(record_of(10, 4)).ok());
  EXPECT_EQ(writer.current_path(), dir / "scans-000002.bin");
  EXPECT_EQ(sizes_in(dir), (std::vector<std::uintmax_t>{28, 18}));
  EXPECT_EQ(read_all(dir / "scans-000002.bin")[8], 4);
}

// A full device, as the kernel reports it to a writer past RLIMIT_FSIZE (EFBIG rather than
// ENOSPC, through the same write path); works as root too, unlike permissions.
TEST(RecordSegmentWriter, AFailedWriteLeavesWholeRecordsAndTheNextAppendTriesAgain) {
  TempDir dir;
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 1000, 1 << 20);
  std::vector<std::uint8_t> records;
  for (int i = 0; i < 2; ++i) {
    append_frame(records, record_of(10, static_cast<std::uint8_t>(i)));
  }
  ASSERT_TRUE(writer.append(records).ok());  // 8 + 2 * 18 = 44 bytes
  std::vector<std::uint8_t> third;
  append_frame(third, record_of(10, 2));

  // Nothing is printed while the limit holds: gtest's own output may be a file.
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = saved;
  small.rlim_cur = 50;  // the third record's first 6 bytes fit, then the device is "full"
  const bool limited = ::setrlimit(RLIMIT_FSIZE, &small) == 0;
  const auto refused = writer.append(third);
  const auto synced = writer.sync();
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);

  ASSERT_TRUE(limited);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, ErrorCode::kIo);
  EXPECT_EQ(refused.error().sys_errno, EFBIG);
  EXPECT_TRUE(synced.ok());
  EXPECT_EQ(writer.write_errors(), 1U);
  EXPECT_EQ(fs::file_size(writer.current_path()), 44U);  // the partial record was cut off
  EXPECT_EQ(writer.bytes_written(), 44U);

  ASSERT_TRUE(writer.append(third).ok());
  const auto file = read_all(writer.current_path());
  const FrameScan scan = scan_frames(file, kSegmentMagic);
  EXPECT_EQ(scan.frames.size(), 3U);
  EXPECT_FALSE(scan.corrupt);
  EXPECT_EQ(scan.torn_tail_bytes, 0U);
  EXPECT_EQ(writer.segments_started(), 1U);
}

TEST(RecordSegmentWriter, SyncsAndMovesWithItsSegment) {
  TempDir dir;
  SegmentWriter writer(dir.path(), "scans", ".bin", kSegmentMagic, 1000, 1 << 20);
  ASSERT_TRUE(writer.append(record_of(3, 1)).ok());
  EXPECT_TRUE(writer.sync().ok());
  SegmentWriter moved = std::move(writer);
  ASSERT_TRUE(moved.append(record_of(3, 2)).ok());
  EXPECT_TRUE(moved.sync().ok());
  EXPECT_EQ(moved.current_path(), dir / "scans-000001.bin");
  EXPECT_EQ(fs::file_size(dir / "scans-000001.bin"), 14U);
  EXPECT_EQ(moved.bytes_written(), 14U);
}

}  // namespace
}  // namespace forklift::record
