#pragma once
// A short history of where the truck and its mast were, so a measurement is placed where the
// sensor was when it was captured, not where it is when it arrives (a scan is 20-40 ms old by the
// time perception is done with it). Fixed capacity, written by the loop at every odometry update;
// at() interpolates between the two samples around the requested time. Allocation-free.
#include <array>
#include <cstddef>
#include <optional>

#include "geometry/carriage.hpp"
#include "geometry/pose2.hpp"

namespace forklift::estimation {

struct PoseStamp {
  double stamp_s = 0.0;
  geometry::Pose2 vehicle;     // the vehicle frame (tine heel) in the site frame
  geometry::MastState mast;    // tine height and tilt
};

class PoseHistory {
 public:
  static constexpr std::size_t kCapacity = 256;  // 2.56 s at 100 Hz
  // A request newer than the newest sample by up to this is extrapolated at the last velocity.
  static constexpr double kMaxExtrapolationS = 0.05;

  // Samples must come in time order; an older or equal stamp is ignored.
  void push(const PoseStamp& sample);
  void clear() { count_ = 0; }
  // The state at stamp_s; nullopt when it is older than the history or too far in the future.
  [[nodiscard]] std::optional<PoseStamp> at(double stamp_s) const;
  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] const PoseStamp* newest() const;

 private:
  [[nodiscard]] const PoseStamp& get(std::size_t age) const;  // 0 = newest

  std::array<PoseStamp, kCapacity> ring_{};
  std::size_t head_ = 0;  // next write
  std::size_t count_ = 0;
};

}  // namespace forklift::estimation
