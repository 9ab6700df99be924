#include "sim/scene_conditions.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "geometry/pose2.hpp"

namespace forklift::sim {

namespace {

using geometry::kDegToRad;

constexpr std::array<SceneConditionInfo, 21> kConditions{{
    {SceneCondition::kNominal, "nominal", "the scenario as drawn", false},
    {SceneCondition::kWideAngle, "wide-angle",
     "face yaw to the line of sight up to +-30 deg, bearing up to +-50 deg", false},
    {SceneCondition::kLoadFlush, "load-flush", "a 0.3-1.5 m load on the deck, flush with the face",
     false},
    {SceneCondition::kLoadOverhang, "load-overhang",
     "a load 0.02-0.15 m over the face, part of it hanging down to 0.02-0.30 m", false},
    {SceneCondition::kLoadSetBack, "load-set-back", "a load set back 0.05-0.25 m from the face",
     false},
    {SceneCondition::kWrapOverSlot, "wrap-over-slot",
     "shrink wrap over 30-100 % of one slot, hanging down to 0-0.10 m", false},
    {SceneCondition::kWallBehind, "wall-behind", "a wall 0-0.3 m behind the pallet", false},
    {SceneCondition::kNeighbour, "neighbour",
     "a second pallet (half of them loaded) beside it, gap 0.05-1 m, sometimes one each side",
     false},
    {SceneCondition::kOccluder, "occluder",
     "a post (0.06-0.15 m) or a person's legs between the sensor and the face", false},
    {SceneCondition::kRack, "rack", "rack uprights 0.05-0.2 m beside the pallet, a beam above",
     false},
    {SceneCondition::kVariant, "variant", "columns shifted +-3 cm and resized +-2 cm", false},
    {SceneCondition::kDamaged, "damaged",
     "one front column missing (block pallets) or broken 2-6 cm back", false},
    {SceneCondition::kOtherSize, "other-size",
     "block pallets 0.8-1.3 m wide with 0.09-0.16 m blocks", false},
    {SceneCondition::kDropouts, "dropouts", "2-15 % of the beams return nothing", false},
    {SceneCondition::kMixedPixels, "mixed-pixels", "every depth edge gives a mixed pixel", false},
    {SceneCondition::kDark, "dark",
     "a wet or black face (reflectivity 0.02-0.08): weak returns drop out", false},
    {SceneCondition::kSunlight, "sunlight", "spurious short returns on 0.5-3 % of the beams",
     false},
    {SceneCondition::kCrateWithFeet, "neg-crate-feet", "a crate standing on four corner feet",
     true},
    {SceneCondition::kTwoCrates, "neg-two-crates", "two crates side by side, 0.15-0.5 m apart",
     true},
    {SceneCondition::kFence, "neg-fence", "a fence of 0.03-0.08 m posts 0.15-0.5 m apart", true},
    {SceneCondition::kStackEdgeOn, "neg-stack-edge-on",
     "a stack of 1-5 stringer pallets seen from their long side", true},
}};

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

bool coin(std::mt19937_64& rng, double p = 0.5) {
  return uniform(rng, 0.0, 1.0) < p;
}

// An object posed like the pallet: boxes are given in the pallet's frame (x into the pallet from
// the face centre, y left, z up from its support).
SceneObject in_pallet_frame(const SceneObject& pallet, std::string name, PartKind kind,
                            std::initializer_list<Aabb> boxes, float reflectivity = 0.5f) {
  SceneObject o;
  o.kind = ObjectKind::kClutter;
  o.name = std::move(name);
  o.position = pallet.position;
  o.yaw_rad = pallet.yaw_rad;
  for (const Aabb& b : boxes) o.add(b, kind, reflectivity);
  return o;
}

// Site-frame point of a pallet-frame point (x, y).
Eigen::Vector2d site_of(const SceneObject& pallet, double x, double y) {
  const double c = std::cos(pallet.yaw_rad), s = std::sin(pallet.yaw_rad);
  return {pallet.position.x() + c * x - s * y, pallet.position.y() + s * x + c * y};
}

// The front face's columns (blocks or stringers whose front is the face plane), sorted left to
// right by their lateral interval in the pallet frame.
std::vector<std::array<double, 2>> face_columns(const SceneObject& pallet) {
  std::vector<std::array<double, 2>> columns;
  for (const Part& p : pallet.parts) {
    if ((p.kind == PartKind::kBlock || p.kind == PartKind::kStringer) &&
        std::abs(p.box.min.x()) < 1e-9) {
      columns.push_back({p.box.min.y(), p.box.max.y()});
    }
  }
  std::sort(columns.begin(), columns.end());
  columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
  return columns;
}

SceneObject* find_pallet(Scene& scene) {
  for (SceneObject& o : scene.objects) {
    if (o.kind == ObjectKind::kPallet) return &o;
  }
  return nullptr;
}

void add_box(Scene& scene, const std::string& name, const Eigen::Vector2d& centre, double yaw,
             double length, double width, double z0, double height, float reflectivity = 0.5f) {
  SceneObject o;
  o.kind = ObjectKind::kClutter;
  o.name = name;
  o.position = Eigen::Vector3d(centre.x(), centre.y(), z0);
  o.yaw_rad = yaw;
  o.add(box(-length / 2, length / 2, -width / 2, width / 2, 0.0, height), PartKind::kClutter,
        reflectivity);
  scene.objects.push_back(std::move(o));
}

void load_overhang(std::mt19937_64& rng, const SceneObject& pallet, const PalletSize& size,
                   Scene& scene) {
  const double over = uniform(rng, 0.02, 0.15);
  const double left = uniform(rng, 0.0, 0.10), right = uniform(rng, 0.0, 0.10);
  const double height = uniform(rng, 0.3, 1.5);
  // The part that sags over the face: a sack's belly, over a share of the width.
  const double span = uniform(rng, 0.2, 0.6) * size.width_m;
  const double centre = uniform(rng, -(size.width_m - span) / 2, (size.width_m - span) / 2);
  const double low = uniform(rng, 0.02, 0.30);
  scene.objects.push_back(in_pallet_frame(
      pallet, "load", PartKind::kLoad,
      {box(-over, size.depth_m, -size.width_m / 2 - right, size.width_m / 2 + left, size.height_m,
           size.height_m + height),
       box(-over, -0.005, centre - span / 2, centre + span / 2, low, size.height_m)},
      0.6f));
}

void wrap_over_slot(std::mt19937_64& rng, const SceneObject& pallet, const PalletSize& size,
                    Scene& scene) {
  const auto columns = face_columns(pallet);
  if (columns.size() < 2) return;
  const std::size_t slot = coin(rng) ? 0 : columns.size() - 2;
  const double y0 = columns[slot][1], y1 = columns[slot + 1][0];  // the slot between two columns
  const double share = uniform(rng, 0.3, 1.0) * (y1 - y0);
  const bool from_left = coin(rng);
  const double a = from_left ? y1 - share : y0, b = from_left ? y1 : y0 + share;
  const double low = uniform(rng, 0.0, 0.10);
  scene.objects.push_back(in_pallet_frame(pallet, "shrink wrap", PartKind::kLoad,
                                          {box(-0.006, -0.001, a, b, low, size.height_m)}, 0.3f));
}

std::vector<Eigen::Vector2d> neighbours(std::mt19937_64& rng, const SceneObject& pallet,
                                        const PalletSpec& spec, const PalletSize& size,
                                        Scene& scene) {
  std::vector<Eigen::Vector2d> faces;
  const bool both = coin(rng, 0.3);
  const double first_side = coin(rng) ? 1.0 : -1.0;
  for (int k = 0; k < (both ? 2 : 1); ++k) {
    const double side = k == 0 ? first_side : -first_side;
    const double gap = uniform(rng, 0.05, 1.0);
    const double ahead = uniform(rng, -0.10, 0.10);  // not quite in line
    PalletSpec n = spec;
    const Eigen::Vector2d at = site_of(pallet, ahead, side * (size.width_m + gap));
    n.x_m = at.x();
    n.y_m = at.y();
    n.yaw_rad = spec.yaw_rad + uniform(rng, -3.0, 3.0) * kDegToRad;
    n.load_height_m = coin(rng) ? uniform(rng, 0.3, 1.5) : 0.0;
    SceneObject o = make_pallet(n, pallet.position.z() - spec.support_offset_m);
    o.name = "neighbour pallet";
    scene.objects.push_back(std::move(o));
    faces.push_back(at);
  }
  return faces;
}

void occluder(std::mt19937_64& rng, const SceneObject& pallet, const PalletSize& size,
              const ConditionContext& context, Scene& scene) {
  const Eigen::Vector2d sensor = context.sensor.translation().head<2>();
  const Eigen::Vector2d face = pallet.position.head<2>();
  const Eigen::Vector2d along = (face - sensor).normalized();
  const Eigen::Vector2d across(-along.y(), along.x());
  const double f = uniform(rng, 0.3, 0.8);
  const double lateral = uniform(rng, -0.4, 0.4) * size.width_m;
  const Eigen::Vector2d at = sensor + f * (face - sensor) + lateral * across;
  const double heading = std::atan2(along.y(), along.x());
  if (coin(rng)) {
    const double post = uniform(rng, 0.06, 0.15);
    add_box(scene, "post", at, heading, post, post, 0.0, 2.5, 0.4f);
  } else {
    // Legs: two 0.10 x 0.12 m boxes 0.15-0.30 m apart (centre to centre), 0.9 m high.
    const double apart = uniform(rng, 0.15, 0.30);
    for (double s : {-0.5, 0.5}) {
      add_box(scene, "leg", at + s * apart * across, heading, 0.10, 0.12, 0.0, 0.9, 0.3f);
    }
  }
}

void rack(std::mt19937_64& rng, const SceneObject& pallet, const PalletSize& size, Scene& scene) {
  const double w = uniform(rng, 0.08, 0.12);
  const double front = uniform(rng, -0.10, 0.10);
  const double ll = size.width_m / 2 + uniform(rng, 0.05, 0.20);
  const double lr = size.width_m / 2 + uniform(rng, 0.05, 0.20);
  const double back = std::max(size.depth_m, 0.8) + 0.1;
  scene.objects.push_back(in_pallet_frame(
      pallet, "rack", PartKind::kClutter,
      {box(front, front + w, ll, ll + w, -pallet.position.z(), 3.0),
       box(front, front + w, -lr - w, -lr, -pallet.position.z(), 3.0),
       box(front + back, front + back + w, ll, ll + w, -pallet.position.z(), 3.0),
       box(front + back, front + back + w, -lr - w, -lr, -pallet.position.z(), 3.0),
       box(front, front + 0.05, -lr, ll, size.height_m + 1.2, size.height_m + 1.32)},
      0.5f));
}

void damage(std::mt19937_64& rng, SceneObject& pallet) {
  std::vector<std::size_t> front;
  for (std::size_t i = 0; i < pallet.parts.size(); ++i) {
    const Part& p = pallet.parts[i];
    if ((p.kind == PartKind::kBlock || p.kind == PartKind::kStringer) &&
        std::abs(p.box.min.x()) < 1e-9) {
      front.push_back(i);
    }
  }
  if (front.empty()) return;
  const std::size_t pick =
      front[std::uniform_int_distribution<std::size_t>(0, front.size() - 1)(rng)];
  Part& part = pallet.parts[pick];
  // A stringer cannot go missing (it is the pallet's length); a block can.
  if (part.kind == PartKind::kBlock && coin(rng)) {
    pallet.parts.erase(pallet.parts.begin() + static_cast<std::ptrdiff_t>(pick));
  } else {
    part.box.min.x() += uniform(rng, 0.02, 0.06);
  }
}

void crate_with_feet(std::mt19937_64& rng, const SceneObject& at, Scene& scene) {
  const double w = uniform(rng, 0.6, 1.2), d = uniform(rng, 0.4, 1.0);
  const double feet = uniform(rng, 0.08, 0.15), foot = uniform(rng, 0.04, 0.08);
  const double h = uniform(rng, 0.3, 0.8);
  scene.objects.push_back(in_pallet_frame(
      at, "crate", PartKind::kClutter,
      {box(0.0, d, -w / 2, w / 2, feet, feet + h), box(0.0, foot, -w / 2, -w / 2 + foot, 0.0, feet),
       box(0.0, foot, w / 2 - foot, w / 2, 0.0, feet),
       box(d - foot, d, -w / 2, -w / 2 + foot, 0.0, feet),
       box(d - foot, d, w / 2 - foot, w / 2, 0.0, feet)},
      0.5f));
}

void two_crates(std::mt19937_64& rng, const SceneObject& at, Scene& scene) {
  const double gap = uniform(rng, 0.15, 0.5);
  const double wl = uniform(rng, 0.3, 0.6), wr = uniform(rng, 0.3, 0.6);
  const double dl = uniform(rng, 0.4, 0.8), dr = uniform(rng, 0.4, 0.8);
  const double xl = uniform(rng, -0.01, 0.01), xr = uniform(rng, -0.01, 0.01);
  scene.objects.push_back(
      in_pallet_frame(at, "two crates", PartKind::kClutter,
                      {box(xl, xl + dl, gap / 2, gap / 2 + wl, 0.0, uniform(rng, 0.3, 1.0)),
                       box(xr, xr + dr, -gap / 2 - wr, -gap / 2, 0.0, uniform(rng, 0.3, 1.0))},
                      0.5f));
}

void fence(std::mt19937_64& rng, const SceneObject& at, Scene& scene) {
  const double post = uniform(rng, 0.03, 0.08), spacing = uniform(rng, 0.15, 0.5);
  SceneObject o = in_pallet_frame(at, "fence", PartKind::kClutter, {}, 0.5f);
  const double start = -2.0 + uniform(rng, 0.0, spacing);
  for (double y = start; y < 2.0; y += spacing) {
    o.add(box(0.0, 0.05, y, y + post, 0.0, 1.2), PartKind::kClutter, 0.5f);
  }
  // A rail above the tine scan plane, as most fences have.
  o.add(box(0.0, 0.03, -2.0, 2.0, 0.25, 0.30), PartKind::kClutter, 0.5f);
  scene.objects.push_back(std::move(o));
}

void stack_edge_on(std::mt19937_64& rng, const SceneObject& at, Scene& scene) {
  PalletSpec g;
  g.type = PalletType::kGma;
  const PalletSize size = pallet_size(g);
  // Turned a quarter: the stack's long side, at y = +width/2 of its own frame, faces the sensor
  // where the pallet's face was.
  g.yaw_rad = at.yaw_rad + std::numbers::pi / 2;
  const Eigen::Vector2d origin = site_of(at, size.width_m / 2, -size.depth_m / 2);
  g.x_m = origin.x();
  g.y_m = origin.y();
  const int layers = std::uniform_int_distribution<int>(1, 5)(rng);
  for (int k = 0; k < layers; ++k) {
    g.support_offset_m = k * size.height_m;
    SceneObject o = make_pallet(g, at.position.z());
    o.kind = ObjectKind::kClutter;  // not a pallet that can be entered from here
    o.name = "stack edge-on";
    scene.objects.push_back(std::move(o));
  }
}

}  // namespace

PlacementSpread placement_spread(SceneCondition condition, PlacementSpread usual) {
  if (condition == SceneCondition::kWideAngle) return {50.0, 30.0};
  return usual;
}

std::span<const SceneConditionInfo> scene_conditions() {
  return kConditions;
}

const SceneConditionInfo& info(SceneCondition condition) {
  return kConditions[static_cast<std::size_t>(condition)];
}

std::optional<SceneCondition> scene_condition_from_name(std::string_view name) {
  for (const SceneConditionInfo& c : kConditions) {
    if (c.name == name) return c.condition;
  }
  return std::nullopt;
}

void apply_to_scenario(SceneCondition condition, std::mt19937_64& rng, Scenario& s) {
  NoiseSpec& n = s.noise;
  switch (condition) {
    case SceneCondition::kLoadFlush:
      if (s.pallet) s.pallet->load_height_m = uniform(rng, 0.3, 1.5);
      break;
    case SceneCondition::kVariant:
      if (!s.pallet) break;
      if (s.pallet->type == PalletType::kCustom) {
        for (FaceBlock& b : s.pallet->face) {
          b.offset_m += uniform(rng, -0.03, 0.03);
          b.width_m = std::max(0.05, b.width_m + uniform(rng, -0.02, 0.02));
        }
      } else {
        for (std::size_t i = 0; i < 3; ++i) {
          s.pallet->column_shift_m[i] = uniform(rng, -0.03, 0.03);
          s.pallet->column_width_delta_m[i] = uniform(rng, -0.02, 0.02);
        }
      }
      break;
    case SceneCondition::kOtherSize: {
      if (!s.pallet) break;
      // Face width and depth of block pallets seen in yards besides EPAL and the 1200 x 1000
      // (ISO 6780's 1140 and 1067 squares, 1300 x 1100, the 800 x 600 half pallet, 1000 x 1200).
      constexpr std::array<std::array<double, 2>, 6> kSizes{
          {{0.8, 0.6}, {1.0, 1.2}, {1.067, 1.067}, {1.14, 1.14}, {1.3, 1.1}, {1.2, 1.2}}};
      const auto& size = kSizes[std::uniform_int_distribution<std::size_t>(0, 5)(rng)];
      PalletSpec& p = *s.pallet;
      p.type = PalletType::kCustom;
      p.width_m = size[0];
      p.depth_m = size[1];
      p.height_m = uniform(rng, 0.13, 0.16);
      const double outer = uniform(rng, 0.09, 0.16), centre = uniform(rng, 0.10, 0.16);
      p.face = {{-(size[0] - outer) / 2, outer}, {0.0, centre}, {(size[0] - outer) / 2, outer}};
      break;
    }
    case SceneCondition::kDropouts:
      n.dropout = uniform(rng, 0.02, 0.15);
      break;
    case SceneCondition::kMixedPixels:
      n.mixed_pixels = true;
      n.mixed_pixel_probability = 1.0;
      n.mixed_pixel_min_jump_m = 0.03;
      break;
    case SceneCondition::kDark:
      n.weak_return_signal = 0.06;
      break;
    case SceneCondition::kSunlight:
      n.spurious_returns = uniform(rng, 0.005, 0.03);
      break;
    default:
      break;
  }
}

std::vector<Eigen::Vector2d> complete_scene(SceneCondition condition, std::mt19937_64& rng,
                                            const PalletSpec& spec, const ConditionContext& context,
                                            Scene& scene) {
  SceneObject* found = find_pallet(scene);
  if (!found) return {};
  const SceneObject pallet = *found;  // a copy: adding objects moves the scene's vector
  const PalletSize size = pallet_size(spec);
  std::vector<Eigen::Vector2d> others;
  switch (condition) {
    case SceneCondition::kLoadOverhang:
      load_overhang(rng, pallet, size, scene);
      break;
    case SceneCondition::kLoadSetBack: {
      const double back = uniform(rng, 0.05, 0.25);
      scene.objects.push_back(
          in_pallet_frame(pallet, "load", PartKind::kLoad,
                          {box(back, size.depth_m, -size.width_m / 2, size.width_m / 2,
                               size.height_m, size.height_m + uniform(rng, 0.3, 1.5))},
                          0.6f));
      break;
    }
    case SceneCondition::kWrapOverSlot:
      wrap_over_slot(rng, pallet, size, scene);
      break;
    case SceneCondition::kWallBehind: {
      const double gap = uniform(rng, 0.0, 0.3);
      scene.objects.push_back(in_pallet_frame(
          pallet, "wall", PartKind::kClutter,
          {box(size.depth_m + gap, size.depth_m + gap + 0.2, -size.width_m / 2 - 1.5,
               size.width_m / 2 + 1.5, -pallet.position.z(), 3.0)},
          0.5f));
      break;
    }
    case SceneCondition::kNeighbour:
      others = neighbours(rng, pallet, spec, size, scene);
      break;
    case SceneCondition::kOccluder:
      occluder(rng, pallet, size, context, scene);
      break;
    case SceneCondition::kRack:
      rack(rng, pallet, size, scene);
      break;
    case SceneCondition::kDamaged:
      damage(rng, *found);
      break;
    case SceneCondition::kDark: {
      const auto r = static_cast<float>(uniform(rng, 0.02, 0.08));
      for (Part& p : found->parts) p.reflectivity = r;
      break;
    }
    case SceneCondition::kCrateWithFeet:
    case SceneCondition::kTwoCrates:
    case SceneCondition::kFence:
    case SceneCondition::kStackEdgeOn: {
      // The look-alike stands where the pallet was (`pallet` is a copy: the erase leaves it).
      scene.objects.erase(scene.objects.begin() + (found - scene.objects.data()));
      if (condition == SceneCondition::kCrateWithFeet) crate_with_feet(rng, pallet, scene);
      if (condition == SceneCondition::kTwoCrates) two_crates(rng, pallet, scene);
      if (condition == SceneCondition::kFence) fence(rng, pallet, scene);
      if (condition == SceneCondition::kStackEdgeOn) stack_edge_on(rng, pallet, scene);
      break;
    }
    default:
      break;
  }
  return others;
}

}  // namespace forklift::sim
