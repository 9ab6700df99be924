#pragma once
// Ray casting against a Scene: an exact ray / axis-aligned-box (slab) test per part, in each
// object's own frame, behind a broad phase that tests the object's bounding box first, plus the
// ground plane. cast() is allocation-free and const, so several sensors may share one caster.
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <memory>
#include <limits>
#include <vector>

#include "sim/scene.hpp"

namespace forklift::sim {

struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // unit length
};

struct Hit {
  static constexpr int kGround = -2;
  static constexpr int kNothing = -1;

  double distance_m = std::numeric_limits<double>::infinity();
  int object = kNothing;  // index into Scene::objects, kGround, or kNothing
  int part = -1;          // index into the object's parts
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // site frame, facing the ray
  float reflectivity = 0.0f;

  [[nodiscard]] bool hit() const { return object != kNothing; }
};

// Entry distance of a ray into a box (the slab method), or a negative value when it misses the
// box within [0, t_max]. A ray starting inside the box enters at 0. `axis` gets the axis of the
// entry face (0, 1, 2). Pure; exposed for tests.
double ray_box_entry(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                     const Aabb& box, double t_max, int& axis);

// The same with 1 / direction precomputed (infinite components for axis-parallel rays).
double ray_box_entry_inv(const Eigen::Vector3d& origin, const Eigen::Vector3d& inv_direction,
                         const Aabb& box, double t_max, int& axis);

class RayCaster {
 public:
  // Copies what it needs from the scene; the scene may go away afterwards.
  explicit RayCaster(const Scene& scene);

  // Moves object `scene_index` (a pallet being pushed, carried or set down). May be called from
  // one thread while others cast: each component is an atomic, so a ray cast during the move sees
  // a pose at most one update stale per component (a millimetre, for a carried pallet).
  void set_pose(int scene_index, const Eigen::Vector3d& position, double yaw_rad);

  // The nearest hit within max_range_m (Hit::hit() false when there is none).
  [[nodiscard]] Hit cast(const Ray& ray, double max_range_m) const;

  [[nodiscard]] std::size_t object_count() const { return objects_.size(); }
  [[nodiscard]] std::size_t part_count() const { return parts_.size(); }

 private:
  struct Object {
    Aabb bounds;
    std::uint32_t first_part;
    std::uint32_t part_count;
    int scene_index;
  };
  struct PartBox {
    Aabb box;
    float reflectivity;
  };
  // Pose of object i: position x, y, z, cos(yaw), sin(yaw) at [5 i .. 5 i + 4].
  static constexpr std::size_t kPoseFields = 5;
  std::vector<Object> objects_;
  std::unique_ptr<std::atomic<double>[]> poses_;
  std::vector<PartBox> parts_;
  bool ground_ = true;
  float ground_reflectivity_ = 0.3f;
};

}  // namespace forklift::sim
