#pragma once
// Files a user names on a command line or in a configuration (configurations, scenarios, scan
// files, candump logs) are checked before they are read: a directory read as a file is an empty
// file to iostreams, and a device or a huge file would be read for ever.
#include <cstdint>
#include <optional>
#include <string>

namespace forklift::hal {

inline constexpr std::uintmax_t kNoSizeLimit = 0;

// Why `path` is not a readable regular file of at most `max_bytes` (kNoSizeLimit: any size):
// "is a directory, not a FILE", "is not a regular file", "cannot be read (strerror)",
// "is N bytes, more than LIMIT". nullopt when it is one. `what` names the kind of file.
std::optional<std::string> input_file_problem(const std::string& path, const char* what,
                                              std::uintmax_t max_bytes = kNoSizeLimit);

}  // namespace forklift::hal
