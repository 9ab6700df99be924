// forkliftd --record's pieces one at a time: the JSON lines replay reads back (bit for bit), the
// candump lines can check reads, the recorder's files and its bounded rings, the recording CAN
// bus, and the [record] table.
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "app/config.hpp"
#include "app/recorder.hpp"
#include "app/recording_json.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "record/frame_file.hpp"
#include "record/scan_codec.hpp"
#include "record/segment_writer.hpp"
#include "vehicle/candump_log.hpp"

namespace forklift::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Through the text and back, as the writer and replay do.
json through_text(const json& j) {
  return json::parse(j.dump());
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "recording-test-XXXXXX").string();
    path_ = ::mkdtemp(pattern.data());
  }
  ~TempDir() { fs::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RecordingJson, ATicksInputsComeBackBitForBit) {
  CycleRecord r;
  r.cycle = 4242;
  r.now_s = 42.42 + 1e-13;
  r.late = true;
  r.feedback.wheel.speed_mps = 0.1 + 0.2;  // 0.30000000000000004
  r.feedback.wheel.encoder_ticks = 4'000'000'000U;
  r.feedback.wheel_rx_s = 42.4199999;
  r.feedback.steering.angle_rad = -1.0 / 3.0;
  r.feedback.steering_rx_s = 42.41;
  r.feedback.yaw.yaw_rate_radps = 1e-300;
  r.feedback.yaw_rx_s = 42.415;
  r.feedback.mast.height_m = 1.234567890123;
  r.feedback.mast.tilt_angle_rad = -0.05;
  r.feedback.mast_rx_s = 42.4;
  r.events = 2;
  r.event_slot = {0, 2};
  r.event_scan = {17, 1ULL << 40};
  r.mission_stepped = false;
  r.safety_normal = true;
  r.load_kg = 812.5;
  r.plan_arrived = 7;
  r.calibration_arrived = true;
  const CycleRecord back = cycle_from_json(through_text(cycle_to_json(r)));
  EXPECT_EQ(back.cycle, 4242U);
  EXPECT_TRUE(same_bits(back.now_s, r.now_s));
  EXPECT_TRUE(back.late);
  EXPECT_TRUE(same_bits(back.feedback.wheel.speed_mps, 0.1 + 0.2));
  EXPECT_EQ(back.feedback.wheel.encoder_ticks, 4'000'000'000U);
  EXPECT_TRUE(same_bits(back.feedback.wheel_rx_s, r.feedback.wheel_rx_s));
  EXPECT_TRUE(same_bits(back.feedback.steering.angle_rad, -1.0 / 3.0));
  EXPECT_TRUE(same_bits(back.feedback.yaw.yaw_rate_radps, 1e-300));
  EXPECT_TRUE(same_bits(back.feedback.yaw_rx_s, r.feedback.yaw_rx_s));
  EXPECT_TRUE(same_bits(back.feedback.mast.height_m, r.feedback.mast.height_m));
  EXPECT_TRUE(same_bits(back.feedback.mast.tilt_angle_rad, -0.05));
  ASSERT_EQ(back.events, 2);
  EXPECT_EQ(back.event_slot[1], 2);
  EXPECT_EQ(back.event_scan[1], 1ULL << 40);
  EXPECT_FALSE(back.mission_stepped);
  EXPECT_TRUE(back.safety_normal);
  EXPECT_EQ(back.load_kg, 812.5);
  EXPECT_EQ(back.plan_arrived, 7U);
  EXPECT_TRUE(back.calibration_arrived);
}

TEST(RecordingJson, ATickWithoutAFieldIsRefused) {
  json j = cycle_to_json(CycleRecord{});
  j.erase("feedback");
  EXPECT_THROW((void)cycle_from_json(j), json::exception);
}

TEST(RecordingJson, DecisionsAreTheMissionsOutputsOnly) {
  CycleRecord r;
  r.state = mission::State::kApproach;
  r.mission_setpoint.speed_mps = 0.25;
  r.plan_requested = true;
  r.plan_request.id = 3;
  const json d = decisions_of(cycle_to_json(r));
  EXPECT_EQ(d.at("state"), "approach");
  EXPECT_EQ(d.at("setpoint").at("speed_mps"), 0.25);
  EXPECT_EQ(d.at("plan_request").at("id"), 3);
  // What the supervisor and the truck did is recorded, not replayed: not a decision.
  EXPECT_FALSE(d.contains("safety"));
  EXPECT_FALSE(d.contains("sent"));
  EXPECT_FALSE(d.contains("feedback"));
}

TEST(RecordingJson, ARequestComesBackWithItsGesture) {
  perception::PerceptionRequest r;
  r.generation = 9;
  r.pallet = true;
  r.voi_site = {6.0 + 1e-15, -0.4};
  r.voi_radius_m = 0.7;
  r.has_yaw = true;
  r.yaw_site_rad = M_PI / 7.0;
  r.truck = true;
  r.bed_prior.height_min_m = 1.05;
  r.bed_prior.gesture = perception::Vec2{5.5, 0.25};
  r.vehicle = {1.0 / 3.0, 2.0, -0.1};
  r.mast = {0.3, 0.01};
  const perception::PerceptionRequest b = request_from_json(through_text(request_to_json(r)));
  EXPECT_EQ(b.generation, 9U);
  EXPECT_TRUE(b.pallet && b.has_yaw && b.truck);
  EXPECT_TRUE(same_bits(b.voi_site.x_m, 6.0 + 1e-15));
  EXPECT_TRUE(same_bits(b.yaw_site_rad, M_PI / 7.0));
  EXPECT_TRUE(same_bits(b.vehicle.x_m, 1.0 / 3.0));
  ASSERT_TRUE(b.bed_prior.gesture.has_value());
  EXPECT_EQ(b.bed_prior.gesture->y(), 0.25);
  EXPECT_EQ(b.bed_prior.height_min_m, 1.05);
  EXPECT_EQ(b.mast.tilt_rad, 0.01);
  r.bed_prior.gesture.reset();
  EXPECT_FALSE(request_from_json(request_to_json(r)).bed_prior.gesture.has_value());
}

TEST(RecordingJson, AMissionCallComesBack) {
  MissionCall c;
  c.cycle = 12;
  c.now_s = 0.12;
  c.kind = MissionCall::Kind::kStart;
  c.directive.action = mission::Action::kPlace;
  c.directive.support = mission::Support::kTruck;
  c.directive.voi = {4.5, -1.25};
  c.directive.voi_radius_m = 0.8;
  c.accepted = true;
  const MissionCall b = mission_call_from_json(through_text(mission_call_to_json(c)));
  EXPECT_EQ(b.cycle, 12U);
  EXPECT_EQ(b.kind, MissionCall::Kind::kStart);
  EXPECT_EQ(b.directive.action, mission::Action::kPlace);
  EXPECT_EQ(b.directive.support, mission::Support::kTruck);
  EXPECT_EQ(b.directive.voi.y_m, -1.25);
  EXPECT_EQ(b.directive.voi_radius_m, 0.8);
  EXPECT_TRUE(b.accepted);
  json wrong = mission_call_to_json(c);
  wrong["kind"] = "pause";
  EXPECT_THROW((void)mission_call_from_json(wrong), std::runtime_error);
}

TEST(RecordingCandump, LinesAreCandumpsOwnFormatAndParseBack) {
  hal::CanFrame f;
  f.id = 0x200;
  f.len = 8;
  f.data = {0x01, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF};
  EXPECT_EQ(candump_line(f, 12.5, "can0"), "(0000000012.500000) can0 200#0123456789ABCDEF");
  hal::CanFrame e;
  e.id = 0x18FF1234;
  e.extended = true;
  e.len = 2;
  e.data = {0xFF, 0x00};
  EXPECT_EQ(candump_line(e, 1700000000.000001, "can0"), "(1700000000.000001) can0 18FF1234#FF00");
  const std::optional<hal::CanFrame> back =
      vehicle::parse_candump_line(candump_line(f, 1.0, "can0"));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->id, 0x200U);
  EXPECT_EQ(back->len, 8);
  EXPECT_EQ(back->data, f.data);
  hal::CanFrame empty;
  empty.id = 0x7FF;
  EXPECT_EQ(candump_line(empty, 0.0, "can0"), "(0000000000.000000) can0 7FF#");
}

RecordingStart a_start() {
  RecordingStart s;
  s.source = "unit test";
  s.config_path = "x.toml";
  s.config_text = "[vehicle]\ncan = \"sim:truck\"\n";
  s.controller = "steering-law";
  s.run = 77;
  return s;
}

std::unique_ptr<hokuyo::Scan> a_scan(std::uint64_t counter) {
  auto s = std::make_unique<hokuyo::Scan>();
  s->scan_counter = counter;
  s->stamp_s = 3.25;
  s->count = 1081;
  s->angle_min_rad = -2.35619449;
  s->angle_increment_rad = 0.0043633231;
  for (std::size_t i = 0; i < s->count; ++i) s->ranges_m[i] = 1.0F + 0.001F * static_cast<float>(i);
  s->ranges_m[5] = std::nanf("");
  s->codes[5] = hokuyo::RangeCode::kNoObject;
  return s;
}

TEST(Recorder, WritesTheStartLineTicksAndScansReplayReads) {
  TempDir dir;
  auto scan = a_scan(31);
  {
    Recorder rec(dir.path().string(), a_start());
    CycleRecord tick;
    tick.cycle = 0;
    tick.now_s = 0.01;
    tick.safety_state = safety::State::kNormal;
    perception::PerceptionRequest request;
    request.generation = 2;
    perception::PerceptionEvent event;
    event.slot = 0;
    event.scan_counter = 31;
    rec.scan(0, *scan, request, event);
    rec.cycle(tick);
    tick.cycle = 1;
    rec.cycle(tick);
    rec.drain();
    const RecorderStats s = rec.stats();
    EXPECT_EQ(s.cycles, 2U);
    EXPECT_EQ(s.scans, 1U);
    EXPECT_EQ(s.dropped, 0U);
    EXPECT_EQ(s.write_errors, 0U);
  }
  std::istringstream loop(slurp(dir.path() / "loop-000001.jsonl"));
  std::vector<json> lines;
  for (std::string l; std::getline(loop, l);) lines.push_back(json::parse(l));
  // start, the scan (before the tick that took it), two ticks, one safety change.
  ASSERT_EQ(lines.size(), 5U);
  EXPECT_EQ(lines[0].at("t"), "start");
  EXPECT_EQ(lines[0].at("run"), 77);
  EXPECT_EQ(lines[0].at("config_text"), "[vehicle]\ncan = \"sim:truck\"\n");
  EXPECT_EQ(lines[1].at("t"), "scan");
  EXPECT_EQ(lines[1].at("seq"), 0);
  EXPECT_EQ(lines[1].at("scan"), 31);
  EXPECT_EQ(lines[1].at("request").at("generation"), 2);
  EXPECT_EQ(lines[2].at("t"), "cycle");
  EXPECT_EQ(lines[3].at("t"), "safety");
  EXPECT_EQ(lines[3].at("state"), "normal");
  EXPECT_EQ(lines[4].at("cycle"), 1);

  const std::string bytes = slurp(dir.path() / "scans-000001.bin");
  const std::span<const std::uint8_t> file{reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                           bytes.size()};
  const record::FrameScan frames = record::scan_frames(file, record::kScanFileMagic);
  ASSERT_EQ(frames.frames.size(), 1U);
  EXPECT_EQ(frames.torn_tail_bytes, 0U);
  const std::span<const std::uint8_t> f = frames.frames[0];
  ASSERT_GT(f.size(), 16U);
  EXPECT_EQ(f[0], 77);  // the run, little-endian
  EXPECT_EQ(f[8], 0);   // the sequence number
  auto back = std::make_unique<hokuyo::Scan>();
  const Result<std::size_t> slot = record::decode_scan(f.subspan(16), *back);
  ASSERT_TRUE(slot.ok());
  EXPECT_EQ(slot.value(), 0U);
  EXPECT_EQ(back->scan_counter, 31U);
  EXPECT_EQ(back->count, 1081);
  EXPECT_EQ(std::memcmp(back->ranges_m.data(), scan->ranges_m.data(), 1081 * sizeof(float)), 0);
  EXPECT_EQ(back->codes[5], hokuyo::RangeCode::kNoObject);
}

TEST(Recorder, AFullRingDropsAndCountsInsteadOfWaiting) {
  TempDir dir;
  Recorder rec(dir.path().string(), a_start());
  auto scan = a_scan(0);
  const perception::PerceptionRequest request;
  perception::PerceptionEvent event;
  for (std::uint64_t i = 0; i < Recorder::kScanRing + 8; ++i) {
    scan->scan_counter = i;
    event.scan_counter = i;
    rec.scan(0, *scan, request, event);
  }
  EXPECT_EQ(rec.stats().dropped, 8U);  // the scan ring holds kScanRing
  rec.drain();
  EXPECT_EQ(rec.stats().scans, Recorder::kScanRing);
  // The ring has room again.
  rec.scan(0, *scan, request, event);
  rec.drain();
  EXPECT_EQ(rec.stats().scans, Recorder::kScanRing + 1);
  EXPECT_EQ(rec.stats().dropped, 8U);
}

TEST(Recorder, EachKindRotatesAndKeepsItsBound) {
  TempDir dir;
  RecorderLimits limits;
  limits.segment_bytes = 30'000;  // three scans of ~9.9 kB per file
  limits.total_bytes = 100'000;
  Recorder rec(dir.path().string(), a_start(), limits);
  auto scan = a_scan(0);
  const perception::PerceptionRequest request;
  const perception::PerceptionEvent event;
  for (int i = 0; i < 30; ++i) {
    rec.scan(0, *scan, request, event);
    rec.drain();
  }
  const std::vector<std::string> scans =
      record::list_segments(dir.path().string(), "scans", ".bin");
  ASSERT_GE(scans.size(), 3U);
  std::uintmax_t total = 0;
  for (const std::string& p : scans) {
    total += fs::file_size(p);
    EXPECT_LE(fs::file_size(p), limits.segment_bytes);
  }
  EXPECT_LE(total, limits.total_bytes);
  EXPECT_NE(scans.front(), (dir.path() / "scans-000001.bin").string());  // the oldest went
  // Every loop file begins with the start line: each says which run it belongs to.
  for (const std::string& p : record::list_segments(dir.path().string(), "loop", ".jsonl")) {
    std::ifstream in(p);
    std::string first;
    std::getline(in, first);
    EXPECT_EQ(json::parse(first).at("t"), "start") << p;
  }
}

TEST(Recorder, AnUnusableDirectoryIsRefusedByName) {
  try {
    Recorder rec("/proc/forkliftd-cannot-be-here", a_start());
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/forkliftd-cannot-be-here"), std::string::npos)
        << e.what();
  }
}

TEST(RecordingCanBus, PassesFramesOnAndRecordsBothWays) {
  TempDir dir;
  hal::VirtualClock clock;
  clock.set(5.0);
  hal::FakeCanBus bus(clock, hal::FakeCanBusOptions{.max_endpoints = 2, .seed = 1});
  const std::unique_ptr<hal::CanBus> daemon = bus.connect("forkliftd");
  const std::unique_ptr<hal::CanBus> truck = bus.connect("truck");
  {
    Recorder rec(dir.path().string(), a_start());
    RecordingCanBus recorded(*daemon, rec, clock);
    hal::CanFrame out;
    out.id = 0x101;
    out.len = 3;
    out.data = {1, 2, 3};
    ASSERT_TRUE(recorded.send(out).ok());
    hal::CanFrame in;
    in.id = 0x200;
    in.len = 1;
    in.data = {0x42};
    ASSERT_TRUE(truck->send(in).ok());
    std::optional<hal::CanEvent> got;
    for (int i = 0; i < 100 && !got; ++i) {
      Result<std::optional<hal::CanEvent>> r = recorded.receive();
      ASSERT_TRUE(r.ok());
      got = r.value();
    }
    ASSERT_TRUE(got.has_value());
    EXPECT_EQ(got->frame.id, 0x200U);
    // The truck got the frame the recorder saw go out.
    std::optional<hal::CanEvent> at_truck;
    for (int i = 0; i < 100 && !at_truck; ++i) at_truck = truck->receive().value();
    ASSERT_TRUE(at_truck.has_value());
    EXPECT_EQ(at_truck->frame.id, 0x101U);
    rec.drain();
    EXPECT_EQ(rec.stats().can_frames, 2U);
  }
  std::istringstream log(slurp(dir.path() / "can-000001.log"));
  std::vector<hal::CanFrame> frames;
  for (std::string l; std::getline(log, l);) {
    const std::optional<hal::CanFrame> f = vehicle::parse_candump_line(l);
    ASSERT_TRUE(f.has_value()) << l;
    frames.push_back(*f);
  }
  ASSERT_EQ(frames.size(), 2U);
  EXPECT_EQ(frames[0].id, 0x101U);
  EXPECT_EQ(frames[0].len, 3);
  EXPECT_EQ(frames[1].id, 0x200U);
  EXPECT_EQ(frames[1].data[0], 0x42);
}

TEST(RecordConfig, TheTableIsReadAndItsDirIsRelativeToTheFile) {
  const Config c = parse_config(
      "[vehicle]\ncan = \"sim:truck\"\n[record]\ndir = \"rec\"\nsegment_mb = 8\ntotal_mb = 64\n",
      "/etc/forkliftd/forkliftd.toml");
  EXPECT_EQ(c.record.dir, "/etc/forkliftd/rec");
  EXPECT_EQ(c.record.segment_mb, 8.0);
  EXPECT_EQ(c.record.total_mb, 64.0);
  EXPECT_EQ(parse_config("[vehicle]\ncan = \"sim:truck\"\n", "a.toml").record.dir, "");
}

TEST(RecordConfig, ErrorsNameFileLineAndColumn) {
  const auto error_of = [](const std::string& text) -> std::string {
    try {
      (void)parse_config("[vehicle]\ncan = \"sim:truck\"\n" + text, "t.toml");
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_of("[record]\nsegment_mb = 64\ntotal_mb = 32\n"),
            "t.toml:5:12: error: 'record.total_mb' = 32 is less than one segment "
            "('record.segment_mb' = 64)");
  EXPECT_EQ(error_of("[record]\nsegment_mb = 0\n"),
            "t.toml:4:14: error: 'record.segment_mb' = 0 must be in [1, 4096]");
  EXPECT_EQ(error_of("[record]\ndirectory = \"x\"\n"),
            "t.toml:4:1: error: unknown key 'record.directory'");
}

}  // namespace
}  // namespace forklift::app
