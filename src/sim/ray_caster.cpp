#include "sim/ray_caster.hpp"

#include <algorithm>
#include <cmath>

namespace forklift::sim {

double ray_box_entry(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                     const Aabb& box, double t_max, int& axis) {
  double t_near = 0.0;
  double t_far = t_max;
  int entry_axis = -1;
  double entry_t = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    const double o = origin[a];
    const double d = direction[a];
    if (std::abs(d) < 1e-12) {
      // Parallel to this slab: inside it or never.
      if (o < box.min[a] || o > box.max[a]) return -1.0;
      continue;
    }
    const double inv = 1.0 / d;
    double t0 = (box.min[a] - o) * inv;
    double t1 = (box.max[a] - o) * inv;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > entry_t) {
      entry_t = t0;
      entry_axis = a;
    }
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return -1.0;
  }
  axis = entry_axis < 0 ? 0 : entry_axis;
  return t_near;
}

RayCaster::RayCaster(const Scene& scene)
    : ground_(scene.ground), ground_reflectivity_(scene.ground_reflectivity) {
  for (std::size_t s = 0; s < scene.objects.size(); ++s) {
    const SceneObject& o = scene.objects[s];
    if (o.parts.empty()) continue;
    objects_.push_back(Object{o.position, std::cos(o.yaw_rad), std::sin(o.yaw_rad), o.bounds,
                              static_cast<std::uint32_t>(parts_.size()),
                              static_cast<std::uint32_t>(o.parts.size()), static_cast<int>(s)});
    for (const Part& p : o.parts) parts_.push_back(PartBox{p.box, p.reflectivity});
  }
  objects_.shrink_to_fit();
  parts_.shrink_to_fit();
}

Hit RayCaster::cast(const Ray& ray, double max_range_m) const {
  Hit best;
  double t_best = max_range_m;
  if (ground_ && ray.direction.z() < -1e-12 && ray.origin.z() >= 0.0) {
    const double t = -ray.origin.z() / ray.direction.z();
    if (t <= t_best) {
      t_best = t;
      best.distance_m = t;
      best.object = Hit::kGround;
      best.normal = Eigen::Vector3d::UnitZ();
      best.reflectivity = ground_reflectivity_;
    }
  }
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    const Object& o = objects_[i];
    // Into the object's frame: rotate by -yaw about z.
    const Eigen::Vector3d rel = ray.origin - o.position;
    const Eigen::Vector3d lo(o.cos_yaw * rel.x() + o.sin_yaw * rel.y(),
                             -o.sin_yaw * rel.x() + o.cos_yaw * rel.y(), rel.z());
    const Eigen::Vector3d ld(o.cos_yaw * ray.direction.x() + o.sin_yaw * ray.direction.y(),
                             -o.sin_yaw * ray.direction.x() + o.cos_yaw * ray.direction.y(),
                             ray.direction.z());
    int axis = 0;
    if (ray_box_entry(lo, ld, o.bounds, t_best, axis) < 0.0) continue;
    for (std::uint32_t p = o.first_part; p < o.first_part + o.part_count; ++p) {
      const double t = ray_box_entry(lo, ld, parts_[p].box, t_best, axis);
      if (t < 0.0 || t > t_best) continue;
      t_best = t;
      best.distance_m = t;
      best.object = o.scene_index;
      best.part = static_cast<int>(p - o.first_part);
      best.reflectivity = parts_[p].reflectivity;
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = ld[axis] > 0.0 ? -1.0 : 1.0;
      best.normal = Eigen::Vector3d(o.cos_yaw * n.x() - o.sin_yaw * n.y(),
                                    o.sin_yaw * n.x() + o.cos_yaw * n.y(), n.z());
    }
  }
  return best;
}

}  // namespace forklift::sim
