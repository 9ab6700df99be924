#pragma once
// SCIP 2.0 building blocks: the character encoding of values, line checksums, the command lines
// the driver sends and the meaning of every status code. Pure functions, no I/O, no allocation.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "hal/result.hpp"

namespace forklift::hokuyo::scip {

// The commands this project sends or recognises in an echo.
enum class Command : std::uint8_t {
  kUnknown,
  kVV,  // version
  kPP,  // parameters
  kII,  // status
  kBM,  // laser on
  kQT,  // laser off / stop a stream
  kRS,  // reset (also resets the timer)
  kRB,  // reboot (twice within 1 s)
  kTM,  // time adjust: TM0 enter, TM1 read, TM2 leave
  kMD,  // continuous ranges, 3 chars
  kMS,  // continuous ranges, 2 chars
  kME,  // continuous range + intensity, 3 + 3 chars
  kGD,  // one scan, 3 chars
  kGS,  // one scan, 2 chars
  kHD,  // one multi-echo scan, 3 chars
  kHE,  // one multi-echo scan with intensity
  kND,  // continuous multi-echo, 3 chars
  kNE,  // continuous multi-echo with intensity
};

[[nodiscard]] Command command_from(char first, char second);
[[nodiscard]] const char* to_string(Command command);

// How a data command lays out one step.
struct DataFormat {
  std::uint8_t range_chars = 0;  // 0 = not a data command
  bool intensity = false;
  bool multi_echo = false;
  bool continuous = false;  // MD-like (interval + scan count) rather than GD-like
};
[[nodiscard]] DataFormat data_format(Command command);

// Line checksum: (sum of bytes & 0x3f) + 0x30.
[[nodiscard]] char checksum(std::string_view bytes);

// One encoded character carries 6 bits: 0x30..0x6f.
[[nodiscard]] constexpr bool is_encoded_char(char c) {
  return c >= 0x30 && c <= 0x6f;
}
// Decodes 1..4 characters (big-endian 6-bit groups); nullopt on a character outside the range or
// a bad length.
[[nodiscard]] std::optional<std::uint32_t> decode_value(std::string_view chars);
// Encodes value into exactly out.size() (1..4) characters; false when it does not fit.
[[nodiscard]] bool encode_value(std::uint32_t value, std::span<char> out);

// "String characters" tag: up to 16 of letters, digits, space and . _ + @
inline constexpr std::size_t kMaxTagLength = 16;
[[nodiscard]] bool valid_tag(std::string_view tag);

// One command line, LF-terminated, in fixed storage.
class CommandLine {
 public:
  static constexpr std::size_t kCapacity = 40;  // MD + 13 digits + ';' + 16 + LF = 33

  [[nodiscard]] std::string_view text() const { return {bytes_.data(), size_}; }
  [[nodiscard]] std::span<const std::uint8_t> bytes() const {
    return {reinterpret_cast<const std::uint8_t*>(bytes_.data()), size_};
  }
  [[nodiscard]] std::size_t size() const { return size_; }

 private:
  friend class CommandWriter;
  std::array<char, kCapacity> bytes_{};
  std::size_t size_ = 0;
};

// A scan request (MD/MS/ME/ND/NE continuous; GD/GS/HD/HE single).
struct ScanRequest {
  Command command = Command::kMD;
  std::uint16_t start_step = 0;
  std::uint16_t end_step = 1080;
  std::uint8_t cluster = 1;   // 0..99; 0 and 1 both mean one step per value
  std::uint8_t interval = 0;  // 0..9 scans skipped between two sent (continuous only)
  std::uint8_t scans = 0;     // 0..99, 0 = forever (continuous only)
};

// Number of values a request returns: ceil((end - start + 1) / cluster).
[[nodiscard]] std::size_t step_count(const ScanRequest& request);

// VV PP II BM QT RS RB (a command without parameters). kInvalidArgument on another command or a
// bad tag.
Result<CommandLine> encode_simple(Command command, std::string_view tag = {});
// TM0 / TM1 / TM2.
Result<CommandLine> encode_time(int mode, std::string_view tag = {});
// Data commands; kInvalidArgument when a field is out of range or end < start.
Result<CommandLine> encode_scan(const ScanRequest& request, std::string_view tag = {});

// Every status code of SCIP 2.0, named per command where the meaning depends on it.
enum class Status : std::uint8_t {
  kOk,        // 00
  kScanData,  // 99: a data frame follows
  // Any command: 0A..0I, 0L
  kCannotCreateReply,        // 0A
  kBufferShortage,           // 0B: or command repeated that is already being processed
  kInsufficientParameters1,  // 0C
  kUndefinedCommand1,        // 0D
  kUndefinedCommand2,        // 0E
  kInsufficientParameters2,  // 0F
  kTagTooLong,               // 0G: string characters exceed 16
  kTagInvalidCharacters,     // 0H
  kFirmwareUpdating,         // 0I
  kAbnormalState,            // 0L: only RB recovers
  // Data commands (MD MS ME GD GS HD HE ND NE)
  kBadStartStep,          // 01
  kBadEndStep,            // 02
  kBadCluster,            // 03
  kEndStepOutOfRange,     // 04
  kEndStepBeforeStart,    // 05
  kBadScanInterval,       // 06
  kBadScanCount,          // 07
  kLaserOff,              // 10 (GD/GS: the laser must be on; BM first)
  kStoppedToVerifyError,  // 21..49
  kHardwareFault,         // 50..97
  kResumedAfterFault,     // 98
  // BM
  kLaserMalfunction,  // 01
  kLaserAlreadyOn,    // 02
  // TM
  kInvalidControlCode,      // 01
  kAlreadyInTimeAdjust,     // 02 (TM0)
  kAlreadyOutOfTimeAdjust,  // 03 (TM2)
  kNotInTimeAdjust,         // 04 (TM1 outside time-adjust mode)
  // RB
  kRebootPending,  // 01: send RB again within 1 s
  // Anything else (a code this table does not know for that command)
  kUnknown,
};

// The meaning of the two status characters `code` in the reply to `command`.
[[nodiscard]] Status classify_status(Command command, std::string_view code);
[[nodiscard]] const char* to_string(Status status);
// 00 / 99, and the replies that leave the sensor in the requested state anyway (laser already
// on, already in / out of time-adjust mode, 98 resumed).
[[nodiscard]] bool is_success(Status status);

}  // namespace forklift::hokuyo::scip
