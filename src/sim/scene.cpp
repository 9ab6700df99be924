#include "sim/scene.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace forklift::sim {

namespace {

constexpr double kInch = 0.0254;

// EPAL (EN 13698-1) entered on its long face: 1200 wide (y) x 800 deep (x) x 144 high.
void add_epal(SceneObject& o, const PalletSpec& spec) {
  constexpr double kBoard = 0.022;
  constexpr double kBlockTop = 0.100;  // 22 mm bottom board + 78 mm block
  constexpr double kStringerTop = 0.122;
  constexpr double kHeight = 0.144;
  constexpr double kHalfWidth = 0.6;
  constexpr double kNominalColumn = 0.145;
  // Block columns along the face: left, centre, right (each as varied by the spec).
  std::array<double, 3> columns{0.6 - 0.0725, 0.0, -(0.6 - 0.0725)};
  std::array<double, 3> widths{};
  for (std::size_t i = 0; i < 3; ++i) {
    columns[i] += spec.column_shift_m[i];
    widths[i] = kNominalColumn + spec.column_width_delta_m[i];
  }
  // Block rows into the pallet: front and back 100 mm deep, centre 145 mm (the short face shows
  // 100 / 145 / 100 with 227.5 mm openings).
  constexpr std::array<std::array<double, 2>, 3> kRows{{{0.0, 0.1}, {0.3275, 0.4725}, {0.7, 0.8}}};
  for (const auto& row : kRows) {
    o.add(box(row[0], row[1], -kHalfWidth, kHalfWidth, 0.0, kBoard), PartKind::kBottomBoard);
    for (std::size_t i = 0; i < 3; ++i) {
      o.add(box(row[0], row[1], columns[i] - widths[i] / 2, columns[i] + widths[i] / 2, kBoard,
                kBlockTop),
            PartKind::kBlock);
    }
  }
  for (std::size_t i = 0; i < 3; ++i) {
    o.add(box(0.0, 0.8, columns[i] - widths[i] / 2, columns[i] + widths[i] / 2, kBlockTop,
              kStringerTop),
          PartKind::kStringerBoard);
  }
  // Top deck: five boards across the pallet, 145 / 100 / 145 / 100 / 145 mm, evenly spaced.
  constexpr std::array<std::array<double, 2>, 5> kDeck{
      {{0.0, 0.145}, {0.18625, 0.28625}, {0.3275, 0.4725}, {0.51375, 0.61375}, {0.655, 0.8}}};
  for (const auto& d : kDeck) {
    o.add(box(d[0], d[1], -kHalfWidth, kHalfWidth, kStringerTop, kHeight), PartKind::kDeckBoard);
  }
}

// GMA 48 x 40 in stringer pallet entered on its 40 in face: three 1-3/8 x 3-1/2 in stringers
// 48 in long with two 9 x 1.5 in notches each, 5/8 in deck boards.
void add_gma(SceneObject& o, const PalletSpec& spec) {
  constexpr double kWidth = 40 * kInch;
  constexpr double kDepth = 48 * kInch;
  constexpr double kBoard = 0.625 * kInch;
  constexpr double kStringerW = 1.375 * kInch;
  constexpr double kStringerH = 3.5 * kInch;
  constexpr double kNotchLength = 9 * kInch;
  constexpr double kNotchHeight = 1.5 * kInch;
  constexpr std::array<double, 2> kNotchCentres{12 * kInch, 36 * kInch};
  const double z0 = kBoard;
  const double z1 = kBoard + kStringerH;
  const std::array<double, 3> stringers{kWidth / 2 - kStringerW / 2, 0.0,
                                        -(kWidth / 2 - kStringerW / 2)};
  for (std::size_t i = 0; i < 3; ++i) {
    const double c = stringers[i] + spec.column_shift_m[i];
    const double w = kStringerW + spec.column_width_delta_m[i];
    const double y0 = c - w / 2;
    const double y1 = c + w / 2;
    o.add(box(0.0, kDepth, y0, y1, z0 + kNotchHeight, z1), PartKind::kStringer);
    double x = 0.0;
    for (double n : kNotchCentres) {
      o.add(box(x, n - kNotchLength / 2, y0, y1, z0, z0 + kNotchHeight), PartKind::kStringer);
      x = n + kNotchLength / 2;
    }
    o.add(box(x, kDepth, y0, y1, z0, z0 + kNotchHeight), PartKind::kStringer);
  }
  // Bottom deck: 5.5 in lead boards front and back and one in the middle, clear of the notches.
  constexpr double kLead = 5.5 * kInch;
  for (double x0 : {0.0, kDepth / 2 - kLead / 2, kDepth - kLead}) {
    o.add(box(x0, x0 + kLead, -kWidth / 2, kWidth / 2, 0.0, kBoard), PartKind::kBottomBoard);
  }
  // Top deck: seven 3.5 in boards, evenly spaced, the first and last flush with the faces.
  constexpr double kDeckBoard = 3.5 * kInch;
  const double gap = (kDepth - 7 * kDeckBoard) / 6;
  for (int i = 0; i < 7; ++i) {
    const double x0 = i * (kDeckBoard + gap);
    o.add(box(x0, x0 + kDeckBoard, -kWidth / 2, kWidth / 2, z1, z1 + kBoard), PartKind::kDeckBoard);
  }
}

// A block pallet of any size: block columns where the face says, in three rows, on bottom boards,
// under boards along the columns and a five-board top deck.
void add_custom(SceneObject& o, const PalletSpec& p) {
  const double board = std::min(0.022, p.height_m / 6.5);
  const double block_top = p.height_m - 2 * board;
  const double row = std::min(0.145, p.depth_m / 5);
  const std::array<std::array<double, 2>, 3> rows{
      {{0.0, row},
       {p.depth_m / 2 - row / 2, p.depth_m / 2 + row / 2},
       {p.depth_m - row, p.depth_m}}};
  const double hw = p.width_m / 2;
  for (const auto& r : rows) {
    o.add(box(r[0], r[1], -hw, hw, 0.0, board), PartKind::kBottomBoard);
    for (const FaceBlock& b : p.face) {
      o.add(
          box(r[0], r[1], b.offset_m - b.width_m / 2, b.offset_m + b.width_m / 2, board, block_top),
          PartKind::kBlock);
    }
  }
  for (const FaceBlock& b : p.face) {
    o.add(box(0.0, p.depth_m, b.offset_m - b.width_m / 2, b.offset_m + b.width_m / 2, block_top,
              block_top + board),
          PartKind::kStringerBoard);
  }
  const double deck = 0.14 * p.depth_m;
  const double gap = (p.depth_m - 5 * deck) / 4;
  for (int i = 0; i < 5; ++i) {
    const double x0 = i * (deck + gap);
    o.add(box(x0, x0 + deck, -hw, hw, block_top + board, p.height_m), PartKind::kDeckBoard);
  }
}

}  // namespace

const char* to_string(PartKind kind) {
  switch (kind) {
    case PartKind::kBlock:
      return "block";
    case PartKind::kBottomBoard:
      return "bottom_board";
    case PartKind::kStringerBoard:
      return "stringer_board";
    case PartKind::kDeckBoard:
      return "deck_board";
    case PartKind::kStringer:
      return "stringer";
    case PartKind::kLoad:
      return "load";
    case PartKind::kBed:
      return "bed";
    case PartKind::kChassis:
      return "chassis";
    case PartKind::kWheel:
      return "wheel";
    case PartKind::kClutter:
      return "clutter";
  }
  return "unknown";
}

void SceneObject::add(const Aabb& b, PartKind part_kind, float reflectivity) {
  if (parts.empty()) {
    bounds = b;
  } else {
    bounds.extend(b);
  }
  parts.push_back(Part{b, part_kind, reflectivity});
}

PalletSize pallet_size(const PalletSpec& spec) {
  switch (spec.type) {
    case PalletType::kEpal:
      return {1.2, 0.8, 0.144};
    case PalletType::kGma:
      return {40 * kInch, 48 * kInch, 3.5 * kInch + 1.25 * kInch};
    case PalletType::kCustom:
      return {spec.width_m, spec.depth_m, spec.height_m};
  }
  return {0.0, 0.0, 0.0};
}

SceneObject make_pallet(const PalletSpec& spec, double support_height_m) {
  SceneObject o;
  o.kind = ObjectKind::kPallet;
  o.name = "pallet";
  o.position = Eigen::Vector3d(spec.x_m, spec.y_m, support_height_m + spec.support_offset_m);
  o.yaw_rad = spec.yaw_rad;
  switch (spec.type) {
    case PalletType::kEpal:
      add_epal(o, spec);
      break;
    case PalletType::kGma:
      add_gma(o, spec);
      break;
    case PalletType::kCustom:
      add_custom(o, spec);
      break;
  }
  if (spec.load_height_m > 0.0) {
    const PalletSize s = pallet_size(spec);
    o.add(box(0.0, s.depth_m, -s.width_m / 2, s.width_m / 2, s.height_m,
              s.height_m + spec.load_height_m),
          PartKind::kLoad, 0.6f);
  }
  return o;
}

SceneObject make_truck(const TruckSpec& spec) {
  SceneObject o;
  o.kind = ObjectKind::kTruck;
  o.name = "truck";
  o.position = Eigen::Vector3d(spec.x_m, spec.y_m, 0.0);
  o.yaw_rad = spec.yaw_rad;
  const double h = spec.bed_height_m;
  const double l = spec.bed_length_m;
  const double hw = spec.bed_width_m / 2;
  constexpr double kDeck = 0.08;
  constexpr double kSill = 0.17;  // steel sill under the rear edge of the deck
  o.add(box(0.0, l, -hw, hw, h - kDeck, h), PartKind::kBed, 0.4f);
  o.add(box(0.0, 0.1, -hw, hw, h - kDeck - kSill, h - kDeck), PartKind::kBed, 0.4f);
  const double rail_top = h - kDeck - kSill;
  const double rail_bottom = std::max(0.15, rail_top - 0.25);
  for (double y : {0.45, -0.45}) {
    o.add(box(0.5, l, y - 0.05, y + 0.05, rail_bottom, rail_top), PartKind::kChassis, 0.2f);
  }
  // Underride guard: a bar across the rear on two posts, where the bed is high enough for one.
  if (rail_bottom > 0.7) {
    for (double y : {0.45, -0.45}) {
      o.add(box(0.3, 0.38, y - 0.04, y + 0.04, 0.6, rail_bottom), PartKind::kChassis, 0.2f);
    }
    o.add(box(0.3, 0.42, -(hw - 0.1), hw - 0.1, 0.45, 0.6), PartKind::kChassis, 0.2f);
  }
  // Two axles of dual wheels at the rear, as boxes of the tyres' outline.
  const double d = std::clamp(rail_bottom - 0.05, 0.2, 1.0);
  for (double axle : {1.3, 1.3 + d + 0.15}) {
    for (double side : {1.0, -1.0}) {
      const double outer = side * (hw - 0.02);
      const double inner = side * (hw - 0.55);
      o.add(box(axle - d / 2, axle + d / 2, std::min(outer, inner), std::max(outer, inner), 0.0, d),
            PartKind::kWheel, 0.05f);
    }
  }
  return o;
}

SceneObject make_clutter(const ClutterBox& c, std::size_t index) {
  SceneObject o;
  o.kind = ObjectKind::kClutter;
  o.name = fmt::format("clutter{}", index);
  o.position = Eigen::Vector3d(c.x_m, c.y_m, c.z_m);
  o.yaw_rad = c.yaw_rad;
  o.add(box(-c.length_m / 2, c.length_m / 2, -c.width_m / 2, c.width_m / 2, 0.0, c.height_m),
        PartKind::kClutter, 0.5f);
  return o;
}

Scene build_scene(const Scenario& scenario) {
  Scene scene;
  if (scenario.truck) scene.objects.push_back(make_truck(*scenario.truck));
  if (scenario.pallet) {
    const double support = scenario.pallet->on == Support::kTruck && scenario.truck
                               ? scenario.truck->bed_height_m
                               : 0.0;
    scene.objects.push_back(make_pallet(*scenario.pallet, support));
  }
  for (std::size_t i = 0; i < scenario.clutter.size(); ++i) {
    scene.objects.push_back(make_clutter(scenario.clutter[i], i));
  }
  return scene;
}

}  // namespace forklift::sim
