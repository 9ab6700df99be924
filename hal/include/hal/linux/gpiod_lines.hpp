#pragma once
// GPIO lines through the kernel's character device with libgpiod 1.6: the e-stop chain input and
// the autonomy-enable relay, beacon and horn outputs. Lines are named by URL:
//
//   CHIP:OFFSET[?active_low=0|1&bias=as-is|disable|pull-up|pull-down&drive=push-pull|open-drain|
//   open-source&edges=none|both]
//
// CHIP is anything gpiod_chip_open_lookup() takes (gpiochip0, /dev/gpiochip0, a chip label or
// number). The caller decides the direction. Options the kernel does not support on a line (bias
// on an old kernel, say) make the request fail rather than being silently dropped: a missing
// pull-up on the e-stop input would leave it floating.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hal/gpio_lines.hpp"
#include "hal/result.hpp"

struct gpiod_chip;
struct gpiod_line;

namespace forklift::hal {

enum class GpioBias : std::uint8_t { kAsIs, kDisabled, kPullUp, kPullDown };
enum class GpioDrive : std::uint8_t { kPushPull, kOpenDrain, kOpenSource };
// kAsIs requests the line without changing its direction, to read it (forkliftctl gpio show).
enum class GpioDirection : std::uint8_t { kInput, kOutput, kAsIs };

struct GpioLineUrl {
  std::string chip;
  unsigned offset = 0;
  bool active_low = false;
  GpioBias bias = GpioBias::kAsIs;
  GpioDrive drive = GpioDrive::kPushPull;
  bool edges = false;  // inputs: also request both-edge events (see GpiodLines::take_edges)

  [[nodiscard]] std::string to_string() const;  // canonical form, options only when not default
};

// Pure; the error's `what` says what is wrong in words an operator can act on.
Result<GpioLineUrl> parse_gpio_line_url(std::string_view url);

struct GpioLineRequest {
  GpioLineUrl url;
  GpioDirection direction = GpioDirection::kInput;
  bool initial = false;  // outputs: the logical value driven from the moment of the request
};

// What the kernel says about one line (forkliftctl gpio show), whoever holds it.
struct GpioLineInfo {
  std::string chip_name;
  std::string chip_label;
  unsigned offset = 0;
  std::string name;      // empty when the line has no name
  std::string consumer;  // empty when free
  bool used = false;
  bool output = false;
  bool active_low = false;
  GpioBias bias = GpioBias::kAsIs;
};

class GpiodLines final : public GpioLines {
 public:
  // Requests every line with `consumer` as the owner the kernel shows. All lines must be on the
  // same chip (kInvalidArgument otherwise); the request is all-or-nothing.
  static Result<std::unique_ptr<GpiodLines>> open(std::span<const GpioLineRequest> lines,
                                                  const char* consumer);
  // Reads a line's information without requesting it.
  static Result<GpioLineInfo> inspect(const GpioLineUrl& url);

  // Only open() can make the key: the chip pointer is adopted, never shared.
  class Key {
    friend class GpiodLines;
    Key() = default;
  };
  GpiodLines(Key /*key*/, gpiod_chip* chip) : chip_(chip) {}
  ~GpiodLines() override;
  GpiodLines(const GpiodLines&) = delete;
  GpiodLines& operator=(const GpiodLines&) = delete;

  // Logical values (active_low applied by the kernel). One ioctl each, never blocks.
  Result<bool> read(std::size_t index) override;
  Result<void> write(std::size_t index, bool value) override;
  [[nodiscard]] std::size_t size() const override { return lines_.size(); }

  // Inputs opened with edges=1: how many edges the kernel queued since the last call, without
  // waiting. A press shorter than the reader's period still shows up here. kNotSupported for a
  // line without events.
  Result<std::size_t> take_edges(std::size_t index) override;

 private:
  struct Line {
    gpiod_line* line = nullptr;
    bool output = false;
    bool events = false;
  };
  gpiod_chip* chip_;
  std::vector<Line> lines_;
};

const char* to_string(GpioBias bias);

}  // namespace forklift::hal
