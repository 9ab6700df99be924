#include "perception/face_bound.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "perception/closest_edge.hpp"

namespace forklift::perception {
namespace {

TEST(LineFitBound, HandComputedCases) {
  // Four points at s = -0.3, -0.1, 0.1, 0.3 seen face-on, sigma 10 mm:
  // sum (s - mean)^2 = 0.2, so sigma_yaw = 0.01 / sqrt(0.2); the offset at the centre is
  // sigma / sqrt(4).
  const std::vector<FaceRay> four{{-0.3, 1.0}, {-0.1, 1.0}, {0.1, 1.0}, {0.3, 1.0}};
  LineBound b = line_fit_bound(four, 0.01);
  EXPECT_EQ(b.points, 4);
  EXPECT_NEAR(b.sigma_yaw_rad, 0.01 / std::sqrt(0.2), 1e-12);
  EXPECT_NEAR(b.sigma_offset_m, 0.005, 1e-12);
  // Seen at 60 deg incidence the perpendicular noise halves, and so do both bounds.
  std::vector<FaceRay> oblique = four;
  for (FaceRay& r : oblique) r.cos_incidence = 0.5;
  b = line_fit_bound(oblique, 0.01);
  EXPECT_NEAR(b.sigma_yaw_rad, 0.5 * 0.01 / std::sqrt(0.2), 1e-12);
  EXPECT_NEAR(b.sigma_offset_m, 0.0025, 1e-12);
  // Unequal weights: s = 0, 0.2, 0.4 with cos = 1, 1, 0.5 (w = 1e4, 1e4, 4e4): weighted mean
  // 0.3, sum w (s - 0.3)^2 = 900 + 100 + 400 = 1400; sum w s^2 = 6800, sum w = 6e4.
  const std::vector<FaceRay> mixed{{0.0, 1.0}, {0.2, 1.0}, {0.4, 0.5}};
  b = line_fit_bound(mixed, 0.01);
  EXPECT_NEAR(b.sigma_yaw_rad, 1.0 / std::sqrt(1400.0), 1e-12);
  EXPECT_NEAR(b.sigma_offset_m, std::sqrt(6800.0 / (6e4 * 1400.0)), 1e-12);
}

TEST(LineFitBound, FewerThanTwoDistinctPointsIsUnbounded) {
  EXPECT_TRUE(std::isinf(line_fit_bound({}, 0.01).sigma_yaw_rad));
  const std::vector<FaceRay> one{{0.1, 1.0}};
  EXPECT_TRUE(std::isinf(line_fit_bound(one, 0.01).sigma_yaw_rad));
  const std::vector<FaceRay> same{{0.1, 1.0}, {0.1, 0.8}};
  EXPECT_TRUE(std::isinf(line_fit_bound(same, 0.01).sigma_yaw_rad));
  EXPECT_TRUE(std::isinf(line_fit_bound(same, 0.01).sigma_offset_m));
}

// The bound is what a line fit actually reaches: rays 0.25 deg apart hit a 0.8 m face 4 m away,
// yawed 20 deg, with 10 mm range noise; the total least squares fit's yaw scatter over 4000 scans
// matches sigma_yaw within a few per cent (and is never clearly below it).
TEST(LineFitBound, TotalLeastSquaresReachesTheBound) {
  const double sigma = 0.01, dist = 4.0, yaw = 20.0 * std::numbers::pi / 180.0;
  const Vec2 n{std::cos(yaw), std::sin(yaw)};  // face normal, away from the sensor
  const Vec2 t{-n.y(), n.x()};
  const Vec2 centre = n * dist;
  std::vector<Vec2> dirs;
  std::vector<FaceRay> rays;
  for (double a = -0.5; a <= 0.5; a += 0.25 * std::numbers::pi / 180.0) {
    const Vec2 u{std::cos(a), std::sin(a)};
    const double r = dist / n.dot(u);
    const double s = t.dot(u * r - centre);
    if (std::abs(s) > 0.4) continue;
    dirs.push_back(u);
    rays.push_back({s, std::abs(n.dot(u))});
  }
  ASSERT_GT(rays.size(), 20u);
  const LineBound b = line_fit_bound(rays, sigma);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<Vec2> pts(dirs.size());
  double sum2 = 0.0;
  const int scans = 4000;
  for (int k = 0; k < scans; ++k) {
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      pts[i] = dirs[i] * (dist / n.dot(dirs[i]) + noise(rng));
    }
    const auto fit = line_fit(pts);
    ASSERT_TRUE(fit.ok());
    const double e = std::atan2(fit->normal.y(), fit->normal.x()) - yaw;
    sum2 += e * e;
  }
  const double measured = std::sqrt(sum2 / scans);
  EXPECT_GT(measured / b.sigma_yaw_rad, 0.96);
  EXPECT_LT(measured / b.sigma_yaw_rad, 1.06);
}

}  // namespace
}  // namespace forklift::perception
