#pragma once
// Recordings as a series of segment files in one directory, PREFIX-NNNNNN.EXT (six digits from
// 000001), each opened with the same header (a frame file's magic, or nothing for text). Bounded
// files keep a damaged one from costing the whole recording and let old data go without
// rewriting anything: the writer rotates to a new segment at a size limit and deletes the oldest
// segments of its prefix to stay under a total. It only appends and never reuses a name, so a
// reader can take any closed segment as final.
//
// Blocking file I/O: for a recorder thread, not the loop thread.
#include <cstdint>
#include <deque>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hal/linux/unique_fd.hpp"
#include "hal/result.hpp"

namespace forklift::record {

// Full paths of DIR's segments of PREFIX and EXT (PREFIX-<at least six digits>EXT), sorted by
// index; other names, and folders or links with a segment's name, are ignored. Empty when the
// directory cannot be read.
std::vector<std::string> list_segments(const std::string& dir, std::string_view prefix,
                                       std::string_view ext);

class SegmentWriter {
 public:
  // Continues after the highest index of PREFIX/EXT already in `directory` and opens its first
  // segment at once, so a directory that is missing or not writable fails here, at start-up:
  // std::runtime_error naming the path and strerror. Creating the directory is the caller's job.
  // Existing segments count towards max_total_bytes and may be deleted to honour it.
  SegmentWriter(std::string directory, std::string prefix, std::string extension,
                std::string_view header, std::uint64_t max_segment_bytes,
                std::uint64_t max_total_bytes);
  // Closes without a sync: the owner calls sync() first when the tail must be durable.
  ~SegmentWriter() = default;
  SegmentWriter(const SegmentWriter&) = delete;
  SegmentWriter& operator=(const SegmentWriter&) = delete;
  SegmentWriter(SegmentWriter&&) noexcept = default;
  SegmentWriter& operator=(SegmentWriter&&) noexcept = default;

  // Appends one whole record. It starts a new segment first when the record would take the
  // current one past max_segment_bytes (a record larger than that gets a fresh segment of its
  // own), then deletes the oldest segments while the total is over max_total_bytes, never the
  // current one. On a failed write (ENOSPC, EIO, ...) the error is returned and counted, the
  // segment is cut back to its last whole record, and the next append tries again.
  Result<void> append(std::span<const std::uint8_t> bytes);
  // fdatasync of the current segment (and of the directory after a new segment appeared): the
  // owner calls it about once a second, so a power cut loses at most the last second.
  Result<void> sync();

  // Bytes written into segments by this writer, headers included.
  [[nodiscard]] std::uint64_t bytes_written() const { return bytes_written_; }
  [[nodiscard]] std::uint64_t segments_started() const { return segments_started_; }
  [[nodiscard]] std::uint64_t segments_deleted() const { return segments_deleted_; }
  // Failed appends and syncs, and failed syncs of a segment being closed.
  [[nodiscard]] std::uint64_t write_errors() const { return write_errors_; }
  // Old segments that could not be deleted: left in place and no longer counted in the total.
  [[nodiscard]] std::uint64_t delete_errors() const { return delete_errors_; }
  // The segment appends go to; empty after a failed rotation until a new segment opens.
  [[nodiscard]] const std::string& current_path() const { return current_path_; }

 private:
  struct Segment {
    std::string name;  // as found in the directory, not re-derived from an index
    std::uint64_t bytes;
  };

  Result<void> open_next_segment();
  void close_current();
  void delete_oldest_over_total();

  std::string directory_;
  std::string prefix_;
  std::string extension_;
  std::string header_;
  std::uint64_t max_segment_bytes_;
  std::uint64_t max_total_bytes_;

  hal::UniqueFd dir_;   // names are resolved against it, and it is what sync() makes durable
  hal::UniqueFd file_;  // the current segment; closed between a failed rotation and the next append
  bool dir_needs_sync_ = false;
  std::uint64_t next_index_ = 1;
  std::string current_name_;
  std::uint64_t current_bytes_ = 0;  // whole records (and header) in the current segment
  std::deque<Segment> closed_;       // oldest first
  std::uint64_t closed_bytes_ = 0;
  std::string current_path_;

  std::uint64_t bytes_written_ = 0;
  std::uint64_t segments_started_ = 0;
  std::uint64_t segments_deleted_ = 0;
  std::uint64_t write_errors_ = 0;
  std::uint64_t delete_errors_ = 0;
};

}  // namespace forklift::record
