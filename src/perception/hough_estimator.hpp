#pragma once
// The pallet-face estimator of seed 001 applied to a horizontal scan: a Hough line for the face,
// a scan along it for the block segments with gap closing, a segment-count check, and the pose
// from the two extreme end points (d = mean of their distances, alpha = asin(delta d / width)).
// The accumulator and buffers are allocated once; estimate() does not allocate.
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "hal/result.hpp"
#include "perception/closest_edge.hpp"

namespace forklift::perception {

struct HoughConfig {
  double theta_step_rad = 0.0087266;  // 0.5 deg
  double r_step_m = 0.01;
  double inlier_band_m = 0.03;  // points this close to the Hough line belong to the face
  double max_gap_m = 0.06;      // gaps up to this (or 2.5 point spacings) are closed
  double gap_spacings = 2.5;
  std::size_t expected_segments = 3;  // three blocks / stringers on the face
  std::size_t min_segment_points = 1;
};

inline constexpr const char* kTooFewSegments = "fewer face segments than expected";
inline constexpr const char* kNoHoughLine = "no line in the Hough accumulator";

struct HoughFace {
  Vec2 normal{1.0, 0.0};     // of the Hough line, away from the sensor
  Vec2 direction{0.0, 1.0};  // along the face, to the left
  double line_r = 0.0;       // distance of the line from the sensor
  std::size_t inliers = 0;
  std::size_t segments_seen = 0;  // before dropping the shortest ones
  // The expected_segments segments kept, right to left: [start, end] along `direction`, and the
  // sensor-frame end points.
  std::array<double, 8> seg_lo{}, seg_hi{};
  std::size_t segments = 0;
  Vec2 right_end{0.0, 0.0};
  Vec2 left_end{0.0, 0.0};
};

class HoughEstimator {
 public:
  static constexpr std::size_t kMaxThetaBins = 400;
  static constexpr std::size_t kMaxRBins = 2048;
  explicit HoughEstimator(HoughConfig config = {});

  // The face in `points` (sensor frame): normals within [theta_min, theta_max], line distances
  // within [r_min, r_max]. `spacing_m` is the point spacing along the face (for gap closing).
  Result<HoughFace> estimate(std::span<const Vec2> points, double theta_min, double theta_max,
                             double r_min, double r_max, double spacing_m);

 private:
  HoughConfig config_;
  std::vector<std::uint16_t> acc_;
  std::vector<Vec2> normals_;
  std::vector<double> along_;
  std::vector<Vec2> inlier_pts_;
};

}  // namespace forklift::perception
