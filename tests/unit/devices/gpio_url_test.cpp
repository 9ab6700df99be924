#include <gtest/gtest.h>

#include <array>
#include <string_view>

#include "hal/linux/gpiod_lines.hpp"

namespace forklift::hal {
namespace {

TEST(GpioLineUrl, ChipAndOffset) {
  auto url = parse_gpio_line_url("gpiochip0:17");
  ASSERT_TRUE(url.ok());
  EXPECT_EQ(url->chip, "gpiochip0");
  EXPECT_EQ(url->offset, 17u);
  EXPECT_FALSE(url->active_low);
  EXPECT_EQ(url->bias, GpioBias::kAsIs);
  EXPECT_EQ(url->drive, GpioDrive::kPushPull);
  EXPECT_FALSE(url->edges);
  EXPECT_EQ(url->to_string(), "gpiochip0:17");
}

TEST(GpioLineUrl, DevicePathAsChip) {
  auto url = parse_gpio_line_url("/dev/gpiochip2:3");
  ASSERT_TRUE(url.ok());
  EXPECT_EQ(url->chip, "/dev/gpiochip2");
  EXPECT_EQ(url->offset, 3u);
}

TEST(GpioLineUrl, Options) {
  auto url = parse_gpio_line_url("gpiochip0:17?active_low=1&bias=pull-up&edges=both");
  ASSERT_TRUE(url.ok());
  EXPECT_TRUE(url->active_low);
  EXPECT_EQ(url->bias, GpioBias::kPullUp);
  EXPECT_TRUE(url->edges);
  EXPECT_EQ(url->to_string(), "gpiochip0:17?active_low=1&bias=pull-up&edges=both");

  auto out = parse_gpio_line_url("gpiochip1:4?drive=open-drain&bias=disable&active_low=false");
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->drive, GpioDrive::kOpenDrain);
  EXPECT_EQ(out->bias, GpioBias::kDisabled);
  EXPECT_FALSE(out->active_low);
  EXPECT_EQ(out->to_string(), "gpiochip1:4?bias=disable&drive=open-drain");
}

TEST(GpioLineUrl, RoundTripsEveryOption) {
  for (std::string_view text :
       {"c:0?bias=pull-down", "c:1?drive=open-source", "c:2?active_low=1&edges=both"}) {
    auto url = parse_gpio_line_url(text);
    ASSERT_TRUE(url.ok()) << text;
    EXPECT_EQ(url->to_string(), text);
  }
}

struct BadUrl {
  std::string_view url;
  std::string_view message;
};

TEST(GpioLineUrl, ErrorsSayWhatIsWrong) {
  const std::array<BadUrl, 9> cases{{
      {"gpiochip0", "not a GPIO line: expected CHIP:OFFSET, e.g. gpiochip0:17"},
      {":5", "GPIO line without a chip: expected CHIP:OFFSET"},
      {"gpiochip0:", "GPIO line offset must be a whole number, e.g. gpiochip0:17"},
      {"gpiochip0:-1", "GPIO line offset must be a whole number, e.g. gpiochip0:17"},
      {"gpiochip0:1x", "GPIO line offset must be a whole number, e.g. gpiochip0:17"},
      {"gpiochip0:1?bias=up", "bias must be as-is, disable, pull-up or pull-down"},
      {"gpiochip0:1?active_low=2", "a GPIO flag option takes 0 or 1 (active_low=1, edges=1)"},
      {"gpiochip0:1?speed=3", "unknown GPIO option: known are active_low, bias, drive and edges"},
      {"gpiochip0:1?edges=both&drive=open-drain",
       "edges are for inputs and drive for outputs: not both on one line"},
  }};
  for (const BadUrl& c : cases) {
    auto url = parse_gpio_line_url(c.url);
    ASSERT_FALSE(url.ok()) << c.url;
    EXPECT_EQ(url.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(std::string_view(url.error().what), c.message) << c.url;
  }
  auto no_pair = parse_gpio_line_url("gpiochip0:1?active_low");
  ASSERT_FALSE(no_pair.ok());
  EXPECT_EQ(std::string_view(no_pair.error().what),
            "URL options are KEY=VALUE pairs joined by '&'");
}

// No gpio-sim here: the real class is exercised only up to the kernel boundary.
TEST(GpiodLines, MissingChipIsNotFound) {
  auto url = parse_gpio_line_url("no-such-gpiochip-xyz:0");
  ASSERT_TRUE(url.ok());
  const std::array<GpioLineRequest, 1> req{GpioLineRequest{*url, GpioDirection::kInput, false}};
  auto lines = GpiodLines::open(req, "unit_devices");
  ASSERT_FALSE(lines.ok());
  EXPECT_EQ(lines.error().code, ErrorCode::kNotFound);
  auto info = GpiodLines::inspect(*url);
  ASSERT_FALSE(info.ok());
  EXPECT_EQ(info.error().code, ErrorCode::kNotFound);
}

TEST(GpiodLines, RejectsMixedChipsAndEdgeOutputsBeforeTouchingTheKernel) {
  GpioLineUrl a;
  a.chip = "gpiochip0";
  GpioLineUrl b = a;
  b.chip = "gpiochip1";
  const std::array<GpioLineRequest, 2> mixed{GpioLineRequest{a, GpioDirection::kInput, false},
                                             GpioLineRequest{b, GpioDirection::kInput, false}};
  auto r = GpiodLines::open(mixed, "unit_devices");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(std::string_view(r.error().what), "all lines of one GpiodLines must be on one chip");

  GpioLineUrl e = a;
  e.edges = true;
  const std::array<GpioLineRequest, 1> edge_out{GpioLineRequest{e, GpioDirection::kOutput, false}};
  auto r2 = GpiodLines::open(edge_out, "unit_devices");
  ASSERT_FALSE(r2.ok());
  EXPECT_EQ(std::string_view(r2.error().what), "edge events only on input lines");

  auto none = GpiodLines::open({}, "unit_devices");
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace forklift::hal
