#include "sim/sim_hokuyo.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "sim/scip_encoder.hpp"

namespace forklift::sim {

namespace {

constexpr std::uint32_t kTimerMask = 0xffffffu;
constexpr std::size_t kMaxLine = 128;

bool parse_digits(std::string_view s, std::uint32_t& out) {
  if (s.empty()) return false;
  std::uint32_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10u + static_cast<std::uint32_t>(c - '0');
  }
  out = v;
  return true;
}

// "" when cmd has exactly n characters, else the SCIP status for too short / too long.
std::string_view length_status(std::string_view cmd, std::size_t n) {
  if (cmd.size() < n) return "0C";
  if (cmd.size() > n) return "0D";
  return "";
}

// String characters after ';': at most 16 of letters, digits, space and ". _ + @".
bool valid_tag(std::string_view tag) {
  if (tag.size() > 17) return false;
  for (char c : tag.substr(1)) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == ' ' || c == '.' || c == '_' || c == '+' || c == '@';
    if (!ok) return false;
  }
  return true;
}

std::uint32_t code_value(hokuyo::RangeCode code) {
  return code == hokuyo::RangeCode::kValid ? 5u : static_cast<std::uint32_t>(code);
}

}  // namespace

const char* to_string(DeviceState state) {
  switch (state) {
    case DeviceState::kBooting:
      return "booting";
    case DeviceState::kIdle:
      return "idle";
    case DeviceState::kStreaming:
      return "streaming";
    case DeviceState::kTimeAdjust:
      return "time-adjust";
    case DeviceState::kError:
      return "error";
  }
  return "unknown";
}

ScanSource scene_scan_source(const LidarModel& model, PoseProvider pose) {
  return [&model, pose = std::move(pose)](double stamp_s, std::uint64_t index, hokuyo::Scan& out) {
    model.render(pose(stamp_s), index, out);
  };
}

SimHokuyo::SimHokuyo(SimHokuyoParams params, ScanSource source, double power_on_s)
    : params_(std::move(params)), source_(std::move(source)) {
  output_.reserve(64 * 1024);
  input_line_.reserve(kMaxLine);
  reset_timer(power_on_s, params_.timer_offset_ms);
  boot_end_s_ = power_on_s + params_.boot_time_s;
  if (params_.boot_time_s <= 0.0) finish_boot();
}

// --- time ---------------------------------------------------------------------------------------

void SimHokuyo::reset_timer(double now_s, std::uint32_t value_ms) {
  timer_epoch_s_ = now_s;
  timer_base_ms_ = static_cast<double>(value_ms);
}

double SimHokuyo::device_ms(double now_s) const {
  return timer_base_ms_ + (now_s - timer_epoch_s_) * 1000.0 * (1.0 + params_.drift_ppm * 1e-6);
}

std::uint32_t SimHokuyo::timer_ms(double now_s) const {
  const double ms = std::floor(device_ms(now_s));
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::max(ms, 0.0)) & kTimerMask);
}

double SimHokuyo::revolution_start_s(std::uint64_t k) const {
  return motor_epoch_s_ +
         static_cast<double>(k) * params_.geometry.scan_period_s / (1.0 + params_.drift_ppm * 1e-6);
}

double SimHokuyo::next_event_s() const {
  if (state_ == DeviceState::kBooting) return boot_end_s_;
  const LidarGeometry& g = params_.geometry;
  const double busy =
      params_.geometry.scan_period_s * (g.amax + 1) / g.ares / (1.0 + params_.drift_ppm * 1e-6);
  return revolution_start_s(next_revolution_) + busy;
}

void SimHokuyo::finish_boot() {
  state_ = DeviceState::kIdle;
  motor_epoch_s_ = boot_end_s_;
  next_revolution_ = 0;
}

void SimHokuyo::step(double now_s) {
  if (state_ == DeviceState::kBooting) {
    if (now_s < boot_end_s_) return;
    finish_boot();
  }
  while (next_event_s() <= now_s) complete_revolution(next_revolution_++);
}

// --- input --------------------------------------------------------------------------------------

void SimHokuyo::receive(std::string_view bytes, double now_s) {
  receive(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                        bytes.size()),
          now_s);
}

void SimHokuyo::receive(std::span<const std::uint8_t> bytes, double now_s) {
  step(now_s);
  if (now_s < stall_until_s_) return;  // a hung firmware reads nothing
  for (std::uint8_t b : bytes) {
    const char c = static_cast<char>(b);
    if (c == '\n' || c == '\r') {
      // CR, LF and CRLF all end a command; the empty line between CR and LF is ignored.
      if (!input_overflow_ && !input_line_.empty()) handle_line(input_line_, now_s);
      input_line_.clear();
      input_overflow_ = false;
    } else if (input_line_.size() < kMaxLine) {
      input_line_.push_back(c);
    } else {
      input_overflow_ = true;
    }
  }
}

void SimHokuyo::reply_begin(std::string_view echo, std::string_view status) {
  output_.append(echo);
  output_.push_back('\n');
  scip::append_line(output_, status);
}

void SimHokuyo::reply(std::string_view echo, std::string_view status) {
  reply_begin(echo, status);
  output_.push_back('\n');
}

void SimHokuyo::handle_line(std::string_view line, double now_s) {
  const std::size_t semi = line.find(';');
  const std::string_view cmd = line.substr(0, semi);
  const std::string_view tag =
      semi == std::string_view::npos ? std::string_view{} : line.substr(semi);
  const std::string_view code = cmd.substr(0, std::min<std::size_t>(2, cmd.size()));

  if (state_ == DeviceState::kError && code != "RB") return reply(line, "0L");
  if (!tag.empty() && !valid_tag(tag)) return reply(line, "0C");

  const bool booting = state_ == DeviceState::kBooting;
  if (code == "VV" || code == "PP" || code == "II") {
    if (auto s = length_status(cmd, 2); !s.empty()) return reply(line, s);
    if (code == "II") return handle_ii(line, now_s);
    reply_begin(line, "00");
    if (code == "VV") {
      scip::append_parameter(output_, "VEND", params_.vendor);
      scip::append_parameter(output_, "PROD", params_.product);
      scip::append_parameter(output_, "FIRM", params_.firmware);
      scip::append_parameter(output_, "PROT", params_.protocol);
      scip::append_parameter(output_, "SERI", params_.serial);
    } else {
      const LidarGeometry& g = params_.geometry;
      scip::append_parameter(output_, "MODL", params_.model);
      scip::append_parameter(output_, "DMIN", fmt::format("{}", std::lround(g.dmin_m * 1000.0)));
      scip::append_parameter(output_, "DMAX", fmt::format("{}", std::lround(g.dmax_m * 1000.0)));
      scip::append_parameter(output_, "ARES", fmt::format("{}", g.ares));
      scip::append_parameter(output_, "AMIN", fmt::format("{}", g.amin));
      scip::append_parameter(output_, "AMAX", fmt::format("{}", g.amax));
      scip::append_parameter(output_, "AFRT", fmt::format("{}", g.afrt));
      scip::append_parameter(output_, "SCAN", fmt::format("{}", params_.scan_rpm));
    }
    output_.push_back('\n');
    return;
  }
  if (code == "MD" || code == "MS" || code == "ME" || code == "ND" || code == "NE") {
    if (booting) return reply(line, "10");
    return handle_measurement(line, cmd, tag, now_s);
  }
  if (code == "GD" || code == "GS" || code == "GE" || code == "HD" || code == "HE") {
    if (booting) return reply(line, "10");
    return handle_single(line, cmd, now_s);
  }
  if (code == "TM") {
    if (booting) return reply(line, "10");
    return handle_tm(line, cmd, now_s);
  }
  if (code == "BM") {
    if (auto s = length_status(cmd, 2); !s.empty()) return reply(line, s);
    if (booting || state_ == DeviceState::kTimeAdjust) return reply(line, "10");
    if (laser_on_) return reply(line, "02");
    laser_on_ = true;
    return reply(line, "00");
  }
  if (code == "QT" || code == "RS") {
    if (auto s = length_status(cmd, 2); !s.empty()) return reply(line, s);
    if (!booting) {
      stop_measurement();
      laser_on_ = false;
      state_ = DeviceState::kIdle;  // QT also leaves time-adjust mode on the UTM
      if (code == "RS") {
        reset_timer(now_s, 0);
        bit_rate_ = kDefaultBitRate;  // RS restores the motor speed and bit rate (8.5)
      }
    }
    return reply(line, "00");
  }
  if (code == "RB") {
    if (auto s = length_status(cmd, 2); !s.empty()) return reply(line, s);
    return handle_rb(line, now_s);
  }
  if (code == "SS") {
    if (auto s = length_status(cmd, 8); !s.empty()) return reply(line, s);
    return handle_ss(line, cmd);
  }
  if (code == "CR") {
    if (auto s = length_status(cmd, 4); !s.empty()) return reply(line, s);
    return handle_cr(line, cmd);
  }
  reply(line, "0E");
}

// SCIP 2.0, 8.7: SS sets the RS-232C bit rate. Over USB (and the -EW's Ethernet) it is accepted
// and has no effect on the link; the rate would apply once connected over RS-232C.
void SimHokuyo::handle_ss(std::string_view echo, std::string_view cmd) {
  static constexpr std::array<std::uint32_t, 7> kRates{19200,  38400,  57600, 115200,
                                                       250000, 500000, 750000};
  std::uint32_t rate = 0;
  if (!parse_digits(cmd.substr(2, 6), rate)) return reply(echo, "01");
  if (std::find(kRates.begin(), kRates.end(), rate) == kRates.end()) return reply(echo, "02");
  if (rate == bit_rate_) return reply(echo, "03");
  bit_rate_ = rate;
  reply(echo, "00");
}

// SCIP 2.0, 8.8: CR sets the motor speed, and "UTM-30LX is not compatible to this command": a
// well-formed request is answered 04 (incompatible), a malformed one 01 or 02 as for any sensor.
void SimHokuyo::handle_cr(std::string_view echo, std::string_view cmd) {
  std::uint32_t level = 0;
  if (!parse_digits(cmd.substr(2, 2), level)) return reply(echo, "01");
  if (level > 10 && level != 99) return reply(echo, "02");
  reply(echo, "04");
}

void SimHokuyo::handle_ii(std::string_view echo, double now_s) {
  const char* mesm = "000 Idle";
  switch (state_) {
    case DeviceState::kBooting:
      mesm = "001 Booting";
      break;
    case DeviceState::kStreaming:
      mesm = "004 Multi_scan";
      break;
    case DeviceState::kTimeAdjust:
      mesm = "005 Time_adjust";
      break;
    default:
      mesm = laser_on_ ? "003 Single_scan" : "000 Idle";
      break;
  }
  reply_begin(echo, "00");
  scip::append_parameter(output_, "MODL", params_.model);
  scip::append_parameter(output_, "LASR", laser_on_ ? "ON" : "OFF");
  scip::append_parameter(output_, "SCSP", fmt::format("{}", params_.scan_rpm));
  scip::append_parameter(output_, "MESM", mesm);
  scip::append_parameter(output_, "SBPS", params_.link);
  scip::append_parameter(output_, "TIME", fmt::format("{:06x}", timer_ms(now_s)));
  scip::append_parameter(output_, "STAT", "Stable 000 no error.");
  output_.push_back('\n');
}

void SimHokuyo::handle_rb(std::string_view echo, double now_s) {
  if (now_s - last_rb_s_ > params_.rb_window_s) {
    last_rb_s_ = now_s;
    return reply(echo, "01");
  }
  reply(echo, "00");
  reboot(now_s);
}

void SimHokuyo::handle_tm(std::string_view echo, std::string_view cmd, double now_s) {
  if (auto s = length_status(cmd, 3); !s.empty()) return reply(echo, s);
  const bool in_tm = state_ == DeviceState::kTimeAdjust;
  switch (cmd[2]) {
    case '0':
      if (in_tm) return reply(echo, "02");
      if (state_ != DeviceState::kIdle) return reply(echo, "10");
      state_ = DeviceState::kTimeAdjust;
      return reply(echo, "00");
    case '1': {
      if (!in_tm) return reply(echo, "04");
      reply_begin(echo, "00");
      std::string t;
      scip::append_encoded(t, timer_ms(now_s), 4);
      scip::append_line(output_, t);
      output_.push_back('\n');
      return;
    }
    case '2':
      if (!in_tm) return reply(echo, "03");
      state_ = DeviceState::kIdle;
      return reply(echo, "00");
    default:
      return reply(echo, "01");
  }
}

namespace {

// Start, end and cluster of MD/MS/ME/GD/GS/GE: the SCIP status of the first bad one, or "".
std::string_view parse_range(std::string_view cmd, const LidarGeometry& g, std::uint32_t& start,
                             std::uint32_t& end, std::uint32_t& cluster) {
  if (!parse_digits(cmd.substr(2, 4), start) || start < g.amin || start > g.amax) return "01";
  if (!parse_digits(cmd.substr(6, 4), end)) return "02";
  if (!parse_digits(cmd.substr(10, 2), cluster)) return "03";
  if (end > g.amax) return "04";
  if (end < start) return "05";
  if (cluster == 0) cluster = 1;
  return "";
}

}  // namespace

void SimHokuyo::handle_measurement(std::string_view echo, std::string_view cmd,
                                   std::string_view tag, double now_s) {
  if (auto s = length_status(cmd, 15); !s.empty()) return reply(echo, s);
  if (state_ == DeviceState::kTimeAdjust) return reply(echo, "10");
  std::uint32_t start = 0, end = 0, cluster = 1, interval = 0, scans = 0;
  if (auto s = parse_range(cmd, params_.geometry, start, end, cluster); !s.empty()) {
    return reply(echo, s);
  }
  if (!parse_digits(cmd.substr(12, 1), interval)) return reply(echo, "06");
  if (!parse_digits(cmd.substr(13, 2), scans)) return reply(echo, "07");

  Measurement& m = measurement_;
  m.intensity = cmd[1] == 'E';
  m.multi_echo = cmd[0] == 'N';
  m.chars = cmd[1] == 'S' ? 2 : 3;
  m.start = static_cast<std::uint16_t>(start);
  m.end = static_cast<std::uint16_t>(end);
  m.cluster = static_cast<std::uint16_t>(cluster);
  m.interval = interval;
  m.scans = scans;
  m.remaining = scans;
  m.echo_head.assign(cmd.substr(0, 13));
  m.tag.assign(tag);
  // The first revolution that starts after the command.
  const double since = (now_s - motor_epoch_s_) * (1.0 + params_.drift_ppm * 1e-6);
  const auto k =
      static_cast<std::uint64_t>(std::max(0.0, std::ceil(since / params_.geometry.scan_period_s)));
  m.first_revolution = std::max(k, next_revolution_);
  laser_on_ = true;
  state_ = DeviceState::kStreaming;
  reply(echo, "00");
}

void SimHokuyo::handle_single(std::string_view echo, std::string_view cmd, double now_s) {
  if (auto s = length_status(cmd, 12); !s.empty()) return reply(echo, s);
  std::uint32_t start = 0, end = 0, cluster = 1;
  if (auto s = parse_range(cmd, params_.geometry, start, end, cluster); !s.empty()) {
    return reply(echo, s);
  }
  if (state_ != DeviceState::kIdle || !laser_on_) return reply(echo, "10");
  Single& s = single_;
  s.pending = true;
  s.chars = cmd[1] == 'S' ? 2 : 3;
  s.intensity = cmd[1] == 'E';   // GE: range and intensity, as ME is to MD
  s.multi_echo = cmd[0] == 'H';  // HD/HE: every echo, as ND/NE
  s.start = static_cast<std::uint16_t>(start);
  s.end = static_cast<std::uint16_t>(end);
  s.cluster = static_cast<std::uint16_t>(cluster);
  const double since = (now_s - motor_epoch_s_) * (1.0 + params_.drift_ppm * 1e-6);
  s.revolution = std::max(
      next_revolution_,
      static_cast<std::uint64_t>(std::max(0.0, std::ceil(since / params_.geometry.scan_period_s))));
  s.echo.assign(echo);
}

void SimHokuyo::stop_measurement() {
  if (state_ == DeviceState::kStreaming) state_ = DeviceState::kIdle;
  single_.pending = false;
}

// --- scans --------------------------------------------------------------------------------------

void SimHokuyo::append_scan_data(const hokuyo::Scan& scan, bool intensity, bool multi_echo,
                                 int chars, std::uint16_t start, std::uint16_t end,
                                 std::uint16_t cluster, std::string& encoded) const {
  const LidarGeometry& g = params_.geometry;
  const auto dmin = static_cast<std::uint32_t>(std::lround(g.dmin_m * 1000.0));
  const auto dmax = static_cast<std::uint32_t>(std::lround(g.dmax_m * 1000.0));
  const std::uint32_t limit = chars == 2 ? 4095u : dmax;
  // A range as the sensor reports it: millimetres, held to what the format and the sensor allow.
  const auto to_mm = [&](float r) {
    return static_cast<std::uint32_t>(std::clamp<long>(
        std::lround(r * 1000.0f), static_cast<long>(dmin), static_cast<long>(limit)));
  };
  for (std::uint32_t first = start; first <= end; first += cluster) {
    const std::uint32_t last = std::min<std::uint32_t>(end, first + cluster - 1u);
    // A cluster reports its nearest valid step, or the first step's error code.
    std::uint32_t value = 0;
    float level = 0.0f;
    bool found = false;
    std::size_t chosen = 0;
    for (std::uint32_t step = first; step <= last; ++step) {
      const std::size_t i = step - scan.first_step;
      if (i >= scan.count || !scan.valid(i)) continue;
      const std::uint32_t mm = to_mm(scan.ranges_m[i]);
      if (!found || mm < value) {
        value = mm;
        level = scan.intensities[i];
        found = true;
        chosen = i;
      }
    }
    if (!found) {
      const std::size_t i = first - scan.first_step;
      value = i < scan.count ? code_value(scan.codes[i]) : code_value(hokuyo::RangeCode::kOther);
    }
    scip::append_encoded(encoded, value, chars);
    if (intensity) {
      scip::append_encoded(encoded, static_cast<std::uint32_t>(std::clamp(level, 0.0f, 262143.0f)),
                           3);
    }
    if (!multi_echo || !found) continue;
    // ND/NE/HD/HE: the later echoes of the chosen step, each after an '&' (urg_library's
    // reading of the format). The scan holds no intensity for them: 0 is sent.
    for (std::size_t e = 0; e + 1 < scan.echoes && e < scan.extra_echoes_m[chosen].size(); ++e) {
      const float r = scan.extra_echoes_m[chosen][e];
      if (!std::isfinite(r)) break;
      encoded.push_back('&');
      scip::append_encoded(encoded, to_mm(r), chars);
      if (intensity) scip::append_encoded(encoded, 0, 3);
    }
  }
}

void SimHokuyo::emit_frame(const std::string& frame) {
  if (output_.size() + frame.size() > params_.max_output_bytes) return;  // client not reading
  const std::size_t at = output_.size();
  output_.append(frame);
  if (corrupt_scans_ > 0) {
    --corrupt_scans_;
    // The first data line's checksum: the character before the fourth LF of the frame.
    std::size_t pos = at;
    for (int lf = 0; lf < 4 && pos != std::string::npos; ++lf)
      pos = output_.find('\n', pos + (lf ? 1 : 0));
    if (pos != std::string::npos && pos > at) {
      char& c = output_[pos - 1];
      c = static_cast<char>(((c - 0x30 + 1) & 0x3f) + 0x30);
    }
  }
  if (drop_bytes_ > 0) {
    const std::size_t n = std::min<std::size_t>(drop_bytes_, frame.size() / 2);
    output_.erase(at + frame.size() / 4, n);
    drop_bytes_ = 0;
  }
}

void SimHokuyo::complete_revolution(std::uint64_t k) {
  const double start_s = revolution_start_s(k);
  const bool stream_due = state_ == DeviceState::kStreaming && k >= measurement_.first_revolution &&
                          (k - measurement_.first_revolution) % (measurement_.interval + 1u) == 0;
  const bool single_due = single_.pending && k >= single_.revolution;
  if (!stream_due && !single_due) return;
  if (start_s < stall_until_s_) return;  // hung: the revolution is lost

  source_(start_s, k, scan_);
  scan_.stamp_s = start_s + scan_.first_step * scan_.time_increment_s;
  scan_.sensor_timestamp_ms = timer_ms(start_s);
  scan_.scan_counter = k;

  std::string frame;
  frame.reserve(8 * 1024);
  std::string stamp;
  scip::append_encoded(stamp, scan_.sensor_timestamp_ms, 4);
  std::string encoded;
  encoded.reserve(6 * hokuyo::kMaxSteps);
  if (single_due) {
    frame.append(single_.echo);
    frame.push_back('\n');
    scip::append_line(frame, "00");
    scip::append_line(frame, stamp);
    append_scan_data(scan_, single_.intensity, single_.multi_echo, single_.chars, single_.start,
                     single_.end, single_.cluster, encoded);
    scip::append_data_block(frame, encoded);
    frame.push_back('\n');
    single_.pending = false;
    emit_frame(frame);
    frame.clear();
    encoded.clear();
  }
  if (stream_due) {
    Measurement& m = measurement_;
    if (m.scans > 0) --m.remaining;
    frame.append(m.echo_head);
    frame.append(fmt::format("{:02}", m.remaining));
    frame.append(m.tag);
    frame.push_back('\n');
    scip::append_line(frame, "99");
    scip::append_line(frame, stamp);
    append_scan_data(scan_, m.intensity, m.multi_echo, m.chars, m.start, m.end, m.cluster, encoded);
    scip::append_data_block(frame, encoded);
    frame.push_back('\n');
    emit_frame(frame);
    if (m.scans > 0 && m.remaining == 0) state_ = DeviceState::kIdle;  // the laser stays on
  }
  ++scans_sent_;
  if (observer_) observer_(scan_);
}

std::string SimHokuyo::take_output() {
  std::string out;
  out.swap(output_);
  output_.reserve(64 * 1024);
  return out;
}

// --- connection and faults ----------------------------------------------------------------------

void SimHokuyo::connection_closed(double now_s) {
  step(now_s);
  if (state_ == DeviceState::kStreaming || state_ == DeviceState::kTimeAdjust) {
    state_ = DeviceState::kIdle;
  }
  single_.pending = false;
  if (state_ != DeviceState::kError && state_ != DeviceState::kBooting) laser_on_ = false;
  input_line_.clear();
  output_.clear();
}

bool SimHokuyo::take_disconnect_request() {
  const bool r = disconnect_requested_;
  disconnect_requested_ = false;
  return r;
}

void SimHokuyo::corrupt_checksums(std::uint32_t scans) {
  corrupt_scans_ += scans;
}
void SimHokuyo::drop_bytes(std::uint32_t bytes) {
  drop_bytes_ = bytes;
}
void SimHokuyo::stall(double now_s, double duration_s) {
  stall_until_s_ = now_s + duration_s;
}
void SimHokuyo::disconnect() {
  disconnect_requested_ = true;
}

void SimHokuyo::enter_abnormal() {
  stop_measurement();
  laser_on_ = false;
  state_ = DeviceState::kError;
}

void SimHokuyo::set_boot_time(double seconds) {
  params_.boot_time_s = seconds;
}

void SimHokuyo::reboot(double now_s) {
  ++reboots_;
  single_.pending = false;
  laser_on_ = false;
  state_ = DeviceState::kBooting;
  bit_rate_ = kDefaultBitRate;
  last_rb_s_ = -std::numeric_limits<double>::infinity();
  stall_until_s_ = -std::numeric_limits<double>::infinity();
  reset_timer(now_s, params_.timer_offset_ms);
  boot_end_s_ = now_s + params_.boot_time_s;
  disconnect_requested_ = true;  // a rebooting UTM-30LX-EW drops its TCP connection
  if (params_.boot_time_s <= 0.0) finish_boot();
}

void SimHokuyo::set_timer_near_wrap(double now_s, std::uint32_t ms_before_wrap) {
  reset_timer(now_s, (kTimerMask + 1u) - std::min(ms_before_wrap, kTimerMask));
}

}  // namespace forklift::sim
