#include "app/replay.hpp"

#include <fmt/format.h>

#include <chrono>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>

#include "app/autonomy.hpp"
#include "app/config.hpp"
#include "app/control_loop.hpp"
#include "app/loop_params.hpp"
#include "app/recording_json.hpp"
#include "estimation/mount_calibration.hpp"
#include "record/frame_file.hpp"
#include "record/scan_codec.hpp"
#include "record/segment_writer.hpp"

namespace forklift::app {

namespace {

using nlohmann::json;

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw std::runtime_error("cannot read " + path);
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::uint64_t le64(std::span<const std::uint8_t> b) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) {
    v = (v << 8) | b[static_cast<std::size_t>(i)];
  }
  return v;
}

// The scans of one run of a recording in the order they were written, one segment in memory at
// a time, found by the sequence number the loop file's scan lines carry.
class ScanStream {
 public:
  ScanStream(const std::string& dir, std::uint64_t run, ReplayReport& report)
      : paths_(record::list_segments(dir, "scans", ".bin")), run_(run), report_(report) {}

  // Scan number `seq` of the run into `scan` (its slot into `slot`). False when the files do not
  // hold it: rotated away (older than the oldest kept), dropped, or after the end (a cut).
  bool find(std::uint64_t seq, std::size_t& slot, hokuyo::Scan& scan) {
    for (;;) {
      if (!have_ && !advance()) {
        return false;
      }
      if (seq_ > seq) {
        return false;  // the one asked for is not here; keep this one for later
      }
      have_ = false;
      if (seq_ < seq) {
        continue;
      }
      const Result<std::size_t> r = record::decode_scan(payload_, scan);
      if (!r.ok()) {
        report_.notes.push_back("scan " + std::to_string(seq) +
                                " did not decode: " + r.error().what);
        return false;
      }
      slot = r.value();
      return true;
    }
  }
  [[nodiscard]] bool ended() const { return ended_; }
  // The sequence number of the run's oldest scan still in the files (0: none was rotated away);
  // nullopt when the files hold none of this run.
  std::optional<std::uint64_t> first_seq() {
    if (!have_ && !advance()) {
      return std::nullopt;
    }
    return seq_;
  }

 private:
  // The next frame of this run into payload_ / seq_.
  bool advance() {
    for (;;) {
      while (index_ >= frames_.frames.size()) {
        if (file_ >= paths_.size()) {
          ended_ = true;
          return false;
        }
        load(paths_[file_++]);
      }
      const std::span<const std::uint8_t> f = frames_.frames[index_++];
      if (f.size() < 16) {
        continue;  // not a scan frame (zeros after a crash)
      }
      if (le64(f.first(8)) != run_) {
        continue;  // another run of the daemon in this directory
      }
      seq_ = le64(f.subspan(8, 8));
      payload_ = f.subspan(16);
      have_ = true;
      return true;
    }
  }

  void load(const std::string& path) {
    bytes_ = read_file(path);
    frames_ = record::scan_frames(bytes_, record::kScanFileMagic);
    index_ = 0;
    report_.torn_tail_bytes += frames_.torn_tail_bytes;
    if (frames_.bad_magic) {
      report_.notes.push_back(path + ": not a scan file");
    }
    if (frames_.corrupt) {
      report_.notes.push_back(path + ": damaged at byte " + std::to_string(frames_.corrupt_at) +
                              "; the scans after it are not read");
    }
  }

  std::vector<std::string> paths_;
  std::uint64_t run_;
  std::size_t file_ = 0;
  std::vector<std::uint8_t> bytes_;
  record::FrameScan frames_;
  std::size_t index_ = 0;
  bool have_ = false;
  bool ended_ = false;
  std::uint64_t seq_ = 0;
  std::span<const std::uint8_t> payload_;
  ReplayReport& report_;
};

// The planner's and the fit's answers, computed at once and handed over at the tick the
// recording says they arrived (in the daemon they come from other threads, some ticks later).
class ReplayPlanner {
 public:
  void submit(const control::ApproachRequest& request) {
    auto plan = std::make_unique<control::ApproachPlan>();
    control::plan_approach(request, *plan);
    plans_[request.id] = std::move(plan);
  }
  const control::ApproachPlan* take(std::uint32_t id) {
    const auto it = plans_.find(id);
    if (it == plans_.end()) {
      return nullptr;
    }
    delivered_.push_back(std::move(it->second));
    plans_.erase(it);
    // The mission keeps tracking the previous plan while it asks for the next: keep two.
    if (delivered_.size() > 2) {
      delivered_.pop_front();
    }
    return delivered_.back().get();
  }
  void submit_calibration(std::span<const estimation::MountObservation> observations,
                          const geometry::Mount& nominal) {
    const Result<estimation::MountCalibration> r =
        estimation::calibrate_mount(observations, nominal);
    calibration_error_ = r.ok() ? nullptr : r.error().what;
    if (r.ok()) {
      calibration_ = r.value();
    }
    calibration_ready_ = true;
  }
  bool take_calibration(const estimation::MountCalibration*& fit, const char*& error) {
    if (!calibration_ready_) {
      return false;
    }
    calibration_ready_ = false;
    fit = calibration_error_ == nullptr ? &calibration_ : nullptr;
    error = calibration_error_;
    return true;
  }

 private:
  std::map<std::uint32_t, std::unique_ptr<control::ApproachPlan>> plans_;
  std::deque<std::unique_ptr<control::ApproachPlan>> delivered_;
  estimation::MountCalibration calibration_{};
  const char* calibration_error_ = nullptr;
  bool calibration_ready_ = false;
};

AutonomyParams params_of(const RecordingStart& start) {
  const Config config =
      start.config_text.empty() ? Config{} : parse_config(start.config_text, start.config_path);
  ControlLoopParams p = loop_params(config);
  if (start.controller == "mpc") {
    p.mission.controller = mission::Controller::kMpc;
  }
  if (start.controller == "steering-law") {
    p.mission.controller = mission::Controller::kSteeringLaw;
  }
  p.initial_pose = start.initial_pose;
  p.mounts = start.mounts;
  return autonomy_params(p);
}

void note(ReplayReport& report, std::size_t max_listed, std::string kind, std::uint64_t at,
          json recorded, json replayed) {
  if (report.first.size() < max_listed) {
    report.first.push_back({std::move(kind), at, std::move(recorded), std::move(replayed)});
  }
}

// The start line of a loop file (its first line), or a discarded json.
json start_line_of(const std::string& path) {
  std::ifstream in(path);
  std::string text;
  if (!in || !std::getline(in, text)) {
    return json(json::value_t::discarded);
  }
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("t", "") != "start") {
    return json(json::value_t::discarded);
  }
  return j;
}

// The loop files' lines of the newest run in DIR, in order, one line in memory at a time; a line
// that does not parse is counted (a torn last line after a power cut is the expected case).
class LoopLines {
 public:
  LoopLines(const std::string& dir, ReplayReport& report) : report_(report) {
    const std::vector<std::string> paths = record::list_segments(dir, "loop", ".jsonl");
    if (paths.empty()) {
      throw std::runtime_error(dir + ": no loop-*.jsonl file: not a recording");
    }
    start_ = start_line_of(paths.back());
    if (start_.is_discarded()) {
      throw std::runtime_error(paths.back() + " does not begin with a start line");
    }
    const std::uint64_t run = start_.value("run", std::uint64_t{0});
    std::uint64_t other_runs = 0;
    std::uint64_t last_other = 0;
    for (const std::string& path : paths) {
      const json start = start_line_of(path);
      if (start.is_discarded()) {
        report.notes.push_back(path + ": no start line; not read");
        continue;
      }
      const std::uint64_t r = start.value("run", std::uint64_t{0});
      if (r == run) {
        paths_.push_back(path);
        continue;
      }
      if (r != last_other) {
        ++other_runs;
      }
      last_other = r;
    }
    if (other_runs > 0) {
      report.notes.push_back(fmt::format(
          "{} older run(s) of the daemon in this directory were not replayed (only the newest)",
          other_runs));
    }
  }

  [[nodiscard]] const json& start() const { return start_; }

  // The next line after the start line; false at the end of the run's last file.
  bool next(json& out) {
    for (;;) {
      if (!in_.is_open() || !std::getline(in_, text_)) {
        if (file_ >= paths_.size()) {
          return false;
        }
        in_.close();
        in_.clear();
        in_.open(paths_[file_++]);
        if (!in_ || !std::getline(in_, text_)) {
          continue;  // each file's start line
        }
        continue;
      }
      const bool complete = !in_.eof();  // the last line of a cut file has no newline
      out = json::parse(text_, nullptr, false);
      if (!out.is_discarded() && out.is_object() && out.contains("t")) {
        return true;
      }
      if (complete) {
        ++report_.unreadable_lines;
      } else {
        report_.torn_tail_bytes += text_.size();
      }
    }
  }

 private:
  ReplayReport& report_;
  json start_;
  std::vector<std::string> paths_;
  std::size_t file_ = 0;
  std::ifstream in_;
  std::string text_;
};

}  // namespace

ReplayReport replay_recording(const std::string& dir, std::size_t max_listed) {
  const auto wall0 = std::chrono::steady_clock::now();
  ReplayReport report;
  LoopLines lines(dir, report);
  const RecordingStart start = start_from_json(lines.start());
  report.source = start.source;

  auto processor = std::make_unique<perception::ScanProcessor>(scan_processor_config(start.mounts));
  auto autonomy = std::make_unique<Autonomy>(params_of(start));
  ReplayPlanner planner;
  ScanStream scans(dir, start.run, report);
  auto scan = std::make_unique<hokuyo::Scan>();
  auto event = std::make_unique<perception::PerceptionEvent>();
  // Re-computed results by (slot, scan counter) until a tick takes them.
  std::map<std::pair<std::size_t, std::uint64_t>, perception::PerceptionEvent> waiting;
  std::multimap<std::uint64_t, MissionCall> calls;
  std::vector<perception::PerceptionEvent> tick_events;
  // Decisions can only be compared from the run's first tick on: autonomy's state (odometry above
  // all) is built up from there. A run whose beginning rotation has deleted is replayed for
  // perception alone.
  std::optional<bool> decisions;
  const std::optional<std::uint64_t> first_scan = scans.first_seq();
  std::uint64_t scans_gone = 0;
  bool first_tick = true;
  double first_s = 0.0;
  double last_s = 0.0;

  for (json line; lines.next(line);) {
    const std::string& t = line.at("t").get_ref<const std::string&>();
    if (t == "scan") {
      std::size_t slot = 0;
      const std::uint64_t seq = line.at("seq").get<std::uint64_t>();
      if (!scans.find(seq, slot, *scan)) {
        if (scans.ended()) {
          report.notes.push_back(
              fmt::format("the scan files end before scan {} (a cut): replay stops there", seq));
          break;
        }
        ++scans_gone;
        continue;
      }
      ++report.scans;
      const perception::PerceptionRequest request = request_from_json(line.at("request"));
      processor->process(slot, *scan, request, *event);
      const json replayed = event_to_json(*event);
      const json& recorded = line.at("event");
      if (replayed != recorded) {
        ++report.detection_differences;
        note(report, max_listed, "detection", seq, recorded, replayed);
      }
      if ((event->pallet_tried && event->pallet.detected) ||
          (event->truck_tried && event->truck.detected)) {
        ++report.detections;
      }
      waiting[{slot, event->scan_counter}] = *event;
    } else if (t == "call") {
      const MissionCall call = mission_call_from_json(line);
      calls.emplace(call.cycle, call);
    } else if (t == "cycle") {
      const CycleRecord r = cycle_from_json(line);
      if (!decisions) {
        decisions = r.cycle == 0 && first_scan.value_or(0) == 0;
        report.decisions_compared = *decisions;
        if (!*decisions) {
          report.notes.push_back(fmt::format(
              "the run's beginning is no longer in the directory (the first tick kept is {}, the "
              "first scan {}): detections are compared, decisions are not",
              r.cycle, first_scan.value_or(0)));
        }
      }
      if (first_tick) {
        first_s = r.now_s;
      }
      first_tick = false;
      last_s = r.now_s;
      ++report.cycles;
      if (!*decisions) {
        for (std::size_t e = 0; e < r.events; ++e) {
          waiting.erase({r.event_slot[e], r.event_scan[e]});
        }
        calls.erase(calls.begin(), calls.upper_bound(r.cycle));
        continue;
      }
      tick_events.clear();
      for (std::size_t e = 0; e < r.events; ++e) {
        const auto it = waiting.find({r.event_slot[e], r.event_scan[e]});
        if (it == waiting.end()) {
          ++report.missing_scans;
          note(report, max_listed, "missing scan", r.cycle,
               json{{"slot", r.event_slot[e]}, {"scan", r.event_scan[e]}}, nullptr);
          continue;
        }
        tick_events.push_back(it->second);
        waiting.erase(it);
      }
      autonomy->observe(r.now_s, r.feedback, tick_events);
      // The calls the loop made this tick (and any of earlier ticks not yet applied), in order.
      for (auto it = calls.begin(); it != calls.end() && it->first <= r.cycle;
           it = calls.erase(it)) {
        const MissionCall& c = it->second;
        ++report.calls;
        if (c.kind == MissionCall::Kind::kAbort) {
          autonomy->mission().abort(c.now_s);
          continue;
        }
        const bool accepted = c.accepted && autonomy->mission().start(c.directive, c.now_s);
        if (accepted) {
          ++report.missions_started;
        }
        if (accepted != c.accepted) {
          ++report.decision_differences;
          note(report, max_listed, "call", c.cycle, mission_call_to_json(c),
               json{{"accepted", accepted}});
        }
      }
      CycleRecord mine;
      if (r.mission_stepped) {
        MissionTickInputs mi;
        mi.now_s = r.now_s;
        mi.safety_normal = r.safety_normal;
        mi.load_kg = r.load_kg;
        mi.plan = r.plan_arrived != 0 ? planner.take(r.plan_arrived) : nullptr;
        if (r.plan_arrived != 0 && mi.plan == nullptr) {
          report.notes.push_back("tick " + std::to_string(r.cycle) + ": plan " +
                                 std::to_string(r.plan_arrived) + " was never asked for here");
        }
        if (r.calibration_arrived) {
          planner.take_calibration(mi.calibration, mi.calibration_error);
        }
        const geometry::Mount tine_before = autonomy->tine_mount();
        const mission::MissionOutputs& out = autonomy->step_mission(mi);
        if (out.plan_requested) {
          planner.submit(out.plan_request);
        }
        if (out.calibration_requested) {
          planner.submit_calibration(out.calibration_observations, tine_before);
        }
      }
      record_decisions(*autonomy, r.mission_stepped, mine);
      const json replayed = decisions_of(cycle_to_json(mine));
      const json recorded = decisions_of(line);
      if (replayed != recorded) {
        ++report.decision_differences;
        // Only the fields that differ: a whole tick's decisions are a screenful.
        json was = json::object(), now = json::object();
        for (const auto& [key, value] : recorded.items()) {
          if (!replayed.contains(key) || replayed.at(key) != value) {
            was[key] = value;
          }
        }
        for (const auto& [key, value] : replayed.items()) {
          if (!recorded.contains(key) || recorded.at(key) != value) {
            now[key] = value;
          }
        }
        note(report, max_listed, "decision", r.cycle, was, now);
      }
      // A result no tick took within a second is not coming back (the loop's ring dropped it).
      for (auto it = waiting.begin(); it != waiting.end();) {
        it = it->second.stamp_s < r.now_s - 1.0 ? waiting.erase(it) : std::next(it);
      }
    }
  }
  if (scans_gone > 0) {
    report.notes.push_back(fmt::format(
        "{} scans named in the loop file are not in the scan files (rotated away or dropped)",
        scans_gone));
  }
  report.recorded_s = last_s - first_s;
  report.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return report;
}

json replay_report_to_json(const ReplayReport& r) {
  json first = json::array();
  for (const ReplayDifference& d : r.first) {
    first.push_back(
        {{"kind", d.kind}, {"at", d.cycle}, {"recorded", d.recorded}, {"replayed", d.replayed}});
  }
  return {{"source", r.source},
          {"identical", r.identical()},
          {"decisions_compared", r.decisions_compared},
          {"cycles", r.cycles},
          {"scans", r.scans},
          {"detections", r.detections},
          {"mission_calls", r.calls},
          {"missions_started", r.missions_started},
          {"detection_differences", r.detection_differences},
          {"decision_differences", r.decision_differences},
          {"missing_scans", r.missing_scans},
          {"recorded_s", r.recorded_s},
          {"wall_s", r.wall_s},
          {"speed_x", r.wall_s > 0.0 ? r.recorded_s / r.wall_s : 0.0},
          {"torn_tail_bytes", r.torn_tail_bytes},
          {"unreadable_lines", r.unreadable_lines},
          {"notes", r.notes},
          {"first_differences", first}};
}

}  // namespace forklift::app
