#pragma once
// A simulation scenario (CONTRACTS.md, "Scenario files"): the pallet, the truck bed, clutter, the
// forklift's start pose, the mission, the sensor noise model, the sensor mounting and the
// randomisation ranges. Read from TOML with toml++; every problem is a ScenarioError whose message
// is "FILE:LINE:COLUMN: error: MESSAGE", the format of the daemon's configuration errors.
//
// Extensions to the contract (all optional, documented in docs/sim-scene.md): [[clutter]] boxes,
// [mounts.tine|left|right] sensor poses, noise keys range_sigma_far_m, mixed_pixel_probability,
// extrinsic_roll_sigma_deg, extrinsic_offset_sigma_m, near_limit_m, max_range_m and seed.
#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry/carriage.hpp"
#include "hal/utility/source_error.hpp"

namespace forklift::sim {

class ScenarioError : public hal::SourceError {
 public:
  using hal::SourceError::SourceError;
};

enum class PalletType : std::uint8_t { kEpal, kGma, kCustom };
enum class Support : std::uint8_t { kGround, kTruck };
// kPickupPlace (an extension): pick the pallet up, then set it down at place_voi.
enum class MissionAction : std::uint8_t { kPickup, kPlace, kPickupPlace };

// One block column of a custom pallet's face: its centre along the face from the face centre
// (positive = left, seen from the forklift) and its width.
struct FaceBlock {
  double offset_m = 0.0;
  double width_m = 0.0;
};

struct PalletSpec {
  PalletType type = PalletType::kEpal;
  // Site frame: the centre of the front face (the face the tines enter) and the direction the
  // tines travel to enter. Its height is that of the support (ground or truck bed).
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  Support on = Support::kGround;
  double load_height_m = 0.0;     // 0 = empty
  double support_offset_m = 0.0;  // the support under it is this much higher (uneven ground)
  // The spread within a type (EPAL and GMA): each of the three face columns (left, centre, right)
  // shifted along the face and made wider or narrower, by a few centimetres (seed 000: pallets of
  // one type "exhibited varying geometry").
  std::array<double, 3> column_shift_m{};
  std::array<double, 3> column_width_delta_m{};
  // Custom pallets only (EPAL and GMA have their standard sizes).
  double width_m = 0.0;   // along the face
  double depth_m = 0.0;   // along the tines
  double height_m = 0.0;  // floor to top of the deck
  std::vector<FaceBlock> face;
};

struct TruckSpec {
  double bed_height_m = 1.25;
  double bed_length_m = 7.0;
  double bed_width_m = 2.45;
  // Site frame: the middle of the bed edge facing the forklift; yaw = the bed's length direction
  // pointing away from the forklift (the direction the tines travel onto the bed).
  double x_m = 7.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// An obstacle: a box standing on the ground, centred at (x, y), bottom at z.
struct ClutterBox {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
  double yaw_rad = 0.0;
  double length_m = 0.5;  // along its own x
  double width_m = 0.5;
  double height_m = 0.5;
};

struct StartPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct MissionSpec {
  MissionAction action = MissionAction::kPickup;
  std::array<double, 3> voi{0.0, 0.0, 1.0};  // x, y, radius in the site frame
  // Where a place (or the place of a pickup-place) sets the pallet down, and on what. For
  // action = "place" the pallet starts on the tines and `voi` is the place's.
  Support place_on = Support::kGround;
  std::array<double, 3> place_voi{0.0, 0.0, 1.0};
};

// What the simulated truck does that its odometry must fight (docs/sim-truck.md). The defaults
// are an ideal truck; the campaign scenarios set realistic values.
struct DynamicsSpec {
  double slip_ratio = 0.0;  // longitudinal: ground distance = wheel distance * (1 - slip)
  double slip_sigma = 0.0;  // its wandering part
  double side_slip_rad = 0.0;
  double steering_lag_s = 0.0;
  double steering_dead_band_rad = 0.0;
  double gyro_bias_radps = 0.002;
  double gyro_noise_radps = 0.005;
  double encoder_counts_per_m = 1000.0;
};

struct NoiseSpec {
  double range_sigma_m = 0.01;           // Gaussian range noise below 10 m
  double range_sigma_far_m = 0.03;       // ... and from 10 m on
  double dropout = 0.0;                  // probability that a beam returns nothing
  bool mixed_pixels = false;             // mixed pixels at depth discontinuities
  double mixed_pixel_probability = 0.5;  // per discontinuity, when mixed_pixels
  double mixed_pixel_min_jump_m = 0.05;  // a neighbour this much farther is a discontinuity
  // Extrinsic error of each sensor: a fixed deviation of its real pose from the nominal mount,
  // drawn once per sensor from the seed (the carriage is not rigid: seed 000).
  double extrinsic_yaw_sigma_deg = 0.0;
  double extrinsic_pitch_sigma_deg = 0.0;
  double extrinsic_roll_sigma_deg = 0.0;
  double extrinsic_offset_sigma_m = 0.0;
  // Weak returns (a wet or black face): a return's signal is reflectivity x cos(incidence) /
  // (1 + 0.1 distance/m), the shape of the simulated intensity; below this signal a beam returns
  // with probability signal / weak_return_signal. 0 = every return is strong enough.
  double weak_return_signal = 0.0;
  // Sunlight or dust: the probability that a beam reports a spurious range, uniform between the
  // near limit and what it would have hit (or the maximum range).
  double spurious_returns = 0.0;
  double near_limit_m = 0.1;  // closer returns report "too near" (UTM-30LX: 0.1-30 m)
  double max_range_m = 30.0;  // farther returns report "no object"
  std::uint64_t seed = 1;
};

// A sensor's pose on the carriage (geometry/carriage.hpp: the carriage frame has its origin at the
// tine heel on the top surface of the tines, mast height above the ground, and moves with lift and
// tilt; R = Rz(yaw) Ry(pitch) Rx(roll); sensor angle 0 is the sensor's own +x).
using Mount = geometry::Mount;

// Documented defaults (docs/sim-scene.md):
// - tine: on the left tine 0.1 m behind the tip of a 1.2 m tine centred on the left EPAL slot
//   (y = 0.264), its scan plane horizontal at the tine's mid-thickness (25 mm below the top).
// - left / right: on the carriage sides (y = +-0.70 m: outboard of a 1.2 m pallet and its load,
// which
//   they must see past when placing), 0.5 m above the tine top, rolled +90 deg
//   so that they scan the vertical x-z plane; positive scan angles look up.
struct SensorMounts {
  Mount tine{1.10, 0.264, -0.025, 0.0, 0.0, 0.0};
  Mount left{0.0, 0.70, 0.5, 1.5707963267948966, 0.0, 0.0};
  Mount right{0.0, -0.70, 0.5, 1.5707963267948966, 0.0, 0.0};
};

// Uniform ranges [lo, hi] drawn per trial (absent = keep the scenario's value).
struct RandomizeSpec {
  std::optional<std::array<double, 2>> pallet_x_m;
  std::optional<std::array<double, 2>> pallet_y_m;
  std::optional<std::array<double, 2>> pallet_yaw_rad;
  std::optional<std::array<double, 2>> start_x_m;
  std::optional<std::array<double, 2>> start_y_m;
  std::optional<std::array<double, 2>> start_yaw_rad;
  std::optional<std::array<double, 2>> bed_height_m;
  // Extensions (docs/sim-scene.md).
  std::optional<std::array<double, 2>> load_height_m;
  std::optional<std::array<double, 2>> column_shift_m;        // each column independently
  std::optional<std::array<double, 2>> column_width_delta_m;  // each column independently
  std::optional<std::array<double, 2>> truck_x_m;
  std::optional<std::array<double, 2>> truck_y_m;
  std::optional<std::array<double, 2>> truck_yaw_rad;
  std::optional<std::array<double, 2>>
      pallet_from_edge_m;  // pallet on a bed: face in from the edge
  std::optional<std::array<double, 2>> pallet_along_edge_m;  // ... and off the bed's centre line
  std::optional<std::array<double, 2>> place_voi_x_m;
  std::optional<std::array<double, 2>> place_voi_y_m;
  std::optional<std::array<double, 2>> slip_ratio;
  std::optional<std::array<double, 2>> side_slip_rad;
  std::optional<std::array<double, 2>> gyro_bias_radps;
  std::optional<std::array<double, 2>> support_offset_m;  // uneven ground/bed under the pallet
};

struct Scenario {
  std::string path;
  std::optional<PalletSpec> pallet;  // absent: a scene with no pallet (clutter only)
  std::optional<TruckSpec> truck;
  std::vector<ClutterBox> clutter;
  StartPose start;
  MissionSpec mission;
  NoiseSpec noise;
  SensorMounts mounts;
  DynamicsSpec dynamics;
  RandomizeSpec randomize;
};

// Reads and validates a scenario file. Throws ScenarioError.
Scenario load_scenario(const std::string& path);
// Same, from text in memory; `path` names the text in messages.
Scenario parse_scenario(const std::string& text, const std::string& path);
// The scenario of one campaign trial: every [randomize] range drawn from `seed`.
Scenario randomized(const Scenario& base, std::uint64_t seed);

}  // namespace forklift::sim
