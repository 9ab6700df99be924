#pragma once
// The daemon's perception stage, between the sensors and the loop (ARCHITECTURE.md, one path for
// the data): each Hokuyo's I/O thread publishes scans into its ScanPool (an SPSC exchange); this
// stage's own thread takes them, runs perception::ScanProcessor under the mission's latest request
// (a TripleBuffer written by the loop) and pushes one PerceptionEvent per scan into an SPSC ring
// that the loop drains every tick. Nothing on either side allocates after start-up, and the
// loop's cost per scan is a copy of the event: the detectors run here, on another core's time.
#include <array>
#include <atomic>
#include <memory>
#include <thread>

#include "app/lidar_set.hpp"
#include "app/loop_recording.hpp"
#include "hal/clock.hpp"
#include "hal/utility/spsc_ring.hpp"
#include "hal/utility/triple_buffer.hpp"
#include "perception/scan_processor.hpp"

namespace forklift::app {

class PerceptionStage final : public LidarFeed {
 public:
  // `lidars` must outlive the stage; its pools are consumed here from now on.
  PerceptionStage(LidarSet& lidars, const perception::ScanProcessorConfig& config);
  ~PerceptionStage() override;
  PerceptionStage(const PerceptionStage&) = delete;
  PerceptionStage& operator=(const PerceptionStage&) = delete;

  void start();
  void stop();

  // Loop thread.
  void poll(double now_s) override;
  [[nodiscard]] const std::array<LidarLoopState, kMaxLidars>& loop_state() const override {
    return state_;
  }
  [[nodiscard]] std::span<const perception::PerceptionEvent> events() const override {
    return {events_->data(), event_count_};
  }
  void request(const perception::PerceptionRequest& request) override;
  // Before start(): every scan, its request and its result go to `recorder` too (on this
  // stage's thread; the recorder must outlive the stage).
  void record_to(LoopRecorderPort* recorder) { recorder_ = recorder; }

  // Any thread: scans processed, and events the loop's ring had no room for.
  [[nodiscard]] std::uint64_t processed() const { return processed_.load(); }
  [[nodiscard]] std::uint64_t dropped() const { return dropped_.load(); }
  // The stage thread's share of time in the processor over its life (seconds).
  [[nodiscard]] double busy_s() const { return static_cast<double>(busy_ns_.load()) * 1e-9; }

 private:
  struct Event {
    std::uint16_t points = 0;
    std::uint16_t valid = 0;
    perception::PerceptionEvent event;
  };
  static constexpr std::size_t kRing = 32;
  static constexpr std::size_t kPerPoll = 16;

  void run();

  LidarSet& lidars_;
  perception::ScanProcessor processor_;
  hal::TripleBuffer<perception::PerceptionRequest> requests_;
  std::unique_ptr<hal::SpscRing<Event, kRing>> ring_;
  std::array<LidarLoopState, kMaxLidars> state_{};
  std::unique_ptr<std::array<perception::PerceptionEvent, kPerPoll>> events_;
  std::size_t event_count_ = 0;
  LoopRecorderPort* recorder_ = nullptr;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> processed_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::int64_t> busy_ns_{0};
  std::thread thread_;
};

}  // namespace forklift::app
