#include <gtest/gtest.h>

#include "app/duration.hpp"

namespace forklift::app {
namespace {

TEST(Duration, Units) {
  EXPECT_DOUBLE_EQ(parse_duration_s("10s"), 10.0);
  EXPECT_DOUBLE_EQ(parse_duration_s("250ms"), 0.25);
  EXPECT_DOUBLE_EQ(parse_duration_s("2m"), 120.0);
  EXPECT_DOUBLE_EQ(parse_duration_s("1h"), 3600.0);
  EXPECT_DOUBLE_EQ(parse_duration_s("1.5"), 1.5);
}

TEST(Duration, Rejects) {
  EXPECT_THROW(parse_duration_s("ten"), std::invalid_argument);
  EXPECT_THROW(parse_duration_s("10 s"), std::invalid_argument);
  EXPECT_THROW(parse_duration_s("10days"), std::invalid_argument);
  EXPECT_THROW(parse_duration_s("-1s"), std::invalid_argument);
  EXPECT_THROW(parse_duration_s("inf"), std::invalid_argument);
}

}  // namespace
}  // namespace forklift::app
