#pragma once
// Monte-Carlo campaigns of whole missions (forkliftctl sim campaign, CONTRACTS.md): each trial
// builds the daemon's control loop from the configuration (app/loop_params.hpp) with its mission,
// filters, detectors and supervisor, and runs it in lock-step on virtual time against the
// simulated truck (its drive-by-wire gateway on the fake CAN bus, counters and CRCs included),
// the PalletWorld the tines act on and the three simulated LIDARs through the perception stage.
// A trial depends only on its scenario and seed: trials run in parallel on `jobs` threads and a
// failed one can be run alone again, with a trace. Nothing here is timed against the wall clock;
// sim_s / wall_s is reported as the speed.
#include <cstdint>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "app/campaign_record.hpp"
#include "app/config.hpp"
#include "sim/scenario.hpp"

namespace forklift::app {

struct TrialOptions {
  Config config;               // the daemon's configuration the loop is built from
  std::string controller;      // "" (the configuration's), "steering-law" or "mpc"
  double max_trial_s = 300.0;  // virtual time; beyond it the trial fails ("trial timeout")
  double trajectory_period_s = 0.1;
  std::ostream* trace = nullptr;  // JSON Lines at 10 Hz: truth, estimates, commands
  // Calibrate the tine LIDAR first (forkliftctl calibrate tine-lidar) with the trial's truck in a
  // workshop (calibration_bay: no slip, an empty pallet 4 m ahead), then run the mission with the
  // mount it found.
  bool calibrate = false;
  // Record the trial as forkliftd --record does into this directory (docs/recording.md), for
  // forkliftctl replay. Empty: no recording.
  std::string record_dir;
  std::uint64_t record_segment_bytes = 64ULL << 20;  // RecorderLimits of that recording
  std::uint64_t record_total_bytes = 1ULL << 30;
};

// A calibration run on its own: the calibrated tine mount, or nullopt with `failure` set.
struct CalibrationOutcome {
  bool ok = false;
  geometry::Mount mount{};     // nominal corrected by the fit
  double yaw_error_rad = 0.0;  // of the corrected mount against the simulated true one
  double y_error_m = 0.0;
  double true_yaw_error_rad = 0.0;  // the simulated mounting error (what an uncalibrated truck has)
  std::string failure;
  double sim_s = 0.0;
};
sim::Scenario calibration_bay(const sim::Scenario& trial);
CalibrationOutcome run_calibration(const sim::Scenario& scenario, std::uint64_t seed,
                                   const TrialOptions& options);

// The seed of trial `index` of a campaign seeded `seed` (splitmix of the two).
std::uint64_t trial_seed(std::uint64_t campaign_seed, int index);

// One trial: `scenario` already randomized for it.
TrialRecord run_trial(const sim::Scenario& scenario, int index, std::uint64_t seed,
                      const TrialOptions& options);

struct CampaignScenario {
  std::string name;
  sim::Scenario scenario;
  int trials = 0;
};

struct CampaignOptions {
  TrialOptions trial;
  std::uint64_t seed = 1;
  int jobs = 1;
  std::optional<int> only_trial;  // run just this trial index (re-run with --trial)
  // Called after every trial (from the worker threads, serialised): done, total, failures.
  std::function<void(int, int, int)> progress;
};

// The scenarios of the default campaign (config/scenarios/campaign_*.toml, built in), with
// `trials` shared out among them.
std::vector<CampaignScenario> default_campaign(int trials);

// Runs every trial of every scenario; records in trial order.
std::vector<TrialRecord> run_campaign(const std::vector<CampaignScenario>& scenarios,
                                      const CampaignOptions& options);

}  // namespace forklift::app
