#include "core/event_log.hpp"

#include <fmt/format.h>

namespace forklift::core {

const char* to_string(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::kTrace:
      return "trace";
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarn:
      return "warn";
    case LogLevel::kError:
      return "error";
    case LogLevel::kCritical:
      return "critical";
  }
  return "unknown";
}

namespace {

std::string apply(const LogEvent& e) {
  const auto& a = e.args;
  switch (e.arg_count) {
    case 0:
      return fmt::format(fmt::runtime(e.format));
    case 1:
      return fmt::format(fmt::runtime(e.format), a[0]);
    case 2:
      return fmt::format(fmt::runtime(e.format), a[0], a[1]);
    case 3:
      return fmt::format(fmt::runtime(e.format), a[0], a[1], a[2]);
    default:
      return fmt::format(fmt::runtime(e.format), a[0], a[1], a[2], a[3]);
  }
}

std::string fallback(const LogEvent& e, const char* reason) {
  std::string text = "<bad log format \"";
  text += e.format != nullptr ? e.format : "(null)";
  text += "\": ";
  text += reason;
  text += ">";
  const std::size_t n = e.arg_count < e.args.size() ? e.arg_count : e.args.size();
  if (n > 0) {
    text += " args:";
    for (std::size_t i = 0; i < n; ++i)
      text += (i == 0 ? " " : ", ") + fmt::format("{}", e.args[i]);
  }
  return text;
}

}  // namespace

std::string format_event(const LogEvent& event) {
  if (event.format == nullptr) return fallback(event, "null format");
  if (event.arg_count > event.args.size()) return fallback(event, "more than 4 arguments");
  try {
    return apply(event);
  } catch (const fmt::format_error& e) {
    try {
      return fallback(event, e.what());
    } catch (...) {
      return "<bad log format>";
    }
  } catch (...) {
    return "<bad log format>";
  }
}

BurstLimiter::Decision BurstLimiter::occurrence(double now_s) noexcept {
  const bool quiet = !seen_ || now_s - last_s_ >= quiet_s_;
  seen_ = true;
  last_s_ = now_s;
  if (!quiet) {
    ++suppressed_;
    return {false, 0};
  }
  const std::uint64_t previous = suppressed_;
  suppressed_ = 0;
  return {true, previous};
}

std::uint64_t BurstLimiter::flush(double now_s) noexcept {
  if (!seen_ || now_s - last_s_ < quiet_s_) return 0;
  const std::uint64_t n = suppressed_;
  suppressed_ = 0;
  return n;
}

}  // namespace forklift::core
