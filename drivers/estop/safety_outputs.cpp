#include "estop/safety_outputs.hpp"

#include <array>

#include "hal/linux/gpiod_lines.hpp"

namespace forklift::estop {

Result<void> OutputLine::set(bool on) {
  if (known_ && on == on_) return ok();
  auto r = lines_->write(index_, on);
  if (!r) {
    ++write_errors_;
    known_ = false;
    return r;
  }
  on_ = on;
  known_ = true;
  return ok();
}

EnableRelay::~EnableRelay() {
  // Best effort: the daemon is going away, the relay must not stay energised by a stale level.
  (void)lines_.write(index_, false);
}

Result<void> EnableRelay::update(bool enable) {
  bool level = false;
  if (enable) level = mode_ == RelayMode::kPulsed ? !level_ : true;
  enabled_ = enable;
  if (known_ && level == level_) return ok();
  auto r = lines_.write(index_, level);
  if (!r) {
    ++write_errors_;
    known_ = false;
    return r;
  }
  level_ = level;
  known_ = true;
  return ok();
}

namespace {

Result<std::unique_ptr<hal::GpioLines>> open_one(const std::string& url_text,
                                                 hal::GpioDirection direction,
                                                 const char* consumer) {
  auto url = hal::parse_gpio_line_url(url_text);
  if (!url) return url.error();
  const std::array<hal::GpioLineRequest, 1> request{hal::GpioLineRequest{*url, direction, false}};
  auto lines = hal::GpiodLines::open(request, consumer);
  if (!lines) return lines.error();
  return std::unique_ptr<hal::GpioLines>(std::move(lines).value());
}

}  // namespace

Result<SafetyGpio> open_safety_gpio(const SafetyGpioUrls& urls, const char* consumer) {
  if (urls.estop.empty()) return invalid_argument("no e-stop GPIO line");
  if (urls.relay.empty()) {
    return invalid_argument("no autonomy-enable relay GPIO line");
  }
  SafetyGpio out;
  auto estop = open_one(urls.estop, hal::GpioDirection::kInput, consumer);
  if (!estop) return estop.error();
  out.estop = std::move(estop).value();
  auto relay = open_one(urls.relay, hal::GpioDirection::kOutput, consumer);
  if (!relay) return relay.error();
  out.relay = std::move(relay).value();
  if (!urls.beacon.empty()) {
    auto beacon = open_one(urls.beacon, hal::GpioDirection::kOutput, consumer);
    if (!beacon) return beacon.error();
    out.beacon = std::move(beacon).value();
  }
  if (!urls.horn.empty()) {
    auto horn = open_one(urls.horn, hal::GpioDirection::kOutput, consumer);
    if (!horn) return horn.error();
    out.horn = std::move(horn).value();
  }
  return out;
}

}  // namespace forklift::estop
