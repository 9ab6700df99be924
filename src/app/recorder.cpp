#include "app/recorder.hpp"

#include <fmt/format.h>
#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "record/frame_file.hpp"
#include "record/scan_codec.hpp"
#include "record/segment_writer.hpp"

namespace forklift::app {

namespace {

std::span<const std::uint8_t> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

}  // namespace

// The rings are large (a scan record is tens of kilobytes): allocated once, at construction.
struct Recorder::Rings {
  hal::SpscRing<CycleRecord, 256> cycles;
  hal::SpscRing<MissionCall, 32> calls;
  hal::SpscRing<Command, 64> commands;
  hal::SpscRing<ScanRecord, kScanRing> scans;
  hal::SpscRing<CanRecord, 2048> can;
};

std::string candump_line(const hal::CanFrame& frame, double stamp_s, const char* interface) {
  std::string data;
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (std::size_t i = 0; i < frame.len && i < frame.data.size(); ++i) {
    data += kHex[frame.data[i] >> 4];
    data += kHex[frame.data[i] & 0xF];
  }
  if (frame.extended) {
    return fmt::format("({:017.6f}) {} {:08X}#{}", stamp_s, interface, frame.id, data);
  }
  return fmt::format("({:017.6f}) {} {:03X}#{}", stamp_s, interface, frame.id, data);
}

RecordingStart recording_start(const Config& config, const ControlLoopParams& params,
                               const std::string& source) {
  RecordingStart start;
  start.source = source;
  start.config_path = config.path;
  if (!config.path.empty()) {
    std::ifstream in(config.path);
    if (!in) {
      throw std::runtime_error("cannot read " + config.path + " for the recording");
    }
    std::ostringstream text;
    text << in.rdbuf();
    start.config_text = text.str();
  }
  start.initial_pose = params.initial_pose;
  start.mounts = params.mounts;
  start.controller = mission::to_string(params.mission.controller);
  return start;
}

Recorder::Recorder(const std::string& dir, const RecordingStart& start,
                   const RecorderLimits& limits)
    : dir_(dir),
      rings_(std::make_unique<Rings>()),
      sync_interval_s_(limits.sync_interval_s),
      scan_in_(std::make_unique<ScanRecord>()),
      scan_out_(std::make_unique<ScanRecord>()),
      cycle_out_(std::make_unique<CycleRecord>()) {
  if (::mkdir(dir.c_str(), 0750) != 0 && errno != EEXIST) {
    throw std::runtime_error("cannot create the recording directory " + dir + ": " +
                             std::strerror(errno));
  }
  RecordingStart first = start;
  if (first.run == 0) {
    timespec now{};
    ::clock_gettime(CLOCK_REALTIME, &now);
    first.run = static_cast<std::uint64_t>(now.tv_sec) * 1'000'000'000ULL +
                static_cast<std::uint64_t>(now.tv_nsec);
  }
  run_ = first.run;
  // Every loop file starts with the start line: each one says which run it belongs to.
  const std::string start_line = start_to_json(first).dump() + "\n";
  scans_ = std::make_unique<record::SegmentWriter>(dir, "scans", ".bin", record::kScanFileMagic,
                                                   limits.segment_bytes, limits.total_bytes);
  can_ = std::make_unique<record::SegmentWriter>(dir, "can", ".log", "", limits.segment_bytes,
                                                 limits.total_bytes);
  loop_ = std::make_unique<record::SegmentWriter>(dir, "loop", ".jsonl", start_line,
                                                  limits.segment_bytes, limits.total_bytes);
  cycles_out_.reserve(256);  // the tick ring's size: one pass takes at most that many
  buffer_.reserve(std::size_t{64} * 1024);
  frame_.reserve(std::size_t{64} * 1024);
}

Recorder::~Recorder() {
  stop();
}

void Recorder::start() {
  stop_.store(false);
  thread_ = std::thread([this] { write_loop(); });
}

void Recorder::stop() {
  stop_.store(true);
  if (thread_.joinable()) {
    thread_.join();
  }
  write_pending();
  sync_all();
}

void Recorder::drain() {
  write_pending();
}

void Recorder::write_loop() {
  auto next_sync = std::chrono::steady_clock::now();
  const auto interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(sync_interval_s_));
  while (!stop_.load()) {
    write_pending();
    if (std::chrono::steady_clock::now() >= next_sync) {
      sync_all();
      next_sync += interval;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

void Recorder::cycle(const CycleRecord& record) {
  // Copy-assigning Eigen members is not noexcept; a moved temporary is.
  (void)rings_->cycles.try_push(CycleRecord(record));
}

void Recorder::mission_call(const MissionCall& call) {
  (void)rings_->calls.try_push(MissionCall(call));
}

void Recorder::operator_command(std::uint64_t cycle, double now_s,
                                const control::OperatorCommand& command) {
  (void)rings_->commands.try_push(Command{cycle, now_s, command});
}

void Recorder::scan(std::size_t slot, const hokuyo::Scan& scan,
                    const perception::PerceptionRequest& request,
                    const perception::PerceptionEvent& event) {
  // Filled in the producer's own preallocated record (tens of kilobytes: not on a stack), then
  // copied into the ring's slot.
  ScanRecord& r = *scan_in_;
  r.slot = slot;
  r.scan = scan;
  r.request = request;
  r.event = event;
  (void)rings_->scans.try_push(std::move(r));
}

void Recorder::can_frame(const hal::CanFrame& frame, bool /*sent*/, double stamp_s) {
  (void)rings_->can.try_push(CanRecord{frame, stamp_s});
}

void Recorder::write_line(const nlohmann::json& line) {
  text_ = line.dump();
  text_ += '\n';
  if (!loop_->append(bytes_of(text_)).ok()) {
    write_errors_.fetch_add(1);
  }
  bytes_.fetch_add(text_.size());
}

void Recorder::write_pending() {
  // The ticks that are queued now are taken first and written last: every scan, call and command
  // a tick depends on was queued before the tick itself, so it is in the rings by now and goes
  // out ahead of it. Replay reads the file in this order.
  cycles_out_.clear();
  while (cycles_out_.size() < cycles_out_.capacity() && rings_->cycles.try_pop(*cycle_out_)) {
    cycles_out_.push_back(*cycle_out_);
  }
  while (rings_->scans.try_pop(*scan_out_)) {
    const ScanRecord& r = *scan_out_;
    // Each frame: the run (u64), the scan's sequence number in it (u64, both little-endian),
    // then the scan. The loop file's scan line carries the same number: replay pairs them by it,
    // also when rotation has taken a different number of old scans and lines away.
    buffer_.clear();
    const std::uint64_t seq = scan_seq_++;
    for (int b = 0; b < 8; ++b) {
      buffer_.push_back(static_cast<std::uint8_t>(run_ >> (8 * b)));
    }
    for (int b = 0; b < 8; ++b) {
      buffer_.push_back(static_cast<std::uint8_t>(seq >> (8 * b)));
    }
    record::encode_scan(r.slot, r.scan, buffer_);
    frame_.clear();
    record::append_frame(frame_, buffer_);
    if (!scans_->append(frame_).ok()) {
      write_errors_.fetch_add(1);
    }
    bytes_.fetch_add(frame_.size());
    write_line({{"t", "scan"},
                {"seq", seq},
                {"slot", r.slot},
                {"scan", r.scan.scan_counter},
                {"request", request_to_json(r.request)},
                {"event", event_to_json(r.event)}});
    scans_written_.fetch_add(1);
  }
  CanRecord c;
  while (rings_->can.try_pop(c)) {
    text_ = candump_line(c.frame, c.stamp_s, "can0");
    text_ += '\n';
    if (!can_->append(bytes_of(text_)).ok()) {
      write_errors_.fetch_add(1);
    }
    bytes_.fetch_add(text_.size());
    can_written_.fetch_add(1);
  }
  MissionCall call;
  while (rings_->calls.try_pop(call)) {
    write_line(mission_call_to_json(call));
  }
  Command command;
  while (rings_->commands.try_pop(command)) {
    write_line(operator_command_to_json(command.cycle, command.now_s, command.command));
  }
  for (const CycleRecord& r : cycles_out_) {
    write_line(cycle_to_json(r));
    cycles_.fetch_add(1);
    if (!have_last_ || r.safety_state != last_safety_ || r.safety_reason != last_reason_) {
      write_line({{"t", "safety"},
                  {"cycle", r.cycle},
                  {"now_s", r.now_s},
                  {"state", safety::to_string(r.safety_state)},
                  {"reason", safety::to_string(r.safety_reason)}});
      last_safety_ = r.safety_state;
      last_reason_ = r.safety_reason;
      have_last_ = true;
    }
    const mast_sensor::MastSensorSample& ms = r.mast_sensor;
    if (r.mast_sensor_configured && ms.has_reading && ms.reading.stamp_s != last_mast_stamp_s_) {
      write_line({{"t", "mast"},
                  {"cycle", r.cycle},
                  {"stamp_s", ms.reading.stamp_s},
                  {"lift_height_m", ms.reading.lift_height_m},
                  {"tilt_rad", ms.reading.tilt_rad},
                  {"load_pressure_bar", ms.reading.load_pressure_bar},
                  {"load_mass_kg", ms.reading.load_mass_kg},
                  {"status_word", ms.reading.status_word},
                  {"healthy", ms.reading.healthy}});
      last_mast_stamp_s_ = ms.reading.stamp_s;
    }
  }
}

void Recorder::sync_all() {
  for (record::SegmentWriter* w : {scans_.get(), can_.get(), loop_.get()}) {
    if (!w->sync().ok()) {
      write_errors_.fetch_add(1);
    }
  }
}

RecorderStats Recorder::stats() const {
  RecorderStats s;
  s.cycles = cycles_.load();
  s.scans = scans_written_.load();
  s.can_frames = can_written_.load();
  s.dropped = rings_->cycles.dropped() + rings_->calls.dropped() + rings_->commands.dropped() +
              rings_->scans.dropped() + rings_->can.dropped();
  s.write_errors = write_errors_.load();
  s.bytes = bytes_.load();
  return s;
}

nlohmann::json recorder_status_json(const Recorder& recorder) {
  const RecorderStats s = recorder.stats();
  return {{"dir", recorder.dir()}, {"run", recorder.run_id()},      {"cycles", s.cycles},
          {"scans", s.scans},      {"can_frames", s.can_frames},    {"bytes", s.bytes},
          {"dropped", s.dropped},  {"write_errors", s.write_errors}};
}

Result<void> RecordingCanBus::send(const hal::CanFrame& frame) {
  const Result<void> r = inner_.send(frame);
  if (r.ok()) {
    recorder_.can_frame(frame, true, clock_.now());
  }
  return r;
}

Result<std::optional<hal::CanEvent>> RecordingCanBus::receive() {
  Result<std::optional<hal::CanEvent>> r = inner_.receive();
  if (r.ok() && r.value() && r.value()->type == hal::CanEvent::Type::kFrame) {
    const hal::CanFrame& f = r.value()->frame;
    recorder_.can_frame(f, false, f.stamp_s > 0.0 ? f.stamp_s : clock_.now());
  }
  return r;
}

}  // namespace forklift::app
