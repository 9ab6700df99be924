#include "sim/lidar_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "sim/scene.hpp"

namespace forklift::sim {
namespace {

using hokuyo::RangeCode;
using hokuyo::Scan;

Eigen::Isometry3d at(double x, double y, double z) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(x, y, z));
  return t;
}

NoiseSpec no_noise() {
  NoiseSpec n;
  n.range_sigma_m = 0.0;
  n.range_sigma_far_m = 0.0;
  return n;
}

struct Segment {
  double y_min, y_max;
};

// Runs of consecutive beams that hit the plane x = face_x (the pallet's front face).
std::vector<Segment> face_segments(const Scan& s, double face_x) {
  std::vector<Segment> out;
  bool in = false;
  for (std::size_t i = 0; i < s.count; ++i) {
    const double a = s.angle_of(i);
    const bool on_face =
        s.valid(i) && std::abs(s.ranges_m[i] * std::cos(a) - face_x) < 0.002 && std::abs(a) < 0.6;
    const double y = s.valid(i) ? s.ranges_m[i] * std::sin(a) : 0.0;
    if (on_face && !in) out.push_back({y, y});
    if (on_face) {
      out.back().y_min = std::min(out.back().y_min, y);
      out.back().y_max = std::max(out.back().y_max, y);
    }
    in = on_face;
  }
  return out;
}

TEST(LidarModel, EpalFaceProfileFromTwoMetres) {
  Scene scene;
  PalletSpec spec;
  spec.x_m = 2.0;
  scene.objects.push_back(make_pallet(spec, 0.0));
  const RayCaster caster(scene);
  const LidarModel model(caster, no_noise(), 0);
  auto scan = std::make_unique<Scan>();
  model.render_truth(at(0, 0, 0.07), *scan);  // horizontal plane through the openings
  EXPECT_EQ(scan->count, 1081);
  EXPECT_NEAR(scan->angle_min_rad, -135.0 * std::numbers::pi / 180.0, 1e-12);

  const std::vector<Segment> seg = face_segments(*scan, 2.0);
  ASSERT_EQ(seg.size(), 3u);
  // Beams are 0.25 deg apart: 8.7 mm at 2 m, so each edge is known to within about that.
  const double tol = 0.01;
  const double blocks[3] = {-0.5275, 0.0, 0.5275};
  for (int b = 0; b < 3; ++b) {
    EXPECT_NEAR((seg[b].y_min + seg[b].y_max) / 2, blocks[b], tol) << b;
    EXPECT_NEAR(seg[b].y_max - seg[b].y_min, 0.145, 2 * tol) << b;
  }
  // The two openings between the blocks: 382.5 mm wide, centred at -+263.75 mm.
  for (int o = 0; o < 2; ++o) {
    const double lo = seg[o].y_max;
    const double hi = seg[o + 1].y_min;
    EXPECT_NEAR(hi - lo, 0.3825, 2 * tol) << o;
    EXPECT_NEAR((hi + lo) / 2, o == 0 ? -0.26375 : 0.26375, tol) << o;
  }
  // Straight through the middle of an opening there is nothing: no return.
  const std::size_t through = static_cast<std::size_t>(
      std::lround((std::atan2(0.26375, 2.0) - scan->angle_min_rad) / scan->angle_increment_rad));
  EXPECT_EQ(scan->codes[through], RangeCode::kNoObject);
  EXPECT_TRUE(std::isnan(scan->ranges_m[through]));
}

TEST(LidarModel, TineSensorRidesTheMast) {
  const SensorMounts mounts;
  CarriagePose pose;
  pose.x_m = 1.0;
  pose.mast_height_m = 1.0;
  Eigen::Isometry3d s = sensor_in_site(pose, mounts.tine);
  EXPECT_NEAR(s.translation().x(), 1.0 + 1.10, 1e-12);
  EXPECT_NEAR(s.translation().y(), 0.264, 1e-12);
  EXPECT_NEAR(s.translation().z(), 0.975, 1e-12);
  // Tilted forward 5 deg: the scan plane pitches down with the tines.
  pose.tilt_rad = 5.0 * std::numbers::pi / 180.0;
  s = sensor_in_site(pose, mounts.tine);
  const Eigen::Vector3d forward = s.linear() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(forward.z(), -std::sin(pose.tilt_rad), 1e-12);
  // The vertical sensors scan the x-z plane: step angle +90 deg looks straight up.
  const Eigen::Isometry3d left = sensor_in_site(CarriagePose{}, mounts.left);
  const Eigen::Vector3d up = left.linear() * Eigen::Vector3d::UnitY();
  EXPECT_NEAR(up.z(), 1.0, 1e-12);
  EXPECT_NEAR(left.translation().y(), 0.70, 1e-12);
}

TEST(LidarModel, TruckBedEdgeHeightSeenByTheVerticalSensor) {
  Scenario scenario;
  scenario.truck = TruckSpec{};
  scenario.truck->x_m = 3.0;
  scenario.truck->bed_height_m = 1.25;
  const Scene scene = build_scene(scenario);
  const RayCaster caster(scene);
  const LidarModel model(caster, no_noise(), 1);
  auto scan = std::make_unique<Scan>();
  CarriagePose pose;  // mast down: the left sensor is at z = 0.55
  const Eigen::Isometry3d sensor = sensor_in_site(pose, scenario.mounts.left);
  model.render_truth(sensor, *scan);
  double top_of_face = 0.0;
  int below_bed = 0;
  int above_edge_at_face = 0;
  for (std::size_t i = 0; i < scan->count; ++i) {
    if (!scan->valid(i)) continue;
    const Eigen::Vector3d p =
        sensor * Eigen::Vector3d(scan->ranges_m[i] * std::cos(scan->angle_of(i)),
                                 scan->ranges_m[i] * std::sin(scan->angle_of(i)), 0.0);
    if (std::abs(p.x() - 3.0) < 0.002) {
      top_of_face = std::max(top_of_face, p.z());
      if (p.z() > 1.25 + 1e-6) ++above_edge_at_face;
    }
    if (p.x() > 3.0 && p.z() > 0.01 && p.z() < 1.0) ++below_bed;  // undercarriage and wheels
  }
  // The highest return on the bed's rear face is its edge, to within one beam (~1.4 cm here).
  EXPECT_LE(top_of_face, 1.25 + 1e-6);
  EXPECT_GT(top_of_face, 1.25 - 0.015);
  EXPECT_EQ(above_edge_at_face, 0);
  EXPECT_GT(below_bed, 10);
}

TEST(LidarModel, ErrorCodesForNoReturnAndTooNear) {
  Scene scene;
  ClutterBox c;
  c.x_m = 0.05 + 0.25;  // its face 5 cm ahead of the sensor
  c.length_m = 0.5;
  c.width_m = 0.02;
  c.height_m = 1.0;
  scene.objects.push_back(make_clutter(c, 0));
  scene.ground = false;
  const RayCaster caster(scene);
  const LidarModel model(caster, no_noise(), 0);
  auto scan = std::make_unique<Scan>();
  model.render_truth(at(0, 0, 0.5), *scan);
  EXPECT_EQ(scan->codes[540], RangeCode::kTooNear);
  EXPECT_TRUE(std::isnan(scan->ranges_m[540]));
  EXPECT_EQ(scan->codes[0], RangeCode::kNoObject);
  EXPECT_EQ(scan->codes[1080], RangeCode::kNoObject);
}

// A wall 5 m ahead covering the central beams.
struct Wall {
  Scene scene;
  Wall() {
    ClutterBox c;
    c.x_m = 5.1;
    c.length_m = 0.2;
    c.width_m = 8.0;
    c.height_m = 2.0;
    scene.objects.push_back(make_clutter(c, 0));
  }
};

TEST(LidarModel, GaussianNoiseAndDropoutStatistics) {
  Wall wall;
  const RayCaster caster(wall.scene);
  NoiseSpec noise;
  noise.range_sigma_m = 0.01;
  noise.dropout = 0.1;
  noise.seed = 42;
  const LidarModel model(caster, noise, 0);
  const LidarModel truth(caster, no_noise(), 0);
  auto clean = std::make_unique<Scan>();
  auto scan = std::make_unique<Scan>();
  truth.render_truth(at(0, 0, 0.5), *clean);
  double sum = 0.0, sum2 = 0.0;
  double n = 0, dropped = 0, hits = 0;
  for (std::uint64_t k = 0; k < 100; ++k) {
    model.render(at(0, 0, 0.5), k, *scan);
    for (std::size_t i = 0; i < scan->count; ++i) {
      if (!clean->valid(i)) continue;
      ++hits;
      if (!scan->valid(i)) {
        EXPECT_EQ(scan->codes[i], RangeCode::kNoObject);
        ++dropped;
        continue;
      }
      const double e = scan->ranges_m[i] - clean->ranges_m[i];
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  ASSERT_GT(hits, 10000);
  const double mean = sum / n;
  const double sigma = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.0005);
  EXPECT_NEAR(sigma, 0.01, 0.0005);
  EXPECT_NEAR(dropped / hits, 0.1, 0.01);
}

TEST(LidarModel, FarRangesUseTheFarSigma) {
  Scene scene;
  ClutterBox c;
  c.x_m = 15.1;
  c.length_m = 0.2;
  c.width_m = 4.0;
  c.height_m = 2.0;
  scene.objects.push_back(make_clutter(c, 0));
  const RayCaster caster(scene);
  NoiseSpec noise;
  noise.range_sigma_m = 0.01;
  noise.range_sigma_far_m = 0.03;
  const LidarModel model(caster, noise, 0);
  auto scan = std::make_unique<Scan>();
  double sum2 = 0.0;
  double n = 0;
  for (std::uint64_t k = 0; k < 200; ++k) {
    model.render(at(0, 0, 0.5), k, *scan);
    for (std::size_t i = 530; i <= 550; ++i) {
      const double truth = 15.0 / std::cos(scan->angle_of(i));
      sum2 += std::pow(scan->ranges_m[i] - truth, 2);
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.03, 0.003);
}

TEST(LidarModel, DeterministicBySeedAndScanIndex) {
  Wall wall;
  const RayCaster caster(wall.scene);
  NoiseSpec noise;
  noise.dropout = 0.05;
  noise.mixed_pixels = true;
  noise.extrinsic_yaw_sigma_deg = 0.5;
  noise.seed = 9;
  auto a = std::make_unique<Scan>();
  auto b = std::make_unique<Scan>();
  const LidarModel m1(caster, noise, 2);
  const LidarModel m2(caster, noise, 2);
  m1.render(at(0, 0, 0.5), 17, *a);
  m2.render(at(0, 0, 0.5), 17, *b);
  for (std::size_t i = 0; i < a->count; ++i) {
    ASSERT_EQ(a->codes[i], b->codes[i]) << i;
    if (a->valid(i)) {
      ASSERT_EQ(a->ranges_m[i], b->ranges_m[i]) << i;
    }
  }
  EXPECT_TRUE(m1.extrinsic_error().isApprox(m2.extrinsic_error()));
  EXPECT_FALSE(m1.extrinsic_error().isApprox(Eigen::Isometry3d::Identity()));
  // Another scan index, another seed or another sensor: other noise.
  const auto differs = [&](const LidarModel& m, std::uint64_t index) {
    m.render(at(0, 0, 0.5), index, *b);
    int d = 0;
    for (std::size_t i = 0; i < a->count; ++i) {
      if (a->valid(i) && b->valid(i) && a->ranges_m[i] != b->ranges_m[i]) ++d;
    }
    return d;
  };
  EXPECT_GT(differs(m1, 18), 100);
  NoiseSpec other = noise;
  other.seed = 10;
  EXPECT_GT(differs(LidarModel(caster, other, 2), 17), 100);
  EXPECT_GT(differs(LidarModel(caster, noise, 1), 17), 100);
}

TEST(LidarModel, ExtrinsicErrorTurnsTheScan) {
  Wall wall;
  const RayCaster caster(wall.scene);
  NoiseSpec noise = no_noise();
  noise.extrinsic_yaw_sigma_deg = 1.0;
  const LidarModel model(caster, noise, 0);
  const Eigen::Vector3d fx = model.extrinsic_error().linear() * Eigen::Vector3d::UnitX();
  const double yaw = std::atan2(fx.y(), fx.x());
  EXPECT_GT(std::abs(yaw), 1e-4);
  EXPECT_LT(std::abs(yaw), 5.0 * std::numbers::pi / 180.0);
  // The wall appears rotated: the ranges of beams at +-a differ accordingly.
  auto scan = std::make_unique<Scan>();
  model.render(at(0, 0, 0.5), 0, *scan);
  const std::size_t i = 540 + 120;  // +30 deg
  const std::size_t j = 540 - 120;
  const double expect_i = 5.0 / std::cos(scan->angle_of(i) + yaw);
  const double expect_j = 5.0 / std::cos(scan->angle_of(j) + yaw);
  EXPECT_NEAR(scan->ranges_m[i], expect_i, 1e-4);
  EXPECT_NEAR(scan->ranges_m[j], expect_j, 1e-4);
}

TEST(LidarModel, MixedPixelsFallBetweenForegroundAndBackground) {
  // A post 2 m ahead in front of the wall at 5 m: every beam at its edges is a candidate.
  Wall wall;
  ClutterBox post;
  post.x_m = 2.05;
  post.length_m = 0.1;
  post.width_m = 0.3;
  post.height_m = 2.0;
  wall.scene.objects.push_back(make_clutter(post, 1));
  const RayCaster caster(wall.scene);
  NoiseSpec noise = no_noise();
  noise.mixed_pixels = true;
  noise.mixed_pixel_probability = 1.0;
  const LidarModel model(caster, noise, 0);
  auto scan = std::make_unique<Scan>();
  auto clean = std::make_unique<Scan>();
  model.render_truth(at(0, 0, 0.5), *clean);
  int mixed = 0;
  for (std::uint64_t k = 0; k < 20; ++k) {
    model.render(at(0, 0, 0.5), k, *scan);
    for (std::size_t i = 0; i < scan->count; ++i) {
      if (!clean->valid(i) || scan->ranges_m[i] == clean->ranges_m[i]) continue;
      // Only beams beside the post's two edges change, and only to a range between 2 and 5 m.
      EXPECT_GT(scan->ranges_m[i], 2.0f);
      EXPECT_LT(scan->ranges_m[i], 5.1f);
      const bool next_to_edge = std::abs(clean->ranges_m[i] - clean->ranges_m[i + 1]) > 1.0f ||
                                std::abs(clean->ranges_m[i] - clean->ranges_m[i - 1]) > 1.0f;
      EXPECT_TRUE(next_to_edge) << i;
      ++mixed;
    }
  }
  EXPECT_EQ(mixed, 2 * 20);  // one beam per edge per scan at probability 1
}

}  // namespace
}  // namespace forklift::sim
