#include "sim/ray_caster.hpp"

#include <algorithm>
#include <cmath>

namespace forklift::sim {

double ray_box_entry_inv(const Eigen::Vector3d& origin, const Eigen::Vector3d& inv_direction,
                         const Aabb& box, double t_max, int& axis) {
  // Slabs with a precomputed 1/d (infinite for an axis-parallel ray). A NaN from 0 * inf (origin
  // exactly on a slab plane of a parallel ray) fails every comparison and so is ignored.
  double t_near = 0.0;
  double t_far = t_max;
  double entry_t = -std::numeric_limits<double>::infinity();
  int entry_axis = 0;
  for (int a = 0; a < 3; ++a) {
    double t0 = (box.min[a] - origin[a]) * inv_direction[a];
    double t1 = (box.max[a] - origin[a]) * inv_direction[a];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > entry_t) {
      entry_t = t0;
      entry_axis = a;
    }
    if (t0 > t_near) t_near = t0;
    if (t1 < t_far) t_far = t1;
    if (t_near > t_far) return -1.0;
  }
  axis = entry_axis;
  return t_near;
}

double ray_box_entry(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                     const Aabb& box, double t_max, int& axis) {
  const Eigen::Vector3d inv(1.0 / direction.x(), 1.0 / direction.y(), 1.0 / direction.z());
  return ray_box_entry_inv(origin, inv, box, t_max, axis);
}

RayCaster::RayCaster(const Scene& scene)
    : ground_(scene.ground), ground_reflectivity_(scene.ground_reflectivity) {
  for (std::size_t s = 0; s < scene.objects.size(); ++s) {
    const SceneObject& o = scene.objects[s];
    if (o.parts.empty()) continue;
    objects_.push_back(Object{o.bounds, static_cast<std::uint32_t>(parts_.size()),
                              static_cast<std::uint32_t>(o.parts.size()), static_cast<int>(s)});
    for (const Part& p : o.parts) parts_.push_back(PartBox{p.box, p.reflectivity});
  }
  objects_.shrink_to_fit();
  parts_.shrink_to_fit();
  poses_ = std::make_unique<std::atomic<double>[]>(objects_.size() * kPoseFields);
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    const SceneObject& o = scene.objects[static_cast<std::size_t>(objects_[i].scene_index)];
    set_pose(objects_[i].scene_index, o.position, o.yaw_rad);
  }
}

void RayCaster::set_pose(int scene_index, const Eigen::Vector3d& position, double yaw_rad) {
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    if (objects_[i].scene_index != scene_index) continue;
    std::atomic<double>* pose = &poses_[i * kPoseFields];
    pose[0].store(position.x(), std::memory_order_relaxed);
    pose[1].store(position.y(), std::memory_order_relaxed);
    pose[2].store(position.z(), std::memory_order_relaxed);
    pose[3].store(std::cos(yaw_rad), std::memory_order_relaxed);
    pose[4].store(std::sin(yaw_rad), std::memory_order_relaxed);
  }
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
    const std::atomic<double>* pose = &poses_[i * kPoseFields];
    const Eigen::Vector3d position(pose[0].load(std::memory_order_relaxed),
                                   pose[1].load(std::memory_order_relaxed),
                                   pose[2].load(std::memory_order_relaxed));
    const double cos_yaw = pose[3].load(std::memory_order_relaxed);
    const double sin_yaw = pose[4].load(std::memory_order_relaxed);
    // Into the object's frame: rotate by -yaw about z.
    const Eigen::Vector3d rel = ray.origin - position;
    const Eigen::Vector3d lo(cos_yaw * rel.x() + sin_yaw * rel.y(),
                             -sin_yaw * rel.x() + cos_yaw * rel.y(), rel.z());
    const Eigen::Vector3d ld(cos_yaw * ray.direction.x() + sin_yaw * ray.direction.y(),
                             -sin_yaw * ray.direction.x() + cos_yaw * ray.direction.y(),
                             ray.direction.z());
    const Eigen::Vector3d inv(1.0 / ld.x(), 1.0 / ld.y(), 1.0 / ld.z());
    int axis = 0;
    if (ray_box_entry_inv(lo, inv, o.bounds, t_best, axis) < 0.0) continue;
    for (std::uint32_t p = o.first_part; p < o.first_part + o.part_count; ++p) {
      const double t = ray_box_entry_inv(lo, inv, parts_[p].box, t_best, axis);
      if (t < 0.0 || t > t_best) continue;
      t_best = t;
      best.distance_m = t;
      best.object = o.scene_index;
      best.part = static_cast<int>(p - o.first_part);
      best.reflectivity = parts_[p].reflectivity;
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = ld[axis] > 0.0 ? -1.0 : 1.0;
      best.normal = Eigen::Vector3d(cos_yaw * n.x() - sin_yaw * n.y(),
                                    sin_yaw * n.x() + cos_yaw * n.y(), n.z());
    }
  }
  return best;
}

}  // namespace forklift::sim
