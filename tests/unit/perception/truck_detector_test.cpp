#include "perception/truck_detector.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/alloc_counter.hpp"
#include "scene_synth.hpp"

namespace forklift::perception {
namespace {

using testing::kDeg;

struct Truck {
  double height;  // bed top above the ground
  double x0;      // bed edge where it crosses y = 0 (vehicle frame)
  double yaw;     // direction into the bed
};

// The vertical scan plane at lateral offset y_s, seen from a sensor z_s above the ground:
// scene coordinates (forward, up - z_s).
std::unique_ptr<hokuyo::Scan> vertical_scan(const Truck& t, double y_s, double z_s,
                                            const testing::NoiseModel& noise,
                                            std::mt19937_64& rng) {
  const double edge = t.x0 - y_s * std::tan(t.yaw);  // where the bed edge cuts this plane
  testing::Scene scene;
  scene.add_wall({0.3, -z_s}, {40.0, -z_s});                             // ground
  scene.add_box({edge + 3.5, t.height - 0.08 - z_s}, 0.0, 3.5, 0.08);    // bed deck
  scene.add_box({edge + 3.5, t.height - 0.30 - z_s}, 0.0, 3.2, 0.14);    // chassis beams
  scene.add_box({edge + 1.2, 0.50 - z_s}, 0.0, 0.50, 0.50);              // rear wheels
  scene.add_box({edge + 0.05, t.height - 0.45 - z_s}, 0.0, 0.05, 0.06);  // bumper bar
  return testing::render(scene, noise, rng);
}

TruckDetectorConfig config_at(double z_s) {
  TruckDetectorConfig c;
  c.left.z_m = z_s;
  c.right.z_m = z_s;
  return c;
}

TEST(TruckDetector, MeasuresHeightDistanceAndHeadingWithoutNoise) {
  std::mt19937_64 rng(1);
  const Truck t{1.25, 3.0, 5.0 * kDeg};
  for (double z_s : {0.8, 1.6}) {  // sensor below and above the bed top
    TruckDetector det(config_at(z_s));
    const auto l = vertical_scan(t, det.config().left.y_m, z_s, {0.0, 0.0, false}, rng);
    const auto r = vertical_scan(t, det.config().right.y_m, z_s, {0.0, 0.0, false}, rng);
    const auto d = det.detect(*l, *r);
    ASSERT_TRUE(d.detected) << d.reason << " z_s=" << z_s;
    EXPECT_NEAR(d.height_m, 1.25, 0.015) << z_s;
    EXPECT_NEAR(d.x_m, 3.0, 0.01) << z_s;
    EXPECT_NEAR(d.y_m, 0.0, 1e-9) << z_s;
    EXPECT_NEAR(d.yaw_rad, 5.0 * kDeg, 0.3 * kDeg) << z_s;
    EXPECT_NEAR(d.left.distance_m, 3.0 - 0.45 * std::tan(t.yaw), 0.01);
  }
}

TEST(TruckDetector, NoisyBedsWithinTheIssueTargets) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> h(1.0, 1.6), x(2.0, 5.0), yaw(-10 * kDeg, 10 * kDeg),
      zs(0.6, 1.9);
  std::vector<double> eh, ed, ey;
  int detected = 0;
  const int trials = 150;
  for (int k = 0; k < trials; ++k) {
    const Truck t{h(rng), x(rng), yaw(rng)};
    const double z_s = zs(rng);
    TruckDetector det(config_at(z_s));
    const auto l = vertical_scan(t, det.config().left.y_m, z_s, {}, rng);
    const auto r = vertical_scan(t, det.config().right.y_m, z_s, {}, rng);
    const auto d = det.detect(*l, *r);
    if (!d.detected) {
      ADD_FAILURE() << d.reason << " h=" << t.height << " x=" << t.x0 << " z_s=" << z_s;
      continue;
    }
    ++detected;
    eh.push_back(std::abs(d.height_m - t.height));
    ed.push_back(std::abs(d.x_m - t.x0));
    ey.push_back(std::abs(d.yaw_rad - t.yaw));
  }
  const auto p95 = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(0.95 * static_cast<double>(v.size() - 1))];
  };
  EXPECT_EQ(detected, trials);
  ASSERT_EQ(eh.size(), static_cast<std::size_t>(trials));
  ASSERT_EQ(ed.size(), eh.size());
  EXPECT_LE(p95(eh), 0.015);
  EXPECT_LE(p95(ed), 0.020);
  EXPECT_LE(p95(ey), 1.5 * kDeg);
}

TEST(TruckDetector, ChecksConsistencyAndThePrior) {
  std::mt19937_64 rng(3);
  TruckDetector det(config_at(1.0));
  const auto l = vertical_scan({1.25, 3.0, 0.0}, 0.45, 1.0, {0.0, 0.0, false}, rng);
  const auto r_low = vertical_scan({1.10, 3.0, 0.0}, -0.45, 1.0, {0.0, 0.0, false}, rng);
  EXPECT_STREQ(det.detect(*l, *r_low).reason, "left and right bed heights differ");
  // A step van (0.6 m) is outside the default prior.
  const auto l2 = vertical_scan({0.60, 3.0, 0.0}, 0.45, 1.0, {0.0, 0.0, false}, rng);
  const auto r2 = vertical_scan({0.60, 3.0, 0.0}, -0.45, 1.0, {0.0, 0.0, false}, rng);
  const auto d2 = det.detect(*l2, *r2);
  EXPECT_FALSE(d2.detected);
  EXPECT_STREQ(d2.reason, "bed height outside the prior");
  EXPECT_NEAR(d2.height_m, 0.60, 0.02);
  // Nothing but ground in one scan.
  testing::Scene ground;
  ground.add_wall({0.3, -1.0}, {40.0, -1.0});
  const auto empty = testing::render(ground, {}, rng);
  const auto d3 = det.detect(*empty, *r2);
  EXPECT_STREQ(d3.reason, "left scan: no bed edge");
  EXPECT_STREQ(d3.left.reason, "too few points above the ground");
  // The gesture ray places the bed where it meets the edge.
  TruckDetectorConfig with_gesture = config_at(1.0);
  with_gesture.prior.gesture = Vec2{3.0, 1.0};
  TruckDetector g(with_gesture);
  const auto lg = vertical_scan({1.25, 3.0, 0.0}, 0.45, 1.0, {0.0, 0.0, false}, rng);
  const auto rg = vertical_scan({1.25, 3.0, 0.0}, -0.45, 1.0, {0.0, 0.0, false}, rng);
  const auto dg = g.detect(*lg, *rg);
  ASSERT_TRUE(dg.detected);
  EXPECT_NEAR(dg.x_m, 3.0, 0.01);
  EXPECT_NEAR(dg.y_m, 1.0, 0.01);
}

TEST(TruckDetector, DoesNotAllocatePerScan) {
  std::mt19937_64 rng(4);
  TruckDetector det(config_at(1.0));
  const auto l = vertical_scan({1.3, 4.0, 0.1}, 0.45, 1.0, {}, rng);
  const auto r = vertical_scan({1.3, 4.0, 0.1}, -0.45, 1.0, {}, rng);
  std::uint64_t before = 0, after = 0;
  bool ok = true;
  {
    core::alloc_counter::ScopedCounting counting;
    before = core::alloc_counter::thread_count();
    for (int i = 0; i < 3; ++i) ok = ok && det.detect(*l, *r).detected;
    after = core::alloc_counter::thread_count();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(after, before);
}

}  // namespace
}  // namespace forklift::perception
