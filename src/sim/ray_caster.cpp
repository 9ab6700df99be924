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

void RayCaster::cast_ground(const Ray& ray, double& t_best, Hit& best) const {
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
}

namespace {

// Into an object's frame: rotate by -yaw about z.
Eigen::Vector3d to_object_frame(const Eigen::Vector3d& v, double cos_yaw, double sin_yaw) {
  return Eigen::Vector3d(cos_yaw * v.x() + sin_yaw * v.y(), -sin_yaw * v.x() + cos_yaw * v.y(),
                         v.z());
}

// Back into the site frame: rotate by +yaw about z.
Eigen::Vector3d from_object_frame(const Eigen::Vector3d& v, double cos_yaw, double sin_yaw) {
  return Eigen::Vector3d(cos_yaw * v.x() - sin_yaw * v.y(), sin_yaw * v.x() + cos_yaw * v.y(),
                         v.z());
}

}  // namespace

RayCaster::ObjectPose RayCaster::object_pose(std::size_t i) const {
  const std::atomic<double>* pose = &poses_[i * kPoseFields];
  return {Eigen::Vector3d(pose[0].load(std::memory_order_relaxed),
                          pose[1].load(std::memory_order_relaxed),
                          pose[2].load(std::memory_order_relaxed)),
          pose[3].load(std::memory_order_relaxed), pose[4].load(std::memory_order_relaxed)};
}

void RayCaster::cast_part(const Object& o, std::uint32_t p, const Eigen::Vector3d& lo,
                          const Eigen::Vector3d& inv, const Eigen::Vector3d& ld, double cos_yaw,
                          double sin_yaw, double& t_best, Hit& best) const {
  int axis = 0;
  const double t = ray_box_entry_inv(lo, inv, parts_[p].box, t_best, axis);
  if (t < 0.0 || t > t_best) return;
  t_best = t;
  best.distance_m = t;
  best.object = o.scene_index;
  best.part = static_cast<int>(p - o.first_part);
  best.reflectivity = parts_[p].reflectivity;
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  n[axis] = ld[axis] > 0.0 ? -1.0 : 1.0;
  best.normal = from_object_frame(n, cos_yaw, sin_yaw);
}

void RayCaster::cast_object(std::size_t i, const Eigen::Vector3d& lo, const Eigen::Vector3d& ld,
                            double cos_yaw, double sin_yaw, double& t_best, Hit& best) const {
  const Object& o = objects_[i];
  const Eigen::Vector3d inv(1.0 / ld.x(), 1.0 / ld.y(), 1.0 / ld.z());
  int axis = 0;
  if (ray_box_entry_inv(lo, inv, o.bounds, t_best, axis) < 0.0) return;
  for (std::uint32_t p = o.first_part; p < o.first_part + o.part_count; ++p) {
    cast_part(o, p, lo, inv, ld, cos_yaw, sin_yaw, t_best, best);
  }
}

void RayCaster::cast_listed_parts(std::size_t i, const Eigen::Vector3d& lo,
                                  const Eigen::Vector3d& ld, double cos_yaw, double sin_yaw,
                                  const std::uint16_t* parts, std::size_t count, double& t_best,
                                  Hit& best) const {
  const Object& o = objects_[i];
  const Eigen::Vector3d inv(1.0 / ld.x(), 1.0 / ld.y(), 1.0 / ld.z());
  int axis = 0;
  if (ray_box_entry_inv(lo, inv, o.bounds, t_best, axis) < 0.0) return;
  // In increasing part order, as cast_object() tests them: a tie in distance goes to the same
  // part either way.
  for (std::size_t k = 0; k < count; ++k) {
    cast_part(o, parts[k], lo, inv, ld, cos_yaw, sin_yaw, t_best, best);
  }
}

Hit RayCaster::cast(const Ray& ray, double max_range_m) const {
  Hit best;
  double t_best = max_range_m;
  cast_ground(ray, t_best, best);
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    const ObjectPose pose = object_pose(i);
    const Eigen::Vector3d lo =
        to_object_frame(ray.origin - pose.position, pose.cos_yaw, pose.sin_yaw);
    const Eigen::Vector3d ld = to_object_frame(ray.direction, pose.cos_yaw, pose.sin_yaw);
    cast_object(i, lo, ld, pose.cos_yaw, pose.sin_yaw, t_best, best);
  }
  return best;
}

RayCaster::Fan::Fan(const RayCaster& caster, const Eigen::Vector3d& origin)
    : caster_(caster), origin_(origin), fallback_(caster.objects_.size() > kMaxObjects) {
  if (fallback_) return;
  for (std::size_t i = 0; i < caster.objects_.size(); ++i) {
    const Object& o = caster.objects_[i];
    const ObjectPose pose = caster.object_pose(i);
    Entry& e = entries_[i];
    e.cos_yaw = pose.cos_yaw;
    e.sin_yaw = pose.sin_yaw;
    // The same expression as cast()'s, so the narrow phase sees the same bits.
    e.local_origin = to_object_frame(origin - pose.position, e.cos_yaw, e.sin_yaw);
    // The sphere around the object's bounding box, its centre in the site frame.
    const Eigen::Vector3d c = 0.5 * (o.bounds.min + o.bounds.max);
    const double sphere_radius = 0.5 * (o.bounds.max - o.bounds.min).norm();
    e.to_centre = pose.position + from_object_frame(c, e.cos_yaw, e.sin_yaw) - origin;
    e.centre_dist2 = e.to_centre.squaredNorm();
    // 1 um (and a relative 1e-9) more than the box's half diagonal: the squared distance below is
    // exact to about 1e-16 * |to_centre|^2 (1e-13 m^2 at 30 m), the margin adds 2e-6 * radius
    // m^2; and the slab test's own rounding is some 1e-14 m.
    e.radius = sphere_radius * (1.0 + 1e-9) + 1e-6;
    e.radius2 = e.radius * e.radius;
  }
}

RayCaster::Fan::Fan(const RayCaster& caster, const Eigen::Vector3d& origin,
                    const Eigen::Vector3d& plane_normal)
    : Fan(caster, origin) {
  if (!fallback_) list_parts_in_plane(plane_normal);
}

void RayCaster::Fan::list_parts_in_plane(const Eigen::Vector3d& plane_normal) {
  if (caster_.parts_.size() > kMaxListedParts) return;
  std::uint16_t listed = 0;
  for (std::size_t i = 0; i < caster_.objects_.size(); ++i) {
    const Object& o = caster_.objects_[i];
    Entry& e = entries_[i];
    e.first_listed = listed;
    // The plane in the object's frame: its normal turned by -yaw, through the local origin.
    const Eigen::Vector3d n = to_object_frame(plane_normal, e.cos_yaw, e.sin_yaw);
    for (std::uint32_t p = o.first_part; p < o.first_part + o.part_count; ++p) {
      const Aabb& b = caster_.parts_[p].box;
      const Eigen::Vector3d centre = 0.5 * (b.min + b.max);
      const Eigen::Vector3d half = 0.5 * (b.max - b.min);
      // The box's extent along the normal, against the centre's distance from the plane. The
      // margin covers a direction up to 1e-9 out of the plane at 30 m (3e-8 m) and rounding.
      const double distance = std::abs(n.dot(centre - e.local_origin));
      const double reach = half.cwiseProduct(n.cwiseAbs()).sum();
      if (distance <= reach + 1e-6) part_list_[listed++] = static_cast<std::uint16_t>(p);
    }
    e.listed_count = static_cast<std::uint16_t>(listed - e.first_listed);
  }
  planar_ = true;
}

std::size_t RayCaster::Fan::listed_parts() const {
  if (!planar_) return caster_.parts_.size();
  std::size_t n = 0;
  for (std::size_t i = 0; i < caster_.objects_.size(); ++i) n += entries_[i].listed_count;
  return n;
}

Hit RayCaster::Fan::cast(const Eigen::Vector3d& direction, double max_range_m) const {
  if (fallback_) return caster_.cast(Ray{origin_, direction}, max_range_m);
  Hit best;
  double t_best = max_range_m;
  caster_.cast_ground(Ray{origin_, direction}, t_best, best);
  for (std::size_t i = 0; i < caster_.objects_.size(); ++i) {
    const Entry& e = entries_[i];
    if (planar_ && e.listed_count == 0) continue;
    // The sphere's centre along the ray (direction is unit length): behind the origin by more
    // than the radius, or farther than the nearest hit so far by more than it, or the line
    // passing farther than the radius from the centre, and no box of the object can be hit.
    const double along = e.to_centre.dot(direction);
    if (along < -e.radius || along - e.radius > t_best) continue;
    if (e.centre_dist2 - along * along > e.radius2) continue;
    const Eigen::Vector3d ld = to_object_frame(direction, e.cos_yaw, e.sin_yaw);
    if (planar_) {
      caster_.cast_listed_parts(i, e.local_origin, ld, e.cos_yaw, e.sin_yaw,
                                &part_list_[e.first_listed], e.listed_count, t_best, best);
    } else {
      caster_.cast_object(i, e.local_origin, ld, e.cos_yaw, e.sin_yaw, t_best, best);
    }
  }
  return best;
}

}  // namespace forklift::sim
