#pragma once
// The three LIDARs of a lock-step run (campaign trials, integration tests): each scans the
// PalletWorld at 40 Hz on virtual time from where the simulated truck's carriage really is (its
// own extrinsic error included), and its scan goes through the same perception stage as in the
// daemon (perception::ScanProcessor, with the mounts the daemon believes). The result reaches the
// loop `latency_s` later, as a scan that went through a driver and a perception thread would, so
// the loop must place it with its pose history. Scans are rendered at one instant (time increment
// 0); the vertical LIDARs scan only while perception asks for the truck bed (nothing else looks at
// them), to save a campaign two thirds of its ray casting. Deterministic; poll() does not
// allocate.
#include <array>
#include <memory>

#include "app/lidar_set.hpp"
#include "app/loop_recording.hpp"
#include "perception/scan_processor.hpp"
#include "sim/forklift_model.hpp"
#include "sim/lidar_model.hpp"
#include "sim/pallet_world.hpp"
#include "sim/scenario.hpp"

namespace forklift::app {

class SimLidarFeed final : public LidarFeed {
 public:
  // `truck` is read at every poll; both it and `world` must outlive the feed.
  SimLidarFeed(const sim::PalletWorld& world, const sim::Scenario& scenario,
               const sim::ForkliftState& truck, const perception::ScanProcessorConfig& processor,
               double latency_s = 0.02);

  void poll(double now_s) override;
  [[nodiscard]] const std::array<LidarLoopState, kMaxLidars>& loop_state() const override {
    return state_;
  }
  [[nodiscard]] std::span<const perception::PerceptionEvent> events() const override {
    return {events_.data(), event_count_};
  }
  void request(const perception::PerceptionRequest& request) override { request_ = request; }

  // Test faults: a sensor stops scanning (its scans no longer reach the loop).
  void set_silent(std::size_t slot, bool silent) { silent_[slot] = silent; }
  [[nodiscard]] const sim::LidarModel& model(std::size_t slot) const { return *models_[slot]; }
  // Every scan and what perception made of it goes to `recorder` too (it must outlive the feed).
  void record_to(LoopRecorderPort* recorder) { recorder_ = recorder; }

 private:
  static constexpr std::size_t kQueue = 16;
  struct Pending {
    double deliver_s = 0.0;
    std::uint16_t points = 0;
    std::uint16_t valid = 0;
    perception::PerceptionEvent event;
  };

  const sim::ForkliftState& truck_;
  std::array<sim::Mount, kMaxLidars> mounts_{};
  std::array<std::unique_ptr<sim::LidarModel>, kMaxLidars> models_;
  std::array<double, kMaxLidars> next_scan_s_{};
  std::array<std::uint64_t, kMaxLidars> scans_{};
  std::array<bool, kMaxLidars> silent_{};
  perception::ScanProcessor processor_;
  perception::PerceptionRequest request_{};
  std::unique_ptr<hokuyo::Scan> scan_;
  std::unique_ptr<std::array<Pending, kQueue>> queue_;
  std::size_t head_ = 0, count_ = 0;
  double latency_s_;
  std::array<LidarLoopState, kMaxLidars> state_{};
  std::array<perception::PerceptionEvent, 8> events_{};
  std::size_t event_count_ = 0;
  std::uint64_t overflow_ = 0;
  LoopRecorderPort* recorder_ = nullptr;
};

}  // namespace forklift::app
