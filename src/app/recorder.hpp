#pragma once
// forkliftd --record DIR: the loop, the perception stage and the CAN link hand their records to
// this recorder through bounded SPSC rings (nothing waits, nothing allocates on their side; a full
// ring drops the record and counts it), and the recorder's own thread writes them out:
//   scans-NNNNNN.bin   every scan, framed binary (record/scan_codec.hpp, record/frame_file.hpp)
//   can-NNNNNN.log     every CAN frame received and sent, in candump -L format
//   loop-NNNNNN.jsonl  the start line, every loop tick, mission call, operator command, each scan's
//                      request and result, and the supervisor's and mast sensor's changes
// Each kind rotates by size and keeps a bounded total; every file is synced about once a second,
// so a power cut loses at most that last second (readers skip a torn tail). docs/recording.md.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "app/config.hpp"
#include "app/control_loop.hpp"
#include "app/loop_recording.hpp"
#include "app/recording_json.hpp"
#include "hal/can_bus.hpp"
#include "hal/clock.hpp"
#include "hal/utility/spsc_ring.hpp"

namespace forklift::record {
class SegmentWriter;
}

namespace forklift::app {

struct RecorderLimits {
  std::uint64_t segment_bytes = 64ULL << 20;  // per file, before the next one is started
  std::uint64_t total_bytes = 1ULL << 30;     // per kind (scans, can, loop): oldest files go
  double sync_interval_s = 1.0;
};

struct RecorderStats {
  std::uint64_t cycles = 0;  // written
  std::uint64_t scans = 0;
  std::uint64_t can_frames = 0;
  std::uint64_t dropped = 0;       // records a full ring had no room for, all kinds
  std::uint64_t write_errors = 0;  // appends the disk refused (full, I/O error)
  std::uint64_t bytes = 0;
};

class Recorder final : public LoopRecorderPort {
 public:
  // Creates `dir` if missing. Throws std::runtime_error naming the path when it cannot.
  Recorder(const std::string& dir, const RecordingStart& start, const RecorderLimits& limits = {});
  ~Recorder() override;
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;
  Recorder(Recorder&&) = delete;
  Recorder& operator=(Recorder&&) = delete;

  // Scans the perception stage may queue before the writer takes them (a full ring drops the
  // scan and counts it). About 2 s of three LIDARs at 40 Hz, as the
  // tick and CAN rings hold about 2.5 s: the writer also syncs the files, and a slow disk holds
  // it up (a Debian guest without KVM lost 9 scans in half a second to a ring of 32).
  static constexpr std::size_t kScanRing = 256;

  // The writer thread. stop() writes out everything queued, syncs and joins.
  void start();
  void stop();
  // Without the thread (lock-step runs): writes out everything queued now, on the caller's thread.
  void drain();

  // LoopRecorderPort: loop thread / perception thread.
  void cycle(const CycleRecord& record) override;
  void mission_call(const MissionCall& call) override;
  void operator_command(std::uint64_t cycle, double now_s,
                        const control::OperatorCommand& command) override;
  void scan(std::size_t slot, const hokuyo::Scan& scan,
            const perception::PerceptionRequest& request,
            const perception::PerceptionEvent& event) override;
  // The loop thread (RecordingCanBus): one frame in or out.
  void can_frame(const hal::CanFrame& frame, bool sent, double stamp_s);

  [[nodiscard]] RecorderStats stats() const;
  [[nodiscard]] const std::string& dir() const { return dir_; }
  [[nodiscard]] std::uint64_t run_id() const { return run_; }

 private:
  struct Command {
    std::uint64_t cycle = 0;
    double now_s = 0.0;
    control::OperatorCommand command;
  };
  struct ScanRecord {
    std::size_t slot = 0;
    hokuyo::Scan scan;
    perception::PerceptionRequest request;
    perception::PerceptionEvent event;
  };
  struct CanRecord {
    hal::CanFrame frame;
    double stamp_s = 0.0;
  };
  struct Rings;

  void write_loop();
  void write_pending();
  void write_line(const nlohmann::json& line);
  void sync_all();

  std::string dir_;
  std::unique_ptr<Rings> rings_;
  std::unique_ptr<record::SegmentWriter> scans_;
  std::unique_ptr<record::SegmentWriter> can_;
  std::unique_ptr<record::SegmentWriter> loop_;
  double sync_interval_s_;
  std::unique_ptr<ScanRecord> scan_in_;  // the scan producer's
  // Writer-side state: the records being written and what changed since the last line.
  std::unique_ptr<ScanRecord> scan_out_;
  std::unique_ptr<CycleRecord> cycle_out_;
  std::vector<CycleRecord> cycles_out_;
  std::vector<std::uint8_t> buffer_;
  std::vector<std::uint8_t> frame_;
  std::string text_;
  std::uint64_t run_ = 0;
  std::uint64_t scan_seq_ = 0;
  bool have_last_ = false;
  safety::State last_safety_ = safety::State::kLatched;
  safety::Reason last_reason_ = safety::Reason::kStartup;
  double last_mast_stamp_s_ = -1.0;
  std::atomic<std::uint64_t> cycles_{0}, scans_written_{0}, can_written_{0}, write_errors_{0},
      bytes_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A CanBus that hands every frame it receives or sends to the recorder, then passes it on.
class RecordingCanBus final : public hal::CanBus {
 public:
  // `inner`, `recorder` and `clock` must outlive this bus.
  RecordingCanBus(hal::CanBus& inner, Recorder& recorder, const hal::Clock& clock)
      : inner_(inner), recorder_(recorder), clock_(clock) {}
  Result<void> send(const hal::CanFrame& frame) override;
  Result<std::optional<hal::CanEvent>> receive() override;
  Result<void> set_filters(std::span<const hal::CanFilter> filters) override {
    return inner_.set_filters(filters);
  }
  [[nodiscard]] hal::CanBusStats stats() const override { return inner_.stats(); }

 private:
  hal::CanBus& inner_;
  Recorder& recorder_;
  const hal::Clock& clock_;
};

// The start line of a recording of a loop built from `config` (whose file is read again for its
// text; none for the built-in defaults) with `params` as the run set them.
RecordingStart recording_start(const Config& config, const ControlLoopParams& params,
                               const std::string& source);

// The status command's "recording" object: dir, run and the counters of RecorderStats.
nlohmann::json recorder_status_json(const Recorder& recorder);

// "(0000012.345678) can0 200#0102030405060708" (candump -L; extended ids with 8 hex digits).
std::string candump_line(const hal::CanFrame& frame, double stamp_s, const char* interface);

}  // namespace forklift::app
