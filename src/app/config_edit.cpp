#include "app/config_edit.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string_view>
#include <vector>

#include "app/config.hpp"

namespace forklift::app {
namespace {

struct Line {
  std::string text;    // without its line ending
  std::string ending;  // "\n", "\r\n" or "" (the last line of a file without one)
};

std::vector<Line> split_lines(const std::string& text) {
  std::vector<Line> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t nl = text.find('\n', start);
    if (nl == std::string::npos) {
      lines.push_back({text.substr(start), ""});
      break;
    }
    const bool crlf = nl > start && text[nl - 1] == '\r';
    lines.push_back({text.substr(start, nl - start - (crlf ? 1 : 0)), crlf ? "\r\n" : "\n"});
    start = nl + 1;
  }
  return lines;
}

std::string join_lines(const std::vector<Line>& lines) {
  std::string out;
  for (const Line& l : lines) out += l.text + l.ending;
  return out;
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

bool bare_key_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-';
}

// A table or array-of-tables header: where the previous table's lines end.
bool is_header(std::string_view line) {
  const std::string_view t = trim(line);
  return !t.empty() && t.front() == '[';
}

// [lidar.NAME], allowing the spacing and quoting TOML allows for simple keys:
// [ lidar . "tine" ] # comment.
bool is_table(std::string_view line, const std::string& dotted) {
  const std::string_view t = trim(line);
  if (t.size() < 2 || t[0] != '[' || t[1] == '[') return false;
  const std::size_t close = t.find(']');
  if (close == std::string_view::npos) return false;
  const std::string_view after = trim(t.substr(close + 1));
  if (!after.empty() && after.front() != '#') return false;
  std::string name;
  for (const char c : t.substr(1, close - 1)) {
    if (c != ' ' && c != '\t' && c != '"' && c != '\'') name += c;
  }
  return name == dotted;
}

// The bare key of a `key = value` line, or empty.
std::string_view key_of(std::string_view line) {
  const std::string_view t = trim(line);
  std::size_t n = 0;
  while (n < t.size() && bare_key_char(t[n])) ++n;
  if (n == 0) return {};
  const std::string_view rest = trim(t.substr(n));
  if (rest.empty() || rest.front() != '=') return {};
  return t.substr(0, n);
}

// A comment-only or blank line: not where a key ends.
bool is_blank_or_comment(std::string_view line) {
  const std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

// `key = OLD   # comment` -> `key = VALUE   # comment`: only the value's token changes.
std::string replace_value(const std::string& line, const std::string& value) {
  std::size_t begin = line.find('=') + 1;
  while (begin < line.size() && (line[begin] == ' ' || line[begin] == '\t')) ++begin;
  std::size_t end = begin;
  while (end < line.size() && line[end] != ' ' && line[end] != '\t' && line[end] != '#') ++end;
  return line.substr(0, begin) + value + line.substr(end);
}

// Fixed decimals; never "-0.000000" (a tiny negative value printed as zero).
std::string format_fixed(double v, int decimals) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

struct Change {
  std::size_t line = 0;  // 0-based in the original; for an insertion, the line it follows
  bool insert = false;
  std::string old_text;
  std::vector<std::string> new_text;
};

// A unified diff without context lines (`patch` takes it).
std::string unified_diff(const std::string& path, const std::vector<Change>& changes) {
  if (changes.empty()) return "";
  std::string out = fmt::format("--- {}\n+++ {}\n", path, path);
  std::size_t offset = 0;  // lines inserted so far
  for (const Change& c : changes) {
    if (c.insert) {
      out +=
          fmt::format("@@ -{},0 +{},{} @@\n", c.line + 1, c.line + 2 + offset, c.new_text.size());
      offset += c.new_text.size();
    } else {
      out += fmt::format("@@ -{} +{} @@\n-{}\n", c.line + 1, c.line + 1 + offset, c.old_text);
    }
    for (const std::string& t : c.new_text) out += "+" + t + "\n";
  }
  return out;
}

struct Key {
  const char* name;
  std::string value;
};

// The changes that set `keys` in the table whose header is line `header`.
std::vector<Change> plan_changes(const std::vector<Line>& lines, std::size_t header,
                                 const std::vector<Key>& keys) {
  std::size_t end = header + 1;
  while (end < lines.size() && !is_header(lines[end].text)) ++end;
  std::size_t last_key = header;
  for (std::size_t i = header + 1; i < end; ++i) {
    if (!is_blank_or_comment(lines[i].text)) last_key = i;
  }
  std::vector<Change> changes;
  Change insertion{last_key, true, "", {}};
  for (const Key& k : keys) {
    std::optional<std::size_t> at;
    for (std::size_t i = header + 1; i < end && !at; ++i) {
      if (key_of(lines[i].text) == k.name) at = i;
    }
    if (!at) {
      insertion.new_text.push_back(fmt::format("{} = {}", k.name, k.value));
      continue;
    }
    const std::string replaced = replace_value(lines[*at].text, k.value);
    if (replaced != lines[*at].text) changes.push_back({*at, false, lines[*at].text, {replaced}});
  }
  // Pushed last, so a replacement of the same line (the last key itself) stays before it.
  if (!insertion.new_text.empty()) changes.push_back(insertion);
  std::stable_sort(changes.begin(), changes.end(),
                   [](const Change& a, const Change& b) { return a.line < b.line; });
  return changes;
}

std::vector<Line> apply_changes(const std::vector<Line>& lines,
                                const std::vector<Change>& changes) {
  // New lines take the file's own line ending.
  const std::string ending = !lines.empty() && lines.front().ending == "\r\n" ? "\r\n" : "\n";
  std::vector<Line> out;
  std::size_t next = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    Line line = lines[i];
    for (; next < changes.size() && changes[next].line == i && !changes[next].insert; ++next) {
      line.text = changes[next].new_text.front();
    }
    if (next < changes.size() && changes[next].line == i && changes[next].insert) {
      if (line.ending.empty()) line.ending = ending;  // the table was the file's last line
      out.push_back(line);
      for (const std::string& t : changes[next].new_text) out.push_back({t, ending});
      ++next;
      continue;
    }
    out.push_back(line);
  }
  return out;
}

// What format_fixed printed, read back without the process's locale (strtod's decimal point).
double parse_double(const std::string& text) {
  double v = std::numeric_limits<double>::quiet_NaN();
  std::from_chars(text.data(), text.data() + text.size(), v);
  return v;
}

// The new text parses as a configuration and holds exactly the printed values.
Result<void> check_reads_back(const std::string& text, const std::string& path,
                              const std::string& lidar, const std::string& y_text,
                              const std::string& yaw_text) {
  Config config;
  try {
    config = parse_config(text, path);
  } catch (const std::exception&) {
    return Error{ErrorCode::kMalformed, 0, kEditWouldNotParse};
  }
  const auto it = std::find_if(config.lidars.begin(), config.lidars.end(),
                               [&](const LidarSection& l) { return l.name == lidar; });
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  if (it == config.lidars.end() || std::abs(it->mount.y_m - parse_double(y_text)) > 1e-12 ||
      std::abs(it->mount.yaw_rad - parse_double(yaw_text) * kDeg) > 1e-12) {
    return Error{ErrorCode::kMalformed, 0, kEditNotReadBack};
  }
  return ok();
}

Result<std::string> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{ErrorCode::kIo, errno, kEditRead};
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return Error{ErrorCode::kIo, errno, kEditRead};
  return buffer.str();
}

bool write_all(int fd, const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

// A temporary file next to `path` (same file system, so the rename is atomic), with the original's
// mode and, when this process may set it, its owner; then renamed over `path`. A crash leaves
// either the old file or the new one, never a mix.
Result<void> replace_file(const std::string& path, const std::string& text,
                          const struct stat& original) {
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash);
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  std::string tmp = dir + "/." + base + ".XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) return Error{ErrorCode::kIo, errno, kEditWrite};
  const auto fail = [&](int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    return Error{ErrorCode::kIo, err, kEditWrite};
  };
  if (!write_all(fd, text)) return fail(errno);
  if (::fchmod(fd, original.st_mode & 07777) != 0) return fail(errno);
  // Only root may give a file away; anyone else writing here owns what it writes (EPERM is
  // expected then, and the mode is what matters for who may read it).
  if ((original.st_uid != ::geteuid() || original.st_gid != ::getegid()) &&
      ::fchown(fd, original.st_uid, original.st_gid) != 0 && errno != EPERM) {
    return fail(errno);
  }
  if (::fsync(fd) != 0) return fail(errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return Error{ErrorCode::kIo, err, kEditWrite};
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return Error{ErrorCode::kIo, err, kEditWrite};
  }
  // The rename itself made durable (best effort: some file systems refuse fsync on a folder).
  if (const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return ok();
}

bool valid_name(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), bare_key_char);
}

}  // namespace

Result<void> set_lidar_mount_keys(const std::string& path, const std::string& lidar,
                                  double mount_y_m, double mount_yaw_deg, std::string* diff_out) {
  if (diff_out != nullptr) diff_out->clear();
  if (!std::isfinite(mount_y_m) || !std::isfinite(mount_yaw_deg) || !valid_name(lidar)) {
    return invalid_argument(kEditBadArgument);
  }
  // Edit the file a symbolic link points to, not replace the link with a copy.
  char resolved[PATH_MAX];
  if (::realpath(path.c_str(), resolved) == nullptr) return Error{ErrorCode::kIo, errno, kEditRead};
  const std::string real = resolved;
  struct stat original {};
  if (::stat(real.c_str(), &original) != 0) return Error{ErrorCode::kIo, errno, kEditRead};
  Result<std::string> text = read_file(real);
  if (!text) return text.error();

  const std::vector<Line> lines = split_lines(*text);
  const std::string dotted = "lidar." + lidar;
  const auto header = std::find_if(lines.begin(), lines.end(),
                                   [&](const Line& l) { return is_table(l.text, dotted); });
  if (header == lines.end()) return Error{ErrorCode::kNotFound, 0, kEditNoLidarTable};

  const std::string y_text = format_fixed(mount_y_m, 6);
  const std::string yaw_text = format_fixed(mount_yaw_deg, 4);
  const std::vector<Change> changes =
      plan_changes(lines, static_cast<std::size_t>(header - lines.begin()),
                   {{"mount_y_m", y_text}, {"mount_yaw_deg", yaw_text}});
  const std::string edited = join_lines(apply_changes(lines, changes));
  if (Result<void> r = check_reads_back(edited, path, lidar, y_text, yaw_text); !r) return r;
  if (edited != *text) {
    if (Result<void> r = replace_file(real, edited, original); !r) return r;
  }
  if (diff_out != nullptr) *diff_out = unified_diff(path, changes);
  return ok();
}

}  // namespace forklift::app
