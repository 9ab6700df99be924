#include "hal/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace forklift::hal {

std::optional<std::string> input_file_problem(const std::string& path, const char* what,
                                              std::uintmax_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return std::string("cannot be read (") + std::strerror(errno) + ")";
  }
  if (S_ISDIR(st.st_mode)) return std::string("is a directory, not a ") + what;
  if (!S_ISREG(st.st_mode)) return std::string("is not a regular file");
  // Opening tells what the permission bits and the process's rights make of it (root reads
  // everything; others may not).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::string("cannot be read (") + std::strerror(errno) + ")";
  ::close(fd);
  if (max_bytes != kNoSizeLimit && static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    return "is " + std::to_string(st.st_size) + " bytes, more than " +
           (max_bytes % (1 << 20) == 0 ? std::to_string(max_bytes >> 20) + " MiB"
                                       : std::to_string(max_bytes) + " bytes");
  }
  return std::nullopt;
}

}  // namespace forklift::hal
