#include "app/control_loop.hpp"

#include <array>
#include <cmath>

#include "geometry/pose2.hpp"

namespace forklift::app {

const char* to_string(LoopPhase phase) {
  switch (phase) {
    case LoopPhase::kRunning:
      return "running";
    case LoopPhase::kStopping:
      return "stopping";
    case LoopPhase::kStopped:
      return "stopped";
  }
  return "unknown";
}

AutonomyParams autonomy_params(const ControlLoopParams& p) {
  AutonomyParams a;
  a.odometry.wheelbase_m = p.wheelbase_m;
  a.odometry.heel_offset_m = p.heel_offset_m;
  a.odometry.encoder_counts_per_m = p.encoder_counts_per_m;
  a.odometry.use_gyro = p.use_gyro;
  a.mounts = p.mounts;
  a.mission = p.mission;
  a.initial_pose = p.initial_pose;
  return a;
}

ControlLoop::ControlLoop(vehicle::VehicleLink& link, const ControlLoopParams& params,
                         core::EventLog& log, LidarFeed* lidars, const SafetyIo& io,
                         control::PlannerPort* planner)
    : link_(link),
      lidars_(lidars),
      io_(io),
      params_(params),
      log_(log),
      bench_(params.limits),
      autonomy_(autonomy_params(params)),
      planner_(planner),
      supervisor_(params.safety_limits, params.safety_timeouts),
      bus_off_(params.bus_off) {
  io_status_.estop_configured = io_.estop != nullptr;
  io_status_.relay_configured = io_.relay != nullptr;
  io_status_.beacon_configured = io_.beacon != nullptr;
  io_status_.horn_configured = io_.horn != nullptr;
  io_status_.mast_sensor_configured = io_.mast_sensor != nullptr;
}

namespace {

safety::SpeedMode speed_mode(control::JogMode mode) {
  switch (mode) {
    case control::JogMode::kApproach:
      return safety::SpeedMode::kApproach;
    case control::JogMode::kInsertion:
      return safety::SpeedMode::kInsertion;
    case control::JogMode::kTravel:
      break;
  }
  return safety::SpeedMode::kTravel;
}

// One static text per reason and state: the loop never formats a string, yet the log must name
// the reason. Indexed by safety::Reason (the static_assert keeps them in step with the enum).
constexpr std::array<const char*, 12> kStoppingText = {
    "safety: controlled stop (no reason)",
    "safety: controlled stop (startup)",
    "safety: controlled stop: vehicle feedback lost",
    "safety: controlled stop: lidar lost",
    "safety: controlled stop: command source lost",
    "safety: controlled stop: loop overruns",
    "safety: controlled stop: e-stop",
    "safety: controlled stop: truck e-stop",
    "safety: controlled stop: operator override",
    "safety: controlled stop: truck fault",
    "safety: controlled stop: CAN bus-off",
    "safety: controlled stop: shutdown"};
constexpr std::array<const char*, 12> kLatchedText = {
    "safety: latched (no reason); motion needs forkliftctl reset",
    "safety: waiting for the first vehicle feedback and the e-stop input",
    "safety: stopped and latched: vehicle feedback lost; motion needs forkliftctl reset",
    "safety: stopped and latched: lidar lost; motion needs forkliftctl reset",
    "safety: stopped and latched: command source lost; motion needs forkliftctl reset",
    "safety: stopped and latched: loop overruns; motion needs forkliftctl reset",
    "safety: stopped and latched: e-stop; release it, then forkliftctl reset",
    "safety: stopped and latched: truck e-stop; release it, then forkliftctl reset",
    "safety: stopped and latched: operator override; motion needs forkliftctl reset",
    "safety: stopped and latched: truck fault; motion needs forkliftctl reset",
    "safety: stopped and latched: CAN bus-off; motion needs forkliftctl reset",
    "safety: stopped and latched: shutdown"};
static_assert(static_cast<std::size_t>(safety::Reason::kShutdown) + 1 == kStoppingText.size());

// One static text per mission state (mission::State order).
constexpr std::array<const char*, 13> kMissionStateText = {
    "mission: idle",        "mission: scanning",
    "mission: approaching", "mission: aligning",
    "mission: inserting",   "mission: lifting",
    "mission: backing out", "mission: placing",
    "mission: lowering",    "mission: calibrating the tine LIDAR",
    "mission: done",        "mission: failed",
    "mission: aborted"};
static_assert(static_cast<std::size_t>(mission::State::kAborted) + 1 == kMissionStateText.size());

const char* reason_text(const std::array<const char*, 12>& table, safety::Reason reason) {
  const auto i = static_cast<std::size_t>(reason);
  if (i >= table.size()) return "safety: unknown reason";
  // cppcheck takes the element of a std::array of pointers for an integer here.
  // cppcheck-suppress CastIntegerToAddressAtReturn
  return table[i];
}

}  // namespace

void ControlLoop::read_safety_inputs(double now_s, safety::Inputs& in) {
  SafetyIoStatus& st = io_status_;
  if (io_.estop != nullptr) {
    st.estop = io_.estop->update(now_s);
    in.estop_pressed = st.estop.pressed;
    if (!st.estop.known) {
      // The first release_s of a closed chain: neither pressed nor released yet. The supervisor
      // waits in its start-up latch, as for the first feedback, instead of latching for an
      // e-stop nobody pressed. (Once known, the state never becomes unknown again.)
      in.estop_pressed = false;
      in.feedback = nullptr;
    }
    if (st.estop.pressed != last_estop_pressed_) {
      if (st.estop.pressed) {
        log_.post(now_s, core::LogLevel::kWarn, "e-stop chain open (pressed, {} read errors)",
                  st.estop.read_errors);
      } else {
        log_.post(now_s, core::LogLevel::kInfo, "e-stop chain closed (released)");
      }
      last_estop_pressed_ = st.estop.pressed;
    }
  }
  // A relay the loop could not drive may still be closed: as unsafe as an open e-stop chain.
  if (st.relay_failed) in.estop_pressed = true;

  if (io_.mast_sensor != nullptr) {
    st.mast_sensor = io_.mast_sensor->latest();
    const mast_sensor::MastSensorSample& ms = st.mast_sensor;
    // A reading whose status word says a value is invalid is no reading at all.
    const bool usable = ms.has_reading && ms.reading.healthy;
    in.mast_sensor.required = true;
    in.mast_sensor.last_s = usable ? ms.reading.stamp_s : -1.0;
    in.load_mass_kg = usable ? ms.reading.load_mass_kg : 0.0;
    st.mast_sensor_age_s = ms.has_reading ? now_s - ms.reading.stamp_s : -1.0;
    const bool fresh =
        usable && now_s - ms.reading.stamp_s <= params_.safety_timeouts.mast_sensor_s;
    if (fresh != st.mast_sensor_fresh) {
      if (fresh) {
        log_.post(now_s, core::LogLevel::kInfo, "mast sensor: readings fresh");
      } else {
        log_.post(now_s, core::LogLevel::kWarn,
                  "mast sensor: no good reading for {} s ({} timeouts, {} CRC errors, {} "
                  "exceptions): mast inhibited, crawl speed only",
                  params_.safety_timeouts.mast_sensor_s, ms.timeouts, ms.crc_errors, ms.exceptions);
      }
      st.mast_sensor_fresh = fresh;
    }
  }
}

void ControlLoop::write_safety_outputs(double now_s, const safety::Output& out, bool stopped) {
  SafetyIoStatus& st = io_status_;
  const bool engaged = out.relay_enable && !stopped;
  if (io_.relay != nullptr) {
    const bool failed = !io_.relay->update(engaged).ok();
    if (failed && !st.relay_failed) {
      log_.post(now_s, core::LogLevel::kError,
                "autonomy-enable relay: write failed; treated as an open e-stop chain");
    }
    st.relay_failed = failed;
    st.relay_line = io_.relay->line_level();
    st.relay_write_errors = io_.relay->write_errors();
  }
  // The horn warns people nearby that the truck has just become able to move on its own.
  if (engaged && !was_engaged_) horn_until_s_ = now_s + params_.horn_s;
  was_engaged_ = engaged;
  st.horn = engaged && now_s < horn_until_s_;
  std::uint64_t errors = 0;
  if (io_.beacon != nullptr) {
    (void)io_.beacon->set(out.beacon && !stopped);  // counted by the line; lights are not safety
    errors += io_.beacon->write_errors();
  }
  if (io_.horn != nullptr) {
    (void)io_.horn->set(st.horn);
    errors += io_.horn->write_errors();
  }
  st.output_write_errors = errors;
}

bool ControlLoop::push_command(const control::OperatorCommand& command) {
  return commands_.try_push(command);
}

bool ControlLoop::push_mission(const MissionCommand& command) {
  return missions_.try_push(command);
}

void ControlLoop::abort_mission(double now_s, std::uint64_t cycle, const char* why) {
  autonomy_.mission().abort(now_s);
  if (recorder_ != nullptr) {
    MissionCall call;
    call.cycle = cycle;
    call.now_s = now_s;
    call.kind = MissionCall::Kind::kAbort;
    call.accepted = true;
    call.why = why;
    recorder_->mission_call(call);
  }
}

void ControlLoop::take_commands(double now_s, std::uint64_t cycle, bool& reset) {
  control::OperatorCommand command;
  while (commands_.try_pop(command)) {
    ++operator_commands_;
    if (recorder_ != nullptr) recorder_->operator_command(cycle, now_s, command);
    if (phase_ != LoopPhase::kRunning) continue;  // shutting down: nothing new starts
    if (command.kind == control::OperatorCommand::Kind::kReset) reset = true;
    // A stop ends a mission too; a bench command while one runs is not for the truck.
    if (command.kind == control::OperatorCommand::Kind::kStop) {
      abort_mission(now_s, cycle, "stop command");
    }
    if (autonomy_.mission().running() && (command.kind == control::OperatorCommand::Kind::kJog ||
                                          command.kind == control::OperatorCommand::Kind::kMast)) {
      continue;
    }
    bench_.apply(command, now_s);
  }
  MissionCommand m;
  while (missions_.try_pop(m)) {
    ++operator_commands_;
    if (m.kind == MissionCommand::Kind::kAbort) {
      abort_mission(now_s, cycle, "operator abort");
      continue;
    }
    const bool accepted =
        phase_ == LoopPhase::kRunning && autonomy_.mission().start(m.directive, now_s);
    if (accepted) bench_.cancel();
    if (recorder_ != nullptr) {
      MissionCall call;
      call.cycle = cycle;
      call.now_s = now_s;
      call.kind = MissionCall::Kind::kStart;
      call.directive = m.directive;
      call.accepted = accepted;
      call.why = "directive";
      recorder_->mission_call(call);
    }
  }
}

void ControlLoop::log_mission(double now_s) {
  const mission::MissionStatus& m = autonomy_.mission().status();
  if (m.state == last_mission_state_) return;
  last_mission_state_ = m.state;
  // The reasons are static strings without braces: safe as a format of their own.
  if (m.state == mission::State::kFailed) {
    log_.post(now_s, core::LogLevel::kWarn, "mission failed (reason follows)");
    log_.post(now_s, core::LogLevel::kWarn, m.failure);
  } else {
    log_.post(now_s, core::LogLevel::kInfo, kMissionStateText[static_cast<std::size_t>(m.state)]);
  }
}

void ControlLoop::log_transitions(double now_s, const safety::Output& out) {
  // A change of reason while latched (an e-stop seen during the start-up wait) is logged too.
  if (out.state != last_state_ || out.reason != last_reason_) {
    if (out.state == safety::State::kStopping) {
      log_.post(now_s, core::LogLevel::kWarn, reason_text(kStoppingText, out.reason));
    } else if (out.state == safety::State::kLatched) {
      log_.post(now_s, core::LogLevel::kWarn, reason_text(kLatchedText, out.reason));
    } else {
      log_.post(now_s, core::LogLevel::kInfo, "safety: normal, motion allowed");
    }
    if (out.state != last_state_) state_since_s_ = now_s;
    last_state_ = out.state;
    last_reason_ = out.reason;
  }
  const vehicle::Mode mode = link_.feedback().system.mode;
  if (mode != last_mode_) {
    log_.post(now_s, core::LogLevel::kInfo, "truck mode {} -> {} (truck reason code {})",
              last_mode_, mode, link_.feedback().system.reason);
    last_mode_ = mode;
  }
  const std::uint64_t warnings = link_.health().controller_problems + link_.health().tx_timeouts;
  if (warnings != last_can_warnings_) {
    if (last_can_warnings_ == 0 || now_s - last_can_warning_log_s_ >= 1.0) {
      log_.post(now_s, core::LogLevel::kWarn,
                "CAN controller: {} error-passive/warning and {} TX-timeout reports so far",
                link_.health().controller_problems, link_.health().tx_timeouts);
      last_can_warning_log_s_ = now_s;
    }
    last_can_warnings_ = warnings;
  }
  const std::uint64_t rejected = link_.health().rejected();
  if (rejected != last_rejected_) {
    // Once per burst: the first one, then at most once a second while they keep coming.
    if (last_rejected_ == 0 || now_s - last_reject_log_s_ >= 1.0) {
      log_.post(now_s, core::LogLevel::kWarn, "vehicle link: {} malformed or stale frames so far",
                rejected);
      last_reject_log_s_ = now_s;
    }
    last_rejected_ = rejected;
  }
}

void ControlLoop::step(double now_s, std::uint64_t cycle, bool late) {
  link_.poll(now_s);
  const vehicle::VehicleFeedback& fb = link_.feedback();
  if (late) ++late_cycles_;
  if (lidars_ != nullptr) lidars_->poll(now_s);
  const std::span<const perception::PerceptionEvent> events =
      lidars_ != nullptr ? lidars_->events() : std::span<const perception::PerceptionEvent>{};
  autonomy_.observe(now_s, fb, events);

  bool reset = false;
  take_commands(now_s, cycle, reset);
  if (phase_ == LoopPhase::kRunning && shutdown_requested_.load(std::memory_order_acquire)) {
    phase_ = LoopPhase::kStopping;
    shutdown_started_s_ = now_s;
    bench_.cancel();
    abort_mission(now_s, cycle, "shutdown");
    log_.post(now_s, core::LogLevel::kInfo, "shutdown: bringing the truck to a stop");
  }

  // The mission: estimation (its filters), decisions, the setpoint it wants.
  MissionTickInputs mi;
  mi.now_s = now_s;
  mi.safety_normal = safety_normal_;
  mi.load_kg = io_status_.mast_sensor_fresh ? io_status_.mast_sensor.reading.load_mass_kg : -1.0;
  const bool stepped = !mission_stalled_.load(std::memory_order_relaxed);
  if (stepped) {
    mi.plan = planner_ != nullptr ? planner_->poll() : nullptr;
    if (planner_ != nullptr) mi.calibration = planner_->poll_calibration(mi.calibration_error);
    // The nominal the fit starts from is the mount before this tick's correction.
    const geometry::Mount tine_before = autonomy_.tine_mount();
    mission_out_ = autonomy_.step_mission(mi);
    if (mission_out_.plan_requested && planner_ != nullptr) {
      (void)planner_->submit(mission_out_.plan_request);
    }
    if (mission_out_.calibration_requested && planner_ != nullptr) {
      (void)planner_->submit_calibration(mission_out_.calibration_observations, tine_before);
    }
    if (autonomy_.mount_calibrated()) {
      log_.post(now_s, core::LogLevel::kInfo,
                "tine LIDAR calibrated: mount yaw {} deg, lateral {} m (applied)",
                autonomy_.tine_mount().yaw_rad * geometry::kRadToDeg, autonomy_.tine_mount().y_m);
    }
    if (lidars_ != nullptr) lidars_->request(mission_out_.perception);
  }
  log_mission(now_s);

  const control::Setpoint setpoint =
      mission_out_.active ? mission_out_.setpoint : bench_.setpoint(now_s);
  safety::Inputs in;
  in.now_s = now_s;
  in.cycle_late = late;
  in.feedback = &fb;
  in.bus_off = bus_off_.step(link_.health().bus_off || link_.bus_stats().bus_off, now_s);
  in.reset_requested = reset;
  in.shutdown = phase_ != LoopPhase::kRunning;
  read_safety_inputs(now_s, in);
  if (lidars_ != nullptr) {
    // Freshness of every sensor; which ones are required is the mission's choice.
    for (std::size_t i = 0; i < kMaxLidars; ++i) {
      in.lidars[i].last_s =
          lidars_->loop_state()[i].scans > 0 ? lidars_->loop_state()[i].last_arrival_s : -1.0;
    }
  }
  // Driving towards a pallet (approach, insertion) is done by what the tine LIDAR sees: the truck
  // must not go on without it. A configuration without one cannot approach at all.
  in.lidars[kTineLidar].required = setpoint.motion && setpoint.mode != control::JogMode::kTravel;
  // A running mission is the command source: its heartbeat must keep coming.
  in.command_source.required = mission_out_.active;
  in.command_source.last_s = mission_out_.heartbeat_s;
  safety::Request request;
  request.mode = speed_mode(setpoint.mode);
  request.engage = phase_ != LoopPhase::kStopped;
  request.motion = setpoint.motion;
  request.speed_mps = setpoint.speed_mps;
  request.steer_rad = setpoint.steer_rad;
  request.lift_mps = setpoint.lift_mps;
  request.tilt_rad = setpoint.tilt_rad;
  const safety::Output out = supervisor_.step(in, request);
  safety_normal_ = out.state == safety::State::kNormal;
  log_transitions(now_s, out);

  if (phase_ == LoopPhase::kStopping) {
    const bool settled = out.state == safety::State::kLatched;
    if (settled || now_s - shutdown_started_s_ > params_.shutdown_timeout_s) {
      if (!settled) {
        log_.post(now_s, core::LogLevel::kError, "shutdown: no standstill after {} s",
                  params_.shutdown_timeout_s);
      }
      phase_ = LoopPhase::kStopped;
      disable_cycles_left_ = 10;  // keep sending enable = 0 with the brake for a few cycles
    }
  }

  write_safety_outputs(now_s, out, phase_ == LoopPhase::kStopped);

  vehicle::CommandSet commands = out.commands;
  if (phase_ == LoopPhase::kStopped) {
    commands.heartbeat.enable = commands.steering.enable = commands.drive.enable =
        commands.mast.enable = false;
    commands.drive.speed_mps = 0.0;
    commands.drive.brake_ratio = 1.0;
  }
  if (!link_.send(commands).ok() && link_.health().tx_failed == 1) {
    log_.post(now_s, core::LogLevel::kError, "vehicle link: a command frame could not be sent");
  }
  if (phase_ == LoopPhase::kStopped) {
    if (disable_cycles_left_ > 0) --disable_cycles_left_;
    if (disable_cycles_left_ == 0) stopped_.store(true, std::memory_order_release);
  }

  LoopStatus& s = status_.back();
  s.stamp_s = now_s;
  s.cycle = cycle;
  s.phase = phase_;
  s.safety_state = out.state;
  s.safety_reason = out.reason;
  s.relay_enable = out.relay_enable;
  s.beacon = out.beacon;
  s.mast_inhibited = out.mast_inhibited;
  s.safety_since_s = state_since_s_;
  s.io = io_status_;
  s.clamped = supervisor_.clamped();
  s.late_cycles = late_cycles_;
  s.enable_sent = commands.heartbeat.enable;
  s.sent = commands;
  s.feedback = fb;
  s.health = link_.health();
  s.bus = link_.bus_stats();
  s.bus_off_held = in.bus_off;
  s.bus_off_episodes = bus_off_.episodes();
  s.bus_off_flapping = bus_off_.flapping();
  const estimation::Odometry& odometry = autonomy_.odometry();
  s.odometry = odometry.pose();
  s.odometry_distance_m = odometry.distance_m();
  s.odometry_covariance = odometry.covariance();
  s.gyro_bias_radps = odometry.gyro_bias_radps();
  s.mission = autonomy_.mission().status();
  s.mission_active = mission_out_.active;
  s.pallet_detections = autonomy_.pallet_detections();
  s.bed_detections = autonomy_.bed_detections();
  s.pallet_misses = autonomy_.pallet_misses();
  s.last_pallet_miss = autonomy_.last_pallet_miss().reason;
  s.last_pallet_rejection = autonomy_.last_pallet_miss().classification.rejection;
  s.last_pallet_miss_features = autonomy_.last_pallet_miss().features;
  s.unplaced_detections = autonomy_.unplaced();
  s.tine_mount = autonomy_.tine_mount();
  s.setpoint = setpoint;
  s.jog_remaining_s = bench_.jog_remaining_s(now_s);
  s.operator_commands = operator_commands_;
  s.commands_dropped = commands_.dropped();
  if (lidars_ != nullptr) s.lidars = lidars_->loop_state();
  status_.publish();

  if (recorder_ != nullptr) {
    record_cycle(now_s, cycle, late, fb, events, mi, stepped, out, commands);
  }
}

void ControlLoop::record_cycle(double now_s, std::uint64_t cycle, bool late,
                               const vehicle::VehicleFeedback& fb,
                               std::span<const perception::PerceptionEvent> events,
                               const MissionTickInputs& mi, bool stepped, const safety::Output& out,
                               const vehicle::CommandSet& commands) {
  CycleRecord& r = record_;
  r.cycle = cycle;
  r.now_s = now_s;
  r.late = late;
  r.feedback = fb;
  r.events = 0;
  for (const perception::PerceptionEvent& ev : events) {
    if (r.events == CycleRecord::kMaxEvents) break;
    r.event_slot[r.events] = static_cast<std::uint8_t>(ev.slot);
    r.event_scan[r.events] = ev.scan_counter;
    ++r.events;
  }
  r.safety_normal = mi.safety_normal;
  r.load_kg = mi.load_kg;
  r.plan_arrived = mi.plan != nullptr ? mi.plan->id : 0;
  r.calibration_arrived = mi.calibration != nullptr || mi.calibration_error != nullptr;
  record_decisions(autonomy_, stepped, r);
  r.safety_state = out.state;
  r.safety_reason = out.reason;
  r.sent = commands;
  r.mast_sensor_configured = io_status_.mast_sensor_configured;
  r.mast_sensor = io_status_.mast_sensor;
  recorder_->cycle(r);
}

}  // namespace forklift::app
