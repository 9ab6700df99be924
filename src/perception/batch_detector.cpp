#include "perception/batch_detector.hpp"

#include <Eigen/LU>
#include <cmath>

namespace forklift::perception {

namespace {

Eigen::Vector3d state(const PalletDetection& d) {
  return {d.x_m, d.y_m, d.yaw_rad};
}

double wrap(double a) {
  return std::remainder(a, 2.0 * 3.14159265358979323846);
}

}  // namespace

bool BatchDetector::add(double height_m, const PalletDetection& detection) {
  if (count_ == entries_.size()) return false;
  std::size_t i = count_;
  while (i > 0 && entries_[i - 1].height_m > height_m) {
    entries_[i] = entries_[i - 1];
    --i;
  }
  entries_[i] = Entry{height_m, detection};
  ++count_;
  return true;
}

BatchResult BatchDetector::evaluate() const {
  BatchResult best;
  best.reason = "no detections";
  const Eigen::Matrix3d r =
      Eigen::Vector3d(config_.sigma_x_m * config_.sigma_x_m, config_.sigma_y_m * config_.sigma_y_m,
                      config_.sigma_yaw_rad * config_.sigma_yaw_rad)
          .asDiagonal();
  const Eigen::Matrix3d r_inv = r.inverse();
  std::size_t best_len = 0;
  double best_spread = 0.0;
  bool any_run = false;
  // Maximal runs only: a run ends at a non-detection or at a detection that disagrees with it,
  // which then starts the next run. (A sub-run of an object consistent over half a metre is not a
  // slot.)
  for (std::size_t i = 0, next = 0; i < count_; i = next) {
    next = i + 1;
    if (!entries_[i].detection.detected) continue;
    // Grow a run upwards while each new detection agrees with the run's mean.
    Eigen::Vector3d sum = state(entries_[i].detection);
    std::size_t n = 1;
    double spread = 0.0;
    std::size_t j = i + 1;
    for (; j < count_ && entries_[j].detection.detected; ++j) {
      const Eigen::Vector3d mean = sum / static_cast<double>(n);
      Eigen::Vector3d e = state(entries_[j].detection) - mean;
      e.z() = wrap(e.z());
      // The new detection's noise plus the uncertainty of the mean so far.
      const double d2 = e.dot((r_inv * static_cast<double>(n) / static_cast<double>(n + 1)) * e);
      if (d2 > config_.gate_chi2) break;
      sum += mean + e;
      spread += d2;
      ++n;
    }
    next = j;
    any_run = true;
    const double span = entries_[j - 1].height_m - entries_[i].height_m;
    const bool span_ok = span >= config_.min_span_m && span <= config_.max_span_m;
    if (n < config_.min_detections || !span_ok) {
      if (best_len == 0) {
        best.reason = n < config_.min_detections ? "too few consistent detections"
                                                 : "detections span a height unlike a pallet slot";
      }
      continue;
    }
    if (n > best_len || (n == best_len && spread < best_spread)) {
      best_len = n;
      best_spread = spread;
      best = BatchResult{};
      best.detected = true;
      best.used = n;
      best.slot_bottom_m = entries_[i].height_m;
      best.slot_top_m = entries_[j - 1].height_m;
      // The averaged detection and the covariance of the mean.
      PalletDetection m = entries_[i].detection;
      double sx = 0, sy = 0, ss = 0, sc = 0, sw = 0, slc = 0, slw = 0, src = 0, srw = 0;
      for (std::size_t k = i; k < j; ++k) {
        const PalletDetection& d = entries_[k].detection;
        sx += d.x_m, sy += d.y_m, ss += std::sin(d.yaw_rad), sc += std::cos(d.yaw_rad);
        sw += d.width_m, slc += d.left.center_m, slw += d.left.width_m;
        src += d.right.center_m, srw += d.right.width_m;
      }
      const double inv = 1.0 / static_cast<double>(n);
      m.x_m = sx * inv, m.y_m = sy * inv, m.yaw_rad = std::atan2(ss, sc), m.width_m = sw * inv;
      m.left = {slc * inv, slw * inv};
      m.right = {src * inv, srw * inv};
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      for (std::size_t k = i; k < j; ++k) {
        Eigen::Vector3d e = state(entries_[k].detection) - state(m);
        e.z() = wrap(e.z());
        scatter += e * e.transpose();
      }
      // Covariance of one detection: the scatter shrunk towards the configured single-scan noise
      // (worth two pseudo-detections, so a short run is not over-confident); of the mean: / n.
      const Eigen::Matrix3d single = (scatter + 2.0 * r) / (static_cast<double>(n - 1) + 2.0);
      best.covariance = single * inv;
      best.mean = m;
    }
  }
  if (!any_run && count_ > 0) best.reason = "no detections";
  return best;
}

}  // namespace forklift::perception
