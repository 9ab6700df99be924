#pragma once
// Which of several pallets to take (seed 002, section 2.4): only faces inside the windows on
// width, depth and lateral position count; of a stack the top layer; of the rows the one on the
// side the truck is unloaded from; within that row the nearest. Pure: detections in, a choice
// and the reason out.
#include <cstddef>
#include <optional>
#include <span>
#include <string>

#include "perception/closest_edge.hpp"

namespace forklift::perception {

enum class UnloadSide { kLeft, kRight };

struct TargetWindow {
  double lo = 0.0;
  double hi = 0.0;
  [[nodiscard]] bool contains(double v) const { return v >= lo && v <= hi; }
};

struct TargetRule {
  // Seed 002's windows, in the frame of the detections (x ahead, y left): depth D - DF .. D + DB
  // and lateral position; a face's width. Absent: no window on that feature.
  std::optional<TargetWindow> depth_m;
  std::optional<TargetWindow> lateral_m;
  std::optional<TargetWindow> width_m;
  // Unloading from the rear of a flatbed, the left-most pallets go first (seed 002, Fig. 13).
  UnloadSide side = UnloadSide::kLeft;
  // Faces whose lateral positions differ by less than this are one row (the nearer first).
  double row_tolerance_m = 0.5;
  // Faces closer than this in the ground plane are one stack (the top one first).
  double stack_tolerance_m = 0.3;
};

struct TargetCandidate {
  Vec2 position{0.0, 0.0};  // front-face centre
  double width_m = 0.0;
  double height_m = 0.0;  // height of the scan that saw it (the mast sweep sees the layers)
};

struct TargetChoice {
  std::optional<std::size_t> index;  // into the candidates; empty when none qualifies
  std::size_t in_windows = 0;        // candidates inside every window
  std::string reason;                // why this one, or why none
};

TargetChoice choose_target(std::span<const TargetCandidate> candidates, const TargetRule& rule);

}  // namespace forklift::perception
