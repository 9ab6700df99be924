#include "perception/classifier.hpp"

#include <cmath>
#include <cstdio>

namespace forklift::perception {

std::vector<PalletTypeSpec> ClassifierConfig::default_types() {
  // Windows are wide enough for single-scan measurement error at 8 m (a few point spacings).
  return {
      // EPAL long face: 1200 mm, openings 382.5 mm, slot centres +-263.75 mm.
      {"epal-long", {1.200, 1.12, 1.28}, {0.3825, 0.30, 0.46}, {0.26375, 0.21, 0.32}},
      // EPAL short face: 800 mm, openings 227.5 mm, centres +-186.25 mm.
      {"epal-short", {0.800, 0.72, 0.88}, {0.2275, 0.16, 0.30}, {0.18625, 0.14, 0.24}},
      // GMA 48x40 in, 40 in face: 1016 mm, three 35 mm stringers, openings about 455 mm.
      {"gma", {1.016, 0.94, 1.10}, {0.4555, 0.38, 0.53}, {0.24525, 0.19, 0.30}, false, true},
      // Other block pallets (ISO 6780 sizes, pockets 0.24-0.44 m).
      {"block", {1.10, 0.88, 1.55}, {0.34, 0.20, 0.50}, {0.30, 0.14, 0.50}, true},
  };
}

namespace {

Rejection reject(const char* feature, const char* reason, const char* type, double value,
                 double min, double max) {
  return Rejection{feature, reason, type, value, min, max};
}

double term(double v, const FeatureBound& b) {
  const double half = 0.5 * (b.max - b.min);
  const double e = (v - b.nominal) / (half > 0.0 ? half : 1.0);
  return e * e;
}

// Stage 2 for one type: the index of the first broken bound (why filled in), or -1 with the score.
int check_type(const PalletFeatures& f, const PalletTypeSpec& t, Rejection& why, double& score) {
  struct Check {
    const char* feature;
    const char* reason;
    double value;
    const FeatureBound* bound;
  };
  const Check checks[] = {
      {"width", "width out of bounds", f.face_width, &t.face_width},
      {"left slot width", "left slot width out of bounds", f.slot_width_left, &t.slot_width},
      {"right slot width", "right slot width out of bounds", f.slot_width_right, &t.slot_width},
      {"left slot center", "left slot center out of bounds", f.slot_center_left, &t.slot_center},
      {"right slot center", "right slot center out of bounds", -f.slot_center_right,
       &t.slot_center},
  };
  score = 0.0;
  int index = 0;
  for (const Check& c : checks) {
    if (!std::isfinite(c.value) || !c.bound->contains(c.value)) {
      why = reject(c.feature, c.reason, t.name, c.value, c.bound->min, c.bound->max);
      return index;
    }
    score += term(c.value, *c.bound);
    ++index;
  }
  return -1;
}

}  // namespace

Classification classify(const PalletFeatures& f, const ClassifierConfig& config) {
  Classification out;
  constexpr const char* kAny = "any pallet";
  // Stage 1: generic pallet-face features, cheapest and most discriminating first.
  if (!std::isfinite(f.face_width) || !config.face_width.contains(f.face_width)) {
    out.rejection = reject("width", "width out of bounds", kAny, f.face_width,
                           config.face_width.min, config.face_width.max);
    return out;
  }
  if (!config.slot_width.contains(f.slot_width_left)) {
    out.rejection = reject("left slot width", "left slot width out of bounds", kAny,
                           f.slot_width_left, config.slot_width.min, config.slot_width.max);
    return out;
  }
  if (!config.slot_width.contains(f.slot_width_right)) {
    out.rejection = reject("right slot width", "right slot width out of bounds", kAny,
                           f.slot_width_right, config.slot_width.min, config.slot_width.max);
    return out;
  }
  const double q = config.widen_by_spacing && std::isfinite(f.spacing_m) && f.spacing_m > 0.0
                       ? f.spacing_m
                       : 0.0;
  const double max_asym = std::hypot(config.max_slot_asymmetry_m, q);
  const double asym = f.slot_center_left + f.slot_center_right;
  if (!(std::abs(asym) <= max_asym)) {
    out.rejection =
        reject("slot asymmetry", "slots not symmetric", kAny, asym, -max_asym, max_asym);
    return out;
  }
  const double max_dw = std::hypot(config.max_slot_width_difference_m, q);
  const double dw = f.slot_width_left - f.slot_width_right;
  if (!(std::abs(dw) <= max_dw)) {
    out.rejection =
        reject("slot width difference", "slot widths differ", kAny, dw, -max_dw, max_dw);
    return out;
  }
  // Stage 2: the most typical type that accepts every feature. If none does, report the type that
  // got furthest through its checks (ties: the first listed).
  int best_depth = -1;
  bool best_generic = true;
  for (std::size_t i = 0; i < config.types.size(); ++i) {
    Rejection why;
    double score = 0.0;
    const int failed_at = check_type(f, config.types[i], why, score);
    if (failed_at < 0) {
      const bool generic = config.types[i].generic;
      // A specific type beats a generic one; among equals, the more typical.
      if (!out.accepted || (best_generic && !generic) ||
          (generic == best_generic && score < out.score)) {
        best_generic = generic;
        out.accepted = true;
        out.type_index = static_cast<int>(i);
        out.type = config.types[i].name;
        out.score = score;
      }
      continue;
    }
    if (out.accepted) continue;
    if (failed_at > best_depth) {
      best_depth = failed_at;
      out.rejection = why;
    }
  }
  if (out.accepted) out.rejection = Rejection{};
  if (!out.accepted && config.types.empty()) {
    out.rejection = reject("type", "no pallet types configured", kAny, 0.0, 0.0, 0.0);
  }
  return out;
}

std::string describe(const Rejection& r) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s: %.3f not in [%.3f, %.3f] (%s)", r.reason, r.value, r.min,
                r.max, r.type);
  return buf;
}

}  // namespace forklift::perception
