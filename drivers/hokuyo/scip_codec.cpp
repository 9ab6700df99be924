#include "hokuyo/scip_codec.hpp"

namespace forklift::hokuyo::scip {

// Appends to a CommandLine's fixed storage; every append checks the room left.
class CommandWriter {
 public:
  bool put(char c) {
    if (line_.size_ >= CommandLine::kCapacity) return false;
    line_.bytes_[line_.size_++] = c;
    return true;
  }
  bool put(std::string_view s) {
    for (const char c : s) {
      if (!put(c)) return false;
    }
    return true;
  }
  // Zero-padded decimal of exactly `width` digits.
  bool put_decimal(unsigned value, std::size_t width) {
    std::array<char, 8> digits{};
    for (std::size_t i = width; i-- > 0;) {
      digits[i] = static_cast<char>('0' + value % 10);
      value /= 10;
    }
    if (value != 0) return false;
    return put(std::string_view(digits.data(), width));
  }
  Result<CommandLine> finish(std::string_view tag) {
    if (!valid_tag(tag)) {
      return invalid_argument("SCIP string characters: at most 16 of A-Z a-z 0-9 space . _ + @");
    }
    if (!tag.empty() && !(put(';') && put(tag))) {
      return invalid_argument("SCIP command line too long");
    }
    if (!put('\n')) return invalid_argument("SCIP command line too long");
    return line_;
  }

 private:
  CommandLine line_;
};

Command command_from(char first, char second) {
  struct Entry {
    char a, b;
    Command command;
  };
  static constexpr std::array<Entry, 17> kTable{{
      {'V', 'V', Command::kVV},
      {'P', 'P', Command::kPP},
      {'I', 'I', Command::kII},
      {'B', 'M', Command::kBM},
      {'Q', 'T', Command::kQT},
      {'R', 'S', Command::kRS},
      {'R', 'B', Command::kRB},
      {'T', 'M', Command::kTM},
      {'M', 'D', Command::kMD},
      {'M', 'S', Command::kMS},
      {'M', 'E', Command::kME},
      {'G', 'D', Command::kGD},
      {'G', 'S', Command::kGS},
      {'H', 'D', Command::kHD},
      {'H', 'E', Command::kHE},
      {'N', 'D', Command::kND},
      {'N', 'E', Command::kNE},
  }};
  for (const Entry& e : kTable) {
    if (e.a == first && e.b == second) return e.command;
  }
  return Command::kUnknown;
}

const char* to_string(Command command) {
  switch (command) {
    case Command::kVV:
      return "VV";
    case Command::kPP:
      return "PP";
    case Command::kII:
      return "II";
    case Command::kBM:
      return "BM";
    case Command::kQT:
      return "QT";
    case Command::kRS:
      return "RS";
    case Command::kRB:
      return "RB";
    case Command::kTM:
      return "TM";
    case Command::kMD:
      return "MD";
    case Command::kMS:
      return "MS";
    case Command::kME:
      return "ME";
    case Command::kGD:
      return "GD";
    case Command::kGS:
      return "GS";
    case Command::kHD:
      return "HD";
    case Command::kHE:
      return "HE";
    case Command::kND:
      return "ND";
    case Command::kNE:
      return "NE";
    case Command::kUnknown:
      break;
  }
  return "??";
}

DataFormat data_format(Command command) {
  switch (command) {
    case Command::kMD:
      return {3, false, false, true};
    case Command::kMS:
      return {2, false, false, true};
    case Command::kME:
      return {3, true, false, true};
    case Command::kGD:
      return {3, false, false, false};
    case Command::kGS:
      return {2, false, false, false};
    case Command::kHD:
      return {3, false, true, false};
    case Command::kHE:
      return {3, true, true, false};
    case Command::kND:
      return {3, false, true, true};
    case Command::kNE:
      return {3, true, true, true};
    default:
      return {};
  }
}

char checksum(std::string_view bytes) {
  unsigned sum = 0;
  for (const char c : bytes) sum += static_cast<unsigned char>(c);
  return static_cast<char>((sum & 0x3fU) + 0x30U);
}

std::optional<std::uint32_t> decode_value(std::string_view chars) {
  if (chars.empty() || chars.size() > 4) return std::nullopt;
  std::uint32_t value = 0;
  for (const char c : chars) {
    if (!is_encoded_char(c)) return std::nullopt;
    value = (value << 6U) | static_cast<std::uint32_t>(c - 0x30);
  }
  return value;
}

bool encode_value(std::uint32_t value, std::span<char> out) {
  if (out.empty() || out.size() > 4) return false;
  const unsigned bits = 6U * static_cast<unsigned>(out.size());
  if (bits < 32 && (value >> bits) != 0) return false;
  for (std::size_t i = out.size(); i-- > 0;) {
    out[i] = static_cast<char>((value & 0x3fU) + 0x30U);
    value >>= 6U;
  }
  return true;
}

bool valid_tag(std::string_view tag) {
  if (tag.size() > kMaxTagLength) return false;
  for (const char c : tag) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == ' ' || c == '.' || c == '_' || c == '+' || c == '@';
    if (!ok) return false;
  }
  return true;
}

std::size_t step_count(const ScanRequest& request) {
  if (request.end_step < request.start_step) return 0;
  const std::size_t cluster = request.cluster == 0 ? 1 : request.cluster;
  return static_cast<std::size_t>(request.end_step - request.start_step) / cluster + 1;
}

Result<CommandLine> encode_simple(Command command, std::string_view tag) {
  switch (command) {
    case Command::kVV:
    case Command::kPP:
    case Command::kII:
    case Command::kBM:
    case Command::kQT:
    case Command::kRS:
    case Command::kRB:
      break;
    default:
      return invalid_argument("not a SCIP command without parameters");
  }
  CommandWriter w;
  w.put(to_string(command));
  return w.finish(tag);
}

Result<CommandLine> encode_time(int mode, std::string_view tag) {
  if (mode < 0 || mode > 2) return invalid_argument("TM mode must be 0..2");
  CommandWriter w;
  w.put("TM");
  w.put(static_cast<char>('0' + mode));
  return w.finish(tag);
}

Result<CommandLine> encode_scan(const ScanRequest& request, std::string_view tag) {
  const DataFormat format = data_format(request.command);
  if (format.range_chars == 0) return invalid_argument("not a data command");
  if (request.start_step > 9999 || request.end_step > 9999) {
    return invalid_argument("scan steps must be 0..9999");
  }
  if (request.end_step < request.start_step) {
    return invalid_argument("scan end step before start step");
  }
  if (request.cluster > 99) return invalid_argument("cluster must be 0..99");
  if (format.continuous && request.interval > 9) {
    return invalid_argument("scan interval must be 0..9");
  }
  if (format.continuous && request.scans > 99) {
    return invalid_argument("scan count must be 0..99");
  }
  CommandWriter w;
  w.put(to_string(request.command));
  w.put_decimal(request.start_step, 4);
  w.put_decimal(request.end_step, 4);
  w.put_decimal(request.cluster, 2);
  if (format.continuous) {
    w.put_decimal(request.interval, 1);
    w.put_decimal(request.scans, 2);
  }
  return w.finish(tag);
}

namespace {

Status classify_data_status(unsigned code) {
  switch (code) {
    case 1:
      return Status::kBadStartStep;
    case 2:
      return Status::kBadEndStep;
    case 3:
      return Status::kBadCluster;
    case 4:
      return Status::kEndStepOutOfRange;
    case 5:
      return Status::kEndStepBeforeStart;
    case 6:
      return Status::kBadScanInterval;
    case 7:
      return Status::kBadScanCount;
    case 10:
      return Status::kLaserOff;
    case 98:
      return Status::kResumedAfterFault;
    default:
      break;
  }
  if (code >= 21 && code <= 49) return Status::kStoppedToVerifyError;
  if (code >= 50 && code <= 97) return Status::kHardwareFault;
  return Status::kUnknown;
}

}  // namespace

Status classify_status(Command command, std::string_view code) {
  if (code.size() != 2) return Status::kUnknown;
  const char hi = code[0];
  const char lo = code[1];
  if (hi == '0') {
    switch (lo) {
      case '0':
        return Status::kOk;
      case 'A':
        return Status::kCannotCreateReply;
      case 'B':
        return Status::kBufferShortage;
      case 'C':
        return Status::kInsufficientParameters1;
      case 'D':
        return Status::kUndefinedCommand1;
      case 'E':
        return Status::kUndefinedCommand2;
      case 'F':
        return Status::kInsufficientParameters2;
      case 'G':
        return Status::kTagTooLong;
      case 'H':
        return Status::kTagInvalidCharacters;
      case 'I':
        return Status::kFirmwareUpdating;
      case 'L':
        return Status::kAbnormalState;
      default:
        break;
    }
  }
  if (hi < '0' || hi > '9' || lo < '0' || lo > '9') return Status::kUnknown;
  const unsigned value = static_cast<unsigned>(hi - '0') * 10U + static_cast<unsigned>(lo - '0');
  if (value == 99) return Status::kScanData;
  if (data_format(command).range_chars != 0) return classify_data_status(value);
  switch (command) {
    case Command::kBM:
      if (value == 1) return Status::kLaserMalfunction;
      if (value == 2) return Status::kLaserAlreadyOn;
      break;
    case Command::kTM:
      if (value == 1) return Status::kInvalidControlCode;
      if (value == 2) return Status::kAlreadyInTimeAdjust;
      if (value == 3) return Status::kAlreadyOutOfTimeAdjust;
      if (value == 4) return Status::kNotInTimeAdjust;
      break;
    case Command::kRB:
      if (value == 1) return Status::kRebootPending;
      break;
    default:
      break;
  }
  return Status::kUnknown;
}

const char* to_string(Status status) {
  switch (status) {
    case Status::kOk:
      return "ok";
    case Status::kScanData:
      return "scan data follows";
    case Status::kCannotCreateReply:
      return "0A: unable to create transmission data or reply";
    case Status::kBufferShortage:
      return "0B: buffer shortage or command already being processed";
    case Status::kInsufficientParameters1:
      return "0C: command with insufficient parameters 1";
    case Status::kUndefinedCommand1:
      return "0D: undefined command 1";
    case Status::kUndefinedCommand2:
      return "0E: undefined command 2";
    case Status::kInsufficientParameters2:
      return "0F: command with insufficient parameters 2";
    case Status::kTagTooLong:
      return "0G: string characters exceed 16";
    case Status::kTagInvalidCharacters:
      return "0H: string characters have invalid letters";
    case Status::kFirmwareUpdating:
      return "0I: sensor is in firmware update mode";
    case Status::kAbnormalState:
      return "0L: sensor is in an abnormal state (needs RB)";
    case Status::kBadStartStep:
      return "start step has a non-numeric value";
    case Status::kBadEndStep:
      return "end step has a non-numeric value";
    case Status::kBadCluster:
      return "cluster count has a non-numeric value";
    case Status::kEndStepOutOfRange:
      return "end step is out of range";
    case Status::kEndStepBeforeStart:
      return "end step is smaller than start step";
    case Status::kBadScanInterval:
      return "scan interval has a non-numeric value";
    case Status::kBadScanCount:
      return "number of scans has a non-numeric value";
    case Status::kLaserOff:
      return "laser is off";
    case Status::kStoppedToVerifyError:
      return "processing stopped to verify an error";
    case Status::kHardwareFault:
      return "hardware fault";
    case Status::kResumedAfterFault:
      return "resumed after confirming normal laser operation";
    case Status::kLaserMalfunction:
      return "unable to control the laser: malfunction";
    case Status::kLaserAlreadyOn:
      return "laser is already on";
    case Status::kInvalidControlCode:
      return "invalid time-adjust control code";
    case Status::kAlreadyInTimeAdjust:
      return "already in time-adjust mode";
    case Status::kAlreadyOutOfTimeAdjust:
      return "already out of time-adjust mode";
    case Status::kNotInTimeAdjust:
      return "time requested outside time-adjust mode";
    case Status::kRebootPending:
      return "reboot requested: send RB again";
    case Status::kUnknown:
      break;
  }
  return "unknown status";
}

bool is_success(Status status) {
  switch (status) {
    case Status::kOk:
    case Status::kScanData:
    case Status::kLaserAlreadyOn:
    case Status::kAlreadyInTimeAdjust:
    case Status::kAlreadyOutOfTimeAdjust:
    case Status::kResumedAfterFault:
      return true;
    default:
      return false;
  }
}

}  // namespace forklift::hokuyo::scip
