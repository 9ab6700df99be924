#include "hal/linux/gpiod_lines.hpp"

#include <gpiod.h>
#include <poll.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <tuple>

#include "hal/utility/url_query.hpp"

namespace forklift::hal {

namespace {

Result<bool> parse_flag(std::string_view v) {
  if (v == "1" || v == "true" || v == "yes") return true;
  if (v == "0" || v == "false" || v == "no") return false;
  return invalid_argument("a GPIO flag option takes 0 or 1 (active_low=1, edges=1)");
}

Result<void> apply_option(GpioLineUrl& url, std::string_view key, std::string_view value) {
  if (key == "active_low") {
    auto flag = parse_flag(value);
    if (!flag) return flag.error();
    url.active_low = *flag;
  } else if (key == "bias") {
    if (value == "as-is") {
      url.bias = GpioBias::kAsIs;
    } else if (value == "disable") {
      url.bias = GpioBias::kDisabled;
    } else if (value == "pull-up") {
      url.bias = GpioBias::kPullUp;
    } else if (value == "pull-down") {
      url.bias = GpioBias::kPullDown;
    } else {
      return invalid_argument("bias must be as-is, disable, pull-up or pull-down");
    }
  } else if (key == "drive") {
    if (value == "push-pull") {
      url.drive = GpioDrive::kPushPull;
    } else if (value == "open-drain") {
      url.drive = GpioDrive::kOpenDrain;
    } else if (value == "open-source") {
      url.drive = GpioDrive::kOpenSource;
    } else {
      return invalid_argument("drive must be push-pull, open-drain or open-source");
    }
  } else if (key == "edges") {
    if (value == "both") {
      url.edges = true;
    } else if (value == "none") {
      url.edges = false;
    } else {
      auto flag = parse_flag(value);
      if (!flag) return invalid_argument("edges must be both or none");
      url.edges = *flag;
    }
  } else {
    return invalid_argument("unknown GPIO option: known are active_low, bias, drive and edges");
  }
  return ok();
}

int request_flags(const GpioLineUrl& url) {
  int flags = 0;
  if (url.active_low) flags |= GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
  switch (url.bias) {
    case GpioBias::kAsIs:
      break;
    case GpioBias::kDisabled:
      flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
      break;
    case GpioBias::kPullUp:
      flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
      break;
    case GpioBias::kPullDown:
      flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
      break;
  }
  switch (url.drive) {
    case GpioDrive::kPushPull:
      break;
    case GpioDrive::kOpenDrain:
      flags |= GPIOD_LINE_REQUEST_FLAG_OPEN_DRAIN;
      break;
    case GpioDrive::kOpenSource:
      flags |= GPIOD_LINE_REQUEST_FLAG_OPEN_SOURCE;
      break;
  }
  return flags;
}

std::string text_or_empty(const char* s) {
  return s == nullptr ? std::string() : std::string(s);
}

}  // namespace

const char* to_string(GpioBias bias) {
  switch (bias) {
    case GpioBias::kAsIs:
      return "as-is";
    case GpioBias::kDisabled:
      return "disable";
    case GpioBias::kPullUp:
      return "pull-up";
    case GpioBias::kPullDown:
      return "pull-down";
  }
  return "unknown";
}

std::string GpioLineUrl::to_string() const {
  std::string out = chip + ":" + std::to_string(offset);
  std::string query;
  auto add = [&query](const std::string& kv) { query += (query.empty() ? "?" : "&") + kv; };
  if (active_low) add("active_low=1");
  if (bias != GpioBias::kAsIs) add(std::string("bias=") + hal::to_string(bias));
  if (drive == GpioDrive::kOpenDrain) add("drive=open-drain");
  if (drive == GpioDrive::kOpenSource) add("drive=open-source");
  if (edges) add("edges=both");
  return out + query;
}

Result<GpioLineUrl> parse_gpio_line_url(std::string_view text) {
  std::string_view rest = text;
  std::string_view query;
  std::tie(rest, query) = split_url_query(rest);
  const std::size_t colon = rest.rfind(':');
  if (colon == std::string_view::npos) {
    return invalid_argument("not a GPIO line: expected CHIP:OFFSET, e.g. gpiochip0:17");
  }
  GpioLineUrl url;
  url.chip = std::string(rest.substr(0, colon));
  if (url.chip.empty()) return invalid_argument("GPIO line without a chip: expected CHIP:OFFSET");
  const std::string_view digits = rest.substr(colon + 1);
  const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), url.offset);
  if (digits.empty() || ec != std::errc{} || ptr != digits.data() + digits.size()) {
    return invalid_argument("GPIO line offset must be a whole number, e.g. gpiochip0:17");
  }
  if (auto r = for_each_url_option(query,
                                   [&url](std::string_view key, std::string_view value) {
                                     return apply_option(url, key, value);
                                   });
      !r.ok()) {
    return r.error();
  }
  if (url.edges && url.drive != GpioDrive::kPushPull) {
    return invalid_argument("edges are for inputs and drive for outputs: not both on one line");
  }
  return url;
}

Result<std::unique_ptr<GpiodLines>> GpiodLines::open(std::span<const GpioLineRequest> lines,
                                                     const char* consumer) {
  if (lines.empty()) return invalid_argument("no GPIO lines to open");
  const std::string& chip_name = lines.front().url.chip;
  for (const GpioLineRequest& r : lines) {
    if (r.url.chip != chip_name)
      return invalid_argument("all lines of one GpiodLines must be on one chip");
    if (r.direction != GpioDirection::kInput && r.url.edges) {
      return invalid_argument("edge events only on input lines");
    }
  }
  gpiod_chip* chip = gpiod_chip_open_lookup(chip_name.c_str());
  if (chip == nullptr) return Error{ErrorCode::kNotFound, errno, "no such GPIO chip"};
  // From here the destructor releases the chip and every line already requested.
  auto out = std::make_unique<GpiodLines>(Key{}, chip);
  out->lines_.reserve(lines.size());
  for (const GpioLineRequest& r : lines) {
    gpiod_line* line = gpiod_chip_get_line(chip, r.url.offset);
    if (line == nullptr) return Error{ErrorCode::kNotFound, errno, "no such line on the GPIO chip"};
    gpiod_line_request_config config{};
    config.consumer = consumer;
    config.flags = request_flags(r.url);
    const bool output = r.direction == GpioDirection::kOutput;
    if (output) {
      config.request_type = GPIOD_LINE_REQUEST_DIRECTION_OUTPUT;
    } else if (r.direction == GpioDirection::kAsIs) {
      config.request_type = GPIOD_LINE_REQUEST_DIRECTION_AS_IS;
    } else {
      config.request_type =
          r.url.edges ? GPIOD_LINE_REQUEST_EVENT_BOTH_EDGES : GPIOD_LINE_REQUEST_DIRECTION_INPUT;
    }
    if (gpiod_line_request(line, &config, r.initial ? 1 : 0) != 0) {
      const int err = errno;
      return Error{err == EBUSY ? ErrorCode::kDisconnected : ErrorCode::kIo, err,
                   err == EBUSY ? "GPIO line is held by another consumer"
                                : "GPIO line request failed (options not supported?)"};
    }
    out->lines_.push_back(Line{line, output, r.url.edges});
  }
  return out;
}

Result<GpioLineInfo> GpiodLines::inspect(const GpioLineUrl& url) {
  gpiod_chip* chip = gpiod_chip_open_lookup(url.chip.c_str());
  if (chip == nullptr) return Error{ErrorCode::kNotFound, errno, "no such GPIO chip"};
  struct Closer {
    gpiod_chip* chip;
    ~Closer() { gpiod_chip_close(chip); }
  } closer{chip};
  gpiod_line* line = gpiod_chip_get_line(chip, url.offset);
  if (line == nullptr) return Error{ErrorCode::kNotFound, errno, "no such line on the GPIO chip"};
  GpioLineInfo info;
  info.chip_name = text_or_empty(gpiod_chip_name(chip));
  info.chip_label = text_or_empty(gpiod_chip_label(chip));
  info.offset = url.offset;
  info.name = text_or_empty(gpiod_line_name(line));
  info.consumer = text_or_empty(gpiod_line_consumer(line));
  info.used = gpiod_line_is_used(line);
  info.output = gpiod_line_direction(line) == GPIOD_LINE_DIRECTION_OUTPUT;
  info.active_low = gpiod_line_active_state(line) == GPIOD_LINE_ACTIVE_STATE_LOW;
  switch (gpiod_line_bias(line)) {
    case GPIOD_LINE_BIAS_DISABLE:
      info.bias = GpioBias::kDisabled;
      break;
    case GPIOD_LINE_BIAS_PULL_UP:
      info.bias = GpioBias::kPullUp;
      break;
    case GPIOD_LINE_BIAS_PULL_DOWN:
      info.bias = GpioBias::kPullDown;
      break;
    default:
      info.bias = GpioBias::kAsIs;
      break;
  }
  return info;
}

GpiodLines::~GpiodLines() {
  for (Line& l : lines_) gpiod_line_release(l.line);
  gpiod_chip_close(chip_);
}

Result<bool> GpiodLines::read(std::size_t index) {
  if (index >= lines_.size()) return invalid_argument("GPIO line index out of range");
  const int v = gpiod_line_get_value(lines_[index].line);
  if (v < 0) return Error{ErrorCode::kIo, errno, "GPIO line read failed"};
  return v != 0;
}

Result<void> GpiodLines::write(std::size_t index, bool value) {
  if (index >= lines_.size()) return invalid_argument("GPIO line index out of range");
  if (!lines_[index].output) return invalid_argument("GPIO line was requested as an input");
  if (gpiod_line_set_value(lines_[index].line, value ? 1 : 0) != 0) {
    return Error{ErrorCode::kIo, errno, "GPIO line write failed"};
  }
  return ok();
}

Result<std::size_t> GpiodLines::take_edges(std::size_t index) {
  if (index >= lines_.size()) return invalid_argument("GPIO line index out of range");
  if (!lines_[index].events) {
    return Error{ErrorCode::kNotSupported, 0, "GPIO line was opened without edges=both"};
  }
  const int fd = gpiod_line_event_get_fd(lines_[index].line);
  if (fd < 0) return Error{ErrorCode::kIo, errno, "GPIO line has no event descriptor"};
  std::size_t count = 0;
  std::array<gpiod_line_event, 16> events{};
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, 0);
    if (ready < 0) return Error{ErrorCode::kIo, errno, "poll on GPIO events failed"};
    if (ready == 0) return count;
    const int n =
        gpiod_line_event_read_fd_multiple(fd, events.data(), static_cast<unsigned>(events.size()));
    if (n < 0) return Error{ErrorCode::kIo, errno, "reading GPIO events failed"};
    count += static_cast<std::size_t>(n);
  }
}

}  // namespace forklift::hal
