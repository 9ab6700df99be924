#include "app/campaign.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "app/control_loop.hpp"
#include "app/loop_params.hpp"
#include "app/planner_worker.hpp"
#include "app/recorder.hpp"
#include "app/sim_lidar_feed.hpp"
#include "core/event_log.hpp"
#include "default_campaign.hpp"
#include "geometry/pose2.hpp"
#include "hal/fake/fake_can_bus.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "sim/lidar_model.hpp"
#include "sim/pallet_world.hpp"
#include "sim/sim_truck.hpp"
#include "vehicle/vehicle_link.hpp"

namespace forklift::app {

namespace {

constexpr double kStepS = 0.005;  // the truck and the world: 200 Hz
constexpr double kEngageS = 1.0;  // the supervisor's start-up and the enable edge
constexpr double kSettleS = 0.5;  // after the mission ends, the truck stops
using geometry::kRadToDeg;

const char* pallet_type_name(const sim::Scenario& s) {
  if (!s.pallet) return "none";
  switch (s.pallet->type) {
    case sim::PalletType::kEpal:
      return "epal";
    case sim::PalletType::kGma:
      return "gma";
    case sim::PalletType::kCustom:
      return "custom";
  }
  return "custom";
}

sim::SimTruckConfig truck_config(const sim::Scenario& s, std::uint64_t seed, bool carrying) {
  sim::SimTruckConfig c;
  c.seed = sim::mix_seed(seed, 0x7275636b, 1);
  const sim::DynamicsSpec& d = s.dynamics;
  c.model.slip_ratio = d.slip_ratio;
  c.model.slip_sigma = d.slip_sigma;
  c.model.side_slip_rad = d.side_slip_rad;
  c.model.steering_time_constant_s = d.steering_lag_s;
  c.model.steering_dead_band_rad = d.steering_dead_band_rad;
  c.model.yaw_rate_bias_radps = d.gyro_bias_radps;
  c.model.yaw_rate_noise_sigma_radps = d.gyro_noise_radps;
  c.model.encoder_counts_per_m = d.encoder_counts_per_m;
  c.start_x_m = s.start.x_m;
  c.start_y_m = s.start.y_m;
  c.start_yaw_rad = s.start.yaw_rad;
  if (carrying) c.start_mast_height_m = 0.30;
  return c;
}

mission::Directive directive(sim::MissionAction action, sim::Support support,
                             const std::array<double, 3>& voi) {
  mission::Directive d;
  d.action =
      action == sim::MissionAction::kPlace ? mission::Action::kPlace : mission::Action::kPickup;
  d.support =
      support == sim::Support::kTruck ? mission::Support::kTruck : mission::Support::kGround;
  d.voi = {voi[0], voi[1]};
  d.voi_radius_m = voi[2];
  return d;
}

// The truck bed's true edge line as the truck's odometry should see it: the edge relative to the
// truck in truth, placed at the odometry pose (height, rho, yaw as in the bed filter's state).
std::array<double, 3> bed_truth_in_odometry(const sim::TruckSpec& bed,
                                            const sim::ForkliftState& truth,
                                            const geometry::Pose2& odometry) {
  const geometry::Pose2 edge = geometry::compose(
      odometry,
      geometry::relative({truth.x_m, truth.y_m, truth.yaw_rad}, {bed.x_m, bed.y_m, bed.yaw_rad}));
  const double rho = std::cos(edge.yaw_rad) * edge.x_m + std::sin(edge.yaw_rad) * edge.y_m;
  return {bed.bed_height_m, rho, edge.yaw_rad};
}

// The trace's first line: the trial's world after randomisation.
nlohmann::json trace_header(const sim::Scenario& scenario) {
  nlohmann::json h{{"voi", scenario.mission.voi}, {"place_voi", scenario.mission.place_voi}};
  if (scenario.pallet) {
    h["pallet"] = {scenario.pallet->x_m, scenario.pallet->y_m, scenario.pallet->yaw_rad};
  }
  if (scenario.truck) {
    h["truck_bed"] = {scenario.truck->x_m, scenario.truck->y_m, scenario.truck->yaw_rad,
                      scenario.truck->bed_height_m};
  }
  return {{"trial", h}};
}

// The trace's line for this instant.
nlohmann::json trace_line(double t, const sim::ForkliftState& truth, const LoopStatus& s,
                          const sim::PalletWorld& world, const sim::Scenario& scenario) {
  const mission::MissionStatus& m = s.mission;
  nlohmann::json line = {
      {"t", t},
      {"truth",
       {truth.x_m, truth.y_m, truth.yaw_rad, truth.speed_mps, truth.steering_angle_rad,
        truth.mast_height_m}},
      {"odometry", {s.odometry.x_m, s.odometry.y_m, s.odometry.yaw_rad}},
      {"state", mission::to_string(m.state)},
      {"phase", mission::to_string(m.phase)},
      {"failure", m.failure},
      {"pallet_truth",
       {world.pallet_pose().x_m, world.pallet_pose().y_m, world.pallet_pose().yaw_rad,
        world.pallet_z_m()}},
      {"pallet_estimate",
       {m.pallet.x_m, m.pallet.y_m, m.pallet.yaw_rad, m.pallet_lateral_sigma_m,
        m.pallet_yaw_sigma_rad}},
      {"bed_estimate", {m.bed_height_m, m.bed_edge_m, m.bed_yaw_rad}},
      {"bed_updates", {m.bed_accepted, m.bed_rejected, m.bed_restarts}},
      {"set_down_target",
       {m.set_down_target.x_m, m.set_down_target.y_m, m.set_down_target.yaw_rad}},
      {"cross_track_m", m.cross_track_m},
      {"heading_error_rad", m.heading_error_rad},
      {"tips_to_face_m", m.tips_to_face_m},
      {"tine_target_m", m.tine_target_m},
      {"setpoint", {s.setpoint.speed_mps, s.setpoint.steer_rad, s.setpoint.lift_mps}},
      {"sent", {s.sent.drive.speed_mps, s.sent.steering.angle_rad, s.sent.mast.lift_velocity_mps}},
      {"safety", safety::to_string(s.safety_state)},
      {"detections", {s.pallet_detections, s.bed_detections}},
      {"pallet_misses", s.pallet_misses},
      {"last_pallet_miss",
       {{"reason", s.last_pallet_miss},
        {"value", s.last_pallet_rejection.value},
        {"min", s.last_pallet_rejection.min},
        {"max", s.last_pallet_rejection.max},
        {"face_width_m", s.last_pallet_miss_features.face_width},
        {"slot_centres_m",
         {s.last_pallet_miss_features.slot_center_left,
          s.last_pallet_miss_features.slot_center_right}},
        {"slot_widths_m",
         {s.last_pallet_miss_features.slot_width_left,
          s.last_pallet_miss_features.slot_width_right}}}},
      {"pallet_updates", {m.pallet_accepted, m.pallet_rejected, m.pallet_reinitialised}}};
  if (scenario.truck) {
    line["bed_truth_in_odometry"] = bed_truth_in_odometry(
        *scenario.truck, truth, {s.odometry.x_m, s.odometry.y_m, s.odometry.yaw_rad});
  }
  return line;
}

}  // namespace

std::uint64_t trial_seed(std::uint64_t campaign_seed, int index) {
  return sim::mix_seed(campaign_seed, 0x747269616c, static_cast<std::uint64_t>(index));
}

namespace {

struct RunSetup {
  bool calibration_pass = false;
  std::optional<geometry::Mount> tine_mount;
};

TrialRecord run_one(const sim::Scenario& scenario, int index, std::uint64_t seed,
                    const TrialOptions& options, const RunSetup& setup,
                    CalibrationOutcome* calibration);

}  // namespace

TrialRecord run_trial(const sim::Scenario& scenario, int index, std::uint64_t seed,
                      const TrialOptions& options) {
  RunSetup setup;
  CalibrationOutcome cal;
  const bool can_calibrate =
      options.calibrate && scenario.pallet && scenario.mission.action != sim::MissionAction::kPlace;
  if (can_calibrate) {
    cal = run_calibration(scenario, seed, options);
    if (cal.ok) setup.tine_mount = cal.mount;
  }
  TrialRecord rec = run_one(scenario, index, seed, options, setup, nullptr);
  if (can_calibrate) {
    rec.calibrated = cal.ok;
    rec.calibration_yaw_error_rad = cal.yaw_error_rad;
    rec.calibration_y_error_m = cal.y_error_m;
    rec.mount_yaw_error_rad = cal.true_yaw_error_rad;
    rec.calibration_failure = cal.failure;
    rec.sim_s += cal.sim_s;
  }
  return rec;
}

sim::Scenario calibration_bay(const sim::Scenario& trial) {
  // The same truck (its sensors keep their mounting errors: same noise seed) on a concrete floor
  // of the workshop: no wheel slip, an empty EPAL 4 m straight ahead. Calibrating on gravel would
  // fit the slip into the mount (a side slip looks exactly like a yawed sensor).
  sim::Scenario bay = trial;
  bay.truck.reset();
  bay.clutter.clear();
  bay.pallet = sim::PalletSpec{};
  bay.pallet->type = sim::PalletType::kEpal;
  bay.pallet->x_m = 4.0;
  bay.pallet->y_m = 0.0;
  bay.start = {};
  bay.mission.action = sim::MissionAction::kPickup;
  bay.mission.voi = {4.0, 0.0, 1.0};
  bay.dynamics.slip_ratio = 0.0;
  bay.dynamics.slip_sigma = 0.0;
  bay.dynamics.side_slip_rad = 0.0;
  return bay;
}

CalibrationOutcome run_calibration(const sim::Scenario& scenario, std::uint64_t seed,
                                   const TrialOptions& options) {
  CalibrationOutcome out;
  RunSetup setup;
  setup.calibration_pass = true;
  TrialOptions quiet = options;
  quiet.trace = nullptr;
  (void)run_one(calibration_bay(scenario), -1, seed, quiet, setup, &out);
  return out;
}

namespace {

TrialRecord run_one(const sim::Scenario& scenario, int index, std::uint64_t seed,
                    const TrialOptions& options, const RunSetup& setup,
                    CalibrationOutcome* calibration) {
  TrialRecord rec;
  rec.trial = index;
  rec.seed = seed;
  rec.scenario = scenario.path;
  rec.pallet_type = pallet_type_name(scenario);
  const sim::MissionAction action = scenario.mission.action;
  const bool place_only = action == sim::MissionAction::kPlace;
  rec.action = place_only                                   ? "place"
               : action == sim::MissionAction::kPickupPlace ? "pickup-place"
                                                            : "pickup";
  const sim::Support support =
      place_only ? scenario.mission.place_on
                 : (scenario.pallet ? scenario.pallet->on : sim::Support::kGround);
  rec.support = support == sim::Support::kTruck ? "truck" : "ground";

  // The world and the truck.
  hal::VirtualClock clock;
  hal::FakeCanBus bus(clock, hal::FakeCanBusOptions{.max_endpoints = 2, .seed = seed});
  const std::unique_ptr<hal::CanBus> daemon_ep = bus.connect("forkliftd");
  const std::unique_ptr<hal::CanBus> truck_ep = bus.connect("truck");
  sim::SimTruck truck(*truck_ep, truck_config(scenario, seed, place_only));
  sim::PalletWorld world(scenario);
  constexpr double kCarriedFaceOffsetM = 0.05;
  if (place_only) world.attach_to_tines(truck.state(), kCarriedFaceOffsetM);

  // The daemon's loop, as the configuration builds it, on the sim truck's start pose.
  ControlLoopParams params = loop_params(options.config);
  if (options.controller == "mpc") params.mission.controller = mission::Controller::kMpc;
  if (options.controller == "steering-law") {
    params.mission.controller = mission::Controller::kSteeringLaw;
  }
  rec.controller = mission::to_string(params.mission.controller);
  params.initial_pose = {truck.state().x_m, truck.state().y_m, truck.state().yaw_rad};
  // The daemon believes the nominal mounts; the simulated sensors deviate from them by the
  // scenario's extrinsic error.
  params.mounts = {scenario.mounts.tine, scenario.mounts.left, scenario.mounts.right};
  if (setup.tine_mount) params.mounts[0] = *setup.tine_mount;
  const perception::ScanProcessorConfig processor = scan_processor_config(params.mounts);
  std::unique_ptr<Recorder> recorder;
  std::unique_ptr<RecordingCanBus> recorded_bus;
  // The calibration pass of a --calibrate trial is not recorded: the recording is the mission.
  if (!options.record_dir.empty() && !setup.calibration_pass) {
    RecorderLimits limits;
    limits.segment_bytes = options.record_segment_bytes;
    limits.total_bytes = options.record_total_bytes;
    recorder = std::make_unique<Recorder>(
        options.record_dir, recording_start(options.config, params, "lock-step"), limits);
    recorded_bus = std::make_unique<RecordingCanBus>(*daemon_ep, *recorder, clock);
  }
  vehicle::VehicleLink link(recorded_bus ? static_cast<hal::CanBus&>(*recorded_bus) : *daemon_ep);
  SimLidarFeed lidars(world, scenario, truck.state(), processor);
  InlinePlanner planner;
  core::EventLog log;
  ControlLoop loop(link, params, log, &lidars, {}, &planner);
  if (recorder) {
    loop.record_to(recorder.get());
    lidars.record_to(recorder.get());
  }
  // The loop's tick; a recording is written out after each (no writer thread: deterministic).
  const auto loop_step = [&](double now_s, int at) {
    loop.step(now_s, static_cast<std::uint64_t>(at / 2));
    if (recorder) recorder->drain();
  };

  const geometry::Pose2 pallet0 = world.initial_pallet_pose();
  const geometry::Pose2 start =
      geometry::relative(pallet0, {truck.state().x_m, truck.state().y_m, truck.state().yaw_rad});
  rec.start_x_m = start.x_m;
  rec.start_y_m = start.y_m;
  rec.start_yaw_rad = start.yaw_rad;

  mission::Directive first =
      place_only ? directive(sim::MissionAction::kPlace, support, scenario.mission.voi)
                 : directive(sim::MissionAction::kPickup, support, scenario.mission.voi);
  if (setup.calibration_pass) first.action = mission::Action::kCalibrate;
  bool second_sent = action != sim::MissionAction::kPickupPlace || setup.calibration_pass;
  bool sent = false;
  std::uint32_t missions_seen = 0;
  double ended_s = -1.0;
  double next_sample_s = 0.0;
  double next_trace_s = 0.0;
  // The place's aim, carried from the truck's belief into the truth at the moment of set-down
  // (the odometry frame has drifted from the site by then; the aim is relative to the truck).
  std::optional<geometry::Pose2> aim_truth;
  const int max_steps = static_cast<int>(options.max_trial_s / kStepS);
  int step = 0;
  double t = 0.0;
  for (; step < max_steps; ++step) {
    t = static_cast<double>(step + 1) * kStepS;
    clock.set(t);
    truck.step(t);
    world.step(truck.state(), t);
    if (step % 2 == 1) loop_step(t, step);
    core::LogEvent ev;
    while (log.pop(ev)) {
    }
    const LoopStatus& s = loop.read_status();
    if (!sent && t >= kEngageS && s.safety_state == safety::State::kNormal) {
      (void)loop.push_mission({MissionCommand::Kind::kStart, first});
      sent = true;
    }
    if (t >= next_sample_s) {
      const geometry::Pose2 rel = geometry::relative(
          pallet0, {truck.state().x_m, truck.state().y_m, truck.state().yaw_rad});
      rec.trajectory.push_back({t, rel.x_m, rel.y_m, rel.yaw_rad});
      next_sample_s += options.trajectory_period_s;
    }
    if (options.trace != nullptr && t >= next_trace_s) {
      if (step == 0) *options.trace << trace_header(scenario).dump() << '\n';
      *options.trace << trace_line(t, truck.state(), s, world, scenario).dump() << '\n';
      next_trace_s += 0.1;
    }
    if (world.first_contact() || world.first_truck_contact()) break;
    const mission::MissionStatus& m = s.mission;
    if (world.set_down() && !aim_truth) {
      const geometry::Pose2 true_truck{truck.state().x_m, truck.state().y_m, truck.state().yaw_rad};
      aim_truth = geometry::compose(true_truck, geometry::relative(s.odometry, m.set_down_target));
    }
    if (sent && m.missions > missions_seen &&
        (m.state == mission::State::kDone || m.state == mission::State::kFailed ||
         m.state == mission::State::kAborted)) {
      missions_seen = m.missions;
      if (m.state == mission::State::kDone && !second_sent) {
        (void)loop.push_mission({MissionCommand::Kind::kStart,
                                 directive(sim::MissionAction::kPlace, scenario.mission.place_on,
                                           scenario.mission.place_voi)});
        second_sent = true;
      } else {
        ended_s = t;
        break;
      }
    }
  }
  // Let the truck come to a stop after the mission's end (what the world then sees counts).
  if (ended_s >= 0.0) {
    for (int i = 0; i < static_cast<int>(kSettleS / kStepS); ++i, ++step) {
      t = static_cast<double>(step + 1) * kStepS;
      clock.set(t);
      truck.step(t);
      world.step(truck.state(), t);
      if (step % 2 == 1) loop_step(t, step);
      core::LogEvent ev;
      while (log.pop(ev)) {
      }
      if (world.first_contact() || world.first_truck_contact()) break;
    }
  }
  rec.sim_s = t;

  const LoopStatus& s = loop.read_status();
  const mission::MissionStatus& m = s.mission;
  if (calibration != nullptr) {
    // The fitted mount against the simulated one (nominal * extrinsic error).
    const Eigen::Isometry3d truth =
        geometry::mount_transform(scenario.mounts.tine) * lidars.model(0).extrinsic_error();
    const double true_yaw = std::atan2(truth.linear()(1, 0), truth.linear()(0, 0));
    calibration->sim_s = t;
    calibration->true_yaw_error_rad = geometry::wrap_angle(true_yaw - scenario.mounts.tine.yaw_rad);
    if (m.state == mission::State::kDone && m.has_calibration && m.calibration.observable) {
      calibration->ok = true;
      calibration->mount = s.tine_mount;
      calibration->yaw_error_rad = geometry::wrap_angle(s.tine_mount.yaw_rad - true_yaw);
      calibration->y_error_m = s.tine_mount.y_m - truth.translation().y();
    } else {
      calibration->failure = m.state == mission::State::kFailed ? m.failure
                             : m.has_calibration                ? "calibration not observable"
                             : world.first_contact()            ? "pallet contact"
                                                                : "calibration did not finish";
    }
    return rec;
  }
  if (world.crossing()) {
    rec.measured = true;
    rec.lateral_error_m = world.crossing()->lateral_m;
    rec.heading_error_rad = world.crossing()->heading_rad;
  }
  // Set-down errors against what the mission aimed for, and square to the bed for a truck.
  if (world.set_down() && aim_truth) {
    rec.placed = true;
    const geometry::Pose2 at = world.pallet_pose();
    rec.place_position_error_m = std::hypot(at.x_m - aim_truth->x_m, at.y_m - aim_truth->y_m);
    double reference_yaw = aim_truth->yaw_rad;
    if (support == sim::Support::kTruck && scenario.truck) reference_yaw = scenario.truck->yaw_rad;
    if (action == sim::MissionAction::kPickupPlace &&
        scenario.mission.place_on == sim::Support::kGround) {
      reference_yaw = aim_truth->yaw_rad;
    }
    rec.place_yaw_error_rad = geometry::wrap_angle(at.yaw_rad - reference_yaw);
    const geometry::Pose2 centre = geometry::ahead(at, 0.5 * world.pallet_depth_m());
    const std::array<double, 3>& voi = scenario.mission.place_voi;
    rec.place_inside_voi = std::hypot(centre.x_m - voi[0], centre.y_m - voi[1]) <= voi[2];
  }

  const bool contact = world.first_contact().has_value();
  const bool truck_contact = world.first_truck_contact().has_value();
  rec.pallet_contact = contact;
  if (contact) {
    rec.failure_reason = std::string("pallet contact: ") + world.first_contact()->what + " on " +
                         world.first_contact()->part;
  } else if (truck_contact) {
    rec.failure_reason = std::string("truck contact: ") + world.first_truck_contact()->what +
                         " on " + world.first_truck_contact()->part;
  } else if (m.state == mission::State::kFailed || m.state == mission::State::kAborted) {
    rec.failure_reason = m.failure;
  } else if (ended_s < 0.0) {
    rec.failure_reason = "trial timeout";
  } else if (action == sim::MissionAction::kPickup && !world.lifted()) {
    rec.failure_reason = "done without the pallet lifted";
  } else if (action != sim::MissionAction::kPickup && !world.set_down()) {
    rec.failure_reason = "done without the pallet set down";
  } else if (action != sim::MissionAction::kPickup && world.straddling()) {
    rec.failure_reason = "set down across the bed's edge";
  } else if (action != sim::MissionAction::kPickup && !rec.place_inside_voi) {
    rec.failure_reason = "set down outside the volume of interest";
  }
  rec.failure_state =
      rec.failure_reason.empty()
          ? ""
          : mission::to_string(m.state == mission::State::kFailed ? m.failed_in : m.state);
  rec.success = rec.failure_reason.empty();
  (void)kRadToDeg;
  return rec;
}

}  // namespace

std::vector<CampaignScenario> default_campaign(int trials) {
  std::vector<CampaignScenario> out;
  const std::size_t n = generated::kDefaultCampaign.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& [name, text] = generated::kDefaultCampaign[i];
    CampaignScenario c;
    c.name = name;
    c.scenario = sim::parse_scenario(text, std::string("builtin:") + name + ".toml");
    // An even share, the remainder to the first ones.
    c.trials = trials / static_cast<int>(n) + (static_cast<int>(i) < trials % static_cast<int>(n));
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<TrialRecord> run_campaign(const std::vector<CampaignScenario>& scenarios,
                                      const CampaignOptions& options) {
  struct Job {
    const CampaignScenario* scenario;
    int index;
  };
  std::vector<Job> jobs;
  int index = 0;
  for (const CampaignScenario& c : scenarios) {
    for (int i = 0; i < c.trials; ++i, ++index) {
      if (!options.only_trial || *options.only_trial == index) jobs.push_back({&c, index});
    }
  }
  std::vector<TrialRecord> records(jobs.size());
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  int done = 0, failures = 0;
  const auto work = [&] {
    for (;;) {
      const std::size_t j = next.fetch_add(1);
      if (j >= jobs.size()) return;
      const std::uint64_t seed = trial_seed(options.seed, jobs[j].index);
      const sim::Scenario s = sim::randomized(jobs[j].scenario->scenario, seed);
      records[j] = run_trial(s, jobs[j].index, seed, options.trial);
      records[j].scenario = jobs[j].scenario->name;
      const std::lock_guard<std::mutex> lock(progress_mutex);
      ++done;
      if (!records[j].success) ++failures;
      if (options.progress) options.progress(done, static_cast<int>(jobs.size()), failures);
    }
  };
  const int threads = std::max(1, std::min<int>(options.jobs, static_cast<int>(jobs.size())));
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (std::thread& th : pool) th.join();
  return records;
}

}  // namespace forklift::app
