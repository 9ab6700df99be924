#include "perception/target_rule.hpp"

#include <fmt/format.h>

#include <cmath>

namespace forklift::perception {

namespace {

bool in_windows(const TargetCandidate& c, const TargetRule& r) {
  return (!r.depth_m || r.depth_m->contains(c.position.x())) &&
         (!r.lateral_m || r.lateral_m->contains(c.position.y())) &&
         (!r.width_m || r.width_m->contains(c.width_m));
}

// Whether `c` is the top of its stack: no candidate within the stack tolerance sits higher.
bool top_of_stack(std::span<const TargetCandidate> all, std::size_t i, const TargetRule& r) {
  for (std::size_t j = 0; j < all.size(); ++j) {
    if (j == i || !in_windows(all[j], r)) continue;
    if ((all[j].position - all[i].position).norm() < r.stack_tolerance_m &&
        all[j].height_m > all[i].height_m) {
      return false;
    }
  }
  return true;
}

}  // namespace

TargetChoice choose_target(std::span<const TargetCandidate> candidates, const TargetRule& rule) {
  TargetChoice choice;
  const double sign = rule.side == UnloadSide::kLeft ? 1.0 : -1.0;
  // The row on the unloading side: the extreme lateral position among the tops of stacks.
  std::optional<double> extreme;
  std::size_t stacked_below = 0;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (!in_windows(candidates[i], rule)) continue;
    ++choice.in_windows;
    if (!top_of_stack(candidates, i, rule)) {
      ++stacked_below;
      continue;
    }
    const double side = sign * candidates[i].position.y();
    if (!extreme || side > *extreme) extreme = side;
  }
  if (!extreme) {
    choice.reason = candidates.empty() ? "no pallet face found"
                                       : fmt::format("none of the {} faces is inside the windows",
                                                     candidates.size());
    return choice;
  }
  // Within that row, the nearest.
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (!in_windows(candidates[i], rule) || !top_of_stack(candidates, i, rule)) continue;
    if (*extreme - sign * candidates[i].position.y() > rule.row_tolerance_m) continue;
    if (!choice.index ||
        candidates[i].position.norm() < candidates[*choice.index].position.norm()) {
      choice.index = i;
    }
  }
  const char* side = rule.side == UnloadSide::kLeft ? "left" : "right";
  choice.reason = fmt::format(
      "{} of {} faces inside the windows; the {}-most row (unloading from the {}), the nearest in "
      "it{}",
      choice.in_windows, candidates.size(), side, side,
      stacked_below > 0 ? fmt::format(", the top of its stack ({} below)", stacked_below) : "");
  return choice;
}

}  // namespace forklift::perception
