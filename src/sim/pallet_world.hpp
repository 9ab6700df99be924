#pragma once
// The world the forklift handles: the scene of a scenario with the pallet as an object that the
// truck can touch, push, carry and set down. Each step it is told where the simulated truck now is
// (pose, mast height, tilt) and checks the tines, the carriage and the truck's front against the
// pallet, its load and the truck bed, exactly (oriented box against box, separating axes):
//   - a tine or the carriage touching a block, stringer, board or the load is a contact: the
//     pallet is pushed along with the truck, and the contact is recorded (a failed trial, never a
//     silent one);
//   - tines under the deck lifting it carry the pallet (it then moves with the carriage, level);
//   - a carried pallet lowered onto the ground or the bed stays where it was set down.
// It also records the moment the tine tips cross the pallet's face and the errors there (the
// campaign's measurement, CONTRACTS.md). The ray caster it owns is what the simulated LIDARs see,
// so a pushed or carried pallet is seen where it is. Pure and deterministic; step() does not
// allocate.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>

#include "geometry/pose2.hpp"
#include "sim/forklift_model.hpp"
#include "sim/ray_caster.hpp"
#include "sim/scenario.hpp"
#include "sim/scene.hpp"

namespace forklift::sim {

// ISO 2328 tines: width x thickness x length, centre-to-centre spread. The default spread centres
// each tine on an EPAL slot (+-0.264 m, where the tine LIDAR sits: scenario.hpp).
struct TineSpec {
  double length_m = 1.2;
  double width_m = 0.12;
  double thickness_m = 0.05;
  double spread_m = 0.528;
};

enum class PalletState : std::uint8_t { kResting, kCarried };

// The tine tips crossing the face (the first time they do while the pallet rests).
struct FaceCrossing {
  double time_s = 0.0;
  double lateral_m = 0.0;    // tines' centre line minus the slot centre line, at the face (left +)
  double heading_rad = 0.0;  // truck heading minus pallet yaw
};

struct Contact {
  double time_s = 0.0;
  const char* what = "";  // "tine", "carriage", "truck body", "carried pallet"
  const char* part = "";  // PartKind name of what was touched
};

class PalletWorld {
 public:
  PalletWorld(const Scenario& scenario, const TineSpec& tines = {});
  PalletWorld(const PalletWorld&) = delete;
  PalletWorld& operator=(const PalletWorld&) = delete;

  // The truck moved to `truck` during the last dt_s.
  void step(const ForkliftState& truck, double time_s);
  // Puts the pallet on the tines of `truck` (a place that starts carrying): its face
  // `face_offset_m` ahead of the heel, on the slot line, level, deck on the tine top.
  void attach_to_tines(const ForkliftState& truck, double face_offset_m);

  [[nodiscard]] const RayCaster& caster() const { return *caster_; }
  [[nodiscard]] const Scene& scene() const { return scene_; }
  [[nodiscard]] bool has_pallet() const { return pallet_index_ >= 0; }
  // The pallet's pose now (front-face centre, yaw into the pallet) and its bottom's height.
  [[nodiscard]] geometry::Pose2 pallet_pose() const { return pose_; }
  [[nodiscard]] double pallet_z_m() const { return z_; }
  // Where it was at the start (the pick-up target).
  [[nodiscard]] geometry::Pose2 initial_pallet_pose() const { return initial_; }
  [[nodiscard]] PalletState state() const { return state_; }
  [[nodiscard]] bool lifted() const { return lifted_; }   // ever carried
  [[nodiscard]] bool set_down() const { return set_down_; }  // carried, then put down
  [[nodiscard]] bool on_truck() const { return on_truck_; }  // resting on the bed
  [[nodiscard]] bool straddling() const { return straddling_; }  // set down across the bed edge
  [[nodiscard]] const std::optional<Contact>& first_contact() const { return contact_; }
  [[nodiscard]] std::uint64_t contact_steps() const { return contact_steps_; }
  // The forklift (tines, carriage, body) touching the truck bed, its chassis or wheels.
  [[nodiscard]] const std::optional<Contact>& first_truck_contact() const { return truck_contact_; }
  [[nodiscard]] const std::optional<FaceCrossing>& crossing() const { return crossing_; }
  // The slot centre line's offset along the face from the face centre (left +), from the pallet's
  // real geometry: what the tines' centre line must meet.
  [[nodiscard]] double slot_line_offset_m() const { return slot_offset_m_; }
  // Depth of the tines under the pallet: heel to face along the pallet axis, <= 0 when outside.
  [[nodiscard]] double insertion_m() const { return insertion_m_; }
  // Mass on the tines (kg): the pallet and its load while carried.
  [[nodiscard]] double load_kg() const { return state_ == PalletState::kCarried ? mass_kg_ : 0.0; }
  [[nodiscard]] const TineSpec& tines() const { return tines_; }
  [[nodiscard]] double pallet_depth_m() const { return size_.depth_m; }

 private:
  void check_resting(const ForkliftState& truck, double time_s);
  void carry(const ForkliftState& truck, double time_s);
  void check_truck(const Eigen::Isometry3d& site_carriage, const Eigen::Isometry3d& site_vehicle,
                   double time_s);
  void touch(double time_s, const char* what, const char* part);
  void place_pallet();
  [[nodiscard]] double support_below(const geometry::Pose2& pose) const;

  Scene scene_;
  std::unique_ptr<RayCaster> caster_;
  TineSpec tines_;
  int pallet_index_ = -1;
  int truck_index_ = -1;
  PalletSize size_{};
  double mass_kg_ = 0.0;
  geometry::Pose2 pose_{};
  geometry::Pose2 initial_{};
  double z_ = 0.0;
  double deck_bottom_m_ = 0.1;  // underside of the deck over the slots, pallet frame
  double slot_offset_m_ = 0.0;
  PalletState state_ = PalletState::kResting;
  bool lifted_ = false;
  bool set_down_ = false;
  bool on_truck_ = false;
  bool straddling_ = false;
  geometry::Pose2 grip_{};     // pallet pose in the vehicle frame while carried
  double grip_z_m_ = 0.0;      // pallet bottom below the tine top while carried
  geometry::Pose2 last_truck_{};
  bool has_last_truck_ = false;
  double insertion_m_ = 0.0;
  double last_tip_x_m_ = -1e9;  // tine tips along the pallet axis, pallet frame
  std::optional<Contact> contact_;
  std::uint64_t contact_steps_ = 0;
  std::optional<FaceCrossing> crossing_;
  std::optional<Contact> truck_contact_;
  std::uint64_t truck_contact_steps_ = 0;
};

// Separating-axis test of an oriented box (centre, rotation, half sizes) against an axis-aligned
// box. Exposed for tests.
bool obb_overlaps_aabb(const Eigen::Vector3d& centre, const Eigen::Matrix3d& rotation,
                       const Eigen::Vector3d& half, const Aabb& box);

}  // namespace forklift::sim
