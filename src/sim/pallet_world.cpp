#include "sim/pallet_world.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "geometry/carriage.hpp"

namespace forklift::sim {

namespace {

constexpr double kPalletKg = 25.0;
constexpr double kLoadDensityKgM3 = 250.0;  // boxed goods
// Touching the deck from below by less than this while lifting is lifting, not a collision.
constexpr double kLiftContactM = 0.015;
// Tines inserted less than this share of the pallet's depth tip it over instead of lifting it.
constexpr double kMinLiftShare = 0.5;

// The carriage and the truck's front as boxes: the carriage plate and load backrest rise from the
// tine top behind the heel (carriage frame); the mast and the body stand on the ground behind it
// (vehicle frame).
const Aabb kCarriageBox{Eigen::Vector3d(-0.12, -0.7, 0.0), Eigen::Vector3d(0.0, 0.7, 1.2)};
const Aabb kBodyBox{Eigen::Vector3d(-2.8, -0.6, 0.05), Eigen::Vector3d(-0.12, 0.6, 2.2)};

Eigen::Isometry3d object_frame(const SceneObject& o) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(o.position);
  t.rotate(Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()));
  return t;
}

struct Obb {
  Eigen::Vector3d centre;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d half;
};

// `box` (given in frame F) as an oriented box in the frame G, with `g_from_f` the pose of F in G.
Obb to_frame(const Eigen::Isometry3d& g_from_f, const Aabb& box) {
  return {g_from_f * (0.5 * (box.min + box.max)), g_from_f.linear(), 0.5 * box.size()};
}

bool overlaps(const Obb& b, const Aabb& box) {
  return obb_overlaps_aabb(b.centre, b.rotation, b.half, box);
}

// Whether b can touch any part of an object whose parts `bounds` holds: the broad phase before the
// parts, checked at every physics step. 1 nm wider than the union of the parts, so that a part
// that b overlaps to within rounding never fails it.
bool may_touch(const Obb& b, const Aabb& bounds) {
  constexpr double kMarginM = 1e-9;
  const Eigen::Vector3d margin = Eigen::Vector3d::Constant(kMarginM);
  return overlaps(b, Aabb{bounds.min - margin, bounds.max + margin});
}

}  // namespace

bool obb_overlaps_aabb(const Eigen::Vector3d& centre, const Eigen::Matrix3d& rotation,
                       const Eigen::Vector3d& half, const Aabb& box) {
  // Separating axes: the box's 3 axes, the oriented box's 3 and their 9 cross products.
  const Eigen::Vector3d a_half = 0.5 * box.size();
  const Eigen::Vector3d t = centre - 0.5 * (box.min + box.max);
  const Eigen::Matrix3d abs_r = rotation.cwiseAbs() + Eigen::Matrix3d::Constant(1e-12);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(t[i]) > a_half[i] + abs_r.row(i).dot(half)) return false;
  }
  for (int j = 0; j < 3; ++j) {
    if (std::abs(t.dot(rotation.col(j))) > a_half.dot(abs_r.col(j)) + half[j]) return false;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(i).cross(rotation.col(j));
      const double length = axis.norm();
      if (length < 1e-9) continue;
      double ra = 0.0, rb = 0.0;
      for (int k = 0; k < 3; ++k) {
        ra += a_half[k] * std::abs(axis[k]);
        rb += half[k] * std::abs(axis.dot(rotation.col(k)));
      }
      if (std::abs(t.dot(axis)) > ra + rb) return false;
    }
  }
  return true;
}

PalletWorld::PalletWorld(const Scenario& scenario, const TineSpec& tines)
    : scene_(build_scene(scenario)), tines_(tines) {
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    if (scene_.objects[i].kind == ObjectKind::kPallet) pallet_index_ = static_cast<int>(i);
    if (scene_.objects[i].kind == ObjectKind::kTruck) truck_index_ = static_cast<int>(i);
  }
  caster_ = std::make_unique<RayCaster>(scene_);
  if (pallet_index_ < 0) return;
  const SceneObject& p = scene_.objects[static_cast<std::size_t>(pallet_index_)];
  size_ = pallet_size(*scenario.pallet);
  mass_kg_ = kPalletKg + kLoadDensityKgM3 * size_.width_m * size_.depth_m *
                             std::max(scenario.pallet->load_height_m, 0.0);
  pose_ = initial_ = {p.position.x(), p.position.y(), p.yaw_rad};
  z_ = p.position.z();
  on_truck_ = scenario.pallet->on == Support::kTruck && scenario.truck.has_value();
  // The deck's underside and the openings between the face columns, from the parts themselves.
  deck_bottom_m_ = std::numeric_limits<double>::infinity();
  for (const Part& part : p.parts) {
    if (part.kind == PartKind::kDeckBoard) deck_bottom_m_ = std::min(deck_bottom_m_, part.box.min.z());
  }
  std::vector<std::array<double, 2>> columns;
  for (const Part& part : p.parts) {
    const bool face = part.box.min.x() < 1e-9;
    const bool column = part.kind == PartKind::kBlock || part.kind == PartKind::kStringer;
    if (face && column && part.box.min.z() < deck_bottom_m_ - 0.03 &&
        part.box.max.z() > deck_bottom_m_ - 0.03) {
      columns.push_back({part.box.min.y(), part.box.max.y()});
    }
  }
  std::sort(columns.begin(), columns.end());
  std::vector<std::array<double, 2>> gaps;  // {width, centre}
  for (std::size_t i = 1; i < columns.size(); ++i) {
    const double w = columns[i][0] - columns[i - 1][1];
    if (w > 0.0) gaps.push_back({w, 0.5 * (columns[i][0] + columns[i - 1][1])});
  }
  std::sort(gaps.begin(), gaps.end(), [](const auto& a, const auto& b) { return a[0] > b[0]; });
  if (gaps.size() >= 2) slot_offset_m_ = 0.5 * (gaps[0][1] + gaps[1][1]);
}

double PalletWorld::support_below(const geometry::Pose2& pose) const {
  if (truck_index_ < 0) return 0.0;
  const SceneObject& truck = scene_.objects[static_cast<std::size_t>(truck_index_)];
  const Aabb& bed = truck.parts.front().box;  // make_truck adds the deck first
  const geometry::Pose2 truck_pose{truck.position.x(), truck.position.y(), truck.yaw_rad};
  int over = 0;
  for (const double dx : {0.0, size_.depth_m}) {
    for (const double dy : {-0.5 * size_.width_m, 0.5 * size_.width_m}) {
      const geometry::Point2 corner = geometry::transform(pose, {dx, dy});
      const geometry::Point2 local = geometry::inverse_transform(truck_pose, corner);
      if (local.x_m >= bed.min.x() && local.x_m <= bed.max.x() && local.y_m >= bed.min.y() &&
          local.y_m <= bed.max.y()) {
        ++over;
      }
    }
  }
  if (over == 0) return 0.0;
  return over == 4 ? bed.max.z() : -bed.max.z();  // negative: straddling the edge
}

void PalletWorld::touch(double time_s, const char* what, const char* part) {
  ++contact_steps_;
  if (!contact_) contact_ = Contact{time_s, what, part};
}

void PalletWorld::place_pallet() {
  SceneObject& p = scene_.objects[static_cast<std::size_t>(pallet_index_)];
  p.position = Eigen::Vector3d(pose_.x_m, pose_.y_m, z_);
  p.yaw_rad = pose_.yaw_rad;
  caster_->set_pose(pallet_index_, p.position, p.yaw_rad);
}

void PalletWorld::attach_to_tines(const ForkliftState& truck, double face_offset_m) {
  if (pallet_index_ < 0) return;
  const geometry::Pose2 vehicle{truck.x_m, truck.y_m, truck.yaw_rad};
  grip_ = {face_offset_m, -slot_offset_m_, 0.0};
  grip_z_m_ = deck_bottom_m_;
  pose_ = initial_ = geometry::compose(vehicle, grip_);
  z_ = truck.mast_height_m - deck_bottom_m_;
  state_ = PalletState::kCarried;
  on_truck_ = false;
  place_pallet();
}

void PalletWorld::step(const ForkliftState& truck, double time_s) {
  if (pallet_index_ < 0) return;
  if (state_ == PalletState::kCarried) {
    carry(truck, time_s);
  } else {
    check_resting(truck, time_s);
  }
  last_truck_ = {truck.x_m, truck.y_m, truck.yaw_rad};
  has_last_truck_ = true;
}

void PalletWorld::check_resting(const ForkliftState& truck, double time_s) {
  const geometry::Pose2 vehicle{truck.x_m, truck.y_m, truck.yaw_rad};
  const Eigen::Isometry3d site_vehicle = geometry::vehicle_in_site(vehicle);
  const Eigen::Isometry3d site_carriage =
      site_vehicle * geometry::carriage_in_vehicle({truck.mast_height_m, truck.tilt_rad});
  const SceneObject& p = scene_.objects[static_cast<std::size_t>(pallet_index_)];
  const Eigen::Isometry3d pallet_site = object_frame(p).inverse();

  // The tips along the pallet axis, and the crossing of the face.
  const geometry::Point2 tip = geometry::inverse_transform(
      pose_, geometry::transform(vehicle, {tines_.length_m, 0.0}));
  insertion_m_ = tip.x_m;
  if (!crossing_ && !lifted_ && last_tip_x_m_ < 0.0 && tip.x_m >= 0.0) {
    const geometry::Pose2 heel = geometry::relative(pose_, vehicle);
    const double c = std::cos(heel.yaw_rad);
    const double y_at_face =
        std::abs(c) > 1e-9 ? heel.y_m - heel.x_m * std::tan(heel.yaw_rad) : heel.y_m;
    // Only a crossing of the face itself (a manoeuvre may cross its line far to the side).
    if (std::abs(y_at_face) < 0.5 * size_.width_m) {
      crossing_ = FaceCrossing{time_s, y_at_face - slot_offset_m_, heel.yaw_rad};
    }
  }
  last_tip_x_m_ = tip.x_m;

  // Tines against the pallet: a collision, or the deck lifted from below.
  bool pushed = false;
  bool lifting = false;
  const Eigen::Isometry3d pallet_carriage = pallet_site * site_carriage;
  for (const double side : {0.5, -0.5}) {
    const Aabb tine{Eigen::Vector3d(0.0, side * tines_.spread_m - 0.5 * tines_.width_m,
                                    -tines_.thickness_m),
                    Eigen::Vector3d(tines_.length_m, side * tines_.spread_m + 0.5 * tines_.width_m,
                                    0.0)};
    const Obb b = to_frame(pallet_carriage, tine);
    if (!may_touch(b, p.bounds)) continue;
    const double tine_top = b.centre.z() + b.rotation.row(2).cwiseAbs().dot(b.half);
    for (const Part& part : p.parts) {
      if (!overlaps(b, part.box)) continue;
      const bool from_below = part.kind == PartKind::kDeckBoard &&
                              tine_top - part.box.min.z() < kLiftContactM &&
                              truck.lift_velocity_mps > 0.0;
      if (from_below && insertion_m_ >= kMinLiftShare * size_.depth_m) {
        lifting = true;
      } else {
        touch(time_s, "tine", to_string(part.kind));
        pushed = true;
      }
    }
  }
  // The carriage and the body against the pallet and its load.
  const Obb carriage = to_frame(pallet_carriage, kCarriageBox);
  const Obb body = to_frame(pallet_site * site_vehicle, kBodyBox);
  const bool carriage_near = may_touch(carriage, p.bounds);
  const bool body_near = may_touch(body, p.bounds);
  for (const Part& part : p.parts) {
    if (!carriage_near && !body_near) break;
    if (carriage_near && overlaps(carriage, part.box)) {
      touch(time_s, "carriage", to_string(part.kind));
      pushed = true;
    }
    if (body_near && overlaps(body, part.box)) {
      touch(time_s, "truck body", to_string(part.kind));
      pushed = true;
    }
  }
  check_truck(site_carriage, site_vehicle, time_s);
  if (pushed && has_last_truck_) {
    // Pushed along with the truck: the pallet follows the heel's motion of this step.
    pose_.x_m += truck.x_m - last_truck_.x_m;
    pose_.y_m += truck.y_m - last_truck_.y_m;
    place_pallet();
  } else if (lifting && !pushed) {
    state_ = PalletState::kCarried;
    lifted_ = true;
    on_truck_ = false;
    grip_ = geometry::relative(vehicle, pose_);
    grip_z_m_ = deck_bottom_m_;
  }
}

void PalletWorld::check_truck(const Eigen::Isometry3d& site_carriage,
                              const Eigen::Isometry3d& site_vehicle, double time_s) {
  if (truck_index_ < 0) return;
  const SceneObject& t = scene_.objects[static_cast<std::size_t>(truck_index_)];
  const Eigen::Isometry3d truck_site = object_frame(t).inverse();
  const Eigen::Isometry3d truck_carriage = truck_site * site_carriage;
  std::array<Obb, 4> boxes{to_frame(truck_carriage, kCarriageBox),
                           to_frame(truck_site * site_vehicle, kBodyBox), Obb{}, Obb{}};
  for (std::size_t i = 0; i < 2; ++i) {
    const double side = i == 0 ? 0.5 : -0.5;
    boxes[2 + i] = to_frame(
        truck_carriage,
        Aabb{Eigen::Vector3d(0.0, side * tines_.spread_m - 0.5 * tines_.width_m,
                             -tines_.thickness_m),
             Eigen::Vector3d(tines_.length_m, side * tines_.spread_m + 0.5 * tines_.width_m, 0.0)});
  }
  static constexpr std::array<const char*, 4> kWhat{"carriage", "truck body", "tine", "tine"};
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (!may_touch(boxes[i], t.bounds)) continue;
    for (const Part& part : t.parts) {
      if (overlaps(boxes[i], part.box)) {
        ++truck_contact_steps_;
        if (!truck_contact_) truck_contact_ = Contact{time_s, kWhat[i], to_string(part.kind)};
        break;
      }
    }
  }
}

void PalletWorld::carry(const ForkliftState& truck, double time_s) {
  const geometry::Pose2 vehicle{truck.x_m, truck.y_m, truck.yaw_rad};
  const Eigen::Isometry3d site_vehicle = geometry::vehicle_in_site(vehicle);
  const Eigen::Isometry3d site_carriage =
      site_vehicle * geometry::carriage_in_vehicle({truck.mast_height_m, truck.tilt_rad});
  check_truck(site_carriage, site_vehicle, time_s);
  // Level on the tines: its deck's underside on the tine top at the grip point.
  const geometry::Pose2 pose = geometry::compose(vehicle, grip_);
  const Eigen::Vector3d grip_in_carriage(grip_.x_m + 0.5 * size_.depth_m, grip_.y_m, 0.0);
  const double tine_top = (site_carriage * grip_in_carriage).z();
  const double bottom = tine_top - grip_z_m_;
  const double support = support_below(pose);
  const double ground = std::abs(support);
  // Lowered onto what is under it; a carried pallet far below a bed's top was driven into the bed
  // (the truck check below), it is not set down there.
  constexpr double kSetDownBandM = 0.05;
  if (bottom <= ground && bottom > ground - kSetDownBandM && truck.lift_velocity_mps <= 0.0) {
    pose_ = pose;
    z_ = ground;
    state_ = PalletState::kResting;
    set_down_ = true;
    straddling_ = support < 0.0;
    on_truck_ = support > 0.0;
    last_tip_x_m_ = std::numeric_limits<double>::infinity();  // no second crossing
    place_pallet();
    return;
  }
  pose_ = pose;
  z_ = bottom;
  place_pallet();
  // A carried pallet must not be driven into the truck.
  if (truck_index_ >= 0) {
    const SceneObject& t = scene_.objects[static_cast<std::size_t>(truck_index_)];
    // Resting on the bed as it is lifted off: its bottom on the deck is not a collision.
    constexpr double kLiftOffM = 0.01;
    const Aabb body{Eigen::Vector3d(0.0, -0.5 * size_.width_m, kLiftOffM),
                    Eigen::Vector3d(size_.depth_m, 0.5 * size_.width_m, size_.height_m)};
    const SceneObject& p = scene_.objects[static_cast<std::size_t>(pallet_index_)];
    const Obb b = to_frame(object_frame(t).inverse() * object_frame(p), body);
    for (const Part& part : t.parts) {
      if (overlaps(b, part.box)) {
        touch(time_s, "carried pallet", to_string(part.kind));
        break;
      }
    }
  }
}

}  // namespace forklift::sim
