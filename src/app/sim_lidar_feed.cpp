#include "app/sim_lidar_feed.hpp"

namespace forklift::app {

namespace {
constexpr double kScanPeriodS = 0.025;
}

SimLidarFeed::SimLidarFeed(const sim::PalletWorld& world, const sim::Scenario& scenario,
                           const sim::ForkliftState& truck,
                           const perception::ScanProcessorConfig& processor, double latency_s)
    : truck_(truck),
      processor_(processor),
      scan_(std::make_unique<hokuyo::Scan>()),
      queue_(std::make_unique<std::array<Pending, kQueue>>()),
      latency_s_(latency_s) {
  mounts_ = {scenario.mounts.tine, scenario.mounts.left, scenario.mounts.right};
  for (std::size_t i = 0; i < kMaxLidars; ++i) {
    models_[i] = std::make_unique<sim::LidarModel>(world.caster(), scenario.noise,
                                                   static_cast<std::uint32_t>(i));
    // The three sensors are not in phase.
    next_scan_s_[i] = 0.005 + 0.008 * static_cast<double>(i);
    state_[i].configured = true;
  }
}

void SimLidarFeed::poll(double now_s) {
  for (std::size_t i = 0; i < kMaxLidars; ++i) {
    while (next_scan_s_[i] <= now_s) {
      const double capture = next_scan_s_[i];
      next_scan_s_[i] += kScanPeriodS;
      if (silent_[i]) continue;
      if (i != perception::kTineSlot && !request_.truck) continue;
      const sim::ForkliftState& t = truck_;
      const Eigen::Isometry3d pose = sim::sensor_in_site(
          sim::CarriagePose{t.x_m, t.y_m, t.yaw_rad, t.mast_height_m, t.tilt_rad}, mounts_[i]);
      hokuyo::Scan& scan = *scan_;
      models_[i]->render(pose, scans_[i], scan);
      scan.sensor_id = static_cast<std::uint32_t>(i);
      scan.scan_counter = scans_[i]++;
      scan.stamp_s = capture;
      scan.publish_s = capture + latency_s_;
      scan.time_increment_s = 0.0;
      if (count_ == kQueue) {
        ++overflow_;
        continue;
      }
      Pending& p = (*queue_)[(head_ + count_) % kQueue];
      p.deliver_s = capture + latency_s_;
      p.points = scan.count;
      p.valid = valid_points(scan);
      processor_.process(i, scan, request_, p.event);
      if (recorder_ != nullptr) recorder_->scan(i, scan, request_, p.event);
      ++count_;
    }
  }
  event_count_ = 0;
  while (count_ > 0 && (*queue_)[head_].deliver_s <= now_s && event_count_ < events_.size()) {
    Pending& p = (*queue_)[head_];
    note_scan(state_[p.event.slot], p.event.stamp_s, now_s, p.points, p.valid);
    events_[event_count_++] = p.event;
    head_ = (head_ + 1) % kQueue;
    --count_;
  }
}

}  // namespace forklift::app
