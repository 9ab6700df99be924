#include "app/logging.hpp"

#include <spdlog/async.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <chrono>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string_view>

namespace forklift::app {

namespace {

spdlog::level::level_enum to_spdlog(core::LogLevel level) {
  switch (level) {
    case core::LogLevel::kTrace:
      return spdlog::level::trace;
    case core::LogLevel::kDebug:
      return spdlog::level::debug;
    case core::LogLevel::kInfo:
      return spdlog::level::info;
    case core::LogLevel::kWarn:
      return spdlog::level::warn;
    case core::LogLevel::kError:
      return spdlog::level::err;
    case core::LogLevel::kCritical:
      return spdlog::level::critical;
  }
  return spdlog::level::info;
}

// "%*": the sd-daemon(3) priority prefix of the message's level.
class JournalPriorityFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm& /*time*/,
              spdlog::memory_buf_t& dest) override {
    const std::string_view prefix = journal_prefix(msg.level);
    dest.append(prefix.data(), prefix.data() + prefix.size());
  }
  [[nodiscard]] std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<JournalPriorityFlag>();
  }

 private:
  static std::string_view journal_prefix(spdlog::level::level_enum level) {
    switch (level) {
      case spdlog::level::critical:
        return SD_CRIT;
      case spdlog::level::err:
        return SD_ERR;
      case spdlog::level::warn:
        return SD_WARNING;
      case spdlog::level::info:
        return SD_INFO;
      default:
        return SD_DEBUG;
    }
  }
};

}  // namespace

std::unique_ptr<spdlog::formatter> make_log_formatter(bool under_journal) {
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<JournalPriorityFlag>('*');
  formatter->set_pattern(under_journal ? "%*%l %v" : "%Y-%m-%d %H:%M:%S.%e [%^%l%$] %v");
  return formatter;
}

void init_logging(const std::string& level) {
  const auto parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off") {
    throw std::invalid_argument("unknown log level '" + level + "'");
  }
  if (spdlog::get("forkliftd") == nullptr) {
    spdlog::init_thread_pool(8192, 1);
    auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    auto logger = std::make_shared<spdlog::async_logger>(
        "forkliftd", sink, spdlog::thread_pool(), spdlog::async_overflow_policy::overrun_oldest);
    spdlog::register_logger(logger);
    spdlog::set_default_logger(logger);
  }
  spdlog::set_formatter(make_log_formatter(std::getenv("JOURNAL_STREAM") != nullptr));
  spdlog::set_level(parsed);
  spdlog::flush_on(spdlog::level::warn);
}

void shutdown_logging() {
  // Through the raw pointer: a shared_ptr copy released here could drop the logger's count while
  // the async worker (inside the uninstrumented libspdlog) frees it, which ThreadSanitizer saw
  // as a race in DaemonProcess.TalksToSystemd.
  if (spdlog::logger* logger = spdlog::default_logger_raw()) logger->flush();
  spdlog::shutdown();
}

LogPump::LogPump(std::vector<core::EventLog*> logs, double period_s)
    : logs_(std::move(logs)), reported_drops_(logs_.size(), 0) {
  thread_ = std::thread([this, period_s] {
    while (!stop_.load(std::memory_order_acquire)) {
      drain();
      std::this_thread::sleep_for(std::chrono::duration<double>(period_s));
    }
  });
}

LogPump::~LogPump() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
  drain();
}

void LogPump::drain() {
  // Only the pump thread drains while it runs; the destructor drains after joining it.
  core::LogEvent event{};
  for (std::size_t i = 0; i < logs_.size(); ++i) {
    while (logs_[i]->pop(event)) {
      spdlog::log(to_spdlog(event.level), "{}", core::format_event(event));
    }
    const std::uint64_t drops = logs_[i]->dropped();
    if (drops != reported_drops_[i]) {
      spdlog::warn("{} log events dropped (ring full)", drops - reported_drops_[i]);
      reported_drops_[i] = drops;
    }
  }
}

}  // namespace forklift::app
