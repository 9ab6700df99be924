#include "perception/hough_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "hokuyo/scan.hpp"

namespace forklift::perception {

HoughEstimator::HoughEstimator(HoughConfig config)
    : config_(config),
      acc_(kMaxThetaBins * kMaxRBins),
      normals_(kMaxThetaBins),
      along_(hokuyo::kMaxSteps),
      inlier_pts_(hokuyo::kMaxSteps) {}

Result<HoughFace> HoughEstimator::estimate(std::span<const Vec2> points, double theta_min,
                                           double theta_max, double r_min, double r_max,
                                           double spacing_m) {
  if (points.empty()) return invalid_argument(kEmptySet);
  if (points.size() > along_.size()) return invalid_argument(kCapacity);
  if (!(theta_max > theta_min) || !(r_max > r_min)) return invalid_argument(kBadSweep);
  const auto n_theta = std::min<std::size_t>(
      kMaxThetaBins,
      static_cast<std::size_t>((theta_max - theta_min) / config_.theta_step_rad) + 1);
  const auto n_r = std::min<std::size_t>(
      kMaxRBins, static_cast<std::size_t>((r_max - r_min) / config_.r_step_m) + 1);
  const double theta_step =
      n_theta > 1 ? (theta_max - theta_min) / static_cast<double>(n_theta - 1) : 0.0;
  for (std::size_t t = 0; t < n_theta; ++t) {
    const double th = theta_min + theta_step * static_cast<double>(t);
    normals_[t] = Vec2{std::cos(th), std::sin(th)};
  }
  std::fill(acc_.begin(), acc_.begin() + static_cast<std::ptrdiff_t>(n_theta * n_r), 0);
  const double inv_r = 1.0 / config_.r_step_m;
  for (const Vec2& p : points) {
    for (std::size_t t = 0; t < n_theta; ++t) {
      const double r = normals_[t].dot(p);
      if (r < r_min || r >= r_max) continue;
      const auto bin = static_cast<std::size_t>((r - r_min) * inv_r);
      if (bin < n_r) ++acc_[t * n_r + bin];
    }
  }
  // The cell with most votes; a line straddling two r bins counts both (sliding pair).
  std::size_t best_t = 0, best_r = 0;
  int best = 0;
  for (std::size_t t = 0; t < n_theta; ++t) {
    const std::uint16_t* row = acc_.data() + t * n_r;
    for (std::size_t r = 0; r + 1 < n_r; ++r) {
      const int votes = row[r] + row[r + 1];
      if (votes > best) {
        best = votes;
        best_t = t;
        best_r = r;
      }
    }
  }
  if (best < 2) return invalid_argument(kNoHoughLine);

  HoughFace face;
  face.normal = normals_[best_t];
  face.direction = Vec2{-face.normal.y(), face.normal.x()};
  face.line_r = r_min + (static_cast<double>(best_r) + 1.0) * config_.r_step_m;
  std::size_t k = 0;
  for (const Vec2& p : points) {
    if (std::abs(face.normal.dot(p) - face.line_r) <= config_.inlier_band_m) {
      inlier_pts_[k] = p;
      along_[k] = face.direction.dot(p);
      ++k;
    }
  }
  face.inliers = k;
  if (k < config_.expected_segments) return invalid_argument(kTooFewSegments);
  std::sort(along_.begin(), along_.begin() + static_cast<std::ptrdiff_t>(k));

  // Scan along the line: gaps up to max_gap are closed, wider ones start a new segment.
  const double gap = std::max(config_.max_gap_m, config_.gap_spacings * spacing_m);
  std::array<double, 64> lo{}, hi{};
  std::array<std::size_t, 64> count{};
  std::size_t segs = 0;
  for (std::size_t i = 0; i < k; ++i) {
    if (segs == 0 || along_[i] - hi[segs - 1] > gap) {
      if (segs == lo.size()) break;
      lo[segs] = hi[segs] = along_[i];
      count[segs] = 1;
      ++segs;
    } else {
      hi[segs - 1] = along_[i];
      ++count[segs - 1];
    }
  }
  // Drop segments with too few points, then the shortest while there are more than expected.
  std::size_t kept = 0;
  for (std::size_t s = 0; s < segs; ++s) {
    if (count[s] < config_.min_segment_points) continue;
    lo[kept] = lo[s], hi[kept] = hi[s], count[kept] = count[s];
    ++kept;
  }
  face.segments_seen = kept;
  while (kept > config_.expected_segments) {
    std::size_t shortest = 0;
    for (std::size_t s = 1; s < kept; ++s) {
      if (hi[s] - lo[s] < hi[shortest] - lo[shortest]) shortest = s;
    }
    for (std::size_t s = shortest; s + 1 < kept; ++s) {
      lo[s] = lo[s + 1], hi[s] = hi[s + 1], count[s] = count[s + 1];
    }
    --kept;
  }
  if (kept < config_.expected_segments || kept > face.seg_lo.size())
    return invalid_argument(kTooFewSegments);
  face.segments = kept;
  for (std::size_t s = 0; s < kept; ++s) face.seg_lo[s] = lo[s], face.seg_hi[s] = hi[s];
  // The extreme end points are the inliers at the two ends.
  const double t_lo = lo[0], t_hi = hi[kept - 1];
  for (std::size_t i = 0; i < k; ++i) {
    const double t = face.direction.dot(inlier_pts_[i]);
    if (t == t_lo) face.right_end = inlier_pts_[i];
    if (t == t_hi) face.left_end = inlier_pts_[i];
  }
  return face;
}

}  // namespace forklift::perception
