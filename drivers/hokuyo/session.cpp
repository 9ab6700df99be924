#include "hokuyo/session.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <numbers>
#include <thread>

namespace forklift::hokuyo {

using scip::Command;
using scip::Event;
using scip::Status;

const char* to_string(SessionState state) {
  switch (state) {
    case SessionState::kDisconnected:
      return "disconnected";
    case SessionState::kStopping:
      return "stopping";
    case SessionState::kReadingVersion:
      return "reading-version";
    case SessionState::kReadingParameters:
      return "reading-parameters";
    case SessionState::kReadingStatus:
      return "reading-status";
    case SessionState::kTimeSync:
      return "time-sync";
    case SessionState::kStarting:
      return "starting";
    case SessionState::kStreaming:
      return "streaming";
    case SessionState::kReady:
      return "ready";
    case SessionState::kRebooting:
      return "rebooting";
  }
  return "unknown";
}

namespace {

bool parse_u32(std::string_view text, std::uint32_t& out) {
  const auto* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return ec == std::errc{} && ptr == end && !text.empty();
}

const std::string* find_value(const std::vector<std::pair<std::string, std::string>>& lines,
                              std::string_view key) {
  for (const auto& [k, v] : lines) {
    if (k == key) return &v;
  }
  return nullptr;
}

}  // namespace

Session::Session(SessionConfig config, StreamFactory factory, ScanSink& sink)
    : config_(config),
      factory_(std::move(factory)),
      sink_(sink),
      scratch_(std::make_unique<Scan>()),
      time_sync_(config.min_drift_span_s),
      stream_command_(config.mode == ScanMode::kRangeIntensity ? Command::kME : Command::kMD),
      backoff_s_(config.backoff_initial_s),
      resync_interval_s_(config.first_resync_s) {
  collecting_.reserve(16);
}

Session::~Session() {
  if (stream_) stream_->close();
}

void Session::step(double now_s) {
  if (!stream_) {
    if (state_ == SessionState::kDisconnected && now_s >= next_connect_s_) connect(now_s);
    if (!stream_) return;
  }
  std::size_t budget = std::size_t{1} << 16;  // bounds one step's work when the sensor floods
  while (budget > 0) {
    const Result<std::size_t> r = stream_->read(rx_);
    if (!r) {
      lose_connection(now_s);
      return;
    }
    const std::size_t n = *r;
    if (n == 0) break;
    for (std::size_t i = 0; i < n; ++i) {
      const Event event = decoder_.feed(rx_[i]);
      if (event != Event::kNone) handle(event, now_s);
      if (!stream_) return;
    }
    budget -= std::min(n, budget);
  }
  check_timers(now_s);
  if (stream_) flush_tx();
}

void Session::wait_for_input(double max_s) {
  if (stream_) {
    (void)stream_->wait_readable(max_s);
  } else {
    std::this_thread::sleep_for(std::chrono::duration<double>(max_s));
  }
}

void Session::connect(double now) {
  Result<std::unique_ptr<hal::ByteStream>> opened = factory_();
  if (!opened) {
    connect_failed_ = true;
    last_connect_error_ = opened.error().code;
    next_connect_s_ = now + backoff_s_;
    backoff_s_ = std::min(backoff_s_ * 2.0, config_.backoff_max_s);
    return;
  }
  stream_ = std::move(opened).value();
  connect_failed_ = false;
  if (ever_connected_) ++reconnects_;
  ever_connected_ = true;
  decoder_.reset();
  tx_len_ = 0;
  stop_attempts_ = 0;
  // Whatever the sensor was doing (streaming for a previous client, time-adjust mode), QT stops
  // it; everything that arrives before the QT reply is drained by the decoder.
  begin_stop(now, true);
}

void Session::lose_connection(double now) {
  if (stream_) stream_->close();
  stream_.reset();
  state_ = SessionState::kDisconnected;
  pending_.active = false;
  streaming_tag_valid_ = false;
  reply_kind_ = ReplyKind::kIgnore;
  decoder_.reset();
  tx_len_ = 0;
  read_info_ = true;
  next_connect_s_ = now + backoff_s_;
  backoff_s_ = std::min(backoff_s_ * 2.0, config_.backoff_max_s);
}

void Session::send(Command command, int time_mode, double now, int attempts) {
  Pending p;
  p.active = true;
  p.command = command;
  p.time_mode = time_mode;
  p.attempts = attempts;
  p.sent_s = now;
  p.deadline_s = now + config_.reply_timeout_s;
  // Unique string characters per request: a late reply to an earlier request cannot be taken
  // for the answer to this one.
  const std::uint32_t n = next_tag_++ % 10000U;
  p.tag = {'F', static_cast<char>('0' + n / 1000), static_cast<char>('0' + n / 100 % 10),
           static_cast<char>('0' + n / 10 % 10), static_cast<char>('0' + n % 10)};
  p.tag_len = 5;
  Result<scip::CommandLine> line = Error{ErrorCode::kInvalidArgument};
  if (command == Command::kTM) {
    line = scip::encode_time(time_mode, p.tag_view());
  } else if (scip::data_format(command).range_chars != 0) {
    line = scip::encode_scan(stream_request(), p.tag_view());
    stream_tag_ = p.tag;
    stream_tag_len_ = p.tag_len;
    streaming_tag_valid_ = true;
  } else {
    line = scip::encode_simple(command, p.tag_view());
  }
  pending_ = p;
  if (!line) return;  // cannot happen for the commands above; the timeout would resend
  const auto bytes = line->bytes();
  if (tx_len_ + bytes.size() <= tx_.size()) {
    std::copy(bytes.begin(), bytes.end(), tx_.begin() + static_cast<std::ptrdiff_t>(tx_len_));
    tx_len_ += bytes.size();
  }
  flush_tx();
}

void Session::resend(double now) {
  ++timeouts_;
  if (pending_.attempts >= config_.retries) {
    lose_connection(now);
    return;
  }
  send(pending_.command, pending_.time_mode, now, pending_.attempts + 1);
}

void Session::flush_tx() {
  if (!stream_ || tx_len_ == 0) return;
  const Result<std::size_t> r = stream_->write({tx_.data(), tx_len_});
  if (!r) {
    // Without a time the backoff starts from the last step; the next step reconnects.
    lose_connection(pending_.sent_s);
    return;
  }
  const std::size_t n = *r;
  std::copy(tx_.begin() + static_cast<std::ptrdiff_t>(n),
            tx_.begin() + static_cast<std::ptrdiff_t>(tx_len_), tx_.begin());
  tx_len_ -= n;
}

void Session::begin_stop(double now, bool read_info) {
  read_info_ = read_info;
  state_ = SessionState::kStopping;
  send(Command::kQT, -1, now);
}

void Session::begin_time_sync(double now) {
  state_ = SessionState::kTimeSync;
  sync_done_ = 0;
  send(Command::kTM, 0, now);
}

void Session::begin_stream(double now) {
  state_ = SessionState::kStarting;
  send(stream_command_, -1, now);
}

void Session::begin_reboot(double now) {
  reboot_requested_ = false;
  streaming_tag_valid_ = false;
  state_ = SessionState::kRebooting;
  send(Command::kRB, -1, now);
}

scip::ScanRequest Session::stream_request() const {
  scip::ScanRequest r;
  r.command = stream_command_;
  r.start_step =
      static_cast<std::uint16_t>(config_.start_step < 0 ? info_.amin : config_.start_step);
  r.end_step = static_cast<std::uint16_t>(config_.end_step < 0 ? info_.amax : config_.end_step);
  r.cluster = config_.cluster;
  r.interval = 0;
  r.scans = 0;
  return r;
}

void Session::handle(Event event, double now) {
  switch (event) {
    case Event::kEcho: {
      const scip::Echo& echo = decoder_.echo();
      reply_kind_ = ReplyKind::kIgnore;
      decoder_.set_scan_target(nullptr);
      if (streaming_tag_valid_ && echo.command == stream_command_ &&
          echo.tag == std::string_view(stream_tag_.data(), stream_tag_len_)) {
        reply_kind_ = ReplyKind::kStream;
        if (current_ == nullptr) current_ = sink_.acquire();
        if (current_ == nullptr) current_ = scratch_.get();
        decoder_.set_scan_target(current_);
      } else if (pending_.active && echo.command == pending_.command &&
                 echo.tag == pending_.tag_view() &&
                 (echo.command != Command::kTM || echo.time_mode == pending_.time_mode)) {
        reply_kind_ = ReplyKind::kPending;
        collecting_.clear();
        have_tm1_ = false;
      } else if (state_ != SessionState::kStopping) {
        // Not what we asked for: skip the whole reply (the decoder keeps framing).
        ++wrong_echoes_;
      }
      break;
    }
    case Event::kStatus: {
      const Status status = decoder_.status();
      if (status == Status::kAbnormalState && state_ != SessionState::kRebooting) {
        reboot_requested_ = true;
      }
      if (reply_kind_ != ReplyKind::kIgnore && !scip::is_success(status) &&
          status != Status::kRebootPending) {
        ++status_errors_;
        last_error_status_ = status;
      }
      break;
    }
    case Event::kParameter:
      if (reply_kind_ == ReplyKind::kPending) {
        collecting_.emplace_back(decoder_.key(), decoder_.value());
      }
      break;
    case Event::kTimestamp:
      if (reply_kind_ == ReplyKind::kPending && pending_.command == Command::kTM) {
        tm1_raw_ = decoder_.timestamp();
        have_tm1_ = true;
      }
      break;
    case Event::kScan:
      if (reply_kind_ == ReplyKind::kStream) on_scan(now);
      break;
    case Event::kScanDropped:
      if (reply_kind_ == ReplyKind::kStream) last_data_s_ = now;  // alive, just broken
      if (reboot_requested_) begin_reboot(now);
      break;
    case Event::kReplyEnd:
      if (reply_kind_ == ReplyKind::kPending ||
          (reply_kind_ == ReplyKind::kStream && pending_.active &&
           pending_.command == stream_command_)) {
        on_reply(now);
      } else if (reboot_requested_) {
        begin_reboot(now);
      }
      break;
    case Event::kNone:
      break;
  }
}

void Session::on_reply(double now) {
  const Status status = decoder_.status();
  if (reboot_requested_ && state_ != SessionState::kRebooting) {
    begin_reboot(now);
    return;
  }
  if (!decoder_.reply_intact()) {
    resend(now);
    return;
  }
  const Pending done = pending_;
  pending_.active = false;
  switch (state_) {
    case SessionState::kStopping:
      if (!scip::is_success(status)) {
        resend(now);
        return;
      }
      streaming_tag_valid_ = false;
      if (read_info_) {
        state_ = SessionState::kReadingVersion;
        send(Command::kVV, -1, now);
      } else {
        begin_time_sync(now);
      }
      return;
    case SessionState::kReadingVersion:
      if (status != Status::kOk) {
        resend(now);
        return;
      }
      take_version();
      state_ = SessionState::kReadingParameters;
      send(Command::kPP, -1, now);
      return;
    case SessionState::kReadingParameters:
      if (status != Status::kOk || !apply_parameters()) {
        resend(now);
        return;
      }
      state_ = SessionState::kReadingStatus;
      send(Command::kII, -1, now);
      return;
    case SessionState::kReadingStatus:
      if (status != Status::kOk) {
        resend(now);
        return;
      }
      info_.status = collecting_;
      info_complete_ = true;
      if (!config_.stream) {
        state_ = SessionState::kReady;
        backoff_s_ = config_.backoff_initial_s;
        return;
      }
      begin_time_sync(now);
      return;
    case SessionState::kTimeSync:
      if (done.time_mode == 0) {
        if (!scip::is_success(status)) {
          // TM0 is refused while the sensor boots or still streams: another QT usually cures it.
          if (++stop_attempts_ > config_.retries) {
            lose_connection(now);
          } else {
            begin_stop(now, read_info_);
          }
          return;
        }
        send(Command::kTM, 1, now);
      } else if (done.time_mode == 1) {
        if (status != Status::kOk || !have_tm1_) {
          resend(now);
          return;
        }
        if (!time_sync_.add(tm1_raw_, done.sent_s, now)) {
          // The timer jumped (the sensor rebooted or was reset): start the fit afresh.
          time_sync_.reset();
          (void)time_sync_.add(tm1_raw_, done.sent_s, now);
        }
        if (++sync_done_ < config_.sync_exchanges) {
          send(Command::kTM, 1, now);
        } else {
          send(Command::kTM, 2, now);
        }
      } else {
        if (!scip::is_success(status)) {
          resend(now);
          return;
        }
        ++syncs_;
        next_sync_s_ = now + resync_interval_s_;
        resync_interval_s_ = std::min(resync_interval_s_ * 2.0, config_.max_resync_s);
        begin_stream(now);
      }
      return;
    case SessionState::kStarting:
      if (status != Status::kOk && status != Status::kScanData) {
        resend(now);
        return;
      }
      state_ = SessionState::kStreaming;
      last_data_s_ = now;
      stop_attempts_ = 0;
      backoff_s_ = config_.backoff_initial_s;
      return;
    case SessionState::kRebooting:
      if (status == Status::kRebootPending) {
        send(Command::kRB, -1, now);  // the second RB, within the sensor's 1 s window
      } else if (status == Status::kOk) {
        // Reboot accepted: the sensor drops off; come back when it has booted.
        if (stream_) stream_->close();
        stream_.reset();
        state_ = SessionState::kDisconnected;
        decoder_.reset();
        tx_len_ = 0;
        time_sync_.reset();
        read_info_ = true;
        next_connect_s_ = now + config_.reboot_wait_s;
      } else {
        resend(now);
      }
      return;
    default:
      return;
  }
}

void Session::on_scan(double now) {
  Scan& s = *current_;
  const scip::Echo& echo = decoder_.echo();
  const double step_dt = info_.step_time_s();
  const double cluster =
      echo.request.cluster == 0 ? 1.0 : static_cast<double>(echo.request.cluster);
  const double rad_per_step = 2.0 * std::numbers::pi / static_cast<double>(info_.ares);
  // The timestamp is the sensor timer at step 0; map it through the clock fit (not arrival time).
  const double step0 = time_sync_.host_time_of(s.sensor_timestamp_ms, now).value_or(now);
  s.sensor_id = config_.sensor_id;
  s.scan_counter = published_;
  s.stamp_s = step0 + static_cast<double>(s.first_step) * step_dt;
  s.publish_s = now;
  s.time_increment_s = cluster * step_dt;
  s.angle_min_rad =
      (static_cast<double>(s.first_step) - static_cast<double>(info_.afrt)) * rad_per_step;
  s.angle_increment_rad = cluster * rad_per_step;
  s.range_min_m = info_.dmin_mm * 0.001;
  s.range_max_m = info_.dmax_mm * 0.001;
  if (state_ == SessionState::kStarting) {
    // The acknowledgement was lost but scans flow: that is as good.
    state_ = SessionState::kStreaming;
    pending_.active = false;
    backoff_s_ = config_.backoff_initial_s;
  }
  last_data_s_ = now;
  last_scan_s_ = now;
  stalled_ = false;
  if (current_ == scratch_.get()) {
    ++sink_full_;  // the consumer holds every buffer: this scan is lost
  } else {
    ++published_;
    s.errors = counters();
    sink_.publish(s);
  }
  current_ = nullptr;
}

void Session::check_timers(double now) {
  if (!stream_) return;
  if (pending_.active && now >= pending_.deadline_s) {
    resend(now);
    return;
  }
  if (state_ != SessionState::kStreaming) return;
  if (!stalled_ && now - last_data_s_ > config_.stall_periods * info_.scan_period_s()) {
    stalled_ = true;
    ++timeouts_;
    begin_stop(now, false);
    return;
  }
  if (now >= next_sync_s_) begin_stop(now, false);
}

void Session::take_version() {
  info_.version = collecting_;
  const auto get = [&](std::string_view key) {
    const std::string* v = find_value(collecting_, key);
    return v != nullptr ? *v : std::string{};
  };
  info_.vendor = get("VEND");
  info_.product = get("PROD");
  info_.firmware = get("FIRM");
  info_.protocol = get("PROT");
  info_.serial = get("SERI");
}

bool Session::apply_parameters() {
  SensorInfo next = info_;
  const std::pair<std::string_view, std::uint32_t*> numeric[] = {
      {"DMIN", &next.dmin_mm},  {"DMAX", &next.dmax_mm}, {"ARES", &next.ares},
      {"AMIN", &next.amin},     {"AMAX", &next.amax},    {"AFRT", &next.afrt},
      {"SCAN", &next.scan_rpm},
  };
  for (const auto& [key, field] : numeric) {
    const std::string* v = find_value(collecting_, key);
    if (v == nullptr || !parse_u32(*v, *field)) return false;
  }
  if (next.ares == 0 || next.scan_rpm == 0 || next.amax < next.amin || next.amax >= 10000) {
    return false;
  }
  if (const std::string* model = find_value(collecting_, "MODL")) next.model = *model;
  next.parameters = collecting_;
  info_ = std::move(next);
  decoder_.set_range_limits(info_.dmin_mm, info_.dmax_mm);
  return true;
}

ScanErrorCounters Session::counters() const {
  const scip::DecoderCounters& d = decoder_.counters();
  ScanErrorCounters c;
  c.checksum = d.checksum_errors;
  c.malformed = d.malformed + wrong_echoes_;
  c.dropped = d.scans_dropped + sink_full_;
  c.resyncs = d.garbage_lines;
  c.timeouts = timeouts_;
  c.reconnects = reconnects_;
  c.status_errors = status_errors_;
  return c;
}

SessionStatus Session::status() const {
  SessionStatus s;
  s.state = state_;
  s.connected = stream_ != nullptr;
  s.stalled = stalled_;
  s.scans_published = published_;
  s.last_scan_s = last_scan_s_;
  s.errors = counters();
  s.clock = time_sync_.estimate();
  s.sync_samples = time_sync_.size();
  s.syncs = syncs_;
  s.last_error_status = last_error_status_;
  s.connect_failed = connect_failed_;
  s.last_connect_error = last_connect_error_;
  return s;
}

}  // namespace forklift::hokuyo
