#include "core/event_log.hpp"

#include <gtest/gtest.h>

#include <string>

#include "core/alloc_counter.hpp"

namespace forklift::core {
namespace {

enum class Stage : int { kRead = 1, kUpdate = 2 };

TEST(EventLog, PostThenPopKeepsFieldsAndOrder) {
  EventLog log;
  EXPECT_TRUE(log.post(1.5, LogLevel::kWarn, "overrun: {} us at cycle {}", 812.25, 42));
  EXPECT_TRUE(log.post(2.0, LogLevel::kInfo, "started"));
  EXPECT_TRUE(log.post(2.5, LogLevel::kError, "{} {} {} {}", 1, 2u, 3.5f, Stage::kUpdate));

  LogEvent e;
  ASSERT_TRUE(log.pop(e));
  EXPECT_EQ(e.stamp_s, 1.5);
  EXPECT_EQ(e.level, LogLevel::kWarn);
  EXPECT_STREQ(e.format, "overrun: {} us at cycle {}");
  EXPECT_EQ(e.arg_count, 2);
  EXPECT_EQ(e.args[0], 812.25);
  EXPECT_EQ(e.args[1], 42.0);
  EXPECT_EQ(format_event(e), "overrun: 812.25 us at cycle 42");

  ASSERT_TRUE(log.pop(e));
  EXPECT_EQ(e.arg_count, 0);
  EXPECT_EQ(format_event(e), "started");

  ASSERT_TRUE(log.pop(e));
  EXPECT_EQ(e.arg_count, 4);
  EXPECT_EQ(format_event(e), "1 2 3.5 2");  // the enum travels as its underlying value

  EXPECT_FALSE(log.pop(e));
  EXPECT_EQ(log.dropped(), 0u);
}

TEST(EventLog, FormatSpecsForDoublesWork) {
  LogEvent e;
  e.format = "lateness {:.1f} us, {:>5.0f} cycles";
  e.args = {12.345, 7.0};
  e.arg_count = 2;
  EXPECT_EQ(format_event(e), "lateness 12.3 us,     7 cycles");
}

TEST(EventLog, FullRingDropsAndCounts) {
  auto log = std::make_unique<EventLog>();
  for (std::size_t i = 0; i < EventLog::kCapacity; ++i) {
    ASSERT_TRUE(log->post(static_cast<double>(i), LogLevel::kDebug, "n={}", i));
  }
  EXPECT_FALSE(log->post(-1.0, LogLevel::kDebug, "lost"));
  EXPECT_FALSE(log->post(-1.0, LogLevel::kDebug, "lost"));
  EXPECT_EQ(log->dropped(), 2u);
  LogEvent e;
  for (std::size_t i = 0; i < EventLog::kCapacity; ++i) {
    ASSERT_TRUE(log->pop(e));
    ASSERT_EQ(e.args[0], static_cast<double>(i));
  }
  EXPECT_FALSE(log->pop(e));
}

TEST(EventLog, PostDoesNotAllocate) {
  auto log = std::make_unique<EventLog>();
  const std::uint64_t before = alloc_counter::thread_count();
  {
    alloc_counter::ScopedCounting counting;
    for (int i = 0; i < 100; ++i) (void)log->post(0.1 * i, LogLevel::kInfo, "cycle {}", i);
  }
  EXPECT_EQ(alloc_counter::thread_count(), before);
}

TEST(EventLog, BadFormatYieldsFallbackTextNotException) {
  LogEvent e;
  e.format = "count {:d}";  // integer presentation for a double: fmt refuses it
  e.args = {1.5};
  e.arg_count = 1;
  std::string text;
  EXPECT_NO_THROW(text = format_event(e));
  EXPECT_EQ(text.rfind("<bad log format \"count {:d}\": ", 0), 0u) << text;
  EXPECT_NE(text.find("> args: 1.5"), std::string::npos) << text;

  e.format = "{} and {}";  // one argument short
  e.arg_count = 1;
  text = format_event(e);
  EXPECT_EQ(text.rfind("<bad log format \"{} and {}\": ", 0), 0u) << text;

  e.format = nullptr;
  EXPECT_EQ(format_event(e), "<bad log format \"(null)\": null format> args: 1.5");

  e.format = "{}";
  e.arg_count = 9;
  EXPECT_EQ(format_event(e).rfind("<bad log format \"{}\": more than 4 arguments>", 0), 0u);
}

TEST(EventLog, LevelNames) {
  EXPECT_STREQ(to_string(LogLevel::kTrace), "trace");
  EXPECT_STREQ(to_string(LogLevel::kDebug), "debug");
  EXPECT_STREQ(to_string(LogLevel::kInfo), "info");
  EXPECT_STREQ(to_string(LogLevel::kWarn), "warn");
  EXPECT_STREQ(to_string(LogLevel::kError), "error");
  EXPECT_STREQ(to_string(LogLevel::kCritical), "critical");
}

TEST(BurstLimiter, AllowsFirstSuppressesBurstAndReportsCountAfterQuiet) {
  BurstLimiter limiter(1.0);
  auto d = limiter.occurrence(0.0);
  EXPECT_TRUE(d.allow);
  EXPECT_EQ(d.suppressed, 0u);
  EXPECT_FALSE(limiter.occurrence(0.1).allow);
  EXPECT_FALSE(limiter.occurrence(0.5).allow);
  EXPECT_FALSE(limiter.occurrence(1.2).allow);  // 0.7 s after the previous one: still the burst
  EXPECT_EQ(limiter.pending(), 3u);
  d = limiter.occurrence(2.5);  // 1.3 s of quiet: a new burst
  EXPECT_TRUE(d.allow);
  EXPECT_EQ(d.suppressed, 3u);
  EXPECT_EQ(limiter.pending(), 0u);
}

TEST(BurstLimiter, FlushReportsSuppressedOnceQuiet) {
  BurstLimiter limiter(1.0);
  EXPECT_EQ(limiter.flush(0.0), 0u);  // nothing seen yet
  EXPECT_TRUE(limiter.occurrence(10.0).allow);
  EXPECT_FALSE(limiter.occurrence(10.2).allow);
  EXPECT_FALSE(limiter.occurrence(10.4).allow);
  EXPECT_EQ(limiter.flush(11.0), 0u);  // 0.6 s since the last: not quiet yet
  EXPECT_EQ(limiter.flush(11.4), 2u);
  EXPECT_EQ(limiter.flush(12.0), 0u);  // already reported
  const auto d = limiter.occurrence(12.0);
  EXPECT_TRUE(d.allow);
  EXPECT_EQ(d.suppressed, 0u);
}

TEST(BurstLimiter, ExactlyOneQuietIntervalEndsTheBurst) {
  BurstLimiter limiter(0.5);
  EXPECT_TRUE(limiter.occurrence(1.0).allow);
  EXPECT_TRUE(limiter.occurrence(1.5).allow);
  EXPECT_FALSE(limiter.occurrence(1.75).allow);
}

}  // namespace
}  // namespace forklift::core
