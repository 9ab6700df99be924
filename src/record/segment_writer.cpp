#include "record/segment_writer.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <utility>

namespace forklift::record {
namespace {

constexpr std::size_t kMinIndexDigits = 6;
constexpr std::size_t kMaxIndexDigits = 18;  // any such number fits a u64

std::string segment_name(std::string_view prefix, std::uint64_t index, std::string_view ext) {
  std::string digits = std::to_string(index);
  if (digits.size() < kMinIndexDigits) {
    digits.insert(0, kMinIndexDigits - digits.size(), '0');
  }
  return std::string(prefix) + "-" + digits + std::string(ext);
}

struct Found {
  std::uint64_t index;
  std::string name;
};

std::optional<std::uint64_t> index_of(std::string_view name, std::string_view prefix,
                                      std::string_view ext) {
  if (name.size() < prefix.size() + 1 + ext.size() || !name.starts_with(prefix) ||
      name[prefix.size()] != '-' || !name.ends_with(ext)) {
    return std::nullopt;
  }
  const std::string_view digits =
      name.substr(prefix.size() + 1, name.size() - prefix.size() - 1 - ext.size());
  if (digits.size() < kMinIndexDigits || digits.size() > kMaxIndexDigits ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  std::uint64_t index = 0;
  for (const char c : digits) {
    index = index * 10 + static_cast<std::uint64_t>(c - '0');
  }
  return index;
}

// Takes ownership of `dir` (closedir). Sorted by index, then name (two spellings of one index).
std::vector<Found> segments_in(DIR* dir, std::string_view prefix, std::string_view ext) {
  std::vector<Found> found;
  while (const dirent* entry = readdir(dir)) {
    if (entry->d_type != DT_REG && entry->d_type != DT_UNKNOWN) {
      continue;  // a folder or link named like a segment is not one
    }
    const std::string_view name = static_cast<const char*>(entry->d_name);
    if (const auto index = index_of(name, prefix, ext)) {
      found.push_back({*index, std::string(name)});
    }
  }
  closedir(dir);
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) {
    return a.index != b.index ? a.index < b.index : a.name < b.name;
  });
  return found;
}

std::string describe(const std::string& path, int err) {
  return path + ": " + std::strerror(err);
}

Error io_error(const char* what) {
  return Error{ErrorCode::kIo, errno, what};
}

// pwrite at an explicit offset, so a retry after a failure overwrites the partial bytes.
Result<void> write_all(int fd, std::span<const std::uint8_t> bytes, std::uint64_t offset) {
  while (!bytes.empty()) {
    const ssize_t n = ::pwrite(fd, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      return io_error("writing a recording segment failed");
    }
    if (n == 0) {
      return Error{ErrorCode::kIo, EIO, "writing a recording segment made no progress"};
    }
    bytes = bytes.subspan(static_cast<std::size_t>(n));
    offset += static_cast<std::uint64_t>(n);
  }
  return ok();
}

std::span<const std::uint8_t> as_bytes(std::string_view text) {
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): bytes of the header text
  return {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
}

}  // namespace

std::vector<std::string> list_segments(const std::string& dir, std::string_view prefix,
                                       std::string_view ext) {
  DIR* const stream = ::opendir(dir.c_str());
  if (stream == nullptr) {
    return {};
  }
  std::vector<std::string> paths;
  for (Found& f : segments_in(stream, prefix, ext)) {
    paths.push_back(dir + "/" + f.name);
  }
  return paths;
}

SegmentWriter::SegmentWriter(std::string directory, std::string prefix, std::string extension,
                             std::string_view header, std::uint64_t max_segment_bytes,
                             std::uint64_t max_total_bytes)
    : directory_(std::move(directory)),
      prefix_(std::move(prefix)),
      extension_(std::move(extension)),
      header_(header),
      max_segment_bytes_(max_segment_bytes),
      max_total_bytes_(max_total_bytes),
      dir_(::open(directory_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {
  if (!dir_.valid()) {
    throw std::runtime_error(describe(directory_, errno));
  }
  const int listing = ::dup(dir_.get());
  DIR* const stream = listing < 0 ? nullptr : ::fdopendir(listing);
  if (stream == nullptr) {
    const int err = errno;
    if (listing >= 0) {
      ::close(listing);
    }
    throw std::runtime_error(describe(directory_, err));
  }
  for (Found& f : segments_in(stream, prefix_, extension_)) {
    next_index_ = std::max(next_index_, f.index + 1);
    struct stat st {};
    // Gone meanwhile, or not a file: nothing this writer could count or delete.
    if (::fstatat(dir_.get(), f.name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0 ||
        !S_ISREG(st.st_mode)) {
      continue;
    }
    closed_.push_back({std::move(f.name), static_cast<std::uint64_t>(st.st_size)});
    closed_bytes_ += static_cast<std::uint64_t>(st.st_size);
  }
  if (const auto opened = open_next_segment(); !opened) {
    const std::string path = directory_ + "/" + segment_name(prefix_, next_index_, extension_);
    throw std::runtime_error(describe(path, opened.error().sys_errno));
  }
}

Result<void> SegmentWriter::open_next_segment() {
  std::string name;
  int fd = -1;
  do {  // O_EXCL never overwrites: a name taken since the listing is skipped
    name = segment_name(prefix_, next_index_++, extension_);
    fd = ::openat(dir_.get(), name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  } while (fd < 0 && errno == EEXIST);
  if (fd < 0) {
    --next_index_;  // nothing was created under it
    return io_error("cannot create a recording segment");
  }
  hal::UniqueFd file(fd);
  dir_needs_sync_ = true;
  if (auto written = write_all(file.get(), as_bytes(header_), 0); !written) {
    // A segment without its whole header would not read back; it holds nothing yet, and once
    // gone its name can be tried again.
    if (::unlinkat(dir_.get(), name.c_str(), 0) == 0) {
      --next_index_;
    }
    return written;
  }
  file_ = std::move(file);
  current_name_ = std::move(name);
  current_path_ = directory_ + "/" + current_name_;
  current_bytes_ = header_.size();
  bytes_written_ += header_.size();
  ++segments_started_;
  return ok();
}

void SegmentWriter::close_current() {
  if (!file_.valid()) {
    return;
  }
  // The owner's once-a-second sync() only reaches the current segment: the one leaving gets its
  // own, so its last second is not left to the kernel's writeback.
  if (::fdatasync(file_.get()) != 0) {
    ++write_errors_;
  }
  file_.reset();
  closed_.push_back({std::move(current_name_), current_bytes_});
  closed_bytes_ += current_bytes_;
  current_name_.clear();
  current_path_.clear();
  current_bytes_ = 0;
}

void SegmentWriter::delete_oldest_over_total() {
  while (!closed_.empty() && closed_bytes_ + current_bytes_ > max_total_bytes_) {
    const Segment& oldest = closed_.front();
    if (::unlinkat(dir_.get(), oldest.name.c_str(), 0) == 0) {
      ++segments_deleted_;
      dir_needs_sync_ = true;
    } else if (errno != ENOENT) {
      // Given up on rather than retried: a segment that cannot go must not stop the newer ones
      // from going, which is what keeps the disk from filling.
      ++delete_errors_;
    }
    closed_bytes_ -= oldest.bytes;
    closed_.pop_front();
  }
}

Result<void> SegmentWriter::append(std::span<const std::uint8_t> bytes) {
  const bool holds_records = current_bytes_ > header_.size();
  if (file_.valid() && holds_records && current_bytes_ + bytes.size() > max_segment_bytes_) {
    close_current();
  }
  if (!file_.valid()) {
    if (auto opened = open_next_segment(); !opened) {
      ++write_errors_;
      return opened;
    }
  }
  if (auto written = write_all(file_.get(), bytes, current_bytes_); !written) {
    ++write_errors_;
    // Cut the partial record off so the segment stays whole records; if even that fails, leave
    // the torn tail where readers expect one, at the end of a closed segment.
    if (::ftruncate(file_.get(), static_cast<off_t>(current_bytes_)) != 0) {
      close_current();
    }
    return written;
  }
  current_bytes_ += bytes.size();
  bytes_written_ += bytes.size();
  delete_oldest_over_total();
  return ok();
}

Result<void> SegmentWriter::sync() {
  if (file_.valid() && ::fdatasync(file_.get()) != 0) {
    ++write_errors_;
    return io_error("fdatasync of a recording segment failed");
  }
  if (dir_needs_sync_) {
    // New and deleted names are durable only once the directory itself is synced.
    if (::fsync(dir_.get()) != 0) {
      ++write_errors_;
      return io_error("fsync of the recording directory failed");
    }
    dir_needs_sync_ = false;
  }
  return ok();
}

}  // namespace forklift::record
