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
    // Below the bed top: the edge bracket, within half a ray spacing (13 mm at 3 m); above it,
    // the highest returns with their correction.
    EXPECT_EQ(d.left.bracketed, z_s < 1.25) << z_s;
    EXPECT_NEAR(d.height_m, 1.25, z_s < 1.25 ? 0.0066 : 0.015) << z_s;
    EXPECT_NEAR(d.x_m, 3.0, 0.01) << z_s;
    EXPECT_NEAR(d.y_m, 0.0, 1e-9) << z_s;
    EXPECT_NEAR(d.yaw_rad, 5.0 * kDeg, 0.3 * kDeg) << z_s;
    EXPECT_NEAR(d.left.distance_m, 3.0 - 0.45 * std::tan(t.yaw), 0.01);
  }
}

TEST(TruckDetector, AnEdgeAtTheNearCutIsNotAnEdge) {
  // The carriage raised over the bed (a place): the deck runs under the sensor into the
  // min_forward cut. Its nearest returns are not the edge, which is behind the cut.
  std::mt19937_64 rng(3);
  const double z_s = 1.9;
  TruckDetector det(config_at(z_s));
  for (const double edge : {0.1, 0.2, 0.25}) {
    const Truck t{1.25, edge, 0.0};
    const auto l = vertical_scan(t, det.config().left.y_m, z_s, {0.0, 0.0, false}, rng);
    const auto r = vertical_scan(t, det.config().right.y_m, z_s, {0.0, 0.0, false}, rng);
    const auto d = det.detect(*l, *r);
    EXPECT_FALSE(d.detected) << edge << " m: " << d.x_m;
    EXPECT_STREQ(d.left.reason, "bed edge too near the sensor") << edge;
  }
  // Just clear of the cut it is measured again.
  const Truck t{1.25, 0.6, 0.0};
  const auto l = vertical_scan(t, det.config().left.y_m, z_s, {0.0, 0.0, false}, rng);
  const auto r = vertical_scan(t, det.config().right.y_m, z_s, {0.0, 0.0, false}, rng);
  const auto d = det.detect(*l, *r);
  ASSERT_TRUE(d.detected) << d.reason << " / " << d.left.reason << " " << d.left.distance_m;
  EXPECT_NEAR(d.x_m, 0.6, 0.01);
}

TEST(TruckDetector, EdgeBracketHeightIsTheMidpointAtTheFace) {
  // Sensor 1.0 m high, face 4.0 m ahead; the rays meet the face 0.25 m and 0.27 m above the
  // sensor, so the edge is estimated at 1.0 + 0.26 m.
  EXPECT_NEAR(edge_bracket_height(1.0, 4.0, std::atan(0.25 / 4.0), std::atan(0.27 / 4.0)), 1.26,
              1e-12);
  // Rays below the sensor (a bed lower than the sensor, seen from above its face).
  EXPECT_NEAR(edge_bracket_height(1.5, 2.0, std::atan(-0.4 / 2.0), std::atan(-0.3 / 2.0)), 1.15,
              1e-12);
}

// Noise-free beds swept finely in height, the sensor below the bed top: the height comes from the
// bracket of the highest face ray and the next ray up, so the error is within half a vertical ray
// spacing at the face and has no bias (the highest return alone is half a spacing low on average).
TEST(TruckDetector, BracketHeightErrorIsWithinHalfASpacing) {
  std::mt19937_64 rng(5);
  const double z_s = 1.0;
  TruckDetector det(config_at(z_s));
  for (double x0 : {2.5, 4.5}) {
    std::vector<double> err;
    double worst_ratio = 0.0;
    for (double h = 1.20; h < 1.30; h += 0.0013) {
      const Truck t{h, x0, 0.0};
      const auto l = vertical_scan(t, 0.45, z_s, {0.0, 0.0, false}, rng);
      const auto r = vertical_scan(t, -0.45, z_s, {0.0, 0.0, false}, rng);
      const auto d = det.detect(*l, *r);
      ASSERT_TRUE(d.detected) << d.reason << " h=" << h;
      EXPECT_TRUE(d.left.bracketed);
      EXPECT_TRUE(d.right.bracketed);
      const double e = std::atan((h - z_s) / x0);
      const double spacing = x0 * 0.25 * kDeg / (std::cos(e) * std::cos(e));
      err.push_back(d.height_m - h);
      worst_ratio = std::max(worst_ratio, std::abs(d.height_m - h) / spacing);
    }
    double mean = 0.0;
    for (double e : err) mean += e / static_cast<double>(err.size());
    const double spacing = x0 * 0.25 * kDeg;
    EXPECT_LE(worst_ratio, 0.5 + 0.02) << x0;
    EXPECT_LE(std::abs(mean), 0.1 * spacing) << x0;
  }
}

// A pallet and its load standing on the bed a few centimetres behind the edge lie in the band
// [d, d + epsilon]: the band's top is the top of the load, 1.3 m above the bed, and no face ray
// at the edge's distance is near it. The bed's own face top (face_top_at_edge) is the edge, with a
// bumper flush with the edge under the bed (a face at the same distance, lower) not taken for it.
TEST(TruckDetector, APalletAndLoadStandingBehindTheEdgeAreNotTheBed) {
  const double z_s = 1.0, h = 1.25;
  for (const double x0 : {3.0, 5.5}) {
    for (const double gap : {0.06, 0.08, 0.15}) {
      for (const bool noisy : {false, true}) {
        SCOPED_TRACE(::testing::Message() << "x0=" << x0 << " gap=" << gap << " noisy=" << noisy);
        std::mt19937_64 rng(11);
        testing::Scene scene;
        scene.add_wall({0.3, -z_s}, {40.0, -z_s});
        scene.add_box({x0 + 3.5, h - 0.08 - z_s}, 0.0, 3.5, 0.08);      // deck
        scene.add_box({x0 + 0.05, h - 0.165 - z_s}, 0.0, 0.05, 0.085);  // sill under its edge
        scene.add_box({x0 + 0.05, h - 0.45 - z_s}, 0.0, 0.05, 0.06);    // bumper, flush
        // A block's column of the pallet (0.144 m) and the load on it, 1.2 m high.
        scene.add_box({x0 + gap + 0.6, h + 0.672 - z_s}, 0.0, 0.6, 0.672);
        const testing::NoiseModel noise =
            noisy ? testing::NoiseModel{} : testing::NoiseModel{0.0, 0.0, false};
        const auto scan = testing::render(scene, noise, rng);
        TruckDetector det(config_at(z_s));
        TruckSide side;
        std::uint64_t before = 0, after = 0;
        {
          core::alloc_counter::ScopedCounting counting;
          before = core::alloc_counter::thread_count();
          side = det.detect_side(*scan, det.config().left);
          after = core::alloc_counter::thread_count();
        }
        EXPECT_EQ(after, before);  // the fallback allocates nothing either
        ASSERT_TRUE(side.ok) << side.reason;
        EXPECT_TRUE(side.bracketed);
        // Within half a ray spacing at the face (and the noise's pull on the face distance).
        const double spacing = x0 * 0.25 * kDeg;
        EXPECT_NEAR(side.height_m, h, 0.5 * spacing + (noisy ? 0.01 : 1e-3));
        EXPECT_NEAR(side.distance_m, x0, noisy ? 0.01 : 1e-3);
      }
    }
  }
}

// With nothing behind the edge it is the bed's top as before, the face top found near the band's
// top; face_top_at_edge on the same scan agrees with it.
TEST(TruckDetector, FaceTopAtTheEdgeKnownAnswers) {
  std::mt19937_64 rng(12);
  const double z_s = 1.0, x0 = 4.0, h = 1.3;
  testing::Scene scene;
  scene.add_wall({0.3, -z_s}, {40.0, -z_s});
  scene.add_box({x0 + 3.5, h - 0.08 - z_s}, 0.0, 3.5, 0.08);    // deck
  scene.add_box({x0 + 0.05, h - 0.45 - z_s}, 0.0, 0.05, 0.06);  // bumper, flush
  const auto scan = testing::render(scene, {0.0, 0.0, false}, rng);
  const VerticalLidarMount mount{0.0, 0.45, z_s, 0.0, true};
  std::vector<double> scratch(hokuyo::kMaxSteps);
  const auto top = face_top_at_edge(*scan, mount, x0, 0.2, 0.03, scratch);
  ASSERT_TRUE(top.has_value());
  // The highest ray on the deck's face: under the bed top, the next one above it.
  const double below = z_s + x0 * std::tan(scan->angle_of(top->step));
  const double above = z_s + x0 * std::tan(scan->angle_of(top->step + 1));
  EXPECT_LT(below, h);
  EXPECT_GT(above, h);
  EXPECT_NEAR(top->distance_m, x0, 1e-3);
  EXPECT_EQ(top->rays_over, 1);
  // Nothing at that distance: no face top.
  EXPECT_FALSE(face_top_at_edge(*scan, mount, x0 + 1.0, 0.2, 0.03, scratch).has_value());
  TruckDetector det(config_at(z_s));
  const TruckSide side = det.detect_side(*scan, mount);
  ASSERT_TRUE(side.bracketed);
  EXPECT_NEAR(
      side.height_m,
      edge_bracket_height(z_s, x0, scan->angle_of(top->step), scan->angle_of(top->step + 1)), 1e-6);
}

// A lone return between the face and the surface behind it, just above the highest face ray, may
// be a mixed pixel whose beam straddled the edge: the bracket then reaches to the ray after it.
TEST(TruckDetector, MixedPixelAtTheEdgeWidensTheBracket) {
  std::mt19937_64 rng(6);
  const double z_s = 1.0, x0 = 3.0;
  const Truck t{1.25, x0, 0.0};
  testing::Scene scene;
  scene.add_wall({0.3, -z_s}, {40.0, -z_s});
  scene.add_box({x0 + 3.5, t.height - 0.08 - z_s}, 0.0, 3.5, 0.08);  // deck
  scene.add_box({x0 + 3.5, t.height - 0.30 - z_s}, 0.0, 3.2, 0.14);  // beams
  scene.add_box({x0 + 0.3, t.height + 0.5 - z_s}, 0.0, 0.1, 0.5);    // load behind the edge
  auto scan = testing::render(scene, {0.0, 0.0, false}, rng);
  TruckDetector det(config_at(z_s));
  const auto clean = det.detect_side(*scan, det.config().left);
  ASSERT_TRUE(clean.ok);
  ASSERT_TRUE(clean.bracketed);
  // The highest face ray and the one above it (angles increase upwards).
  std::size_t top = 0;
  for (std::size_t i = 0; i < scan->count; ++i) {
    if (scan->valid(i) && std::abs(scan->ranges_m[i] * std::cos(scan->angle_of(i)) - x0) < 0.01 &&
        scan->ranges_m[i] * std::sin(scan->angle_of(i)) < t.height - z_s) {
      top = i;
    }
  }
  const double a0 = scan->angle_of(top), a1 = scan->angle_of(top + 1), a2 = scan->angle_of(top + 2);
  EXPECT_NEAR(clean.height_m, edge_bracket_height(z_s, x0, a0, a1), 1e-3);
  // The ray above now returns halfway between the face and the load.
  scan->ranges_m[top + 1] = static_cast<float>((x0 + 0.1) / std::cos(a1));
  const auto mixed = det.detect_side(*scan, det.config().left);
  ASSERT_TRUE(mixed.bracketed);
  EXPECT_NEAR(mixed.height_m, edge_bracket_height(z_s, x0, a0, a2), 1e-3);
  // Something nearer than the face above it: no bracket (the correction of the highest return).
  scan->ranges_m[top + 1] = static_cast<float>((x0 - 0.5) / std::cos(a1));
  const auto blocked = det.detect_side(*scan, det.config().left);
  EXPECT_FALSE(blocked.bracketed);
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
