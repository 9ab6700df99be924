#pragma once
// What one Monte-Carlo trial of `forkliftctl sim campaign` leaves behind, and what the campaign as
// a whole was. The simulation fills these; app/campaign_report turns them into report.json, the
// figures and the pages, without simulating anything (so the report can be tested by hand-made
// records and re-made from saved ones).
#include <cstdint>
#include <string>
#include <vector>

namespace forklift::app {

// One sample of a trial's trajectory: the vehicle frame (tine heel on the ground) relative to the
// pallet frame (origin at the pallet's front-face centre, x into the pallet, y left), metres/rad.
struct TrajectoryPoint {
  double t_s = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct TrialRecord {
  int trial = 0;
  std::uint64_t seed = 0;   // the seed that re-runs this trial alone (`--trial N --seed SEED`)
  std::string scenario;     // scenario name (or file) as given to `sim campaign --scenario`
  std::string controller;   // "steering-law" | "mpc"
  std::string pallet_type;  // "epal", "gma", ...
  std::string action;       // "pickup" | "place"
  std::string support;      // "ground" | "truck"
  bool success = false;
  // Empty on success; a mission failure name ("pallet not detected", ...) or "pallet contact",
  // "timeout".
  std::string failure_reason;
  std::string failure_state;  // mission state in which it failed
  bool pallet_contact =
      false;              // tines or truck touched the pallet/load before a successful insertion
  bool measured = false;  // the insertion crossing was reached and measured
  // Immediately before the tine tips cross the face (CONTRACTS.md definitions), signed.
  double lateral_error_m = 0.0;
  double heading_error_rad = 0.0;
  // Place only: the set-down errors.
  bool placed = false;
  double place_position_error_m = 0.0;
  double place_yaw_error_rad = 0.0;
  bool place_inside_voi = false;
  // Start pose in the pallet frame.
  double start_x_m = 0.0;
  double start_y_m = 0.0;
  double start_yaw_rad = 0.0;
  double sim_s = 0.0;                       // simulated duration of the trial
  // Calibration (sim campaign --calibrate): the tine LIDAR's mount was fitted from the truck's
  // own drive in front of the pallet first; its errors against the simulated mounting error.
  bool calibrated = false;
  double calibration_yaw_error_rad = 0.0;
  double calibration_y_error_m = 0.0;
  double mount_yaw_error_rad = 0.0;  // the simulated mounting error itself (yaw)
  std::string calibration_failure;   // why the calibration gave nothing usable
  std::vector<TrajectoryPoint> trajectory;  // decimated (e.g. every 0.1 s)
};

struct CampaignMeta {
  std::string scenario;
  std::uint64_t seed = 1;
  int jobs = 1;         // trials run in parallel
  double wall_s = 0.0;  // wall-clock time of the whole campaign
  std::string controller;
  std::string command_line;  // how the campaign was started (shown on the pages)
  std::string build;         // e.g. the git description and build type
};

}  // namespace forklift::app
