#include "sim/ray_caster.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "sim/scene.hpp"

namespace forklift::sim {
namespace {

TEST(RayBoxEntry, HandComputedDistances) {
  int axis = -1;
  // Straight ahead onto the face x = 2.
  EXPECT_DOUBLE_EQ(ray_box_entry({0, 0, 0}, {1, 0, 0}, box(2, 3, -1, 1, -1, 1), 100.0, axis), 2.0);
  EXPECT_EQ(axis, 0);
  // 45 degrees onto the corner region: enters at (1, 1) through the x and y faces at once.
  const Eigen::Vector3d diag = Eigen::Vector3d(1, 1, 0).normalized();
  EXPECT_NEAR(ray_box_entry({0, 0, 0}, diag, box(1, 2, 1, 2, -1, 1), 100.0, axis), std::sqrt(2.0),
              1e-12);
  // 45 degrees, entering through the y face: box x [0, 5], y [2, 3] -> hits y = 2 at x = 2.
  EXPECT_NEAR(ray_box_entry({0, 0, 0}, diag, box(0, 5, 2, 3, -1, 1), 100.0, axis),
              2.0 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(axis, 1);
  // From above: z face at 1 from origin z = 4 looking down.
  EXPECT_DOUBLE_EQ(ray_box_entry({0.5, 0.5, 4}, {0, 0, -1}, box(0, 1, 0, 1, 0, 1), 100.0, axis),
                   3.0);
  EXPECT_EQ(axis, 2);
  // Misses: beside, behind, parallel outside the slab, beyond the range.
  EXPECT_LT(ray_box_entry({0, 0, 0}, {1, 0, 0}, box(2, 3, 0.5, 1, -1, 1), 100.0, axis), 0.0);
  EXPECT_LT(ray_box_entry({0, 0, 0}, {-1, 0, 0}, box(2, 3, -1, 1, -1, 1), 100.0, axis), 0.0);
  EXPECT_LT(ray_box_entry({0, 0, 2}, {1, 0, 0}, box(2, 3, -1, 1, -1, 1), 100.0, axis), 0.0);
  EXPECT_LT(ray_box_entry({0, 0, 0}, {1, 0, 0}, box(2, 3, -1, 1, -1, 1), 1.5, axis), 0.0);
  // Starting inside: entry at 0.
  EXPECT_DOUBLE_EQ(ray_box_entry({2.5, 0, 0}, {1, 0, 0}, box(2, 3, -1, 1, -1, 1), 100.0, axis),
                   0.0);
}

TEST(RayCaster, PosedObjectsAndGround) {
  Scene scene;
  ClutterBox c;
  c.x_m = 5.0;
  c.y_m = 0.0;
  c.yaw_rad = std::numbers::pi / 2;  // its 2 m length now lies along y, its 1 m width along x
  c.length_m = 2.0;
  c.width_m = 1.0;
  c.height_m = 1.0;
  scene.objects.push_back(make_clutter(c, 0));
  const RayCaster caster(scene);
  EXPECT_EQ(caster.object_count(), 1u);

  const Hit front = caster.cast(Ray{{0, 0, 0.5}, {1, 0, 0}}, 30.0);
  ASSERT_TRUE(front.hit());
  EXPECT_NEAR(front.distance_m, 4.5, 1e-12);
  EXPECT_EQ(front.object, 0);
  EXPECT_NEAR(front.normal.x(), -1.0, 1e-12);
  // 0.9 m to the left still hits (half length 1 m along y), 1.1 m misses.
  const Eigen::Vector3d d1 = Eigen::Vector3d(4.5, 0.9, 0).normalized();
  EXPECT_NEAR(caster.cast(Ray{{0, 0, 0.5}, d1}, 30.0).distance_m, std::hypot(4.5, 0.9), 1e-9);
  const Eigen::Vector3d d2 = Eigen::Vector3d(4.5, 1.1, 0).normalized();
  EXPECT_FALSE(caster.cast(Ray{{0, 0, 0.5}, d2}, 30.0).hit());
  // Over the box, down onto the ground 45 degrees away: sqrt(2) * height.
  const Eigen::Vector3d down = Eigen::Vector3d(-1, 0, -1).normalized();
  const Hit ground = caster.cast(Ray{{0, 0, 2.0}, down}, 30.0);
  ASSERT_TRUE(ground.hit());
  EXPECT_EQ(ground.object, Hit::kGround);
  EXPECT_NEAR(ground.distance_m, 2.0 * std::sqrt(2.0), 1e-12);
  // Onto the top of the box from above.
  EXPECT_NEAR(caster.cast(Ray{{5, 0, 3}, {0, 0, -1}}, 30.0).distance_m, 2.0, 1e-12);
  // Out of range.
  EXPECT_FALSE(caster.cast(Ray{{0, 0, 0.5}, {1, 0, 0}}, 4.0).hit());
}

TEST(RayCaster, NearestOfSeveralParts) {
  Scene scene;
  PalletSpec spec;  // EPAL at x = 3 facing +x
  spec.x_m = 3.0;
  scene.objects.push_back(make_pallet(spec, 0.0));
  const RayCaster caster(scene);
  EXPECT_EQ(caster.part_count(), scene.objects[0].parts.size());
  // Block height: hits the centre block's front face at x = 3.
  const Hit block = caster.cast(Ray{{0, 0, 0.06}, {1, 0, 0}}, 30.0);
  ASSERT_TRUE(block.hit());
  EXPECT_NEAR(block.distance_m, 3.0, 1e-12);
  EXPECT_EQ(scene.objects[0].parts[block.part].kind, PartKind::kBlock);
  // Through the left opening at slot height: nothing until far away.
  EXPECT_FALSE(caster.cast(Ray{{0, 0.26375, 0.06}, {1, 0, 0}}, 30.0).hit());
  // At 0.13 m the ray meets the top deck's front board.
  const Hit deck = caster.cast(Ray{{0, 0.26375, 0.13}, {1, 0, 0}}, 30.0);
  ASSERT_TRUE(deck.hit());
  EXPECT_EQ(scene.objects[0].parts[deck.part].kind, PartKind::kDeckBoard);
  // At 0.01 m the bottom board.
  const Hit bottom = caster.cast(Ray{{0, 0.26375, 0.01}, {1, 0, 0}}, 30.0);
  ASSERT_TRUE(bottom.hit());
  EXPECT_EQ(scene.objects[0].parts[bottom.part].kind, PartKind::kBottomBoard);
}

// A pallet 3 m out, turned 0.3 rad, and a truck 6 m out beyond it, turned the other way: the
// scene the fan tests cast into.
Scene pallet_and_truck() {
  Scene scene;
  PalletSpec spec;
  spec.x_m = 3.0;
  spec.y_m = 0.4;
  spec.yaw_rad = 0.3;
  scene.objects.push_back(make_pallet(spec, 0.0));
  TruckSpec truck;
  truck.x_m = 6.0;
  truck.y_m = -1.0;
  truck.yaw_rad = -0.2;
  scene.objects.push_back(make_truck(truck));
  return scene;
}

// A fan must return exactly what cast() returns: the same distance, object, part, normal and
// reflectivity, bit for bit, for rays that hit, rays that graze the boxes and rays that miss.
TEST(RayCaster, FanIsExactlyCast) {
  Scene scene = pallet_and_truck();
  ClutterBox c;
  c.x_m = -2.0;
  c.y_m = 3.0;
  scene.objects.push_back(make_clutter(c, 0));
  const RayCaster caster(scene);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int hits = 0;
  for (int f = 0; f < 40; ++f) {
    const Eigen::Vector3d origin(unit(rng), unit(rng), 0.3 + 0.5 * unit(rng));
    const RayCaster::Fan fan(caster, origin);
    for (int i = 0; i < 2000; ++i) {
      Eigen::Vector3d d;
      if (i % 2 == 0) {
        d = Eigen::Vector3d(unit(rng), unit(rng), 0.3 * unit(rng)).normalized();
      } else {
        // At a random corner of a random part, a little off: rays that just hit or just miss.
        const SceneObject& o = scene.objects[static_cast<std::size_t>(i / 2) % 3];
        const Part& p = o.parts[static_cast<std::size_t>(i / 6) % o.parts.size()];
        Eigen::Vector3d corner((i & 4) ? p.box.max.x() : p.box.min.x(),
                               (i & 8) ? p.box.max.y() : p.box.min.y(),
                               (i & 16) ? p.box.max.z() : p.box.min.z());
        corner += 1e-7 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
        const double cy = std::cos(o.yaw_rad), sy = std::sin(o.yaw_rad);
        const Eigen::Vector3d site =
            o.position + Eigen::Vector3d(cy * corner.x() - sy * corner.y(),
                                         sy * corner.x() + cy * corner.y(), corner.z());
        d = (site - origin).normalized();
      }
      const double range = i % 5 == 0 ? 4.0 : 30.0;
      const Hit a = caster.cast(Ray{origin, d}, range);
      const Hit b = fan.cast(d, range);
      ASSERT_EQ(a.object, b.object);
      ASSERT_EQ(a.part, b.part);
      // Bit for bit (EXPECT_EQ on doubles is exact; both infinite when nothing is hit).
      ASSERT_EQ(a.distance_m, b.distance_m);
      ASSERT_EQ(a.normal, b.normal);
      ASSERT_EQ(a.reflectivity, b.reflectivity);
      hits += a.object >= 0;
    }
  }
  EXPECT_GT(hits, 1000);  // about a third of the rays end on a box
}

// A planar fan (a LIDAR's scan plane, tilted and turned at random) must also return exactly what
// cast() returns, for rays in its plane aimed at part corners a little off (the rays that the
// culling of parts could get wrong), from outside the objects and from inside a pallet's opening.
TEST(RayCaster, PlanarFanIsExactlyCast) {
  Scene scene = pallet_and_truck();
  const RayCaster caster(scene);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int hits = 0;
  const SceneObject& pallet = scene.objects[0];
  for (int f = 0; f < 90; ++f) {
    Eigen::Vector3d origin(unit(rng), unit(rng), 0.6 + 0.5 * unit(rng));
    if (f % 3 == 2) {
      // Inside the pallet's middle opening, under its deck: the boards' shadows hold the origin.
      const double c = std::cos(pallet.yaw_rad), s = std::sin(pallet.yaw_rad);
      const Eigen::Vector3d local(0.6 + 0.1 * unit(rng), 0.1 * unit(rng), 0.07);
      origin = pallet.position + Eigen::Vector3d(c * local.x() - s * local.y(),
                                                 s * local.x() + c * local.y(), local.z());
    }
    // Aim the plane's first axis at a random part corner, so its rays graze that part's edges.
    const SceneObject& o = scene.objects[static_cast<std::size_t>(f) % 2];
    const Part& p = o.parts[static_cast<std::size_t>(f * 7) % o.parts.size()];
    const Eigen::Vector3d corner((f & 1) ? p.box.max.x() : p.box.min.x(),
                                 (f & 2) ? p.box.max.y() : p.box.min.y(),
                                 (f & 4) ? p.box.max.z() : p.box.min.z());
    const double cy = std::cos(o.yaw_rad), sy = std::sin(o.yaw_rad);
    const Eigen::Vector3d site = o.position +
                                 Eigen::Vector3d(cy * corner.x() - sy * corner.y(),
                                                 sy * corner.x() + cy * corner.y(), corner.z()) +
                                 1e-7 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    const Eigen::Vector3d u = (site - origin).normalized();
    // Horizontal-ish for even fans (the tine LIDAR), steep for odd ones (the vertical LIDARs).
    const Eigen::Vector3d seed_axis =
        f % 2 == 0 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(-u.y(), u.x(), 0.0);
    const Eigen::Vector3d normal = (seed_axis - seed_axis.dot(u) * u).normalized();
    const Eigen::Vector3d v = normal.cross(u);
    const RayCaster::Fan fan(caster, origin, normal);
    for (int i = 0; i < 1081; ++i) {
      // Around the aimed corner in fine steps, the rest of the circle in coarse ones.
      const double a = i < 200 ? 1e-4 * (i - 100) : 2.0 * std::numbers::pi * i / 1081.0;
      const Eigen::Vector3d d = std::cos(a) * u + std::sin(a) * v;
      const Hit want = caster.cast(Ray{origin, d}, 30.0);
      const Hit got = fan.cast(d, 30.0);
      ASSERT_EQ(want.object, got.object) << f << " " << i;
      ASSERT_EQ(want.part, got.part) << f << " " << i;
      ASSERT_EQ(want.distance_m, got.distance_m) << f << " " << i;
      ASSERT_EQ(want.normal, got.normal) << f << " " << i;
      ASSERT_EQ(want.reflectivity, got.reflectivity) << f << " " << i;
      hits += want.object >= 0;
    }
  }
  EXPECT_GT(hits, 5000);
}

// The cull itself does not show in the hits (that is the point), so the fan tells how many parts
// it kept. A horizontal plane at slot height cuts a pallet's blocks only; one at the deck's height
// its deck boards and the stringer boards or blocks that reach it; one above the pallet nothing.
TEST(RayCaster, PlanarFanKeepsOnlyThePartsItsPlaneCuts) {
  Scene scene;
  PalletSpec spec;
  spec.x_m = 2.0;
  spec.yaw_rad = 0.2;
  scene.objects.push_back(make_pallet(spec, 0.0));
  const RayCaster caster(scene);
  const std::vector<Part>& parts = scene.objects[0].parts;
  const auto cut_at = [&](double z) {
    return static_cast<std::size_t>(std::count_if(parts.begin(), parts.end(), [&](const Part& p) {
      return p.box.min.z() <= z && z <= p.box.max.z();
    }));
  };
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const double slot = 0.07;
  const double deck = scene.objects[0].bounds.max.z() - 0.005;
  ASSERT_GT(cut_at(slot), 0u);
  ASSERT_LT(cut_at(slot), parts.size());
  for (const Part& p : parts) {
    if (p.box.min.z() <= slot && slot <= p.box.max.z()) {
      EXPECT_EQ(p.kind, PartKind::kBlock);
    }
  }
  EXPECT_EQ(RayCaster::Fan(caster, Eigen::Vector3d(0, 0, slot), up).listed_parts(), cut_at(slot));
  EXPECT_EQ(RayCaster::Fan(caster, Eigen::Vector3d(0, 0, deck), up).listed_parts(), cut_at(deck));
  EXPECT_EQ(RayCaster::Fan(caster, Eigen::Vector3d(0, 0, 0.5), up).listed_parts(), 0u);
  // A fan that is not planar tests every part.
  EXPECT_EQ(RayCaster::Fan(caster, Eigen::Vector3d(0, 0, slot)).listed_parts(), parts.size());
}

}  // namespace
}  // namespace forklift::sim
