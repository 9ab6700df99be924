#include "sim/scene_conditions.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <string>

#include "sim/lidar_model.hpp"
#include "sim/ray_caster.hpp"

namespace forklift::sim {
namespace {

// An EPAL 3 m ahead of a sensor at the origin (0.07 m up, the tine scan height), face to it.
struct Setup {
  Scenario scenario;
  ConditionContext context;
  Setup() {
    scenario.pallet = PalletSpec{};
    scenario.pallet->x_m = 3.0;
    context.sensor = Eigen::Isometry3d::Identity();
    context.sensor.translate(Eigen::Vector3d(0.0, 0.0, 0.07));
  }
};

// Builds the scene of `condition` for `seed`: the scenario's part, then the scene's.
struct Built {
  Scenario scenario;
  Scene scene;
  std::vector<Eigen::Vector2d> others;
};
Built build(SceneCondition condition, std::uint64_t seed) {
  Setup setup;
  Built b;
  std::mt19937_64 rng(seed);
  b.scenario = setup.scenario;
  apply_to_scenario(condition, rng, b.scenario);
  b.scene = build_scene(b.scenario);
  b.others = complete_scene(condition, rng, *b.scenario.pallet, setup.context, b.scene);
  return b;
}

// Distance from (0, y, 0.07) straight along +x to the first surface, and what it hit.
Hit cast_ahead(const Scene& scene, double y, double z = 0.07) {
  const RayCaster caster(scene);
  return caster.cast(Ray{Eigen::Vector3d(0.0, y, z), Eigen::Vector3d::UnitX()}, 30.0);
}

int pallets_in(const Scene& scene) {
  return static_cast<int>(
      std::count_if(scene.objects.begin(), scene.objects.end(),
                    [](const auto& o) { return o.kind == ObjectKind::kPallet; }));
}

TEST(SceneConditions, NamesAreUniqueAndRoundTrip) {
  std::set<std::string> names;
  for (const SceneConditionInfo& c : scene_conditions()) {
    EXPECT_TRUE(names.insert(std::string(c.name)).second) << c.name;
    ASSERT_EQ(scene_condition_from_name(c.name), c.condition);
    EXPECT_EQ(info(c.condition).name, c.name);
    // The negatives, and only they, have no pallet to find; their names say so.
    EXPECT_EQ(c.negative, c.name.starts_with("neg-")) << c.name;
    EXPECT_FALSE(c.description.empty());
  }
  EXPECT_EQ(names.size(), 21u);
  EXPECT_FALSE(scene_condition_from_name("Nominal"));
  EXPECT_FALSE(scene_condition_from_name(""));
}

TEST(SceneConditions, NominalChangesNothing) {
  const Built b = build(SceneCondition::kNominal, 1);
  ASSERT_EQ(b.scene.objects.size(), 1u);
  EXPECT_TRUE(b.others.empty());
  EXPECT_EQ(b.scenario.noise.dropout, NoiseSpec{}.dropout);
  EXPECT_EQ(b.scenario.pallet->load_height_m, 0.0);
  // Through the left slot (its centre 0.264 m left of the face centre) and out at the back:
  // the EPAL's slots are open all the way through.
  EXPECT_FALSE(cast_ahead(b.scene, 0.264).hit());
  EXPECT_NEAR(cast_ahead(b.scene, 0.0).distance_m, 3.0, 1e-9);  // the centre block's face
}

TEST(SceneConditions, WallStandsBehindThePalletWithinItsGap) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Built b = build(SceneCondition::kWallBehind, seed);
    const Hit through_slot = cast_ahead(b.scene, 0.264);
    ASSERT_TRUE(through_slot.hit()) << seed;
    EXPECT_EQ(b.scene.objects[static_cast<std::size_t>(through_slot.object)].name, "wall");
    // EPAL depth 0.8 m, gap 0-0.3 m.
    EXPECT_GE(through_slot.distance_m, 3.8 - 1e-9) << seed;
    EXPECT_LE(through_slot.distance_m, 4.1 + 1e-9) << seed;
    EXPECT_NEAR(cast_ahead(b.scene, 0.0).distance_m, 3.0, 1e-9);  // the face is not covered
  }
}

TEST(SceneConditions, NeighbourPalletsStandBesideWithTheirGap) {
  int both_sides = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const Built b = build(SceneCondition::kNeighbour, seed);
    ASSERT_GE(b.others.size(), 1u);
    ASSERT_LE(b.others.size(), 2u);
    both_sides += b.others.size() == 2 ? 1 : 0;
    EXPECT_EQ(pallets_in(b.scene), 1 + static_cast<int>(b.others.size()));
    // The target is still the first pallet of the scene (the evaluation's truth).
    const auto first = std::find_if(b.scene.objects.begin(), b.scene.objects.end(),
                                    [](const auto& o) { return o.kind == ObjectKind::kPallet; });
    EXPECT_EQ(first->name, "pallet");
    for (const Eigen::Vector2d& f : b.others) {
      EXPECT_NEAR(f.x(), 3.0, 0.1 + 1e-9) << seed;
      EXPECT_GE(std::abs(f.y()), 1.2 + 0.05 - 1e-9) << seed;
      EXPECT_LE(std::abs(f.y()), 1.2 + 1.0 + 1e-9) << seed;
    }
    if (b.others.size() == 2) {
      EXPECT_LT(b.others[0].y() * b.others[1].y(), 0.0);  // one each side
    }
  }
  EXPECT_GT(both_sides, 3);
  EXPECT_LT(both_sides, 25);
}

TEST(SceneConditions, OccluderStandsBetweenTheSensorAndTheFace) {
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    const Built b = build(SceneCondition::kOccluder, seed);
    ASSERT_GE(b.scene.objects.size(), 2u);
    for (std::size_t i = 1; i < b.scene.objects.size(); ++i) {
      const SceneObject& o = b.scene.objects[i];
      EXPECT_TRUE(o.name == "post" || o.name == "leg") << o.name;
      // 30-80 % of the way to the face at 3 m, within the face's width of the line of sight.
      EXPECT_GE(o.position.x(), 0.9 - 1e-9);
      EXPECT_LE(o.position.x(), 2.4 + 1e-9);
      EXPECT_LE(std::abs(o.position.y()), 0.4 * 1.2 + 0.15 + 1e-9);
    }
  }
}

TEST(SceneConditions, WrapCoversPartOfOneSlotJustInFrontOfTheFace) {
  int covered = 0;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    const Built b = build(SceneCondition::kWrapOverSlot, seed);
    ASSERT_EQ(b.scene.objects.size(), 2u);
    const Aabb& wrap = b.scene.objects[1].parts.at(0).box;
    EXPECT_EQ(b.scene.objects[1].name, "shrink wrap");
    EXPECT_LT(wrap.max.x(), 0.0);  // in front of the face plane
    EXPECT_GT(wrap.min.x(), -0.01);
    // Within one slot: the left one (0.0725 .. 0.455) or the right one.
    const bool left = wrap.min.y() >= 0.0725 - 1e-9 && wrap.max.y() <= 0.455 + 1e-9;
    const bool right = wrap.max.y() <= -0.0725 + 1e-9 && wrap.min.y() >= -0.455 - 1e-9;
    EXPECT_TRUE(left || right) << wrap.min.y() << " " << wrap.max.y();
    EXPECT_GE(wrap.size().y(), 0.3 * 0.3825 - 1e-9);
    if (wrap.min.z() < 0.07) {
      ++covered;
      const double y = 0.5 * (wrap.min.y() + wrap.max.y());
      const Hit h = cast_ahead(b.scene, y);
      ASSERT_TRUE(h.hit());
      EXPECT_EQ(h.object, 1);
      EXPECT_NEAR(h.distance_m, 3.0 + wrap.min.x(), 1e-9);
    }
  }
  EXPECT_GT(covered, 10);  // the wrap reaches below the scan plane in most draws (0-0.10 m)
}

TEST(SceneConditions, DamageRemovesOrRecessesOneFrontColumn) {
  int missing = 0, recessed = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const Built b = build(SceneCondition::kDamaged, seed);
    // Along the scan line at the three column centres: one hits nothing at 3 m.
    int at_face = 0;
    for (double y : {0.5275, 0.0, -0.5275}) {
      const Hit h = cast_ahead(b.scene, y);
      if (h.hit() && std::abs(h.distance_m - 3.0) < 1e-9) {
        ++at_face;
      } else if (h.hit() && h.distance_m > 3.02 - 1e-9 && h.distance_m < 3.06 + 1e-9) {
        ++recessed;
      } else {
        ++missing;  // the next row of blocks (0.3275 m in) or nothing
        EXPECT_TRUE(!h.hit() || h.distance_m >= 3.3275 - 1e-9) << seed;
      }
    }
    EXPECT_EQ(at_face, 2) << seed;
  }
  EXPECT_GT(missing, 5);
  EXPECT_GT(recessed, 5);
}

TEST(SceneConditions, NegativesTakeThePalletAway) {
  for (SceneCondition c : {SceneCondition::kCrateWithFeet, SceneCondition::kTwoCrates,
                           SceneCondition::kFence, SceneCondition::kStackEdgeOn}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const Built b = build(c, seed);
      EXPECT_EQ(pallets_in(b.scene), 0) << info(c).name;
      EXPECT_TRUE(b.others.empty());
      ASSERT_FALSE(b.scene.objects.empty()) << info(c).name;
      // Something stands where the pallet's face was.
      bool near_face = false;
      for (double y = -0.6; y <= 0.6; y += 0.01) {
        const Hit h = cast_ahead(b.scene, y, 0.05);
        near_face = near_face || (h.hit() && std::abs(h.distance_m - 3.0) < 0.02);
      }
      EXPECT_TRUE(near_face) << info(c).name << " seed " << seed;
    }
  }
}

TEST(SceneConditions, CrateFeetLeaveNoCentreColumn) {
  const Built b = build(SceneCondition::kCrateWithFeet, 3);
  EXPECT_FALSE(cast_ahead(b.scene, 0.0, 0.05).hit() &&
               std::abs(cast_ahead(b.scene, 0.0, 0.05).distance_m - 3.0) < 0.01);
}

TEST(SceneConditions, NoiseConditionsSetTheirNoise) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const Built d = build(SceneCondition::kDropouts, seed);
    EXPECT_GE(d.scenario.noise.dropout, 0.02);
    EXPECT_LE(d.scenario.noise.dropout, 0.15);
    const Built s = build(SceneCondition::kSunlight, seed);
    EXPECT_GE(s.scenario.noise.spurious_returns, 0.005);
    EXPECT_LE(s.scenario.noise.spurious_returns, 0.03);
    const Built k = build(SceneCondition::kDark, seed);
    EXPECT_GT(k.scenario.noise.weak_return_signal, 0.0);
    for (const Part& p : k.scene.objects.at(0).parts) {
      EXPECT_GE(p.reflectivity, 0.02f);
      EXPECT_LE(p.reflectivity, 0.08f);
    }
  }
  const Built m = build(SceneCondition::kMixedPixels, 1);
  EXPECT_TRUE(m.scenario.noise.mixed_pixels);
  EXPECT_EQ(m.scenario.noise.mixed_pixel_probability, 1.0);
}

TEST(SceneConditions, OtherSizesAreBlockPalletsWithFlushOuterBlocks) {
  std::set<double> widths;
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    const Built b = build(SceneCondition::kOtherSize, seed);
    const PalletSpec& p = *b.scenario.pallet;
    ASSERT_EQ(p.type, PalletType::kCustom);
    ASSERT_EQ(p.face.size(), 3u);
    widths.insert(p.width_m);
    EXPECT_NEAR(p.face[0].offset_m - p.face[0].width_m / 2, -p.width_m / 2, 1e-12);
    EXPECT_NEAR(p.face[2].offset_m + p.face[2].width_m / 2, p.width_m / 2, 1e-12);
    EXPECT_NEAR(cast_ahead(b.scene, 0.0).distance_m, 3.0, 1e-9);
  }
  EXPECT_EQ(widths.size(), 6u);
}

TEST(SceneConditions, TheSameSeedBuildsTheSameScene) {
  for (const SceneConditionInfo& c : scene_conditions()) {
    const Built a = build(c.condition, 77), b = build(c.condition, 77);
    ASSERT_EQ(a.scene.objects.size(), b.scene.objects.size()) << c.name;
    for (std::size_t i = 0; i < a.scene.objects.size(); ++i) {
      ASSERT_EQ(a.scene.objects[i].parts.size(), b.scene.objects[i].parts.size());
      EXPECT_EQ(a.scene.objects[i].position, b.scene.objects[i].position);
      for (std::size_t k = 0; k < a.scene.objects[i].parts.size(); ++k) {
        EXPECT_EQ(a.scene.objects[i].parts[k].box.min, b.scene.objects[i].parts[k].box.min);
        EXPECT_EQ(a.scene.objects[i].parts[k].box.max, b.scene.objects[i].parts[k].box.max);
      }
    }
  }
}

TEST(SceneConditions, WideAngleOnlyWidensThePlacement) {
  const PlacementSpread usual{20.0, 25.0};
  EXPECT_EQ(placement_spread(SceneCondition::kWideAngle, usual).bearing_deg, 50.0);
  EXPECT_EQ(placement_spread(SceneCondition::kWideAngle, usual).yaw_deg, 30.0);
  EXPECT_EQ(placement_spread(SceneCondition::kRack, usual).yaw_deg, 25.0);
}

// The lidar model's weak returns and spurious returns, which the dark and sunlight conditions
// use: a wall 3 m ahead filling +-30 deg of the scan.
struct WallScan {
  Scene scene;
  std::unique_ptr<RayCaster> caster;
  hokuyo::Scan scan;
  explicit WallScan(float reflectivity) {
    SceneObject wall;
    wall.kind = ObjectKind::kClutter;
    wall.add(Aabb{Eigen::Vector3d(3.0, -2.0, 0.0), Eigen::Vector3d(3.2, 2.0, 1.0)},
             PartKind::kClutter, reflectivity);
    scene.objects.push_back(wall);
    scene.ground = false;
    caster = std::make_unique<RayCaster>(scene);
  }
  // Returns per beam within +-30 deg, and their ranges.
  std::vector<double> render(const NoiseSpec& noise, int& beams) {
    const LidarModel m(*caster, noise, 0);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translate(Eigen::Vector3d(0.0, 0.0, 0.5));
    std::vector<double> ranges;
    beams = 0;
    for (std::uint64_t k = 0; k < 10; ++k) {
      m.render(pose, k, scan);
      for (std::size_t i = 0; i < scan.count; ++i) {
        if (std::abs(scan.angle_of(i)) > 30.0 * std::numbers::pi / 180.0) continue;
        ++beams;
        if (scan.valid(i)) ranges.push_back(scan.ranges_m[i]);
      }
    }
    return ranges;
  }
};

TEST(LidarModelReturns, WeakReturnsDropOutInProportionToTheirSignal) {
  NoiseSpec n;
  n.range_sigma_m = 0.0;
  n.weak_return_signal = 0.06;
  int beams = 0;
  // Bright: every signal (>= 0.9 x cos 30 / 1.35 = 0.58) is above the threshold.
  WallScan bright(0.9f);
  EXPECT_EQ(static_cast<int>(bright.render(n, beams).size()), beams);
  // Dark (0.03): signal 0.03 cos(a) / (1 + 0.1 r) = 0.019-0.023, so 32-38 % of the beams return.
  WallScan dark(0.03f);
  const double share = static_cast<double>(dark.render(n, beams).size()) / beams;
  EXPECT_GT(share, 0.29);
  EXPECT_LT(share, 0.41);
  // Off by default.
  n.weak_return_signal = 0.0;
  EXPECT_EQ(static_cast<int>(dark.render(n, beams).size()), beams);
}

TEST(LidarModelReturns, SpuriousReturnsAreShortOfTheSurface) {
  NoiseSpec n;
  n.range_sigma_m = 0.0;
  n.spurious_returns = 0.2;
  WallScan wall(0.5f);
  int beams = 0;
  const std::vector<double> r = wall.render(n, beams);
  EXPECT_EQ(static_cast<int>(r.size()), beams);  // every beam still returns something
  int short_of_wall = 0;
  for (double v : r) {
    EXPECT_GE(v, n.near_limit_m);
    EXPECT_LE(v, 3.5);  // the wall is 3-3.46 m away within +-30 deg
    short_of_wall += v < 2.99 ? 1 : 0;
  }
  const double share = static_cast<double>(short_of_wall) / beams;
  EXPECT_GT(share, 0.15);
  EXPECT_LT(share, 0.25);
}

}  // namespace
}  // namespace forklift::sim
