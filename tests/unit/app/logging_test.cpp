#include "app/logging.hpp"

#include <gtest/gtest.h>
#include <spdlog/details/log_msg.h>

#include <string>

namespace forklift::app {
namespace {

std::string formatted(bool under_journal, spdlog::level::level_enum level, const char* text) {
  const auto formatter = make_log_formatter(under_journal);
  spdlog::memory_buf_t out;
  formatter->format(spdlog::details::log_msg("forkliftd", level, text), out);
  return {out.data(), out.size()};
}

// journald reads a line's priority from its "<N>" prefix; these are what `journalctl -p` filters.
TEST(Logging, UnderTheJournalEachLineCarriesItsSyslogPriority) {
  EXPECT_EQ(formatted(true, spdlog::level::critical, "x"), "<2>critical x\n");
  EXPECT_EQ(formatted(true, spdlog::level::err, "the loop thread ended"),
            "<3>error the loop thread ended\n");
  EXPECT_EQ(formatted(true, spdlog::level::warn, "safety: stopped"),
            "<4>warning safety: stopped\n");
  EXPECT_EQ(formatted(true, spdlog::level::info, "serving"), "<6>info serving\n");
  EXPECT_EQ(formatted(true, spdlog::level::debug, "d"), "<7>debug d\n");
  EXPECT_EQ(formatted(true, spdlog::level::trace, "t"), "<7>trace t\n");
}

TEST(Logging, OnATerminalLinesAreTimestampedWithoutAPriorityPrefix) {
  const std::string line = formatted(false, spdlog::level::warn, "safety: stopped");
  ASSERT_GE(line.size(), 24U);
  EXPECT_EQ(line[4], '-');  // 2026-12-21 09:16:24.900 [warning] ...
  EXPECT_EQ(line[10], ' ');
  EXPECT_EQ(line[19], '.');
  EXPECT_NE(line.find("warning"), std::string::npos);
  EXPECT_EQ(line.find('<'), std::string::npos);
  EXPECT_EQ(line.substr(line.size() - 17), " safety: stopped\n");
}

}  // namespace
}  // namespace forklift::app
