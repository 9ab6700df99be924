// Record and replay of whole lock-step missions (sim campaign --trial N --record DIR, forkliftctl
// replay DIR): the same build replays a recording with no difference, and any change to what was
// recorded (one scan, one decision) is found where it was made; a recording cut short by a power
// failure, one whose beginning rotation deleted and a directory holding several runs all replay
// what they still hold.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "app/campaign.hpp"
#include "app/replay.hpp"
#include "record/frame_file.hpp"
#include "record/scan_codec.hpp"
#include "record/segment_writer.hpp"

namespace forklift {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// An empty EPAL on the ground, its long face 5 m ahead and 0.3 m to the side (mission_lockstep's
// scene, with a lateral offset so the approach steers).
sim::Scenario recorded_scenario() {
  sim::Scenario s;
  s.path = "record_replay:ground_epal";
  sim::PalletSpec p;
  p.type = sim::PalletType::kEpal;
  p.x_m = 5.0;
  p.y_m = 0.3;
  p.on = sim::Support::kGround;
  s.pallet = p;
  s.mission.action = sim::MissionAction::kPickup;
  s.mission.voi = {5.0, 0.3, 1.0};
  s.noise.seed = 1;
  return s;
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "record-replay-XXXXXX").string();
    path_ = ::mkdtemp(pattern.data());
  }
  ~TempDir() { fs::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }
  [[nodiscard]] std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

app::TrialRecord record_trial(const std::string& dir, std::uint64_t seed = 1,
                              std::uint64_t segment_bytes = 64ULL << 20,
                              std::uint64_t total_bytes = 1ULL << 30) {
  app::TrialOptions o;
  o.record_dir = dir;
  o.record_segment_bytes = segment_bytes;
  o.record_total_bytes = total_bytes;
  o.max_trial_s = 120.0;
  return app::run_trial(recorded_scenario(), 0, seed, o);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<json> loop_lines(const fs::path& file) {
  std::istringstream in(slurp(file));
  std::vector<json> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(json::parse(l));
  return lines;
}

void write_lines(const fs::path& file, const std::vector<json>& lines) {
  std::ofstream out(file, std::ios::trunc);
  for (const json& j : lines) out << j.dump() << '\n';
}

// One recording shared by the tests that only read it (a trial takes a second in release).
class Replay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    trial_ = new app::TrialRecord(record_trial(dir_->str()));
  }
  static void TearDownTestSuite() {
    delete trial_;
    delete dir_;
  }
  // A private copy to change.
  static void copy_to(const fs::path& to) {
    fs::copy(dir_->path(), to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  }
  static TempDir* dir_;
  static app::TrialRecord* trial_;
};
TempDir* Replay::dir_ = nullptr;
app::TrialRecord* Replay::trial_ = nullptr;

TEST_F(Replay, ALockStepPickupReplaysIdentically) {
  ASSERT_TRUE(trial_->success) << trial_->failure_reason;
  const app::ReplayReport r = app::replay_recording(dir_->str());
  EXPECT_TRUE(r.identical()) << app::replay_report_to_json(r).dump(2);
  EXPECT_EQ(r.source, "lock-step");
  EXPECT_EQ(r.missions_started, 1U);
  EXPECT_EQ(r.calls, 1U);
  EXPECT_EQ(r.detection_differences, 0U);
  EXPECT_EQ(r.decision_differences, 0U);
  EXPECT_EQ(r.missing_scans, 0U);
  // Every tick of the trial (100 Hz), and the pallet seen in hundreds of scans.
  EXPECT_NEAR(r.recorded_s, trial_->sim_s, 0.05);
  EXPECT_NEAR(static_cast<double>(r.cycles), trial_->sim_s * 100.0, 2.0);
  EXPECT_GT(r.scans, 1000U);
  EXPECT_GT(r.detections, 200U);
  EXPECT_EQ(r.torn_tail_bytes, 0U);
  EXPECT_TRUE(r.notes.empty()) << r.notes.front();
  EXPECT_TRUE(r.decisions_compared);
}

TEST_F(Replay, AChangedScanIsADetectionDifferenceAtThatScan) {
  TempDir copy;
  copy_to(copy.path());
  // The 400th scan in which the pallet was found: its ranges 2 cm longer.
  std::uint64_t target = 0;
  int found = 0;
  for (const json& j : loop_lines(copy.path() / "loop-000001.jsonl")) {
    if (j.at("t") == "scan" && j.at("event").contains("pallet") &&
        j.at("event").at("pallet").at("detected") == true && ++found == 400) {
      target = j.at("seq").get<std::uint64_t>();
      break;
    }
  }
  ASSERT_EQ(found, 400);
  const std::string bytes = slurp(copy.path() / "scans-000001.bin");
  const std::span<const std::uint8_t> file{reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                           bytes.size()};
  const record::FrameScan frames = record::scan_frames(file, record::kScanFileMagic);
  std::vector<std::uint8_t> out(record::kScanFileMagic.begin(), record::kScanFileMagic.end());
  int changed = 0;
  for (const std::span<const std::uint8_t> f : frames.frames) {
    std::vector<std::uint8_t> payload(f.begin(), f.end());
    std::uint64_t seq = 0;  // bytes 8..15, little-endian (docs/recording.md)
    for (std::size_t b = 16; b-- > 8;) seq = (seq << 8) | (f.size() > b ? f[b] : 0U);
    if (seq == target) {
      auto scan = std::make_unique<hokuyo::Scan>();
      const Result<std::size_t> slot =
          record::decode_scan(std::span<const std::uint8_t>(payload).subspan(16), *scan);
      ASSERT_TRUE(slot.ok());
      for (std::size_t i = 0; i < scan->count; ++i) scan->ranges_m[i] += 0.02F;
      payload.resize(16);
      record::encode_scan(slot.value(), *scan, payload);
      ++changed;
    }
    record::append_frame(out, payload);
  }
  ASSERT_EQ(changed, 1);
  std::ofstream(copy.path() / "scans-000001.bin", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(out.data()), static_cast<std::streamsize>(out.size()));

  const app::ReplayReport r = app::replay_recording(copy.str());
  EXPECT_FALSE(r.identical());
  EXPECT_EQ(r.detection_differences, 1U);
  ASSERT_FALSE(r.first.empty());
  EXPECT_EQ(r.first[0].kind, "detection");
  EXPECT_EQ(r.first[0].cycle, target);
  EXPECT_NE(r.first[0].recorded.at("pallet").at("pose"),
            r.first[0].replayed.at("pallet").at("pose"));
}

TEST_F(Replay, AChangedDecisionIsReportedAtItsTickAndOnlyThere) {
  TempDir copy;
  copy_to(copy.path());
  std::vector<json> lines = loop_lines(copy.path() / "loop-000001.jsonl");
  bool done = false;
  for (json& j : lines) {
    if (j.at("t") == "cycle" && j.at("cycle") == 2500) {
      j["setpoint"]["steer_rad"] = j["setpoint"]["steer_rad"].get<double>() + 1e-9;
      done = true;
    }
  }
  ASSERT_TRUE(done);
  write_lines(copy.path() / "loop-000001.jsonl", lines);
  const app::ReplayReport r = app::replay_recording(copy.str());
  EXPECT_EQ(r.detection_differences, 0U);
  EXPECT_EQ(r.decision_differences, 1U);
  ASSERT_EQ(r.first.size(), 1U);
  EXPECT_EQ(r.first[0].kind, "decision");
  EXPECT_EQ(r.first[0].cycle, 2500U);
  // Only what differs is listed.
  EXPECT_EQ(r.first[0].recorded.size(), 1U);
  EXPECT_TRUE(r.first[0].recorded.contains("setpoint"));
}

TEST_F(Replay, ARecordingCutByAPowerFailureReplaysWhatWasWritten) {
  TempDir copy;
  copy_to(copy.path());
  // Each file cut at its own arbitrary byte, mid-record: what a power failure leaves of writes
  // that had not been synced.
  for (const auto& [name, share] : std::vector<std::pair<std::string, double>>{
           {"loop-000001.jsonl", 0.61}, {"scans-000001.bin", 0.73}, {"can-000001.log", 0.5}}) {
    const fs::path p = copy.path() / name;
    fs::resize_file(p,
                    static_cast<std::uintmax_t>(static_cast<double>(fs::file_size(p)) * share) + 3);
  }
  const app::ReplayReport r = app::replay_recording(copy.str());
  EXPECT_TRUE(r.identical()) << app::replay_report_to_json(r).dump(2);
  EXPECT_GT(r.torn_tail_bytes, 0U);
  EXPECT_EQ(r.unreadable_lines, 0U);
  const app::ReplayReport whole = app::replay_recording(dir_->str());
  EXPECT_GT(r.cycles, whole.cycles / 3);
  EXPECT_LT(r.cycles, whole.cycles);
}

TEST(ReplayRotated, ARecordingWhoseBeginningRotatedAwayReplaysItsDetections) {
  TempDir dir;
  // 2 MB files, 8 MB of each kind: the scan files rotate several times over the trial.
  const app::TrialRecord trial = record_trial(dir.str(), 1, 2ULL << 20, 8ULL << 20);
  ASSERT_TRUE(trial.success) << trial.failure_reason;
  const std::vector<std::string> scans = record::list_segments(dir.str(), "scans", ".bin");
  ASSERT_GE(scans.size(), 3U);
  EXPECT_NE(scans.front(), (dir.path() / "scans-000001.bin").string());
  const app::ReplayReport r = app::replay_recording(dir.str());
  EXPECT_GT(r.scans, 300U);
  EXPECT_EQ(r.detection_differences, 0U);
  EXPECT_EQ(r.decision_differences, 0U);
  EXPECT_FALSE(r.notes.empty());
  EXPECT_EQ(r.missing_scans, 0U);  // ticks are not replayed without their inputs
  EXPECT_FALSE(r.decisions_compared);
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes[0].find("the run's beginning is no longer in the directory"), std::string::npos)
      << r.notes[0];
}

TEST(ReplayRuns, ADirectoryWithTwoRunsReplaysTheNewest) {
  TempDir dir;
  const app::TrialRecord first = record_trial(dir.str(), 1);
  const app::TrialRecord second = record_trial(dir.str(), 2);
  ASSERT_TRUE(first.success && second.success);
  EXPECT_EQ(record::list_segments(dir.str(), "loop", ".jsonl").size(), 2U);
  const app::ReplayReport r = app::replay_recording(dir.str());
  EXPECT_TRUE(r.identical()) << app::replay_report_to_json(r).dump(2);
  EXPECT_NEAR(r.recorded_s, second.sim_s, 0.05);
  EXPECT_EQ(r.missions_started, 1U);
  ASSERT_EQ(r.notes.size(), 1U);
  EXPECT_NE(r.notes[0].find("1 older run"), std::string::npos) << r.notes[0];
}

TEST(ReplayErrors, ADirectoryWithoutARecordingIsRefusedByName) {
  TempDir dir;
  try {
    (void)app::replay_recording(dir.str());
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not a recording"), std::string::npos) << e.what();
  }
  std::ofstream(dir.path() / "loop-000001.jsonl") << "{\"t\":\"cycle\"}\n";
  EXPECT_THROW((void)app::replay_recording(dir.str()), std::runtime_error);
}

}  // namespace
}  // namespace forklift
