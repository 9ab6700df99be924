#pragma once
// Ray casting against a Scene: an exact ray / axis-aligned-box (slab) test per part, in each
// object's own frame, behind a broad phase that tests the object's bounding box first, plus the
// ground plane. cast() is allocation-free and const, so several sensors may share one caster.
// RayCaster::Fan casts a LIDAR's scan (many rays from one origin) cheaper: each object is first
// tested against its bounding sphere, which costs a dot product per ray, and a fan whose rays lie
// in one plane (a scan plane) tests only the parts that plane meets.
#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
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

  // Rays that share one origin, cast against the poses read when the fan is made (a scan rendered
  // at one instant). Fan::cast(d, r) returns exactly what cast(Ray{origin, d}, r) returns for those
  // poses: it only adds a test that skips an object whose bounding sphere the ray's line passes
  // (with a 1 um margin, far above rounding), so the boxes of a skipped object would all have
  // been missed. Per fan, each object's pose is read and the origin moved into its frame once,
  // not once per ray. Allocation-free; lives on the caller's stack.
  class Fan {
   public:
    Fan(const RayCaster& caster, const Eigen::Vector3d& origin);
    // A planar fan: every direction cast lies in the plane through `origin` with unit normal
    // `plane_normal` (a LIDAR's scan plane; directions within 1e-9 of it). A ray in the plane can
    // only meet a box the plane cuts, so the parts the plane passes (by more than 1 um) are
    // dropped once per fan: a horizontal plane at slot height cuts a pallet's blocks and none of
    // its boards. The result is still exactly cast()'s.
    Fan(const RayCaster& caster, const Eigen::Vector3d& origin,
        const Eigen::Vector3d& plane_normal);
    [[nodiscard]] Hit cast(const Eigen::Vector3d& direction, double max_range_m) const;
    // The parts a ray of this fan is tested against (every part, unless the fan is planar).
    [[nodiscard]] std::size_t listed_parts() const;

   private:
    struct Entry {
      Eigen::Vector3d local_origin;  // the fan's origin in the object's frame
      double cos_yaw, sin_yaw;
      Eigen::Vector3d to_centre;  // bounding sphere centre less the origin, site frame
      double centre_dist2;        // |to_centre|^2
      double radius, radius2;     // the sphere's radius with the margin, and its square
      // A planar fan's parts of this object: part_list_[first_listed .. + listed_count).
      std::uint16_t first_listed = 0, listed_count = 0;
    };
    // Scenes have a pallet, a truck and a few clutter boxes; a scene with more objects than this
    // casts each ray with RayCaster::cast (the same result, without the sphere test).
    static constexpr std::size_t kMaxObjects = 32;
    // A planar fan over a scene with more parts than this tests every part (the same result).
    static constexpr std::size_t kMaxListedParts = 512;
    void list_parts_in_plane(const Eigen::Vector3d& plane_normal);
    const RayCaster& caster_;
    Eigen::Vector3d origin_;
    bool fallback_ = false;
    bool planar_ = false;
    std::array<Entry, kMaxObjects> entries_;
    std::array<std::uint16_t, kMaxListedParts> part_list_{};
  };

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
  struct ObjectPose {
    Eigen::Vector3d position;
    double cos_yaw, sin_yaw;
  };
  // Object i's pose as set_pose() last stored it (each field read once, relaxed).
  [[nodiscard]] ObjectPose object_pose(std::size_t i) const;
  // The ground plane's hit of a ray, if nearer than t_best (which it then lowers).
  void cast_ground(const Ray& ray, double& t_best, Hit& best) const;
  // The boxes of object i for a ray already in its frame (local origin lo, direction ld, pose
  // cos / sin of its yaw, to turn the normal back into the site frame).
  void cast_object(std::size_t i, const Eigen::Vector3d& lo, const Eigen::Vector3d& ld,
                   double cos_yaw, double sin_yaw, double& t_best, Hit& best) const;
  // The same over the listed parts of object i only (global part indices).
  void cast_listed_parts(std::size_t i, const Eigen::Vector3d& lo, const Eigen::Vector3d& ld,
                         double cos_yaw, double sin_yaw, const std::uint16_t* parts,
                         std::size_t count, double& t_best, Hit& best) const;
  // Part p of object o, for a ray in o's frame with 1 / direction `inv`: lowers t_best and fills
  // best when it is hit nearer.
  void cast_part(const Object& o, std::uint32_t p, const Eigen::Vector3d& lo,
                 const Eigen::Vector3d& inv, const Eigen::Vector3d& ld, double cos_yaw,
                 double sin_yaw, double& t_best, Hit& best) const;

  std::vector<Object> objects_;
  std::unique_ptr<std::atomic<double>[]> poses_;
  std::vector<PartBox> parts_;
  bool ground_ = true;
  float ground_reflectivity_ = 0.3f;
};

}  // namespace forklift::sim
