#pragma once
// The conditions of a real yard that the perception evaluation samples one at a time (issue 11):
// loads, walls, neighbours, occluders, racks, varied and damaged pallets, other sizes, poor
// returns, and pallet-free look-alikes. Each condition is an independent axis: it changes the
// trial's scenario (pallet, noise) before the scene is built and adds its objects to the built
// scene, drawn from the trial's own random stream, so a condition's table row says what that
// condition alone does to the detectors. docs/sim-scene.md draws each one.
#include <Eigen/Geometry>
#include <optional>
#include <random>
#include <span>
#include <string_view>
#include <vector>

#include "sim/scenario.hpp"
#include "sim/scene.hpp"

namespace forklift::sim {

enum class SceneCondition : std::uint8_t {
  kNominal,        // the scenario as it is
  kWideAngle,      // face yaw to the line of sight up to +-30 deg, bearing up to +-50 deg
  kLoadFlush,      // a load on the deck, flush with the face
  kLoadOverhang,   // a load overhanging the face, its front hanging down to 0.02-0.30 m
  kLoadSetBack,    // a load set back 0.05-0.25 m from the face
  kWrapOverSlot,   // shrink wrap hanging over part of one slot, down to 0-0.10 m
  kWallBehind,     // a wall 0-0.3 m behind the pallet
  kNeighbour,      // a second pallet (or a stack) beside it, 0.05-1 m gap
  kOccluder,       // a post or a person's legs between the sensor and the face
  kRack,           // rack uprights beside the pallet and a beam above it
  kVariant,        // columns shifted and resized by a few centimetres
  kDamaged,        // one front block missing, or broken back into the pallet
  kOtherSize,      // block pallets of sizes other than 1200 x 800 and 1200 x 1000
  kDropouts,       // 2-15 % of the beams return nothing
  kMixedPixels,    // every depth edge gives a mixed pixel
  kDark,           // a wet or black face: weak returns drop out
  kSunlight,       // spurious short returns on 0.5-3 % of the beams
  kCrateWithFeet,  // negative: a crate standing on corner feet
  kTwoCrates,      // negative: two crates with a slot-like gap
  kFence,          // negative: a fence of thin posts
  kStackEdgeOn,    // negative: a stack of stringer pallets seen from their long side
};

struct SceneConditionInfo {
  SceneCondition condition;
  std::string_view name;         // the command line's and the report's name
  std::string_view description;  // one line for the report and the docs
  bool negative;                 // no pallet in the scene: only false positives count
};

// Every condition, in the order above.
std::span<const SceneConditionInfo> scene_conditions();
const SceneConditionInfo& info(SceneCondition condition);
std::optional<SceneCondition> scene_condition_from_name(std::string_view name);

// How far the pallet's placement spreads around the sensor's axis: bearing of the face centre
// and yaw of the face to the line of sight (degrees, +-). Only wide-angle widens it.
struct PlacementSpread {
  double bearing_deg;
  double yaw_deg;
};
PlacementSpread placement_spread(SceneCondition condition, PlacementSpread usual);

// Where the sensor is (site frame), for conditions placed between it and the pallet.
struct ConditionContext {
  Eigen::Isometry3d sensor = Eigen::Isometry3d::Identity();
};

// The part of a condition drawn before the scene is built: the pallet's type and geometry, the
// noise, the pose spread. For a negative condition the pallet's pose is kept as the place of the
// look-alike, and the pallet itself is removed when the scene is completed.
void apply_to_scenario(SceneCondition condition, std::mt19937_64& rng, Scenario& scenario);

// The part drawn on the built scene: objects around the pallet (or, for a negative, instead of
// it). `spec` is the pallet's spec (for a negative: where the look-alike goes). Returns the site-frame
// front-face centres of any other pallets added (a neighbour), which are pallets too, not false
// positives, for a detector run without a volume of interest.
std::vector<Eigen::Vector2d> complete_scene(SceneCondition condition, std::mt19937_64& rng,
                                            const PalletSpec& spec,
                                            const ConditionContext& context, Scene& scene);

}  // namespace forklift::sim
