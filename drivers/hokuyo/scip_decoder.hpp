#pragma once
// A byte-at-a-time decoder of SCIP 2.0 replies. Feed it every byte the sensor sends; it returns an
// event when a byte completes something (an echo, a status, a parameter line, a timestamp, a scan,
// the end of a reply). Every line's checksum is verified: status, timestamp (TM1 and scans),
// parameter and data lines. Data blocks are decoded straight into a caller-provided Scan, so a scan
// costs no allocation and no copy. Line endings LF, CR and CRLF are all accepted.
//
// Resynchronisation: between replies, lines that cannot be an echo are skipped and counted; a reply
// that loses its terminating empty line is detected when the next echo arrives where the data (or
// the empty line) should be, and that echo starts the next reply.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hokuyo/scan.hpp"
#include "hokuyo/scip_codec.hpp"

namespace forklift::hokuyo::scip {

enum class Event : std::uint8_t {
  kNone,
  kEcho,         // echo(): a reply begins
  kStatus,       // status(), status_code()
  kParameter,    // key(), value(): one verified `KEY:value` line of VV / PP / II
  kTimestamp,    // timestamp(): TM1 reply or the timestamp line of a scan
  kScan,         // the data block was complete and every checksum held; the target holds it
  kScanDropped,  // a data reply ended broken (checksum, length, format): discard the target
  kReplyEnd,     // the empty line ending a reply that carried no scan; reply_intact() tells
};

// The echo of the command a reply answers, parsed.
struct Echo {
  Command command = Command::kUnknown;
  std::string_view text;  // the echo line without its terminator
  std::string_view tag;   // string characters after ';' (empty if none)
  ScanRequest request{};  // data commands: the parameters as echoed
  bool request_valid = false;
  int time_mode = -1;  // TM: 0, 1 or 2
};

struct DecoderCounters {
  std::uint64_t bytes = 0;
  std::uint64_t replies = 0;          // replies that reached their end (intact or not)
  std::uint64_t checksum_errors = 0;  // lines whose checksum failed
  std::uint64_t malformed = 0;        // lines of a wrong shape or length, truncated replies
  std::uint64_t garbage_lines = 0;    // lines skipped while looking for an echo (resync)
  std::uint64_t scans = 0;            // scans decoded intact
  std::uint64_t scans_dropped = 0;    // data replies dropped
};

class Decoder {
 public:
  static constexpr std::size_t kMaxLine = 128;  // data lines are 66, echoes <= 40

  Event feed(std::uint8_t byte);

  // Where the next data block goes (may change at every kEcho); nullptr decodes and verifies
  // without storing.
  void set_scan_target(Scan* scan) { scan_ = scan; }
  // Values below min_mm are error codes, above max_mm out of range (PP DMIN / DMAX).
  void set_range_limits(std::uint32_t min_mm, std::uint32_t max_mm) {
    min_mm_ = min_mm;
    max_mm_ = max_mm;
  }
  // Forget any partial reply (after a reconnect).
  void reset();

  // The current reply's parsed echo; valid until the next echo.
  [[nodiscard]] const Echo& echo() const { return echo_; }
  [[nodiscard]] Status status() const { return status_; }
  [[nodiscard]] std::string_view status_code() const { return {status_code_.data(), 2}; }
  // Valid until the next feed().
  [[nodiscard]] std::string_view key() const { return key_; }
  [[nodiscard]] std::string_view value() const { return value_; }
  [[nodiscard]] std::uint32_t timestamp() const { return timestamp_; }
  // False when any line of the current reply failed its checksum or shape.
  [[nodiscard]] bool reply_intact() const { return intact_; }
  [[nodiscard]] const DecoderCounters& counters() const { return counters_; }

 private:
  enum class State : std::uint8_t { kIdle, kStatus, kTimestamp, kData, kParams, kTrailer, kSkip };

  Event end_line();
  Event on_idle_line(std::string_view line);
  Event on_status_line(std::string_view line);
  Event on_timestamp_line(std::string_view line);
  Event on_data_line(std::string_view line);
  Event on_param_line(std::string_view line);
  Event finish_reply();
  void begin_data();
  void data_char(char c);
  void store_value(std::uint32_t value);
  [[nodiscard]] bool data_complete() const;
  void fail() { intact_ = false; }

  State state_ = State::kIdle;
  std::array<char, kMaxLine> line_{};
  std::size_t line_len_ = 0;
  bool line_overflow_ = false;
  bool prev_cr_ = false;

  std::array<char, kMaxLine> echo_buf_{};
  Echo echo_{};
  Status status_ = Status::kUnknown;
  std::array<char, 2> status_code_{'-', '-'};
  std::string_view key_;
  std::string_view value_;
  std::uint32_t timestamp_ = 0;
  bool intact_ = true;
  bool data_reply_ = false;  // this reply carries (or should have carried) a scan

  // Data block state.
  Scan* scan_ = nullptr;
  std::uint32_t min_mm_ = 23;
  std::uint32_t max_mm_ = 60000;
  DataFormat format_{};
  std::size_t expected_steps_ = 0;
  std::size_t steps_started_ = 0;
  std::uint32_t acc_ = 0;
  std::uint8_t acc_chars_ = 0;
  std::uint8_t field_ = 0;  // 0 range, 1 intensity
  std::uint8_t echo_index_ = 0;
  bool step_open_ = false;    // the current step's first echo is complete ('&' may follow)
  bool amp_pending_ = false;  // '&' seen: the next value is another echo of the same step
  bool data_broken_ = false;

  DecoderCounters counters_{};
};

}  // namespace forklift::hokuyo::scip
