#pragma once
// The hierarchical classifier of seed 000, section IV-C, for pallet faces. Features measured by
// DISTFIND / EDGEFIND are compared, stage by stage, with nominal values and acceptance bounds per
// pallet type; the first bound a candidate breaks is named in the rejection. Classification never
// allocates: names are static strings and the configuration is read-only.
#include <cstddef>
#include <string>
#include <vector>

namespace forklift::perception {

struct FeatureBound {
  double nominal = 0.0;
  double min = 0.0;
  double max = 0.0;
  [[nodiscard]] bool contains(double v) const { return v >= min && v <= max; }
};

// One face of one pallet type (EPAL has two faces the tines can enter).
struct PalletTypeSpec {
  const char* name = "";
  FeatureBound face_width;   // m
  FeatureBound slot_width;   // m, each slot
  FeatureBound slot_center;  // m, |offset| of each slot centre from the face centre
  bool generic = false;      // a catch-all window: chosen only when no specific type accepts
  // A stringer face: narrow stringers whose long sides run into the pallet behind each face
  // column (seen through the slots); the detector then refits the face on the columns' fronts.
  bool stringer = false;
};

struct ClassifierConfig {
  // Stage 1: is it a pallet face at all (MIT: 0.9-1.5 m wide, two equal slots offset
  // symmetrically)?
  FeatureBound face_width{1.2, 0.70, 1.60};
  FeatureBound slot_width{0.35, 0.15, 0.60};
  double max_slot_asymmetry_m = 0.05;         // |x_left + x_right| (x_right is negative)
  double max_slot_width_difference_m = 0.06;  // |w_left - w_right|
  // Both consistency bounds grow with the scan's resolution on the face: every slot edge and face
  // end is known to within one point spacing (the bracket of the last return on a block and the
  // first ray past it), so the asymmetry and the width difference (sums of four such errors)
  // carry about one spacing at 2 sigma. The bound used is hypot(bound, spacing_m).
  bool widen_by_spacing = true;
  // Stage 2: which type. Defaults from EN 13698-1, the GMA 48x40 and commercial windows
  // (docs/perception.md); widen them, never tighten them to one simulator.
  std::vector<PalletTypeSpec> types = default_types();

  static std::vector<PalletTypeSpec> default_types();
};

// What was measured on one candidate face.
struct PalletFeatures {
  double face_width = 0.0;       // f1: width of the edge
  double far_left = 0.0;         // f2: far side of the left slot from the face centre
  double near_left = 0.0;        // f3
  double far_right = 0.0;        // f4 (magnitude, to the right)
  double near_right = 0.0;       // f5
  double slot_width_left = 0.0;  // far_left - near_left
  double slot_width_right = 0.0;
  double slot_center_left = 0.0;   // signed offset along the face, positive = left
  double slot_center_right = 0.0;  // negative
  double spacing_m = 0.0;          // point spacing along the face at its centre (0: unknown)
};

struct Rejection {
  const char* feature = "";  // e.g. "width", "left slot width"
  const char* reason = "";   // "width out of bounds", ...
  const char* type = "";     // "any pallet" for stage 1, else the type name
  double value = 0.0;
  double min = 0.0;
  double max = 0.0;
};

struct Classification {
  bool accepted = false;
  int type_index = -1;
  const char* type = "";
  double score = 0.0;   // sum of squared (feature - nominal) / half-window: lower = more typical
  Rejection rejection;  // when !accepted
};

Classification classify(const PalletFeatures& f, const ClassifierConfig& config);

// "width out of bounds: 2.310 not in [0.700, 1.600] (any pallet)"; for logs and the CLI only.
std::string describe(const Rejection& r);

}  // namespace forklift::perception
