#pragma once
// Logging from the loop thread without formatting: the loop posts a plain event (time, level, a
// static fmt-syntax format string and up to four numbers) into an SPSC ring; a logger thread pops
// the events and formats them with format_event(). A full ring drops the event and counts it.
#include <array>
#include <cstdint>
#include <string>
#include <type_traits>

#include "hal/utility/spsc_ring.hpp"

namespace forklift::core {

enum class LogLevel : std::uint8_t { kTrace, kDebug, kInfo, kWarn, kError, kCritical };

// "trace", "debug", "info", "warn", "error", "critical".
const char* to_string(LogLevel level) noexcept;

struct LogEvent {
  double stamp_s = 0.0;  // host monotonic seconds
  LogLevel level = LogLevel::kInfo;
  const char* format = "";  // static string (never owned), fmt syntax, e.g. "overrun: {} us"
  std::array<double, 4> args{};
  std::uint8_t arg_count = 0;
};

class EventLog {
 public:
  static constexpr std::size_t kCapacity = 1024;

  // Producer side (one thread). Arguments must be arithmetic or enums; they travel as doubles, so
  // integers above 2^53 lose precision. Returns false when the ring was full (counted in
  // dropped()).
  template <class... A>
  bool post(double stamp_s, LogLevel level, const char* format, A... args) noexcept {
    static_assert(sizeof...(A) <= 4, "an event carries at most four numbers");
    static_assert(((std::is_arithmetic_v<A> || std::is_enum_v<A>)&&...),
                  "event arguments must be numbers");
    LogEvent event;
    event.stamp_s = stamp_s;
    event.level = level;
    event.format = format;
    event.args = {to_double(args)...};
    event.arg_count = static_cast<std::uint8_t>(sizeof...(A));
    return ring_.try_push(event);
  }

  // Consumer side (one thread).
  bool pop(LogEvent& out) noexcept { return ring_.try_pop(out); }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return ring_.dropped(); }

 private:
  template <class V>
  static double to_double(V value) noexcept {
    if constexpr (std::is_enum_v<V>) {
      return static_cast<double>(static_cast<std::underlying_type_t<V>>(value));
    } else {
      return static_cast<double>(value);
    }
  }

  hal::SpscRing<LogEvent, kCapacity> ring_;
};

// The event's message (format applied to its arguments), for the logger thread. Never throws: a
// bad format string yields "<bad log format "...": reason> args: a, b".
std::string format_event(const LogEvent& event);

// Log once per burst: the first occurrence is allowed, later ones are suppressed until a quiet
// interval has passed since the last occurrence; the next allowed one then reports how many were
// suppressed ("... (N more)"). Pure, with explicit time.
class BurstLimiter {
 public:
  explicit BurstLimiter(double quiet_interval_s) noexcept : quiet_s_(quiet_interval_s) {}

  struct Decision {
    bool allow;                // log this occurrence
    std::uint64_t suppressed;  // occurrences swallowed in the previous burst (when allow)
  };
  Decision occurrence(double now_s) noexcept;

  // When the current burst has gone quiet, the number of occurrences suppressed in it (and resets
  // that count), so the caller can log "N more" without waiting for the next burst; else 0.
  std::uint64_t flush(double now_s) noexcept;

  [[nodiscard]] std::uint64_t pending() const noexcept { return suppressed_; }

 private:
  double quiet_s_;
  bool seen_ = false;
  double last_s_ = 0.0;  // time of the last occurrence, allowed or not
  std::uint64_t suppressed_ = 0;
};

}  // namespace forklift::core
