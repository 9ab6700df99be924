#pragma once
// A small analytic 2D scene and ray caster for perception tests: pallet blocks as oriented
// rectangles in the scan plane, walls as segments, Gaussian range noise, dropouts and mixed pixels
// at depth discontinuities. Independent of src/sim on purpose (tests must not share the model they
// check against).
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "hokuyo/scan.hpp"
#include "perception/closest_edge.hpp"

namespace forklift::perception::testing {

inline constexpr double kDeg = std::numbers::pi / 180.0;

struct Box {  // oriented rectangle: centre, unit axis u (along the pallet face), half sizes
  Vec2 c;
  Vec2 u;
  double half_u;
  double half_v;
};

struct Segment {
  Vec2 a, b;
};

// Blocks of a pallet in its own frame: s along the face (left positive), t into the pallet.
struct Block {
  double s, t, half_s, half_t;
};

struct PalletModel {
  const char* name;
  double width;
  std::vector<Block> blocks;
};

inline PalletModel epal_long() {
  PalletModel m{"epal-long", 1.2, {}};
  for (double t : {0.05, 0.40, 0.75}) {
    const double ht = t == 0.40 ? 0.0725 : 0.05;
    for (double s : {-0.5275, 0.0, 0.5275}) m.blocks.push_back({s, t, 0.0725, ht});
  }
  return m;
}
inline PalletModel epal_short() {
  PalletModel m{"epal-short", 0.8, {}};
  for (double t : {0.0725, 0.6, 1.1275}) {
    m.blocks.push_back({-0.35, t, 0.05, 0.0725});
    m.blocks.push_back({0.0, t, 0.0725, 0.0725});
    m.blocks.push_back({0.35, t, 0.05, 0.0725});
  }
  return m;
}
inline PalletModel gma() {
  PalletModel m{"gma", 1.016, {}};
  for (double s : {-0.4905, 0.0, 0.4905}) m.blocks.push_back({s, 0.6095, 0.0175, 0.6095});
  return m;
}
inline PalletModel block_1100() {
  PalletModel m{"block", 1.1, {}};
  for (double t : {0.06, 0.55, 1.04}) {
    for (double s : {-0.49, 0.0, 0.49}) m.blocks.push_back({s, t, 0.06, 0.06});
  }
  return m;
}

struct Scene {
  std::vector<Box> boxes;
  std::vector<Segment> walls;

  // `face` = front-face centre, `yaw` = direction into the pallet (sensor frame).
  void add_pallet(const PalletModel& m, const Vec2& face, double yaw) {
    const Vec2 t{std::cos(yaw), std::sin(yaw)};
    const Vec2 s{-t.y(), t.x()};
    for (const Block& b : m.blocks)
      boxes.push_back({face + s * b.s + t * b.t, s, b.half_s, b.half_t});
  }
  void add_box(const Vec2& c, double yaw, double half_u, double half_v) {
    boxes.push_back({c, Vec2{std::cos(yaw), std::sin(yaw)}, half_u, half_v});
  }
  void add_wall(const Vec2& a, const Vec2& b) { walls.push_back({a, b}); }

  // Distance along the unit ray from the origin to the first surface, or +inf.
  [[nodiscard]] double cast(const Vec2& ray) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Box& b : boxes) {
      const Vec2 v{-b.u.y(), b.u.x()};
      // Slab test in the box frame.
      const double o[2] = {-b.u.dot(b.c), -v.dot(b.c)};
      const double dvec[2] = {b.u.dot(ray), v.dot(ray)};
      const double h[2] = {b.half_u, b.half_v};
      double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
      bool hit = true;
      for (int k = 0; k < 2 && hit; ++k) {
        if (std::abs(dvec[k]) < 1e-15) {
          if (std::abs(o[k]) > h[k]) hit = false;
          continue;
        }
        double a = (-h[k] - o[k]) / dvec[k];
        double c = (h[k] - o[k]) / dvec[k];
        if (a > c) std::swap(a, c);
        t0 = std::max(t0, a);
        t1 = std::min(t1, c);
        if (t0 > t1) hit = false;
      }
      if (hit && t0 > 1e-9) best = std::min(best, t0);
    }
    for (const Segment& w : walls) {
      const Vec2 e = w.b - w.a;
      const double den = ray.x() * e.y() - ray.y() * e.x();
      if (std::abs(den) < 1e-15) continue;
      const double t = (w.a.x() * e.y() - w.a.y() * e.x()) / den;
      const double s = (w.a.x() * ray.y() - w.a.y() * ray.x()) / den;
      if (t > 1e-9 && s >= 0.0 && s <= 1.0) best = std::min(best, t);
    }
    return best;
  }
};

struct NoiseModel {
  double sigma_m = 0.01;
  double dropout = 0.005;
  bool mixed_pixels = true;
};

// A UTM-30LX-like scan: 1081 steps of 0.25 deg from -135 deg, 30 m range.
inline std::unique_ptr<hokuyo::Scan> render(const Scene& scene, const NoiseModel& noise,
                                            std::mt19937_64& rng) {
  auto scan = std::make_unique<hokuyo::Scan>();
  scan->count = static_cast<std::uint16_t>(hokuyo::kMaxSteps);
  scan->angle_min_rad = -135.0 * kDeg;
  scan->angle_increment_rad = 0.25 * kDeg;
  scan->range_min_m = 0.023;
  scan->range_max_m = 30.0;
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (std::size_t i = 0; i < hokuyo::kMaxSteps; ++i) {
    const double a = scan->angle_of(i);
    double r = scene.cast({std::cos(a), std::sin(a)});
    if (noise.mixed_pixels) {
      const double da = scan->angle_increment_rad / 3.0;
      const double r1 = scene.cast({std::cos(a - da), std::sin(a - da)});
      const double r2 = scene.cast({std::cos(a + da), std::sin(a + da)});
      if (std::isfinite(r1) && std::isfinite(r2) && std::abs(r1 - r2) > 0.05 && u01(rng) < 0.5) {
        r = r1 + (r2 - r1) * u01(rng);
      }
    }
    const bool dropped = u01(rng) < noise.dropout;
    if (!std::isfinite(r) || r > scan->range_max_m || dropped) {
      scan->ranges_m[i] = std::numeric_limits<float>::quiet_NaN();
      scan->codes[i] = hokuyo::RangeCode::kNoObject;
      continue;
    }
    r += noise.sigma_m * gauss(rng);
    scan->ranges_m[i] = static_cast<float>(r);
    scan->codes[i] = hokuyo::RangeCode::kValid;
  }
  return scan;
}

}  // namespace forklift::perception::testing
