#pragma once
// From a Scan's ranges to sensor-frame points, with the beam's step index kept beside each point.
// The cos/sin table is built once per scan geometry, so converting a scan is multiply-adds only.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "hokuyo/scan.hpp"
#include "perception/closest_edge.hpp"

namespace forklift::perception {

// A volume of interest: a disc in the sensor frame (CONTRACTS.md: x, y, r). Beyond the contract,
// the face's orientation may be known (a pallet being tracked, or its other face wanted): the
// face normals searched are then those within normal_half_span_rad of normal_rad (the direction
// into the pallet, sensor frame) instead of those around the disc's bearing.
struct Voi {
  double x_m = 0.0;
  double y_m = 0.0;
  double radius_m = 0.0;
  bool has_normal = false;
  double normal_rad = 0.0;
  double normal_half_span_rad = 0.35;
};

// A point set with the index of the beam each point came from, in scan order.
struct PointSet {
  std::span<Vec2> points;
  std::span<std::uint16_t> steps;
  std::size_t size = 0;
  [[nodiscard]] std::span<const Vec2> view() const { return {points.data(), size}; }
};

class ScanConverter {
 public:
  ScanConverter();
  // Valid returns of `scan` as points; storage is the converter's own (kMaxSteps), overwritten
  // by the next call.
  PointSet convert(const hokuyo::Scan& scan);

 private:
  std::vector<Vec2> rays_;  // unit ray per step for the cached geometry
  double angle_min_ = 0.0;
  double angle_increment_ = 0.0;
  std::size_t count_ = 0;
  std::vector<Vec2> points_;
  std::vector<std::uint16_t> steps_;
};

// Points of `in` inside the disc, in order, written to `out` (same capacity as `in`).
std::size_t cull_to_voi(const PointSet& in, const Voi& voi, PointSet& out);

}  // namespace forklift::perception
