#include "scripted_device.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hokuyo/scip_codec.hpp"

namespace forklift::hokuyo::testing {

namespace {

std::string encoded(std::uint32_t value, std::size_t width) {
  std::string s(width, '0');
  if (!scip::encode_value(value, {s.data(), s.size()})) s.assign(width, '0');
  return s;
}

std::string param(const std::string& key_value) {
  return key_value + ";" + std::string(1, scip::checksum(key_value));
}

}  // namespace

ScriptedDevice::ScriptedDevice(const hal::Clock& clock, DeviceOptions options)
    : clock_(clock), options_(std::move(options)), rng_(options_.seed) {}

void ScriptedDevice::attach(std::unique_ptr<hal::ByteStream> stream) {
  stream_ = std::move(stream);
  in_.clear();
  out_.clear();
}

void ScriptedDevice::detach() {
  if (stream_) stream_->close();
  stream_.reset();
  in_.clear();
  out_.clear();
}

std::uint32_t ScriptedDevice::timer_at(double host_s) const {
  const double ms = options_.timer_offset_ms + host_s * 1000.0 * (1.0 + options_.drift_ppm * 1e-6);
  const auto whole = static_cast<std::int64_t>(std::floor(ms));
  return static_cast<std::uint32_t>(((whole % (1 << 24)) + (1 << 24)) % (1 << 24));
}

std::uint32_t ScriptedDevice::range_of(std::uint64_t scan, std::size_t step) {
  if (step % 97 == 5) return 1;  // an error code now and then
  return static_cast<std::uint32_t>(500 + (step * 37 + scan * 11) % 29000);
}

std::uint32_t ScriptedDevice::intensity_of(std::uint64_t scan, std::size_t step) {
  return static_cast<std::uint32_t>((step * 13 + scan) % 9000);
}

void ScriptedDevice::step() {
  if (!stream_) return;
  const double now = clock_.now();
  std::uint8_t buf[512];
  for (;;) {
    const Result<std::size_t> r = stream_->read(buf);
    if (!r) {
      detach();
      return;
    }
    if (*r == 0) break;
    for (std::size_t i = 0; i < *r; ++i) {
      const char c = static_cast<char>(buf[i]);
      if (c == '\n' || c == '\r') {
        const std::string line = in_;
        in_.clear();
        if (!line.empty()) on_command(line, now);
        if (!stream_) return;  // the command dropped the link (reboot)
      } else {
        in_.push_back(c);
      }
    }
  }
  if (streaming_ && !silent_) {
    // A scan is sent once its rotation is complete.
    while (now >= next_capture_s_ + options_.scan_period_s) {
      emit_scan(next_capture_s_);
      next_capture_s_ += options_.scan_period_s;
    }
  }
  flush();
}

void ScriptedDevice::flush() {
  if (!stream_ || out_.empty() || silent_) return;
  std::size_t want = out_.size();
  if (options_.trickle_max > 0) {
    want =
        std::min(want, std::uniform_int_distribution<std::size_t>(1, options_.trickle_max)(rng_));
  }
  const Result<std::size_t> r =
      stream_->write({reinterpret_cast<const std::uint8_t*>(out_.data()), want});
  if (!r) {
    detach();
    return;
  }
  out_.erase(0, *r);
}

void ScriptedDevice::put_line(const std::string& text) {
  out_ += text + options_.eol;
}

void ScriptedDevice::put_checked(const std::string& text) {
  put_line(text + std::string(1, scip::checksum(text)));
}

void ScriptedDevice::reply(const std::string& echo, const std::string& status,
                           const std::vector<std::string>& lines) {
  put_line(echo);
  put_checked(status);
  for (const std::string& l : lines) put_line(l);
  put_line("");
}

void ScriptedDevice::on_command(const std::string& line, double now) {
  commands_.push_back(line);
  if (silent_) return;
  const std::string cmd = line.substr(0, 2);
  const std::size_t semi = line.find(';');
  const std::string params =
      line.substr(2, semi == std::string::npos ? std::string::npos : semi - 2);
  const std::string tag = semi == std::string::npos ? "" : line.substr(semi + 1);
  if (abnormal_ && cmd != "RB") {
    reply(line, "0L");
    return;
  }
  if (cmd == "RB") {
    if (now - last_rb_s_ <= 1.0) {
      reply(line, "00");
      flush();
      // Reboot: everything stops, the timer restarts from 0 and the link drops.
      ++reboots_;
      abnormal_ = false;
      streaming_ = false;
      time_adjust_ = false;
      last_rb_s_ = -10.0;
      options_.timer_offset_ms = -now * 1000.0 * (1.0 + options_.drift_ppm * 1e-6);
      detach();
    } else {
      last_rb_s_ = now;
      reply(line, "01");
    }
    return;
  }
  last_rb_s_ = -10.0;
  if (cmd == "QT") {
    streaming_ = false;
    time_adjust_ = false;
    reply(line, "00");
  } else if (cmd == "BM" || cmd == "RS") {
    reply(line, "00");
  } else if (cmd == "VV") {
    std::vector<std::string> lines = {
        param("VEND:Hokuyo Automatic Co.,Ltd."), param("PROD:SOKUIKI Sensor TOP-URG UTM-30LX-EW"),
        param("FIRM:1.2.3(01/Jan./2020)"), param("PROT:SCIP 2.0"), param("SERI:H1234567")};
    if (options_.shuffle_version) {
      std::reverse(lines.begin(), lines.end());
      lines.insert(lines.begin() + 2, param("XTRA:unknown key"));
    }
    reply(line, "00", lines);
  } else if (cmd == "PP") {
    std::vector<std::string> lines = {
        param("MODL:UTM-30LX-EW"), param("DMIN:23"),   param("DMAX:60000"), param("ARES:1440"),
        param("AMIN:0"),           param("AMAX:1080"), param("AFRT:540"),   param("SCAN:2400")};
    if (options_.extra_parameters) lines.insert(lines.begin() + 3, param("NEWK:42"));
    reply(line, "00", lines);
  } else if (cmd == "II") {
    reply(line, "00",
          {param("MODL:UTM-30LX-EW"), param("LASR:ON"), param("SCSP:2400"),
           param("MESM:Measuring by Normal Mode"), param("SBPS:Ethernet 100 [Mbps]"),
           param("TIME:" + encoded(timer_at(now), 4)), param("STAT:Stable 000 no error.")});
  } else if (cmd == "TM") {
    const char mode = params.empty() ? '?' : params[0];
    if (mode == '0') {
      reply(line, time_adjust_ ? "02" : "00");
      time_adjust_ = true;
    } else if (mode == '1') {
      if (!time_adjust_) {
        reply(line, "04");
      } else {
        const std::string ts = encoded(timer_at(now), 4);
        reply(line, "00", {ts + std::string(1, scip::checksum(ts))});
      }
    } else if (mode == '2') {
      reply(line, time_adjust_ ? "00" : "03");
      time_adjust_ = false;
    } else {
      reply(line, "01");
    }
  } else if (cmd == "MD" || cmd == "ME") {
    unsigned start = 0, end = 0, cluster = 0, interval = 0, scans = 0;
    if (params.size() != 13 || std::sscanf(params.c_str(), "%4u%4u%2u%1u%2u", &start, &end,
                                           &cluster, &interval, &scans) != 5) {
      reply(line, "0C");
      return;
    }
    if (end > 1080) {
      reply(line, "04");
      return;
    }
    if (end < start) {
      reply(line, "05");
      return;
    }
    reply(line, "00");
    streaming_ = true;
    time_adjust_ = false;
    stream_command_ = cmd;
    stream_tag_ = tag;
    start_ = start;
    end_ = end;
    cluster_ = cluster == 0 ? 1 : cluster;
    next_capture_s_ = std::ceil(now / options_.scan_period_s) * options_.scan_period_s;
  } else {
    reply(line, "0E");
  }
}

void ScriptedDevice::emit_scan(double capture_s) {
  char head[32];
  std::snprintf(head, sizeof head, "%s%04u%04u%02u000", stream_command_.c_str(), start_, end_,
                cluster_);
  std::string echo = head;
  if (!stream_tag_.empty()) echo += ";" + stream_tag_;
  const std::uint32_t ts = timer_at(capture_s);
  std::string data;
  std::size_t i = 0;
  for (unsigned s = start_; s <= end_; s += cluster_, ++i) {
    data += encoded(range_of(scan_index_, i), 3);
    if (stream_command_ == "ME") data += encoded(intensity_of(scan_index_, i), 3);
  }
  put_line(echo);
  put_checked("99");
  put_checked(encoded(ts, 4));
  const bool corrupt = corrupt_next_;
  corrupt_next_ = false;
  for (std::size_t pos = 0; pos < data.size(); pos += 64) {
    const std::string chunk = data.substr(pos, 64);
    char sum = scip::checksum(chunk);
    if (corrupt && pos == 64 * 3) sum = static_cast<char>(sum == '0' ? '1' : '0');
    put_line(chunk + std::string(1, sum));
  }
  put_line("");
  emitted_.push_back({ts, capture_s, scan_index_});
  ++scan_index_;
}

}  // namespace forklift::hokuyo::testing
