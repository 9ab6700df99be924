#include "estimation/pose_history.hpp"

namespace forklift::estimation {

namespace {

PoseStamp blend(const PoseStamp& a, const PoseStamp& b, double stamp_s) {
  const double span = b.stamp_s - a.stamp_s;
  const double t = span > 0.0 ? (stamp_s - a.stamp_s) / span : 0.0;
  PoseStamp out;
  out.stamp_s = stamp_s;
  out.vehicle = geometry::interpolate(a.vehicle, b.vehicle, t);
  out.mast.height_m = a.mast.height_m + t * (b.mast.height_m - a.mast.height_m);
  out.mast.tilt_rad = a.mast.tilt_rad + t * (b.mast.tilt_rad - a.mast.tilt_rad);
  return out;
}

}  // namespace

void PoseHistory::push(const PoseStamp& sample) {
  if (count_ > 0 && sample.stamp_s <= get(0).stamp_s) return;
  ring_[head_] = sample;
  head_ = (head_ + 1) % kCapacity;
  if (count_ < kCapacity) ++count_;
}

const PoseStamp& PoseHistory::get(std::size_t age) const {
  return ring_[(head_ + kCapacity - 1 - age) % kCapacity];
}

const PoseStamp* PoseHistory::newest() const {
  return count_ == 0 ? nullptr : &get(0);
}

std::optional<PoseStamp> PoseHistory::at(double stamp_s) const {
  if (count_ == 0) return std::nullopt;
  const PoseStamp& last = get(0);
  if (stamp_s >= last.stamp_s) {
    if (stamp_s - last.stamp_s > kMaxExtrapolationS) return std::nullopt;
    if (count_ == 1) {
      PoseStamp out = last;
      out.stamp_s = stamp_s;
      return out;
    }
    return blend(get(1), last, stamp_s);  // t > 1: extrapolates along the last step
  }
  // Newest first: the samples a scan wants are almost always the last few.
  for (std::size_t age = 1; age < count_; ++age) {
    const PoseStamp& older = get(age);
    if (older.stamp_s <= stamp_s) return blend(older, get(age - 1), stamp_s);
  }
  return std::nullopt;
}

}  // namespace forklift::estimation
