#pragma once
// The simulated world the LIDARs see: objects made of axis-aligned boxes in their own frames, each
// object posed in the site frame (a translation and a yaw: everything stands on the ground or on
// the truck bed), plus the ground plane z = 0. Pallets are built from their real parts (blocks,
// boards, stringers; reference/pallets-and-sensing.md), the truck from its bed, chassis rails,
// underride guard and wheels. docs/sim-scene.md draws the frames.
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/scenario.hpp"

namespace forklift::sim {

struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();

  [[nodiscard]] Eigen::Vector3d size() const { return max - min; }
  void extend(const Aabb& other) {
    min = min.cwiseMin(other.min);
    max = max.cwiseMax(other.max);
  }
};

// The box [x0, x1] x [y0, y1] x [z0, z1].
inline Aabb box(double x0, double x1, double y0, double y1, double z0, double z1) {
  return Aabb{Eigen::Vector3d(x0, y0, z0), Eigen::Vector3d(x1, y1, z1)};
}

// What a box is; perception tests and the SVG drawings tell returns apart by it.
enum class PartKind : std::uint8_t {
  kBlock,  // pallet block (also the front face of a stringer pallet's stringer)
  kBottomBoard,
  kStringerBoard,  // EPAL boards over the block columns, under the top deck
  kDeckBoard,
  kStringer,  // GMA stringer
  kLoad,
  kBed,
  kChassis,  // truck chassis rails and underride guard
  kWheel,
  kClutter,
};

const char* to_string(PartKind kind);

struct Part {
  Aabb box;  // in the object's frame
  PartKind kind = PartKind::kBlock;
  float reflectivity = 0.5f;  // 0..1, scales the simulated intensity
};

enum class ObjectKind : std::uint8_t { kPallet, kTruck, kClutter };

struct SceneObject {
  ObjectKind kind = ObjectKind::kClutter;
  std::string name;
  // Object frame in the site frame: p_site = position + Rz(yaw) p_object.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  std::vector<Part> parts;
  Aabb bounds;  // union of the parts, object frame (the ray caster's broad phase)

  void add(const Aabb& box, PartKind part_kind, float reflectivity = 0.5f);
};

struct Scene {
  std::vector<SceneObject> objects;
  bool ground = true;  // the plane z = 0
  float ground_reflectivity = 0.3f;
};

// Pallet geometry in its own frame: origin at the centre of the front face on the support surface,
// x into the pallet (the way the tines travel), y left, z up. Occupies x in [0, depth],
// y in [-width/2, width/2], z in [0, height].
// EPAL entered on its long (1200 mm) face: three 145 mm block columns, openings 382.5 mm wide from
// z = 22 to 122 mm; GMA 48 x 40 in entered on its 40 in face: three stringers, 455 mm openings,
// 89 mm high, with the 9 x 1.5 in partial 4-way notches; custom: block columns at `face`.
SceneObject make_pallet(const PalletSpec& spec, double support_height_m);
// Truck: origin at the middle of the bed's rear edge on the ground, x along the bed away from the
// forklift. The bed deck, its rear sill, two chassis rails, the underride guard and two axles of
// wheels (as boxes).
SceneObject make_truck(const TruckSpec& spec);
SceneObject make_clutter(const ClutterBox& box, std::size_t index);

// Pallet width along its face and depth for a spec (standard sizes for EPAL and GMA).
struct PalletSize {
  double width_m;
  double depth_m;
  double height_m;
};
PalletSize pallet_size(const PalletSpec& spec);

// Everything of a scenario: the pallet (on the ground or the bed), the truck, the clutter.
Scene build_scene(const Scenario& scenario);

}  // namespace forklift::sim
