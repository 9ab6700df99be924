#include "perception/truck_detector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace forklift::perception {

double edge_bracket_height(double sensor_h_m, double face_m, double low_rad, double high_rad) {
  return sensor_h_m + 0.5 * face_m * (std::tan(low_rad) + std::tan(high_rad));
}

namespace {

// Ray i's elevation above the horizontal, in the vertical plane.
double elevation(const hokuyo::Scan& scan, const VerticalLidarMount& mount, std::size_t i) {
  return mount.pitch_rad + (mount.angle_up ? scan.angle_of(i) : -scan.angle_of(i));
}

// The forward distance of ray i's return in the vertical plane, or nothing (no return).
std::optional<double> ray_forward(const hokuyo::Scan& scan, const VerticalLidarMount& mount,
                                  std::ptrdiff_t i) {
  if (i < 0 ||
      static_cast<std::size_t>(i) >= std::min<std::size_t>(scan.count, hokuyo::kMaxSteps)) {
    return std::nullopt;
  }
  const auto u = static_cast<std::size_t>(i);
  if (!scan.in_range(u)) return std::nullopt;
  return scan.ranges_m[u] * std::cos(elevation(scan, mount, u));
}

// The scan step one ray higher.
std::ptrdiff_t step_up(const hokuyo::Scan& scan, const VerticalLidarMount& mount) {
  return (mount.angle_up ? 1.0 : -1.0) * scan.angle_increment_rad > 0.0 ? 1 : -1;
}

// Whether the rays above face ray `top` go over the edge of a face at forward distance `face_m`.
// A ray with no return, or with a return beyond the face that the ray after it confirms (same
// surface), went cleanly over the edge: 1. A lone return between the face and what lies behind it
// may be a mixed pixel whose beam straddled the edge: it belongs to neither side, so the bracket
// reaches up to the ray after it: 2. Something nearer than the face above it: 0 (no edge there).
int rays_over_edge(const hokuyo::Scan& scan, const VerticalLidarMount& mount, std::size_t top,
                   double face_m, double tolerance_m) {
  if (top >= std::min<std::size_t>(scan.count, hokuyo::kMaxSteps)) return 0;
  const std::ptrdiff_t step = step_up(scan, mount);
  const std::ptrdiff_t above = static_cast<std::ptrdiff_t>(top) + step;
  const auto f1 = ray_forward(scan, mount, above);
  if (!f1) return 1;
  if (*f1 < face_m - tolerance_m) return 0;  // blocked by something nearer than the face
  const auto f2 = ray_forward(scan, mount, above + step);
  if (f2 && std::abs(*f2 - *f1) <= 1.5 * tolerance_m) return 1;
  if (f2 && *f2 < face_m - tolerance_m) return 0;
  return 2;
}

}  // namespace

std::optional<FaceTop> face_top_at_edge(const hokuyo::Scan& scan, const VerticalLidarMount& mount,
                                        double edge_m, double min_forward_m, double tolerance_m,
                                        std::vector<double>& scratch) {
  const std::size_t count = std::min<std::size_t>(scan.count, hokuyo::kMaxSteps);
  if (count == 0) return std::nullopt;
  const std::ptrdiff_t step = step_up(scan, mount);
  const std::ptrdiff_t first = step > 0 ? 0 : static_cast<std::ptrdiff_t>(count) - 1;
  const std::ptrdiff_t end = step > 0 ? static_cast<std::ptrdiff_t>(count) : -1;
  std::size_t len = 0;  // the current run: its rays' distances in scratch[0, len)
  double ref = 0.0;     // the run's first distance
  std::ptrdiff_t last = 0;
  const auto close_run = [&]() -> std::optional<FaceTop> {
    if (len < 2) return std::nullopt;
    const auto mid = scratch.begin() + static_cast<std::ptrdiff_t>(len / 2);
    std::nth_element(scratch.begin(), mid, scratch.begin() + static_cast<std::ptrdiff_t>(len));
    const double median = *mid;
    if (std::abs(median - edge_m) > tolerance_m) return std::nullopt;
    const int over =
        rays_over_edge(scan, mount, static_cast<std::size_t>(last), median, tolerance_m);
    if (over == 0) return std::nullopt;
    return FaceTop{static_cast<std::size_t>(last), median, over};
  };
  std::optional<FaceTop> highest;
  for (std::ptrdiff_t i = first; i != end; i += step) {
    const auto f = ray_forward(scan, mount, i);
    const bool usable = f && *f >= min_forward_m;
    if (len > 0 && usable && std::abs(*f - ref) <= tolerance_m) {
      scratch[len++] = *f;
      last = i;
      continue;
    }
    if (len > 0) {
      // One stray ray inside a face (noise, a dropout) when the ray after it is back on the face.
      const auto next = ray_forward(scan, mount, i + step);
      if (i == last + step && next && std::abs(*next - ref) <= tolerance_m) continue;
      if (auto top = close_run()) highest = top;
      len = 0;
    }
    if (usable) {
      ref = *f;
      scratch[len++] = *f;
      last = i;
    }
  }
  if (auto top = close_run()) highest = top;
  return highest;
}

TruckDetector::TruckDetector(TruckDetectorConfig config)
    : config_(std::move(config)),
      ws_(hokuyo::kMaxSteps),
      above_(hokuyo::kMaxSteps),
      band_(hokuyo::kMaxSteps),
      above_step_(hokuyo::kMaxSteps),
      face_x_(hokuyo::kMaxSteps) {}

TruckSide TruckDetector::detect_side(const hokuyo::Scan& scan, const VerticalLidarMount& mount) {
  TruckSide side;
  // X1: returns above the ground estimate, as (forward of the sensor, height above ground).
  std::size_t n = 0;
  const double ground = config_.ground_z_m + config_.ground_margin_m;
  const std::size_t count = std::min<std::size_t>(scan.count, hokuyo::kMaxSteps);
  for (std::size_t i = 0; i < count; ++i) {
    if (!scan.in_range(i)) continue;
    const double r = scan.ranges_m[i];
    const double elev = elevation(scan, mount, i);
    const double fwd = r * std::cos(elev);
    const double z = mount.z_m + r * std::sin(elev);
    if (fwd < config_.min_forward_m || z <= ground) continue;
    above_step_[n] = static_cast<std::uint16_t>(i);
    above_[n++] = Vec2{fwd, z - config_.ground_z_m};
  }
  side.above_ground = n;
  const std::span<const Vec2> x1(above_.data(), n);
  auto d = dist_find(config_.nu_distance, Vec2{1.0, 0.0}, x1, ws_);
  if (!d) {
    side.reason = "too few points above the ground";
    return side;
  }
  // Returns nearer than min_forward_m were dropped, so a bed whose nearest returns begin at that
  // cut may reach nearer still: over the edge, the deck runs into the cut and DISTFIND would call
  // the cut the edge. Only an edge clear of the cut by the band is an edge.
  if (*d < config_.min_forward_m + config_.band_m) {
    side.reason = "bed edge too near the sensor";
    return side;
  }
  // X2: the band [d, d + epsilon], searched downwards from search_height_m above the ground.
  std::size_t k = 0;
  for (const Vec2& p : x1) {
    if (p.x() >= *d && p.x() <= *d + config_.band_m) {
      band_[k++] = Vec2{p.x() - *d, config_.search_height_m - p.y()};
    }
  }
  side.band_points = k;
  auto top =
      dual_solve(config_.nu_height, Vec2{0.0, 1.0}, std::span<const Vec2>(band_.data(), k), ws_);
  if (!top || k < config_.min_points) {
    side.reason = "too few points on the bed edge";
    return side;
  }
  double h = config_.search_height_m - top->rho;
  // Whether the highest returns are on the vertical face (just beyond d) or on the deck. A sensor
  // below the edge cannot see the deck's top; above it, the highest band returns tell (a mixed
  // pixel at the edge can lie in the band, so they are the only test there).
  const double sensor_h = mount.z_m - config_.ground_z_m;
  const bool below_edge = h > sensor_h;
  const bool top_on_face = below_edge || top->centroid.x() < 0.03;
  double dist = *d;
  if (config_.refine) {
    // The vertical face: returns just below the top, around d. Their median is the face distance,
    // free of the soft minimum's pull towards the sensor.
    std::size_t m = 0;
    for (const Vec2& p : x1) {
      if (p.y() < h - 0.02 && p.y() > h - 0.5 && std::abs(p.x() - *d) <= 0.5 * config_.band_m) {
        face_x_[m++] = p.x();
      }
    }
    if (m >= config_.min_points) {
      const auto mid = face_x_.begin() + static_cast<std::ptrdiff_t>(m / 2);
      std::nth_element(face_x_.begin(), mid, face_x_.begin() + static_cast<std::ptrdiff_t>(m));
      dist = *mid;
    }
    if (below_edge) {
      // The edge bracket (the sensor is below the edge, so every ray over it goes to what stands
      // behind the edge, or to nothing): the highest ray on the face near the band's top (within
      // face_tolerance_m of the face distance), and the next ray up that went over it.
      double best_elev = -std::numeric_limits<double>::infinity();
      std::size_t best = count;
      for (std::size_t j = 0; j < n; ++j) {
        const Vec2& p = above_[j];
        if (std::abs(p.x() - dist) > config_.face_tolerance_m) continue;
        if (p.y() < h - 0.3 || p.y() > h + 0.15) continue;
        const double elev = elevation(scan, mount, above_step_[j]);
        if (elev <= best_elev) continue;
        best_elev = elev;
        best = above_step_[j];
      }
      int rays_up = rays_over_edge(scan, mount, best, dist, config_.face_tolerance_m);
      if (rays_up == 0) {
        // No edge near the band's top: that top may be a pallet and load standing on the bed a
        // few centimetres behind the edge (in the band, but not at the edge's distance). The
        // bed's own face top then (face_top_at_edge).
        if (const auto face = face_top_at_edge(scan, mount, *d, config_.min_forward_m,
                                               config_.face_tolerance_m, face_x_)) {
          best = face->step;
          best_elev = elevation(scan, mount, best);
          dist = face->distance_m;
          rays_up = face->rays_over;
        }
      }
      if (rays_up > 0) {
        const double high = best_elev + rays_up * std::abs(scan.angle_increment_rad);
        h = edge_bracket_height(sensor_h, dist, best_elev, high);
        side.bracketed = true;
      }
    }
    if (top_on_face && !side.bracketed) {
      // No clean bracket: the highest return is on average half a vertical spacing under the
      // edge, and DISTFIND averages nu of them.
      const double spacing = std::hypot(dist, h - sensor_h) * std::abs(scan.angle_increment_rad) *
                             std::hypot(dist, h - sensor_h) / std::max(0.2, dist);
      h += 0.5 * config_.nu_height * spacing;
    }
  }
  side.ok = true;
  side.distance_m = dist;
  side.height_m = h;
  side.point = Vec2{mount.x_m + dist, mount.y_m};
  return side;
}

TruckDetection TruckDetector::detect(const hokuyo::Scan& left, const hokuyo::Scan& right) {
  TruckDetection t;
  t.left = detect_side(left, config_.left);
  t.right = detect_side(right, config_.right);
  if (!t.left.ok) {
    t.reason = "left scan: no bed edge";
    return t;
  }
  if (!t.right.ok) {
    t.reason = "right scan: no bed edge";
    return t;
  }
  const double allowed =
      config_.max_height_difference_m +
      config_.max_height_difference_per_m * 0.5 * (t.left.distance_m + t.right.distance_m);
  if (std::abs(t.left.height_m - t.right.height_m) > allowed) {
    t.reason = "left and right bed heights differ";
    return t;
  }
  t.height_m = 0.5 * (t.left.height_m + t.right.height_m);
  const Vec2 edge = t.left.point - t.right.point;  // along the bed edge, to the left
  if (edge.norm() <= 0.0) {
    t.reason = "left and right sensors coincide";
    return t;
  }
  const Vec2 normal = Vec2{edge.y(), -edge.x()}.normalized();
  t.yaw_rad = std::atan2(normal.y(), normal.x());
  Vec2 pos = 0.5 * (t.left.point + t.right.point);
  if (config_.prior.gesture) {
    // Where the ray from the vehicle origin towards the gesture meets the edge line.
    const Vec2 g = config_.prior.gesture->normalized();
    const double den = normal.dot(g);
    if (std::abs(den) > 1e-6) pos = g * (normal.dot(t.right.point) / den);
  }
  t.x_m = pos.x();
  t.y_m = pos.y();
  const TruckPrior& p = config_.prior;
  if (t.height_m < p.height_min_m || t.height_m > p.height_max_m) {
    t.reason = "bed height outside the prior";
    return t;
  }
  if (t.x_m < p.distance_min_m || t.x_m > p.distance_max_m) {
    t.reason = "bed distance outside the prior";
    return t;
  }
  if (std::abs(std::remainder(t.yaw_rad - p.yaw_rad, 2.0 * 3.14159265358979323846)) >
      p.yaw_tolerance_rad) {
    t.reason = "bed heading outside the prior";
    return t;
  }
  t.detected = true;
  return t;
}

}  // namespace forklift::perception
