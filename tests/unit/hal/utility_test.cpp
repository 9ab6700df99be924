#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "hal/utility/source_error.hpp"
#include "hal/utility/url_query.hpp"

namespace forklift::hal {
namespace {

TEST(UrlQuery, SplitsAtTheFirstQuestionMark) {
  EXPECT_EQ(split_url_query("/dev/ttyUSB0?baud=19200&slave=3"),
            (std::pair<std::string_view, std::string_view>{"/dev/ttyUSB0", "baud=19200&slave=3"}));
  EXPECT_EQ(split_url_query("host:502"),
            (std::pair<std::string_view, std::string_view>{"host:502", ""}));
}

TEST(UrlQuery, VisitsEachOptionInOrderAndStopsAtTheFirstError) {
  std::vector<std::string> seen;
  const auto collect = [&seen](std::string_view k, std::string_view v) -> Result<void> {
    seen.push_back(std::string(k) + "=" + std::string(v));
    if (k == "bad") return Error{ErrorCode::kInvalidArgument, 0, "bad option"};
    return {};
  };
  ASSERT_TRUE(for_each_url_option("baud=19200&slave=3&empty=", collect).ok());
  EXPECT_EQ(seen, (std::vector<std::string>{"baud=19200", "slave=3", "empty="}));
  seen.clear();
  const auto stopped = for_each_url_option("a=1&bad=2&c=3", collect);
  ASSERT_FALSE(stopped.ok());
  EXPECT_STREQ(stopped.error().what, "bad option");
  EXPECT_EQ(seen.size(), 2U);  // c was not visited
  for (const char* malformed : {"novalue", "=1", "a=1&&b=2"}) {
    const auto r = for_each_url_option(malformed, collect);
    ASSERT_FALSE(r.ok()) << malformed;
    EXPECT_STREQ(r.error().what, kMalformedQueryText) << malformed;
  }
}

TEST(SourceError, SaysWhereAsCompilersDo) {
  const SourceError e("cfg.toml", 3, 14, "'x' must be in [0, 1]");
  EXPECT_STREQ(e.what(), "cfg.toml:3:14: error: 'x' must be in [0, 1]");
  EXPECT_EQ(e.file(), "cfg.toml");
  EXPECT_EQ(e.line(), 3U);
  EXPECT_EQ(e.column(), 14U);
  const SourceError unknown("cfg.toml", 0, 0, "empty");
  EXPECT_STREQ(unknown.what(), "cfg.toml:1:1: error: empty");
}

}  // namespace
}  // namespace forklift::hal
