#pragma once
// Logging for forkliftd: spdlog with an asynchronous sink (spdlog's own worker thread writes), and
// a LogPump thread that drains the EventLogs the loop and simulation threads post into and formats
// them. Threads that must not format (the loop) only ever call EventLog::post().
#include <spdlog/formatter.h>

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/event_log.hpp"

namespace forklift::app {

// Sets up the "forkliftd" logger as spdlog's default. Under systemd (JOURNAL_STREAM set) lines
// carry their priority and no timestamp: the journal stamps them itself.
// Throws std::invalid_argument for an unknown level name.
void init_logging(const std::string& level);
// The line format: under the journal "<N>level message", where <N> is the syslog priority
// journald reads from a stream's line prefix (sd-daemon(3)): without it every line of the
// daemon's was stored at the stream's default, info. Elsewhere a timestamped line.
std::unique_ptr<spdlog::formatter> make_log_formatter(bool under_journal);
// Flushes and stops spdlog's worker thread (call once, at exit).
void shutdown_logging();

class LogPump {
 public:
  // Drains every log in `logs` (each must outlive the pump) roughly every `period_s`.
  explicit LogPump(std::vector<core::EventLog*> logs, double period_s = 0.02);
  ~LogPump();
  LogPump(const LogPump&) = delete;
  LogPump& operator=(const LogPump&) = delete;

 private:
  // Formats and logs everything queued now. Runs on the pump thread, and once more in the
  // destructor after that thread has ended (each ring has exactly one consumer at a time).
  void drain();

  std::vector<core::EventLog*> logs_;
  std::vector<std::uint64_t> reported_drops_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace forklift::app
