#pragma once
// The engagement state machine (seed 000, sections V-VII): from an operator's directive to tines
// in the pallet and back out, or to a pallet set down. One step() per loop tick, on the loop
// thread, with explicit time; it owns the estimators a mission trusts (the pallet and truck-bed
// filters, the batch detector of active scanning) and the controllers it drives with (the
// steering law or the predictive controller, the manoeuvre tracker). What it needs from outside
// comes in as plain inputs (odometry, the mast, detections already placed in the site frame, the
// planner's answer); what it wants goes out as a setpoint for the safety supervisor, a perception
// request and a planning request. Nothing allocates; every state has a timeout and every failure
// a name, and a failure stops the truck (docs/closed-loop.md).
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>

#include "control/approach_planner.hpp"
#include "control/bench_commander.hpp"
#include "control/mpc_steering.hpp"
#include "control/path_tracker.hpp"
#include "control/steering.hpp"
#include "estimation/mount_calibration.hpp"
#include "estimation/pallet_filter.hpp"
#include "estimation/truck_bed_filter.hpp"
#include "geometry/carriage.hpp"
#include "geometry/pose2.hpp"
#include "perception/batch_detector.hpp"
#include "perception/pallet_detector.hpp"
#include "perception/scan_processor.hpp"

namespace forklift::mission {

// kCalibrate: forkliftctl calibrate tine-lidar, in front of a pallet (the target).
enum class Action : std::uint8_t { kPickup, kPlace, kCalibrate };
enum class Support : std::uint8_t { kGround, kTruck };

// forkliftctl pickup --from ground|truck --voi X,Y,R / place --on ground|truck --voi X,Y,R.
const char* to_string(Action action);    // "pickup", "place", "calibrate"
const char* to_string(Support support);  // "ground", "truck"

struct Directive {
  Action action = Action::kPickup;
  Support support = Support::kGround;
  geometry::Point2 voi;  // site frame
  double voi_radius_m = 1.0;
};

enum class State : std::uint8_t {
  kIdle,
  kScan,      // stand, find the bed (truck), sweep the mast, batch detection
  kApproach,  // towards the VOI, a manoeuvre, then the law along the target line
  kAlign,     // stopped at the pre-insertion pose: fine height sweep, tolerances checked
  kInsert,    // straight in at the insertion speed
  kLift,
  kBackOut,
  kPlace,  // carrying: to the set-down pose
  kLower,
  kCalibrate,  // turns, a straight approach and turns in front of the target, then the fit
  kDone,
  kFailed,
  kAborted,
};
const char* to_string(State state);

// Finer steps inside a state, for the status and the trace.
enum class Phase : std::uint8_t {
  kNone,
  kWaitStill,
  kBedSearch,
  kMastToStart,
  kSweep,
  kToVoi,
  kPlanning,
  kManoeuvre,
  kLaw,
  kFineSweep,
  kDriveIn,
  kLowerToTravel,
  kScript,   // calibration: the scripted moves
  kSolving,  // calibration: the fit runs off the loop
};
const char* to_string(Phase phase);

enum class Controller : std::uint8_t { kSteeringLaw, kMpc };
const char* to_string(Controller controller);  // "steering-law", "mpc" (the configuration's names)

struct PalletDepth {
  const char* type;      // the classifier's type name
  double depth_m;        // along the tines
  double deck_bottom_m;  // underside of the deck over the slots, above the support
};

struct MissionConfig {
  Controller controller = Controller::kSteeringLaw;
  control::SteeringGeometry steering{};  // lead_m: the controlled point (tine tips)
  control::SteeringLawGains law{};
  // The last metres before the face, slow and already near the line: the law on the tine heel
  // with high gains (modes near -2.5 per metre, where the tips allow no faster than -1.2 with
  // the heading left to converge on its own). docs/closed-loop.md has the comparison.
  control::SteeringGeometry fine_steering{1.6, 0.45, 1.0, 0.7};
  control::SteeringLawGains fine_law{10.0, 3.5};
  double fine_from_m = 1.8;  // tips this far from the face: the fine law, at the insertion speed
  control::MpcConfig mpc{};
  control::PathTrackerConfig tracker{};
  double heel_offset_m = 0.45;  // drive axle to tine heel
  double tine_length_m = 1.2;
  double tine_thickness_m = 0.05;
  double tine_width_m = 0.12;
  double tine_spread_m = 0.528;  // centre to centre
  // A face whose slots the tines do not fit (a 4-way pallet's other side) is not entered; the
  // scan looks for the face at right angles to it this many times.
  int other_face_attempts = 1;
  // The tine LIDAR's scan plane below the tine top (its mount z): the tines are set from slot
  // heights measured in that plane.
  double scan_plane_below_tine_top_m = 0.025;

  // Speeds (m/s) and where they change (distances of the tine tips to the face).
  double travel_speed_mps = 0.8;
  double approach_speed_mps = 0.5;
  double insertion_speed_mps = 0.2;
  double slow_down_from_m = 2.8;  // tips this far from the face: start slowing
  double insertion_speed_at_m = 1.8;
  double back_out_speed_mps = 0.2;  // with the load raised (the supervisor's creep); else approach
  double stop_decel_mps2 = 0.3;     // profile to a stop point
  double stop_tolerance_m = 0.01;

  // Active scanning (seed 000, Fig. 6): the scan plane swept from below the support to above
  // the slots, at this speed.
  double sweep_below_m = 0.03;
  double sweep_above_m = 0.20;
  double sweep_speed_mps = 0.08;  // 2 scans per centimetre at 40 Hz
  // A pick-up from a bed whose sweep finds no pallet sweeps again from the lowest bed expected:
  // the vertical LIDARs cannot tell a pallet and load standing flush with the edge from a taller
  // bed (the band behind the edge holds both), so the bed estimate may be the top of the load.
  double lowest_bed_m = 0.9;
  // The pallet found sitting this much lower than the bed estimate: its slot band gives the
  // support for lifting it (the bed estimate was something standing on the bed).
  double support_contradiction_m = 0.08;

  double mast_tolerance_m = 0.004;
  // The approach drives only with the tines this near their slot height: the supervisor holds the
  // mast while the truck moves, and a scan plane left high sees the load, not the slots (after a
  // sweep from the lowest bed the mast ends far above them).
  double mast_drive_tolerance_m = 0.01;
  double mast_gain_per_s = 3.0;  // lift speed per metre of height error
  double max_lift_mps = 0.3;
  double voi_scan_range_m = 7.0;   // a VOI farther than this: drive nearer before scanning
  double voi_approach_to_m = 5.0;  // ... to this distance
  double bed_search_s = 3.0;  // the bed not seen standing this long: drive nearer, facing the VOI
  double bed_search_timeout_s = 15.0;   // place: faced from nearby, the bed not found by then
  double bed_max_yaw_sigma_rad = 0.02;  // place: the bed's heading known this well first
  double bed_restart_s = 2.0;       // standing, nothing accepted this long: the bed filter restarts
  // The vertical LIDARs' planes across the truck's axis (their mounts' y; loop_params sets them).
  double vertical_left_y_m = 0.70;
  double vertical_right_y_m = -0.70;
  // Place on a bed: a plane past one of the bed's corners meets its side, and the pairs it makes
  // are wrong. The target moves along the edge to keep both planes this far inside the corners
  // the bed filter found, as far as the pallet's centre stays this far inside the VOI.
  double bed_corner_margin_m = 0.10;
  double voi_inside_margin_m = 0.10;
  // Standing in the bed search, the line not found and a plane past a corner: the truck drives
  // this far towards the VOI moved away from that corner (its planes move across the bed only as
  // it turns), stopping no nearer the VOI than bed_reaim_nearest_m (the pallet on the tines, at
  // travel height, stays clear of the bed's underside).
  double bed_reaim_m = 1.5;
  double bed_reaim_nearest_m = 3.0;
  double rescan_from_m = 3.5;       // a scan that finds nothing is repeated this near the VOI
  double track_voi_radius_m = 0.8;  // once the filter has the pallet: VOI around its estimate
  // The tine LIDAR closer than this to the face sees the blocks' sides and the slots' insides, not
  // the face: detection stops there and the estimate is held for the last centimetres.
  double min_detection_range_m = 0.5;
  double tine_lidar_behind_tips_m = 0.1;  // where the tine LIDAR sits (its mount x): 1.1 of 1.2 m

  // The approach: the pre-insertion pose has the tips this far before the face; a manoeuvre ends
  // this much farther back, for the law to settle on the line.
  double pre_insertion_gap_m = 0.6;
  double manoeuvre_extra_m = 2.5;
  double turning_radius_m = 1.6;
  bool allow_direct = true;

  // Tolerances at the pre-insertion pose (tips) and while inserting.
  double align_lateral_m = 0.012;
  double align_heading_rad = 0.012;
  double align_sigma_m = 0.006;  // the filter's lateral 1-sigma must be below this
  int align_retries = 2;
  double retreat_m =
      2.5;  // a failed alignment manoeuvres back this far behind the pre-insertion pose
  double slot_margin_m = 0.03;         // kept between a tine and a block while inserting
  double heel_clearance_m = 0.04;      // heel to face when fully in
  double bed_edge_clearance_m = 0.02;  // heel to the bed edge, at most
  double min_insertion_share = 0.6;    // of the pallet depth, or the lift would tip it

  // Calibration (forkliftctl calibrate tine-lidar): the law brings the tips calib_far_m from the
  // face; there the truck turns on short arcs each way, drives straight to calib_near_m, turns
  // again, drives straight back out and turns once more (estimation/mount_calibration.hpp: a
  // straight drive gives the yaw, turns at two places the lateral offset too, and the way back
  // tells the odometry's heading drift from the mount's yaw). An arc of 0.4 m at 0.9 rad turns the
  // truck 18 deg.
  double calib_far_m = 2.6;
  double calib_near_m = 1.4;
  double calib_arc_m = 0.4;
  double calib_steer_rad = 0.9;
  double calib_speed_mps = 0.2;
  double calibrate_timeout_s = 150.0;

  double lift_clearance_m = 0.07;  // above the slot top, to carry
  double travel_height_m = 0.15;   // tine top above the ground while carrying
  double back_out_m = 0.4;  // a lifted pallet on the ground: this far back; from a bed: clear of it
  double set_down_clearance_m = 0.05;  // pallet bottom above the bed while driving over it

  // Time limits (s).
  double scan_timeout_s = 45.0;
  double approach_timeout_s = 90.0;
  double align_timeout_s = 25.0;
  double insert_timeout_s = 30.0;
  double lift_timeout_s = 15.0;
  double back_out_timeout_s = 30.0;
  double place_timeout_s = 90.0;
  double lower_timeout_s = 25.0;
  double plan_timeout_s = 2.0;
  double pallet_lost_s = 2.0;  // no accepted detection this long while approaching far out
  // Lost with the tips this near the face: once per mission, stop and measure the slot band
  // again (the alignment's sweep, early) instead of failing. The tine LIDAR's pitch error moves
  // its scan plane at the face by range x angle as the truck closes in (0.9 deg over 4 m is
  // 63 mm, more than half a slot), so the plane can leave the slots before the pre-insertion
  // stop. 0: never.
  double early_align_within_m = 3.0;

  std::array<PalletDepth, 4> depths{{{"epal-long", 0.8, 0.122},
                                     {"epal-short", 1.2, 0.100},
                                     {"gma", 1.219, 0.1206},
                                     {"block", 1.0, 0.12}}};
  estimation::PalletFilterConfig pallet_filter{};
  estimation::TruckBedFilterConfig bed_filter{};
  estimation::BedPriorConfig bed_prior{};
  perception::BatchConfig batch{};
};

// A single-scan detection placed in the site frame by the loop (pose history at capture time).
struct PalletObservation {
  double capture_s = 0.0;
  double z_m = 0.0;      // height of the scan plane at the face (the batch's height)
  double range_m = 0.0;  // sensor to face
  // The same detection as the sensor saw it, and the truck's pose and mast at its capture (what
  // the mount calibration fits).
  geometry::Pose2 in_sensor;
  geometry::Pose2 vehicle;
  geometry::MastState mast;
  perception::PalletDetection site;  // x, y, yaw in the site frame
};

struct MissionInputs {
  double now_s = 0.0;
  geometry::Pose2 vehicle;  // odometry: the tine heel, site frame
  double speed_mps = 0.0;
  double steer_rad = 0.0;
  bool standing = false;
  geometry::MastState mast;    // measured
  bool safety_normal = false;  // the supervisor follows requests this tick
  double load_kg = -1.0;       // from the mast sensor; < 0: not fitted
  std::span<const PalletObservation> pallets;
  std::span<const estimation::BedMeasurement> beds;
  const control::ApproachPlan* plan = nullptr;                // a plan that arrived this tick
  const estimation::MountCalibration* calibration = nullptr;  // a fit that arrived this tick
  const char* calibration_error = nullptr;                    // ... or why it failed
};

struct MissionOutputs {
  control::Setpoint setpoint;
  bool active = false;  // a mission is running: the supervisor watches its heartbeat
  double heartbeat_s = -1.0;
  perception::PerceptionRequest perception;
  bool plan_requested = false;  // this tick: plan_request goes to the planner
  control::ApproachRequest plan_request;
  // This tick: fit the mount to these observations (they stay valid until the fit's answer).
  bool calibration_requested = false;
  std::span<const estimation::MountObservation> calibration_observations;
};

// What status and the campaign's trace show.
struct MissionStatus {
  State state = State::kIdle;
  Phase phase = Phase::kNone;
  const char* failure = "";  // why, in kFailed (static string)
  State failed_in = State::kIdle;
  double state_since_s = 0.0;
  Directive directive;
  std::uint32_t missions = 0;
  bool pallet_estimate = false;
  geometry::Pose2 pallet;  // face centre, site frame
  geometry::Pose2 slot_line;
  double pallet_lateral_sigma_m = 0.0;
  double pallet_yaw_sigma_rad = 0.0;
  std::uint64_t pallet_accepted = 0;
  std::uint64_t pallet_rejected = 0;
  std::uint64_t pallet_reinitialised = 0;
  bool bed_estimate = false;
  double bed_height_m = 0.0;
  double bed_yaw_rad = 0.0;
  double bed_edge_m = 0.0;  // rho
  double bed_height_sigma_m = 0.0;
  std::uint64_t bed_accepted = 0;
  std::uint32_t bed_restarts = 0;  // the bed filter started again from the VOI (stuck)
  std::uint64_t bed_rejected = 0;
  double tine_target_m = 0.0;  // tine top height the mission set
  double cross_track_m = 0.0;  // of the controlled point to the target line
  double heading_error_rad = 0.0;
  double tips_to_face_m = 0.0;  // positive: before the face
  const char* controller = "";
  int align_attempts = 0;
  std::uint32_t plans = 0;
  int manoeuvre_cusps = 0;
  bool carrying = false;            // a pickup ended with the pallet on the tines
  geometry::Pose2 set_down_target;  // place: where the pallet's face centre was aimed
  const char* pallet_type = "";
  double batch_slot_bottom_m = 0.0;
  double batch_slot_top_m = 0.0;
  std::size_t batch_used = 0;
  int scan_attempts = 0;
  // Calibration: the observations taken, and the last fit (valid when has_calibration).
  std::size_t calibration_observations = 0;
  bool has_calibration = false;
  estimation::MountCalibration calibration;
};

class Mission {
 public:
  explicit Mission(const MissionConfig& config);
  Mission(const Mission&) = delete;
  Mission& operator=(const Mission&) = delete;

  // A new directive (refused while one runs: false). Starts on the next step.
  bool start(const Directive& directive, double now_s);
  // End the mission: a controlled stop with the tines kept still.
  void abort(double now_s);
  MissionOutputs step(const MissionInputs& in);

  [[nodiscard]] const MissionStatus& status() const { return status_; }
  [[nodiscard]] bool running() const;
  [[nodiscard]] const estimation::PalletFilter& pallet_filter() const { return pallet_; }
  [[nodiscard]] const estimation::TruckBedFilter& bed_filter() const { return bed_; }
  [[nodiscard]] const MissionConfig& config() const { return config_; }
  // The carried pallet, as the last pickup left it (for a place without a pickup: set by hand).
  void set_carried(double face_offset_m, double depth_m, double deck_bottom_m);

 private:
  void enter(State state, double now_s, Phase phase = Phase::kNone);
  void fail(const char* reason, double now_s);
  void update_estimates(const MissionInputs& in);
  void step_scan(const MissionInputs& in, MissionOutputs& out);
  void step_approach(const MissionInputs& in, MissionOutputs& out);
  void step_align(const MissionInputs& in, MissionOutputs& out);
  void step_insert(const MissionInputs& in, MissionOutputs& out);
  void step_lift(const MissionInputs& in, MissionOutputs& out);
  void step_back_out(const MissionInputs& in, MissionOutputs& out);
  void step_place(const MissionInputs& in, MissionOutputs& out);
  void step_lower(const MissionInputs& in, MissionOutputs& out);
  // Setpoint helpers.
  void stand(MissionOutputs& out) const;
  double mast_to(const MissionInputs& in, double target_m, MissionOutputs& out) const;
  // Steers the controlled point onto `line` at `speed`; returns its lateral error. `fine`: the
  // last metres before the face (the fine law).
  double follow_line(const MissionInputs& in, const control::ReferenceLine& line, double speed,
                     MissionOutputs& out, bool fine = false);
  // Towards the directive's VOI along the line from where this started (start_to_voi), stopping
  // stop_at_m from its centre; true once stopped there.
  bool to_voi(const MissionInputs& in, double stop_at_m, MissionOutputs& out);
  void start_to_voi(const MissionInputs& in);
  [[nodiscard]] bool voi_out_of_view(const MissionInputs& in) const;
  void request_plan(const MissionInputs& in, const control::ReferenceLine& line,
                    double goal_along_axle_m, MissionOutputs& out);
  [[nodiscard]] double state_age(double now_s) const { return now_s - status_.state_since_s; }
  [[nodiscard]] const PalletDepth& depth_of(const char* type) const;
  [[nodiscard]] control::ReferenceLine target_line() const;
  [[nodiscard]] double support_height() const;
  [[nodiscard]] double tips_to_face(const geometry::Pose2& vehicle) const;

  MissionConfig config_;
  MissionStatus status_;
  estimation::PalletFilter pallet_;
  estimation::TruckBedFilter bed_;
  perception::BatchDetector batch_;
  std::unique_ptr<control::SteeringController> steering_;  // the law or the MPC
  std::unique_ptr<control::SteeringController> fine_;      // the fine law, or the MPC again
  bool fine_active_ = false;
  control::PathTracker tracker_;
  const control::ApproachPlan* path_owner_ = nullptr;  // the plan being tracked (outlives it)
  bool pending_start_ = false;
  Directive pending_{};
  std::uint32_t plan_id_ = 0;
  std::uint32_t generation_ = 0;
  double phase_since_s_ = 0.0;
  geometry::Pose2 last_vehicle_{};
  double last_now_s_ = 0.0;
  bool have_last_ = false;
  double last_pallet_seen_s_ = 0.0;
  double sweep_from_m_ = 0.0;  // mast heights of the sweep
  double sweep_to_m_ = 0.0;
  double tine_target_m_ = 0.0;  // tine top for the insertion
  double slot_bottom_m_ = 0.0;  // plane heights of the slot band above the support
  double slot_top_m_ = 0.0;
  double slot_width_m_ = 0.38;
  double pallet_depth_m_ = 0.8;
  double deck_bottom_m_ = 0.12;
  double insertion_limit_m_ = 0.0;  // tips past the face, at most
  double back_out_from_along_m_ = 0.0;
  double carried_face_offset_m_ = 0.05;  // heel to the carried pallet's face
  double carried_depth_m_ = 0.8;
  double carried_deck_bottom_m_ = 0.122;
  double carried_slot_centre_m_ = 0.072;  // the tine's centre height above the support when picked
  std::uint64_t bed_accepted_seen_ = 0;   // restart_bed_if_stuck's view of the filter
  double last_bed_accept_s_ = 0.0;
  control::ReferenceLine place_line_{};  // place: the line the heel follows to the target
  double steer_cmd_ = 0.0;
  // Calibration: the script's step, where it started (odometry distance), the observations.
  void keep_place_target_at_bed_edge();
  // `p` on the bed's edge moved along it, at most `max_shift_m`, so that the vertical planes are
  // inside the corners the bed filter knows: those of a truck square to the edge at `p` (the
  // set-down), or, given `from`, of a truck there facing the moved point (a drive towards it).
  [[nodiscard]] geometry::Point2 away_from_corners(
      const geometry::Point2& p, double max_shift_m,
      const std::optional<geometry::Pose2>& from = std::nullopt) const;
  void restart_bed_if_stuck(const MissionInputs& in);
  void step_calibrate(const MissionInputs& in, MissionOutputs& out);
  static constexpr std::size_t kMaxCalibrationObservations = 2048;
  std::unique_ptr<std::array<estimation::MountObservation, kMaxCalibrationObservations>>
      observations_;
  std::size_t observation_count_ = 0;
  int script_step_ = 0;
  geometry::Pose2 step_start_{};
  double travelled_m_ = 0.0;  // path length driven (from the odometry poses)
  double travelled_at_step_m_ = 0.0;
  control::ReferenceLine voi_line_{};
  geometry::Point2 aim_{};         // where start_to_voi's line points: the VOI, or moved (bed)
  bool approached_voi_ = false;    // drove nearer the VOI once already
  bool reaimed_ = false;           // place on a bed: drove away from a corner once already
  bool rescanned_nearer_ = false;  // the scan found nothing and was repeated nearer
  bool swept_low_ = false;         // ... or was repeated from the lowest bed
  bool early_align_ = false;       // lost near the face: stopping to sweep the slot band again
  bool early_aligned_ = false;     // that happened once already in this mission
  // The pick-up's support as the pallet's slot band tells it, when that contradicts the bed filter.
  std::optional<double> pallet_support_m_;
  double to_voi_stop_m_ = 5.0;
  bool want_yaw_ = false;  // the scan looks for a face of this orientation
  double want_yaw_rad_ = 0.0;
};

// How far to move a truck along a bed's edge (positive to the left) so that its vertical planes,
// crossing the edge at left_at_m and right_at_m (coordinates along it), are margin_m inside the
// corners known: the least move that does it, or, between two corners too near each other for
// both, the middle; at most max_shift_m either way.
double shift_inside_corners(double left_at_m, double right_at_m,
                            std::optional<double> left_corner_m,
                            std::optional<double> right_corner_m, double margin_m,
                            double max_shift_m);

// Where the vertical planes of a truck at `truck` (each parallel to its axis, left_m and right_m
// across it) cross the edge line n(edge_yaw) . p = edge_rho, as coordinates along the edge
// (estimation::along_edge). A plane nearly parallel to the edge (the truck more than 1.37 rad
// off square) is taken where it starts.
struct PlaneCrossings {
  double left_m = 0.0;
  double right_m = 0.0;
};
PlaneCrossings plane_crossings(const geometry::Pose2& truck, double left_m, double right_m,
                               double edge_yaw, double edge_rho);

// Whether the tines, `spread_m` apart and `width_m` wide, centred on the slot line, fit inside the
// two slots of `d` (each within `tolerance_m` of its measured width).
bool tines_fit(const perception::PalletDetection& d, double spread_m, double width_m,
               double tolerance_m);

}  // namespace forklift::mission
