#include "hokuyo/scip_decoder.hpp"

#include <algorithm>
#include <limits>

namespace forklift::hokuyo::scip {

namespace {

bool looks_like_echo(std::string_view line) {
  if (line.size() < 2) return false;
  if (line[0] < 'A' || line[0] > 'Z' || line[1] < 'A' || line[1] > 'Z') return false;
  return std::all_of(line.begin(), line.end(), [](char c) { return c >= 0x20 && c <= 0x7e; });
}

// Exactly `digits` decimal digits from s at pos.
bool parse_decimal(std::string_view s, std::size_t pos, std::size_t digits, unsigned& out) {
  if (pos + digits > s.size()) return false;
  unsigned v = 0;
  for (std::size_t i = pos; i < pos + digits; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10U + static_cast<unsigned>(s[i] - '0');
  }
  out = v;
  return true;
}

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

}  // namespace

void Decoder::reset() {
  state_ = State::kIdle;
  line_len_ = 0;
  line_overflow_ = false;
  prev_cr_ = false;
  intact_ = true;
  data_reply_ = false;
}

Event Decoder::feed(std::uint8_t byte) {
  ++counters_.bytes;
  if (byte == '\n' || byte == '\r') {
    const bool second_half_of_crlf = byte == '\n' && prev_cr_;
    prev_cr_ = byte == '\r';
    if (second_half_of_crlf) return Event::kNone;
    return end_line();
  }
  prev_cr_ = false;
  if (line_len_ < line_.size()) {
    line_[line_len_++] = static_cast<char>(byte);
  } else {
    line_overflow_ = true;
  }
  return Event::kNone;
}

Event Decoder::end_line() {
  const std::string_view line(line_.data(), line_len_);
  const bool overflow = line_overflow_;
  line_len_ = 0;
  line_overflow_ = false;
  if (overflow) {
    // Too long for any SCIP line: garbage between replies, a broken line inside one.
    if (state_ == State::kIdle) {
      ++counters_.garbage_lines;
      return Event::kNone;
    }
    ++counters_.malformed;
    fail();
    if (state_ == State::kData) {
      data_broken_ = true;
    } else {
      state_ = State::kSkip;
    }
    return Event::kNone;
  }
  switch (state_) {
    case State::kIdle:
      return on_idle_line(line);
    case State::kStatus:
      return on_status_line(line);
    case State::kTimestamp:
      return on_timestamp_line(line);
    case State::kData:
      return on_data_line(line);
    case State::kParams:
      return on_param_line(line);
    case State::kTrailer:
      if (line.empty()) return finish_reply();
      // The empty line was lost: if this is the next reply's echo, start over with it.
      ++counters_.malformed;
      fail();
      if (looks_like_echo(line)) {
        finish_reply();
        return on_idle_line(line);
      }
      state_ = State::kSkip;
      return Event::kNone;
    case State::kSkip:
      if (line.empty()) return finish_reply();
      return Event::kNone;
  }
  return Event::kNone;
}

Event Decoder::finish_reply() {
  ++counters_.replies;
  state_ = State::kIdle;
  if (data_reply_) {
    data_reply_ = false;
    if (intact_ && !data_broken_ && data_complete()) {
      ++counters_.scans;
      if (scan_ != nullptr) {
        scan_->count = static_cast<std::uint16_t>(expected_steps_);
        scan_->first_step = echo_.request.start_step;
        scan_->has_intensity = format_.intensity;
        scan_->sensor_timestamp_ms = timestamp_;
      }
      return Event::kScan;
    }
    ++counters_.scans_dropped;
    intact_ = false;
    return Event::kScanDropped;
  }
  return Event::kReplyEnd;
}

Event Decoder::on_idle_line(std::string_view line) {
  if (line.empty()) return Event::kNone;  // a stray terminator between replies
  if (!looks_like_echo(line)) {
    ++counters_.garbage_lines;
    return Event::kNone;
  }
  std::copy(line.begin(), line.end(), echo_buf_.begin());
  const std::string_view text(echo_buf_.data(), line.size());
  echo_ = Echo{};
  echo_.text = text;
  echo_.command = command_from(text[0], text[1]);
  std::string_view params = text.substr(2);
  if (const std::size_t semi = text.find(';'); semi != std::string_view::npos) {
    echo_.tag = text.substr(semi + 1);
    params = text.substr(2, semi - 2);
  }
  const DataFormat format = data_format(echo_.command);
  if (format.range_chars != 0) {
    unsigned start = 0, end = 0, cluster = 0, interval = 0, scans = 0;
    bool ok = params.size() == (format.continuous ? 13U : 10U) &&
              parse_decimal(params, 0, 4, start) && parse_decimal(params, 4, 4, end) &&
              parse_decimal(params, 8, 2, cluster);
    if (ok && format.continuous) {
      ok = parse_decimal(params, 10, 1, interval) && parse_decimal(params, 11, 2, scans);
    }
    if (ok) {
      echo_.request = ScanRequest{echo_.command,
                                  static_cast<std::uint16_t>(start),
                                  static_cast<std::uint16_t>(end),
                                  static_cast<std::uint8_t>(cluster),
                                  static_cast<std::uint8_t>(interval),
                                  static_cast<std::uint8_t>(scans)};
      echo_.request_valid = end >= start;
    }
  } else if (echo_.command == Command::kTM && params.size() == 1 && params[0] >= '0' &&
             params[0] <= '2') {
    echo_.time_mode = params[0] - '0';
  }
  intact_ = true;
  data_reply_ = false;
  data_broken_ = false;
  status_ = Status::kUnknown;
  status_code_ = {'-', '-'};
  state_ = State::kStatus;
  return Event::kEcho;
}

Event Decoder::on_status_line(std::string_view line) {
  const bool is_data_command = data_format(echo_.command).range_chars != 0;
  if (line.empty()) {
    ++counters_.malformed;
    fail();
    data_reply_ = is_data_command;
    data_broken_ = true;
    return finish_reply();
  }
  if (line.size() != 3) {
    ++counters_.malformed;
    fail();
    // An echo here means the status and terminator were lost: restart on it.
    if (looks_like_echo(line)) {
      finish_reply();
      return on_idle_line(line);
    }
    data_reply_ = is_data_command;
    data_broken_ = true;
    state_ = State::kSkip;
    return Event::kNone;
  }
  if (checksum(line.substr(0, 2)) != line[2]) {
    ++counters_.checksum_errors;
    fail();
    data_reply_ = is_data_command;
    data_broken_ = true;
    state_ = State::kSkip;
    return Event::kNone;
  }
  status_code_ = {line[0], line[1]};
  status_ = classify_status(echo_.command, line.substr(0, 2));
  const DataFormat format = data_format(echo_.command);
  if (format.range_chars != 0 &&
      (status_ == Status::kScanData || (!format.continuous && status_ == Status::kOk))) {
    data_reply_ = true;
    begin_data();
    state_ = State::kTimestamp;
  } else if (status_ != Status::kOk) {
    state_ = State::kTrailer;
  } else if (echo_.command == Command::kTM && echo_.time_mode == 1) {
    state_ = State::kTimestamp;
  } else if (echo_.command == Command::kVV || echo_.command == Command::kPP ||
             echo_.command == Command::kII) {
    state_ = State::kParams;
  } else {
    state_ = State::kTrailer;
  }
  return Event::kStatus;
}

Event Decoder::on_timestamp_line(std::string_view line) {
  if (line.empty()) {
    ++counters_.malformed;
    fail();
    data_broken_ = true;
    return finish_reply();
  }
  bool ok = line.size() == 5;
  if (!ok) {
    ++counters_.malformed;
  } else if (checksum(line.substr(0, 4)) != line[4]) {
    ok = false;
    ++counters_.checksum_errors;
  }
  if (!ok) {
    fail();
    if (data_reply_) {
      data_broken_ = true;
      state_ = State::kData;
    } else {
      state_ = State::kSkip;
    }
    return Event::kNone;
  }
  timestamp_ = decode_value(line.substr(0, 4)).value_or(0);
  if (!decode_value(line.substr(0, 4))) {
    ++counters_.malformed;
    fail();
    data_broken_ = true;
  }
  if (data_reply_) {
    if (scan_ != nullptr) scan_->sensor_timestamp_ms = timestamp_;
    state_ = State::kData;
  } else {
    state_ = State::kTrailer;
  }
  return Event::kTimestamp;
}

void Decoder::begin_data() {
  format_ = data_format(echo_.command);
  expected_steps_ = echo_.request_valid ? step_count(echo_.request) : 0;
  data_broken_ = !echo_.request_valid || expected_steps_ == 0 || expected_steps_ > kMaxSteps;
  steps_started_ = 0;
  acc_ = 0;
  acc_chars_ = 0;
  field_ = 0;
  echo_index_ = 0;
  step_open_ = false;
  amp_pending_ = false;
  if (scan_ != nullptr) {
    scan_->has_intensity = format_.intensity;
    scan_->echoes = 1;
  }
}

bool Decoder::data_complete() const {
  return steps_started_ == expected_steps_ && acc_chars_ == 0 && field_ == 0 && !amp_pending_;
}

Event Decoder::on_data_line(std::string_view line) {
  if (line.empty()) return finish_reply();
  if (!format_.multi_echo && !data_broken_ && data_complete() && looks_like_echo(line)) {
    // Every value arrived but the terminator did not: this line opens the next reply.
    ++counters_.malformed;
    fail();
    finish_reply();
    return on_idle_line(line);
  }
  if (data_broken_ && line.size() == echo_.text.size() &&
      line.substr(0, 2) == echo_.text.substr(0, 2) && looks_like_echo(line)) {
    // A broken scan lost its terminator and the next scan's echo arrived: resynchronise on it
    // rather than losing that scan too.
    ++counters_.malformed;
    finish_reply();
    return on_idle_line(line);
  }
  if (line.size() < 2) {
    ++counters_.malformed;
    fail();
    data_broken_ = true;
    return Event::kNone;
  }
  const std::string_view payload = line.substr(0, line.size() - 1);
  if (checksum(payload) != line.back()) {
    ++counters_.checksum_errors;
    fail();
    data_broken_ = true;
    return Event::kNone;
  }
  if (data_broken_) return Event::kNone;
  for (const char c : payload) {
    data_char(c);
    if (data_broken_) {
      ++counters_.malformed;
      fail();
      break;
    }
  }
  return Event::kNone;
}

void Decoder::data_char(char c) {
  if (c == '&') {
    if (!format_.multi_echo || !step_open_ || acc_chars_ != 0 || field_ != 0 ||
        echo_index_ + 1U >= kMaxEchoes) {
      data_broken_ = true;
      return;
    }
    ++echo_index_;
    amp_pending_ = true;
    return;
  }
  if (!is_encoded_char(c)) {
    data_broken_ = true;
    return;
  }
  if (acc_chars_ == 0 && field_ == 0 && !amp_pending_) {
    if (steps_started_ >= expected_steps_) {
      data_broken_ = true;  // more values than the request asked for
      return;
    }
    ++steps_started_;
    echo_index_ = 0;
    step_open_ = false;
    if (scan_ != nullptr && format_.multi_echo) {
      scan_->extra_echoes_m[steps_started_ - 1].fill(kNaN);
    }
  }
  amp_pending_ = false;
  acc_ = (acc_ << 6U) | static_cast<std::uint32_t>(c - 0x30);
  if (++acc_chars_ < format_.range_chars) return;
  store_value(acc_);
  acc_ = 0;
  acc_chars_ = 0;
  if (format_.intensity && field_ == 0) {
    field_ = 1;
  } else {
    field_ = 0;
    step_open_ = true;
  }
}

void Decoder::store_value(std::uint32_t value) {
  if (scan_ == nullptr) return;
  const std::size_t step = steps_started_ - 1;
  if (field_ == 1) {
    if (echo_index_ == 0) scan_->intensities[step] = static_cast<float>(value);
    return;
  }
  RangeCode code = RangeCode::kValid;
  if (value < min_mm_) {
    code = (value >= 1 && value <= 5) ? static_cast<RangeCode>(value) : RangeCode::kOther;
  } else if (value > max_mm_) {
    code = RangeCode::kOutOfRange;
  }
  const float metres = code == RangeCode::kValid ? static_cast<float>(value) * 0.001F : kNaN;
  if (echo_index_ == 0) {
    scan_->ranges_m[step] = metres;
    scan_->codes[step] = code;
  } else {
    scan_->extra_echoes_m[step][echo_index_ - 1U] = metres;
    scan_->echoes =
        std::max<std::uint8_t>(scan_->echoes, static_cast<std::uint8_t>(echo_index_ + 1));
  }
}

Event Decoder::on_param_line(std::string_view line) {
  if (line.empty()) return finish_reply();
  // KEY:value;S: the checksum covers KEY:value.
  const std::size_t colon = line.find(':');
  if (line.size() < 4 || line[line.size() - 2] != ';' || colon == std::string_view::npos ||
      colon == 0 || colon > line.size() - 3) {
    ++counters_.malformed;
    fail();
    return Event::kNone;
  }
  const std::string_view covered = line.substr(0, line.size() - 2);
  if (checksum(covered) != line.back()) {
    ++counters_.checksum_errors;
    fail();
    return Event::kNone;
  }
  key_ = covered.substr(0, colon);
  value_ = covered.substr(colon + 1);
  return Event::kParameter;
}

}  // namespace forklift::hokuyo::scip
