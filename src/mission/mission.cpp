#include "mission/mission.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

namespace forklift::mission {

namespace {

double clamp_abs(double v, double limit) {
  return std::clamp(v, -limit, limit);
}

// Speed that still stops within `distance_m` at `decel`, never below `creep` while short of it.
double stopping_speed(double distance_m, double decel, double creep, double tolerance) {
  if (distance_m <= tolerance) return 0.0;
  return std::max(std::sqrt(2.0 * decel * distance_m), creep);
}

}  // namespace

bool tines_fit(const perception::PalletDetection& d, double spread_m, double width_m,
               double tolerance_m) {
  const double line = 0.5 * (d.left.center_m + d.right.center_m);
  const double left_gap = std::abs(d.left.center_m - (line + 0.5 * spread_m)) + 0.5 * width_m;
  const double right_gap = std::abs(d.right.center_m - (line - 0.5 * spread_m)) + 0.5 * width_m;
  return left_gap <= 0.5 * d.left.width_m + tolerance_m &&
         right_gap <= 0.5 * d.right.width_m + tolerance_m;
}

const char* to_string(Action action) {
  switch (action) {
    case Action::kPickup:
      return "pickup";
    case Action::kPlace:
      return "place";
    case Action::kCalibrate:
      return "calibrate";
  }
  return "pickup";
}

const char* to_string(Controller controller) {
  return controller == Controller::kMpc ? "mpc" : "steering-law";
}

const char* to_string(Support support) {
  return support == Support::kTruck ? "truck" : "ground";
}

const char* to_string(State state) {
  switch (state) {
    case State::kIdle:
      return "idle";
    case State::kScan:
      return "scan";
    case State::kApproach:
      return "approach";
    case State::kAlign:
      return "align";
    case State::kInsert:
      return "insert";
    case State::kLift:
      return "lift";
    case State::kBackOut:
      return "back_out";
    case State::kPlace:
      return "place";
    case State::kLower:
      return "lower";
    case State::kCalibrate:
      return "calibrate";
    case State::kDone:
      return "done";
    case State::kFailed:
      return "failed";
    case State::kAborted:
      return "aborted";
  }
  return "unknown";
}

const char* to_string(Phase phase) {
  switch (phase) {
    case Phase::kNone:
      return "";
    case Phase::kWaitStill:
      return "wait_still";
    case Phase::kBedSearch:
      return "bed_search";
    case Phase::kMastToStart:
      return "mast_to_start";
    case Phase::kSweep:
      return "sweep";
    case Phase::kToVoi:
      return "to_voi";
    case Phase::kPlanning:
      return "planning";
    case Phase::kManoeuvre:
      return "manoeuvre";
    case Phase::kLaw:
      return "law";
    case Phase::kFineSweep:
      return "fine_sweep";
    case Phase::kDriveIn:
      return "drive_in";
    case Phase::kLowerToTravel:
      return "lower_to_travel";
    case Phase::kScript:
      return "script";
    case Phase::kSolving:
      return "solving";
  }
  return "unknown";
}

Mission::Mission(const MissionConfig& config)
    : config_(config),
      pallet_(config.pallet_filter),
      bed_(config.bed_filter),
      batch_(config.batch),
      tracker_(config.tracker),
      observations_(std::make_unique<
                    std::array<estimation::MountObservation, kMaxCalibrationObservations>>()) {
  if (config_.controller == Controller::kMpc) {
    steering_ = std::make_unique<control::MpcSteering>(config_.steering, config_.mpc);
  } else {
    steering_ = std::make_unique<control::SteeringLaw>(config_.steering, config_.law);
    fine_ = std::make_unique<control::SteeringLaw>(config_.fine_steering, config_.fine_law);
  }
  status_.controller = steering_->name();
}

bool Mission::running() const {
  return status_.state != State::kIdle && status_.state != State::kDone &&
         status_.state != State::kFailed && status_.state != State::kAborted;
}

bool Mission::start(const Directive& directive, double /*now_s*/) {
  if (running() || pending_start_) return false;
  pending_ = directive;
  pending_start_ = true;
  return true;
}

void Mission::abort(double now_s) {
  pending_start_ = false;
  if (!running()) return;
  status_.failed_in = status_.state;
  status_.failure = "aborted by the operator";
  enter(State::kAborted, now_s);
}

void Mission::set_carried(double face_offset_m, double depth_m, double deck_bottom_m) {
  carried_face_offset_m_ = face_offset_m;
  carried_depth_m_ = depth_m;
  carried_deck_bottom_m_ = deck_bottom_m;
}

void Mission::enter(State state, double now_s, Phase phase) {
  status_.state = state;
  status_.phase = phase;
  status_.state_since_s = now_s;
  phase_since_s_ = now_s;
}

void Mission::fail(const char* reason, double now_s) {
  status_.failure = reason;
  status_.failed_in = status_.state;
  enter(State::kFailed, now_s);
}

const PalletDepth& Mission::depth_of(const char* type) const {
  for (const PalletDepth& d : config_.depths) {
    if (type != nullptr && std::strcmp(d.type, type) == 0) return d;
  }
  return config_.depths.back();
}

double Mission::support_height() const {
  if (status_.directive.support == Support::kGround) return 0.0;
  if (pallet_support_m_) return *pallet_support_m_;
  return bed_.initialised() ? bed_.height_m() : config_.bed_prior.nominal_height_m;
}

control::ReferenceLine Mission::target_line() const {
  if (status_.directive.action == Action::kPlace) return place_line_;
  return {pallet_.slot_line()};
}

double Mission::tips_to_face(const geometry::Pose2& vehicle) const {
  const geometry::Pose2 tips = geometry::ahead(vehicle, config_.tine_length_m);
  return -geometry::inverse_transform(target_line().origin, {tips.x_m, tips.y_m}).x_m;
}

void Mission::stand(MissionOutputs& out) const {
  out.setpoint.motion = false;
  out.setpoint.speed_mps = 0.0;
  out.setpoint.steer_rad = steer_cmd_;
}

double Mission::mast_to(const MissionInputs& in, double target_m, MissionOutputs& out) const {
  const double error = target_m - in.mast.height_m;
  out.setpoint.lift_mps = std::abs(error) <= 0.5 * config_.mast_tolerance_m
                              ? 0.0
                              : clamp_abs(config_.mast_gain_per_s * error, config_.max_lift_mps);
  return error;
}

double Mission::follow_line(const MissionInputs& in, const control::ReferenceLine& line,
                            double speed, MissionOutputs& out, bool fine) {
  const geometry::Pose2 axle = geometry::ahead(in.vehicle, -config_.heel_offset_m);
  // The fine law when asked for (and configured); the switch starts it from the wheel's angle.
  const bool use_fine = fine && fine_ != nullptr;
  if (use_fine != fine_active_) {
    (use_fine ? *fine_ : *steering_).reset(in.steer_rad);
    fine_active_ = use_fine;
  }
  control::SteeringController& controller = use_fine ? *fine_ : *steering_;
  const double lead = use_fine ? config_.fine_steering.lead_m : config_.steering.lead_m;
  const control::LineTracking e = control::track_error(axle, lead, line);
  const double dt = have_last_ ? std::max(in.now_s - last_now_s_, 0.0) : 0.01;
  // The controller runs on the measured speed; standing still there is nothing to steer.
  const double v = std::max(std::abs(in.speed_mps), 0.05) * (speed < 0.0 ? -1.0 : 1.0);
  steer_cmd_ = controller.steer(e, v, in.steer_rad, dt);
  out.setpoint.motion = true;
  out.setpoint.speed_mps = speed;
  out.setpoint.steer_rad = steer_cmd_;
  status_.cross_track_m = e.lateral_m;
  status_.heading_error_rad = e.heading_rad;
  return e.lateral_m;
}

bool Mission::to_voi(const MissionInputs& in, double stop_at_m, MissionOutputs& out) {
  const geometry::Point2 voi = status_.directive.voi;
  const double left = std::hypot(voi.x_m - in.vehicle.x_m, voi.y_m - in.vehicle.y_m) - stop_at_m;
  const double v =
      std::min(config_.approach_speed_mps,
               stopping_speed(left, config_.stop_decel_mps2, 0.05, config_.stop_tolerance_m));
  if (v == 0.0) {
    stand(out);
    return in.standing;
  }
  (void)follow_line(in, voi_line_, v, out);
  return false;
}

void Mission::start_to_voi(const MissionInputs& in) {
  voi_line_ = {{in.vehicle.x_m, in.vehicle.y_m,
                std::atan2(aim_.y_m - in.vehicle.y_m, aim_.x_m - in.vehicle.x_m)}};
}

bool Mission::voi_out_of_view(const MissionInputs& in) const {
  const geometry::Point2 voi = status_.directive.voi;
  const double distance = std::hypot(voi.x_m - in.vehicle.x_m, voi.y_m - in.vehicle.y_m);
  if (distance > config_.voi_scan_range_m) return true;
  // A bed must lie across both vertical planes: the truck has to face it.
  const double bearing = geometry::wrap_angle(
      std::atan2(voi.y_m - in.vehicle.y_m, voi.x_m - in.vehicle.x_m) - in.vehicle.yaw_rad);
  return status_.directive.support == Support::kTruck && std::abs(bearing) > 0.12 &&
         distance > config_.voi_approach_to_m + 0.5;
}

void Mission::request_plan(const MissionInputs& in, const control::ReferenceLine& line,
                           double goal_along_axle_m, MissionOutputs& out) {
  control::ApproachRequest& r = out.plan_request;
  r.id = ++plan_id_;
  r.start_axle = geometry::ahead(in.vehicle, -config_.heel_offset_m);
  r.line = line;
  r.pre_insertion_along_m = goal_along_axle_m;
  r.geometry = config_.steering;
  r.gains = config_.law;
  r.check_speed_mps = config_.approach_speed_mps;
  r.turning_radius_m = config_.turning_radius_m;
  r.allow_direct = config_.allow_direct;
  out.plan_requested = true;
  ++status_.plans;
}

void Mission::update_estimates(const MissionInputs& in) {
  const double dt = have_last_ ? in.now_s - last_now_s_ : 0.0;
  if (have_last_) {
    travelled_m_ +=
        std::hypot(in.vehicle.x_m - last_vehicle_.x_m, in.vehicle.y_m - last_vehicle_.y_m);
    pallet_.predict(last_vehicle_, in.vehicle, dt);
    bed_.predict(
        std::hypot(in.vehicle.x_m - last_vehicle_.x_m, in.vehicle.y_m - last_vehicle_.y_m));
  }
  const bool tracking = status_.directive.action != Action::kPlace &&
                        (status_.state == State::kApproach || status_.state == State::kAlign ||
                         status_.state == State::kInsert || status_.state == State::kCalibrate);
  const bool collecting = status_.state == State::kCalibrate && status_.phase == Phase::kScript;
  for (const PalletObservation& o : in.pallets) {
    if (!o.site.detected) continue;
    if (status_.state == State::kScan ||
        (status_.state == State::kAlign && status_.phase == Phase::kFineSweep)) {
      (void)batch_.add(o.z_m, o.site);
    }
    if (collecting && observation_count_ < kMaxCalibrationObservations) {
      (*observations_)[observation_count_++] = {o.capture_s, o.vehicle, o.mast, o.in_sensor};
      status_.calibration_observations = observation_count_;
    }
    if (tracking && pallet_.initialised()) {
      estimation::PalletMeasurement m;
      m.stamp_s = o.capture_s;
      m.face = {o.site.x_m, o.site.y_m, o.site.yaw_rad};
      m.left_center_m = o.site.left.center_m;
      m.right_center_m = o.site.right.center_m;
      m.range_m = o.range_m;
      const estimation::PalletUpdate u = pallet_.update(m);
      if (u == estimation::PalletUpdate::kAccepted ||
          u == estimation::PalletUpdate::kReinitialised) {
        last_pallet_seen_s_ = in.now_s;
      }
    }
  }
  for (const estimation::BedMeasurement& b : in.beds) {
    if (bed_.initialised()) (void)bed_.update(b);
  }
}

MissionOutputs Mission::step(const MissionInputs& in) {
  MissionOutputs out;
  out.setpoint.tilt_rad = 0.0;  // the tines level throughout
  out.setpoint.mode = control::JogMode::kTravel;
  stand(out);
  if (pending_start_) {
    pending_start_ = false;
    status_.directive = pending_;
    status_.failure = "";
    ++status_.missions;
    ++generation_;
    batch_.clear();
    pallet_.reset();
    bed_.reset();
    status_.align_attempts = 0;
    status_.bed_restarts = 0;
    bed_accepted_seen_ = 0;
    last_bed_accept_s_ = in.now_s;
    status_.manoeuvre_cusps = 0;
    status_.plans = 0;
    status_.pallet_type = "";
    status_.scan_attempts = 0;
    want_yaw_ = false;
    approached_voi_ = false;
    reaimed_ = false;
    aim_ = pending_.voi;
    rescanned_nearer_ = false;
    swept_low_ = false;
    early_align_ = false;
    early_aligned_ = false;
    pallet_support_m_.reset();
    path_owner_ = nullptr;
    steering_->reset(in.steer_rad);
    steer_cmd_ = in.steer_rad;
    last_pallet_seen_s_ = in.now_s;
    if (pending_.support == Support::kTruck) {
      bed_.initialise_from_voi(pending_.voi, in.vehicle, config_.bed_prior);
    }
    observation_count_ = 0;
    status_.calibration_observations = 0;
    script_step_ = 0;
    if (pending_.action != Action::kPlace) {
      if (pending_.action == Action::kPickup) status_.carrying = false;
      enter(State::kScan, in.now_s, Phase::kWaitStill);
    } else {
      enter(State::kPlace, in.now_s,
            pending_.support == Support::kTruck ? Phase::kBedSearch : Phase::kPlanning);
    }
  }
  if (running()) {
    update_estimates(in);
    if (!in.safety_normal) {
      fail("safety stop", in.now_s);
    } else {
      switch (status_.state) {
        case State::kScan:
          step_scan(in, out);
          break;
        case State::kApproach:
          step_approach(in, out);
          break;
        case State::kAlign:
          step_align(in, out);
          break;
        case State::kInsert:
          step_insert(in, out);
          break;
        case State::kLift:
          step_lift(in, out);
          break;
        case State::kBackOut:
          step_back_out(in, out);
          break;
        case State::kPlace:
          step_place(in, out);
          break;
        case State::kLower:
          step_lower(in, out);
          break;
        case State::kCalibrate:
          step_calibrate(in, out);
          break;
        default:
          break;
      }
    }
  }
  if (!running()) {
    // Failed, aborted or done: a controlled stop with the tines kept still.
    stand(out);
    out.setpoint.lift_mps = 0.0;
  }
  out.active = running();
  out.heartbeat_s = out.active ? in.now_s : -1.0;

  // What perception should look for.
  perception::PerceptionRequest& p = out.perception;
  p.generation = generation_;
  p.vehicle = in.vehicle;
  p.mast = in.mast;
  const bool pickup = status_.directive.action != Action::kPlace;  // a calibration too
  const bool close =
      pallet_.initialised() &&
      tips_to_face(in.vehicle) + config_.tine_lidar_behind_tips_m < config_.min_detection_range_m;
  p.pallet = out.active && pickup && !close &&
             (status_.state == State::kScan || status_.state == State::kApproach ||
              status_.state == State::kAlign || status_.state == State::kInsert ||
              status_.state == State::kCalibrate);
  if (pallet_.initialised()) {
    // Tracking: around the estimate, and only faces turned like it.
    p.voi_site = {pallet_.face().x_m, pallet_.face().y_m};
    p.voi_radius_m = config_.track_voi_radius_m;
    p.has_yaw = true;
    p.yaw_site_rad = pallet_.face().yaw_rad;
  } else {
    p.voi_site = status_.directive.voi;
    p.voi_radius_m = status_.directive.voi_radius_m;
    p.has_yaw = want_yaw_;
    p.yaw_site_rad = want_yaw_rad_;
  }
  p.truck = out.active && status_.directive.support == Support::kTruck && bed_.initialised() &&
            status_.state != State::kLift && status_.state != State::kLower;
  if (p.truck) {
    // The bed as the filter expects it, in the vehicle frame, with windows of about 3 sigma.
    const estimation::BedMatrix& c = bed_.covariance();
    const double h_window = std::max(0.08, 3.0 * std::sqrt(c(0, 0)));
    p.bed_prior.height_min_m = bed_.height_m() - h_window;
    p.bed_prior.height_max_m = bed_.height_m() + h_window;
    // The detector measures the edge where it crosses the truck's own axis (the midpoint of the
    // two planes' points), not square to the edge: the same here.
    const double facing = std::cos(bed_.yaw_rad() - in.vehicle.yaw_rad);
    const double edge = -bed_.depth_of({in.vehicle.x_m, in.vehicle.y_m}) / std::max(facing, 0.2);
    // Until a pair has fixed the line, the edge distance along the truck's view depends on the
    // prior's loose heading (and one-sided points have narrowed only its distance): the prior's
    // own window then.
    double d_window = std::max(0.3, 3.0 * std::sqrt(c(1, 1)));
    if (!bed_.line_fixed()) d_window = std::max(d_window, 3.0 * config_.bed_prior.sigma_edge_m);
    p.bed_prior.distance_min_m = std::max(0.05, edge - d_window);
    p.bed_prior.distance_max_m = edge + d_window;
    p.bed_prior.yaw_rad = geometry::wrap_angle(bed_.yaw_rad() - in.vehicle.yaw_rad);
    // Never narrower than the filter's own pair guard: the filter must see the pairs that tell it
    // its line is the wrong one.
    p.bed_prior.yaw_tolerance_rad =
        std::max(3.0 * std::sqrt(c(2, 2)), bed_.config().max_pair_yaw_change_rad);
  }

  // Status.
  status_.pallet_estimate = pallet_.initialised();
  if (pallet_.initialised()) {
    status_.pallet = pallet_.face();
    status_.slot_line = pallet_.slot_line();
    status_.pallet_lateral_sigma_m = pallet_.lateral_sigma_m();
    status_.pallet_yaw_sigma_rad = pallet_.yaw_sigma_rad();
  }
  status_.pallet_accepted = pallet_.accepted();
  status_.pallet_rejected = pallet_.rejected();
  status_.pallet_reinitialised = pallet_.reinitialisations();
  status_.bed_estimate = bed_.detected();
  status_.bed_height_m = bed_.height_m();
  status_.bed_yaw_rad = bed_.yaw_rad();
  status_.bed_edge_m = bed_.state()(1);
  status_.bed_height_sigma_m = std::sqrt(bed_.covariance()(0, 0));
  status_.bed_accepted = bed_.accepted();
  status_.bed_rejected = bed_.rejected();
  status_.tine_target_m = tine_target_m_;
  if (pallet_.initialised() || status_.directive.action == Action::kPlace) {
    status_.tips_to_face_m = tips_to_face(in.vehicle);
  }

  last_vehicle_ = in.vehicle;
  last_now_s_ = in.now_s;
  have_last_ = true;
  return out;
}

// ---- Pick-up ---------------------------------------------------------------------------------

void Mission::step_scan(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  if (state_age(in.now_s) > c.scan_timeout_s) {
    fail(status_.directive.support == Support::kTruck && !bed_.detected() ? "truck bed not detected"
                                                                          : "scan timeout",
         in.now_s);
    return;
  }
  switch (status_.phase) {
    case Phase::kWaitStill:
      if (in.standing) {
        // A VOI far away is scanned from nearer: the pallet's few returns at 8-10 m do not make
        // a detection often enough (docs/perception.md). A bed off to the side is faced first.
        if (voi_out_of_view(in) && !approached_voi_) {
          approached_voi_ = true;
          start_to_voi(in);
          to_voi_stop_m_ = c.voi_approach_to_m;
          enter(State::kApproach, in.now_s, Phase::kToVoi);
          return;
        }
        status_.phase =
            status_.directive.support == Support::kTruck ? Phase::kBedSearch : Phase::kMastToStart;
        phase_since_s_ = in.now_s;
      }
      break;
    case Phase::kBedSearch:
      // The vertical LIDARs find the bed; the tines wait low. Not seen: nearer, facing the VOI.
      restart_bed_if_stuck(in);
      if (bed_.accepted() >= 10 && std::sqrt(bed_.covariance()(0, 0)) < 0.01) {
        status_.phase = Phase::kMastToStart;
        phase_since_s_ = in.now_s;
      } else if (!approached_voi_ && in.now_s - phase_since_s_ > c.bed_search_s) {
        approached_voi_ = true;
        start_to_voi(in);
        to_voi_stop_m_ = c.voi_approach_to_m;
        enter(State::kApproach, in.now_s, Phase::kToVoi);
      }
      break;
    case Phase::kMastToStart: {
      const double support = support_height();
      const double lowest = swept_low_ ? std::min(support, c.lowest_bed_m) : support;
      sweep_from_m_ =
          std::max(lowest - c.sweep_below_m + c.scan_plane_below_tine_top_m, c.tine_thickness_m);
      sweep_to_m_ = support + c.sweep_above_m + c.scan_plane_below_tine_top_m;
      if (std::abs(mast_to(in, sweep_from_m_, out)) <= c.mast_tolerance_m) {
        batch_.clear();
        status_.phase = Phase::kSweep;
        phase_since_s_ = in.now_s;
      }
      break;
    }
    case Phase::kSweep: {
      out.setpoint.lift_mps = c.sweep_speed_mps;
      if (in.mast.height_m < sweep_to_m_) break;
      out.setpoint.lift_mps = 0.0;
      const perception::BatchResult r = batch_.evaluate();
      status_.batch_used = r.used;
      if (!r.detected) {
        // On a bed: once more from the lowest bed (the estimate may be the top of the load).
        if (status_.directive.support == Support::kTruck && !swept_low_ &&
            support_height() > c.lowest_bed_m + c.support_contradiction_m) {
          swept_low_ = true;
          status_.phase = Phase::kMastToStart;
          phase_since_s_ = in.now_s;
          return;
        }
        // Far away a face gives few returns (a 35 mm stringer one ray at 8 m): once more, nearer.
        const geometry::Point2 voi = status_.directive.voi;
        const double distance = std::hypot(voi.x_m - in.vehicle.x_m, voi.y_m - in.vehicle.y_m);
        if (!rescanned_nearer_ && distance > c.rescan_from_m + 0.5) {
          rescanned_nearer_ = true;
          start_to_voi(in);
          enter(State::kApproach, in.now_s, Phase::kToVoi);
          to_voi_stop_m_ = c.rescan_from_m;
          return;
        }
        fail("pallet not detected", in.now_s);
        return;
      }
      ++status_.scan_attempts;
      const bool calibrating = status_.directive.action == Action::kCalibrate;
      if (!calibrating && !tines_fit(r.mean, c.tine_spread_m, c.tine_width_m, 0.01)) {
        if (status_.scan_attempts > c.other_face_attempts) {
          fail("pallet face does not fit the tines", in.now_s);
          return;
        }
        // The face at right angles that the sensor can see: its direction into the pallet points
        // away from the truck.
        const double bearing = std::atan2(r.mean.y_m - in.vehicle.y_m, r.mean.x_m - in.vehicle.x_m);
        const double a = geometry::wrap_angle(r.mean.yaw_rad + 0.5 * M_PI);
        want_yaw_rad_ = std::cos(a - bearing) > 0.0 ? a : geometry::wrap_angle(a + M_PI);
        want_yaw_ = true;
        status_.phase = Phase::kMastToStart;
        phase_since_s_ = in.now_s;
        return;
      }
      // The filter starts from the batch mean; its covariance at least what a few centimetres
      // and a degree of systematic error (mounting, a sloped support) are worth.
      estimation::PalletMeasurement m;
      m.stamp_s = in.now_s;
      m.face = {r.mean.x_m, r.mean.y_m, r.mean.yaw_rad};
      m.left_center_m = r.mean.left.center_m;
      m.right_center_m = r.mean.right.center_m;
      m.range_m = std::hypot(r.mean.x_m - in.vehicle.x_m, r.mean.y_m - in.vehicle.y_m);
      estimation::PalletMatrix p = pallet_.measurement_covariance(m);
      p.topLeftCorner<3, 3>() += r.covariance;
      p(0, 0) += 0.02 * 0.02;
      p(1, 1) += 0.02 * 0.02;
      p(2, 2) += 0.01 * 0.01;
      pallet_.initialise(m, p);
      last_pallet_seen_s_ = in.now_s;
      const PalletDepth& d = depth_of(r.mean.classification.type);
      const double under_pallet_m = r.slot_top_m - d.deck_bottom_m;  // what its slot band says
      if (status_.directive.support == Support::kTruck &&
          under_pallet_m < support_height() - c.support_contradiction_m) {
        pallet_support_m_ = under_pallet_m;
      }
      status_.pallet_type = d.type;
      pallet_depth_m_ = d.depth_m;
      deck_bottom_m_ = d.deck_bottom_m;
      slot_width_m_ = std::min(r.mean.left.width_m, r.mean.right.width_m);
      // The slot band in the scan plane, above the support; the tine's mid-thickness (where the
      // plane is) goes to its middle.
      const double support = support_height();
      slot_bottom_m_ = r.slot_bottom_m - support;
      slot_top_m_ = r.slot_top_m - support;
      status_.batch_slot_bottom_m = slot_bottom_m_;
      status_.batch_slot_top_m = slot_top_m_;
      tine_target_m_ =
          support + 0.5 * (slot_bottom_m_ + slot_top_m_) + c.scan_plane_below_tine_top_m;
      enter(State::kApproach, in.now_s, Phase::kPlanning);
      const double stop_gap = calibrating ? c.calib_far_m : c.pre_insertion_gap_m;
      request_plan(in, target_line(),
                   -(stop_gap + c.tine_length_m + c.heel_offset_m + c.manoeuvre_extra_m), out);
      // A start already near: the law must be on the line by the stop, a metre before it.
      out.plan_request.converged_by_along_m = -(stop_gap + 1.0 + c.tine_length_m + c.heel_offset_m);
      break;
    }
    default:
      break;
  }
}

void Mission::step_approach(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  if (state_age(in.now_s) > c.approach_timeout_s) {
    fail("approach timeout", in.now_s);
    return;
  }
  out.setpoint.mode = control::JogMode::kApproach;
  const bool tines_set = status_.phase == Phase::kToVoi ||
                         std::abs(mast_to(in, tine_target_m_, out)) <= c.mast_drive_tolerance_m;
  if (!tines_set && (status_.phase == Phase::kManoeuvre || status_.phase == Phase::kLaw)) {
    // Standing while the tines get there; the pallet, out of the scan plane meanwhile, is not lost.
    stand(out);
    last_pallet_seen_s_ = in.now_s;
    return;
  }
  switch (status_.phase) {
    case Phase::kToVoi:
      if (to_voi(in, to_voi_stop_m_, out)) enter(State::kScan, in.now_s, Phase::kWaitStill);
      break;
    case Phase::kPlanning:
      if (in.plan != nullptr && in.plan->id == plan_id_) {
        if (in.plan->kind == control::ApproachKind::kFailed) {
          fail(in.plan->reason, in.now_s);
          return;
        }
        if (in.plan->kind == control::ApproachKind::kManoeuvre) {
          path_owner_ = in.plan;
          tracker_.start(in.plan->path);
          status_.manoeuvre_cusps = in.plan->path.cusps;
          status_.phase = Phase::kManoeuvre;
        } else {
          steering_->reset(in.steer_rad);
          status_.phase = Phase::kLaw;
        }
        phase_since_s_ = in.now_s;
      } else if (in.now_s - phase_since_s_ > c.plan_timeout_s) {
        fail("planner did not answer", in.now_s);
      }
      break;
    case Phase::kManoeuvre: {
      const geometry::Pose2 axle = geometry::ahead(in.vehicle, -c.heel_offset_m);
      const double dt = std::max(in.now_s - last_now_s_, 0.0);
      const control::TrackerCommand t = tracker_.step(axle, in.speed_mps, in.steer_rad, dt);
      status_.cross_track_m = t.cross_track_m;
      if (t.done) {
        steering_->reset(in.steer_rad);
        status_.phase = Phase::kLaw;
        phase_since_s_ = in.now_s;
        break;
      }
      steer_cmd_ = t.steer_rad;
      out.setpoint.motion = true;
      out.setpoint.speed_mps = t.speed_mps;
      out.setpoint.steer_rad = t.steer_rad;
      break;
    }
    case Phase::kLaw: {
      const double d = tips_to_face(in.vehicle);
      if (early_align_) {
        stand(out);
        if (in.standing) enter(State::kAlign, in.now_s, Phase::kWaitStill);
        return;
      }
      if (in.now_s - last_pallet_seen_s_ > c.pallet_lost_s) {
        if (!early_aligned_ && d < c.early_align_within_m) {
          early_align_ = true;
          early_aligned_ = true;
          stand(out);
          return;
        }
        fail("pallet lost", in.now_s);
        return;
      }
      double v = c.approach_speed_mps;
      if (d < c.slow_down_from_m) {
        const double t = std::clamp(
            (d - c.insertion_speed_at_m) / (c.slow_down_from_m - c.insertion_speed_at_m), 0.0, 1.0);
        v = c.insertion_speed_mps + t * (c.approach_speed_mps - c.insertion_speed_mps);
      }
      const bool calibrating = status_.directive.action == Action::kCalibrate;
      v = std::min(v, stopping_speed(d - (calibrating ? c.calib_far_m : c.pre_insertion_gap_m),
                                     c.stop_decel_mps2, 0.03, c.stop_tolerance_m));
      if (v == 0.0) {
        stand(out);
        if (in.standing) {
          if (calibrating) {
            script_step_ = 0;
            step_start_ = in.vehicle;
            travelled_at_step_m_ = travelled_m_;
            enter(State::kCalibrate, in.now_s, Phase::kScript);
          } else {
            enter(State::kAlign, in.now_s, Phase::kWaitStill);
          }
        }
        return;
      }
      (void)follow_line(in, target_line(), v, out, d < c.fine_from_m);
      break;
    }
    default:
      break;
  }
}

void Mission::step_align(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  out.setpoint.mode = control::JogMode::kInsertion;
  if (state_age(in.now_s) > c.align_timeout_s) {
    fail("could not align", in.now_s);
    return;
  }
  switch (status_.phase) {
    case Phase::kWaitStill:
      if (in.standing) {
        // The whole slot band again, from close by.
        const double support = support_height();
        batch_.clear();
        sweep_from_m_ =
            std::max(support - c.sweep_below_m + c.scan_plane_below_tine_top_m, c.tine_thickness_m);
        sweep_to_m_ = support + c.sweep_above_m + c.scan_plane_below_tine_top_m;
        status_.phase = Phase::kMastToStart;
        phase_since_s_ = in.now_s;
      }
      break;
    case Phase::kMastToStart:
      if (std::abs(mast_to(in, sweep_from_m_, out)) <= c.mast_tolerance_m) {
        status_.phase = Phase::kFineSweep;
        phase_since_s_ = in.now_s;
      }
      break;
    case Phase::kFineSweep: {
      out.setpoint.lift_mps = c.sweep_speed_mps;
      if (in.mast.height_m < sweep_to_m_) break;
      out.setpoint.lift_mps = 0.0;
      // From close by, the slot band is measured again: the tine LIDAR's pitch error moves the
      // far scan's heights by range x angle (26 mm at 5 m for 0.3 deg).
      const perception::BatchResult r = batch_.evaluate();
      const double support = support_height();
      // Sent here because the pallet was lost: without it in the sweep, nothing is left to trust.
      if (!r.detected && early_align_) {
        fail("pallet lost", in.now_s);
        return;
      }
      early_align_ = false;
      if (r.detected) {
        slot_bottom_m_ = r.slot_bottom_m - support;
        slot_top_m_ = r.slot_top_m - support;
        status_.batch_slot_bottom_m = slot_bottom_m_;
        status_.batch_slot_top_m = slot_top_m_;
        tine_target_m_ =
            support + 0.5 * (slot_bottom_m_ + slot_top_m_) + c.scan_plane_below_tine_top_m;
      }
      status_.phase = Phase::kNone;
      phase_since_s_ = in.now_s;
      break;
    }
    case Phase::kNone: {
      if (std::abs(mast_to(in, tine_target_m_, out)) > c.mast_tolerance_m) break;
      // The tolerances of the tine tips against the target line, and what the filter knows.
      const geometry::Pose2 axle = geometry::ahead(in.vehicle, -c.heel_offset_m);
      const control::LineTracking e =
          control::track_error(axle, c.heel_offset_m + c.tine_length_m, target_line());
      status_.cross_track_m = e.lateral_m;
      status_.heading_error_rad = e.heading_rad;
      // How deep the tines may go: their length less the heel's clearance, and on a truck not
      // past the bed's edge with the carriage.
      insertion_limit_m_ = c.tine_length_m - c.heel_clearance_m;
      if (status_.directive.support == Support::kTruck && bed_.initialised()) {
        const geometry::Pose2 o = target_line().origin;
        const double n_dir = std::cos(bed_.yaw_rad() - o.yaw_rad);
        if (std::abs(n_dir) > 0.1) {
          const double edge_along = -bed_.depth_of({o.x_m, o.y_m}) / n_dir;
          insertion_limit_m_ =
              std::min(insertion_limit_m_, edge_along - c.bed_edge_clearance_m + c.tine_length_m);
        }
      }
      if (insertion_limit_m_ < c.min_insertion_share * pallet_depth_m_) {
        fail("pallet too far from the bed edge", in.now_s);
        return;
      }
      const bool aligned = std::abs(e.lateral_m) <= c.align_lateral_m &&
                           std::abs(e.heading_rad) <= c.align_heading_rad &&
                           pallet_.lateral_sigma_m() <= c.align_sigma_m;
      if (aligned) {
        enter(State::kInsert, in.now_s);
        return;
      }
      if (++status_.align_attempts > c.align_retries) {
        fail("could not align", in.now_s);
        return;
      }
      // Back onto the line, not straight back: a manoeuvre (reversing) to retreat_m behind the
      // pre-insertion pose, planned from the estimate as it is now, then the law again. Straight
      // back kept the heading error, and the law's 1.5 m only halved it per try (a wide start's
      // approach came in 2.5 deg off and failed its three tries).
      enter(State::kApproach, in.now_s, Phase::kPlanning);
      request_plan(in, target_line(),
                   -(c.pre_insertion_gap_m + c.retreat_m + c.tine_length_m + c.heel_offset_m), out);
      out.plan_request.allow_direct = false;
      out.plan_request.converged_by_along_m = 0.0;
      break;
    }
    default:
      break;
  }
}

void Mission::step_insert(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  out.setpoint.mode = control::JogMode::kInsertion;
  if (state_age(in.now_s) > c.insert_timeout_s) {
    fail("insertion timeout", in.now_s);
    return;
  }
  (void)mast_to(in, tine_target_m_, out);
  const double past = -tips_to_face(in.vehicle);  // tips past the face
  const double v = std::min(
      c.insertion_speed_mps,
      stopping_speed(insertion_limit_m_ - past, c.stop_decel_mps2, 0.02, c.stop_tolerance_m));
  if (v == 0.0) {
    stand(out);
    if (in.standing) {
      carried_face_offset_m_ = c.tine_length_m - past;
      carried_depth_m_ = pallet_depth_m_;
      carried_deck_bottom_m_ = deck_bottom_m_;
      carried_slot_centre_m_ = tine_target_m_ - support_height() - 0.5 * c.tine_thickness_m;
      enter(State::kLift, in.now_s);
    }
    return;
  }
  const double lateral = follow_line(in, target_line(), v, out, true);
  // Before the tips enter, a tine must stay clear of the blocks beside its slot.
  const double clearance = 0.5 * (slot_width_m_ - c.tine_width_m) - c.slot_margin_m;
  if (past < 0.0 && std::abs(lateral) > clearance) {
    stand(out);
    fail("insertion out of tolerance", in.now_s);
  }
}

void Mission::step_lift(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  out.setpoint.mode = control::JogMode::kInsertion;
  if (state_age(in.now_s) > c.lift_timeout_s) {
    fail("lift timeout", in.now_s);
    return;
  }
  const double target = support_height() + carried_deck_bottom_m_ + c.lift_clearance_m;
  if (std::abs(mast_to(in, target, out)) <= c.mast_tolerance_m) {
    status_.carrying = true;
    back_out_from_along_m_ = tips_to_face(in.vehicle);
    enter(State::kBackOut, in.now_s);
  }
}

void Mission::step_back_out(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  // Out of a pallet just set down, or a lifted one low on the ground: the approach's limits. A
  // raised load (from a bed) creeps at the insertion's.
  const bool raised_load =
      status_.directive.action == Action::kPickup && status_.directive.support == Support::kTruck;
  out.setpoint.mode = raised_load ? control::JogMode::kInsertion : control::JogMode::kApproach;
  if (state_age(in.now_s) > c.back_out_timeout_s) {
    fail("back-out timeout", in.now_s);
    return;
  }
  // Picked: back out until the pallet is clear of where it stood (from a bed: its far end clear of
  // the edge). Placed: until the tips are out of the pallet and clear of it.
  const bool placed = status_.directive.action == Action::kPlace;
  const bool truck = status_.directive.support == Support::kTruck;
  double needed = c.back_out_m;
  if (placed) {
    needed = c.tine_length_m + 0.3;
  } else if (truck) {
    needed = c.tine_length_m + 0.1;  // the tips off the bed before the tines come down
  }
  const double moved = tips_to_face(in.vehicle) - back_out_from_along_m_;
  const double left = needed - moved;
  // Empty tines, or a load low: the approach speed; a raised load creeps.
  const double cruise = raised_load ? c.back_out_speed_mps : c.approach_speed_mps;
  const double v =
      std::min(cruise, stopping_speed(left, c.stop_decel_mps2, 0.03, c.stop_tolerance_m));
  if (v == 0.0) {
    stand(out);
    if (in.standing) enter(State::kLower, in.now_s, Phase::kLowerToTravel);
    return;
  }
  out.setpoint.motion = true;
  out.setpoint.speed_mps = -v;
  out.setpoint.steer_rad = 0.0;
  steer_cmd_ = 0.0;
}

void Mission::step_lower(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  out.setpoint.mode = control::JogMode::kInsertion;
  if (state_age(in.now_s) > c.lower_timeout_s) {
    fail("lower timeout", in.now_s);
    return;
  }
  if (status_.phase == Phase::kLowerToTravel) {
    // Carrying: the pallet's bottom at travel height; empty: the tines there.
    const double target =
        status_.carrying ? c.travel_height_m + carried_deck_bottom_m_ : c.travel_height_m;
    if (std::abs(mast_to(in, target, out)) <= c.mast_tolerance_m) enter(State::kDone, in.now_s);
    return;
  }
  // Setting down: the tines back to where they were in the slot when it was picked.
  const double target = support_height() + carried_slot_centre_m_ + 0.5 * c.tine_thickness_m;
  if (std::abs(mast_to(in, target, out)) <= c.mast_tolerance_m) {
    status_.carrying = false;
    back_out_from_along_m_ = tips_to_face(in.vehicle);
    enter(State::kBackOut, in.now_s);
  }
}

// ---- Place ------------------------------------------------------------------------------------

void Mission::step_place(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  if (state_age(in.now_s) > c.place_timeout_s) {
    fail(status_.phase == Phase::kBedSearch ? "truck bed not detected" : "place timeout", in.now_s);
    return;
  }
  const bool truck = status_.directive.support == Support::kTruck;
  const double pallet_centre = carried_face_offset_m_ + 0.5 * carried_depth_m_;
  switch (status_.phase) {
    case Phase::kToVoi:
      out.setpoint.mode = control::JogMode::kApproach;
      if (to_voi(in, to_voi_stop_m_, out)) {
        status_.phase = Phase::kBedSearch;
        phase_since_s_ = in.now_s;
      }
      break;
    case Phase::kBedSearch: {
      stand(out);
      if (in.load_kg >= 0.0 && in.load_kg < 20.0) {
        fail("no pallet on the tines", in.now_s);
        return;
      }
      if (in.standing && !approached_voi_ &&
          (voi_out_of_view(in) || in.now_s - phase_since_s_ > c.bed_search_s)) {
        approached_voi_ = true;
        aim_ =
            away_from_corners(status_.directive.voi,
                              status_.directive.voi_radius_m - c.voi_inside_margin_m, in.vehicle);
        start_to_voi(in);
        to_voi_stop_m_ = c.voi_approach_to_m;
        status_.phase = Phase::kToVoi;
        phase_since_s_ = in.now_s;
        break;
      }
      restart_bed_if_stuck(in);
      // The line fixed by both planes, its distance and heading known: then the place is planned.
      if (!bed_.line_fixed() || bed_.accepted() < 10 || std::sqrt(bed_.covariance()(1, 1)) > 0.02 ||
          std::sqrt(bed_.covariance()(2, 2)) > c.bed_max_yaw_sigma_rad) {
        // Standing there, a plane past a corner sees the bed's side until the truck turns: once,
        // towards the VOI moved away from that corner.
        const double voi_distance = std::hypot(status_.directive.voi.x_m - in.vehicle.x_m,
                                               status_.directive.voi.y_m - in.vehicle.y_m);
        if (in.standing && approached_voi_ && !reaimed_ &&
            (bed_.corner(estimation::BedSide::kLeft) || bed_.corner(estimation::BedSide::kRight)) &&
            voi_distance - c.bed_reaim_m >= c.bed_reaim_nearest_m) {
          reaimed_ = true;
          aim_ =
              away_from_corners(status_.directive.voi,
                                status_.directive.voi_radius_m - c.voi_inside_margin_m, in.vehicle);
          start_to_voi(in);
          to_voi_stop_m_ = voi_distance - c.bed_reaim_m;
          status_.phase = Phase::kToVoi;
          phase_since_s_ = in.now_s;
          break;
        }
        // Faced from nearby and still not found: standing longer shows nothing new.
        if (approached_voi_ && in.now_s - phase_since_s_ > c.bed_search_timeout_s) {
          fail("truck bed not detected", in.now_s);
        }
        break;
      }
      // Square to the bed edge, as near the VOI's centre as the carriage may go: its heel stops
      // before the edge, so the pallet's near face is at the edge. Along the edge, both vertical
      // planes inside the corners found, as far as the pallet's centre stays inside the VOI.
      const geometry::Pose2 foot = bed_.edge_at(status_.directive.voi);
      const geometry::Pose2 unmoved =
          geometry::ahead(geometry::ahead(foot, -c.bed_edge_clearance_m), pallet_centre);
      const double off = std::hypot(unmoved.x_m - status_.directive.voi.x_m,
                                    unmoved.y_m - status_.directive.voi.y_m);
      const double room = status_.directive.voi_radius_m - c.voi_inside_margin_m;
      const geometry::Point2 moved = away_from_corners(
          {foot.x_m, foot.y_m}, std::sqrt(std::max(room * room - off * off, 0.0)));
      const geometry::Pose2 edge{moved.x_m, moved.y_m, foot.yaw_rad};
      const geometry::Pose2 heel = geometry::ahead(edge, -c.bed_edge_clearance_m);
      const geometry::Pose2 centre = geometry::ahead(heel, pallet_centre);
      if (std::hypot(centre.x_m - status_.directive.voi.x_m,
                     centre.y_m - status_.directive.voi.y_m) > status_.directive.voi_radius_m) {
        fail("place target out of reach", in.now_s);
        return;
      }
      place_line_ = {heel};
      status_.set_down_target = geometry::ahead(heel, carried_face_offset_m_);
      status_.phase = Phase::kPlanning;
      phase_since_s_ = in.now_s;
      request_plan(in, place_line_, -(c.heel_offset_m + pallet_centre + 2.0), out);
      break;
    }
    case Phase::kPlanning:
      if (!truck && status_.plans == 0) {
        stand(out);
        if (in.load_kg >= 0.0 && in.load_kg < 20.0) {
          fail("no pallet on the tines", in.now_s);
          return;
        }
        // On the ground: the pallet's centre on the VOI's, entered the way the truck faces it.
        const geometry::Point2 v = status_.directive.voi;
        const double yaw = std::atan2(v.y_m - in.vehicle.y_m, v.x_m - in.vehicle.x_m);
        const geometry::Pose2 heel = geometry::ahead({v.x_m, v.y_m, yaw}, -pallet_centre);
        place_line_ = {heel};
        status_.set_down_target = geometry::ahead(heel, carried_face_offset_m_);
        request_plan(in, place_line_, -(c.heel_offset_m + 2.0), out);
        break;
      }
      stand(out);
      if (in.plan != nullptr && in.plan->id == plan_id_) {
        if (in.plan->kind == control::ApproachKind::kFailed) {
          fail(in.plan->reason, in.now_s);
          return;
        }
        if (in.plan->kind == control::ApproachKind::kManoeuvre) {
          path_owner_ = in.plan;
          tracker_.start(in.plan->path);
          status_.manoeuvre_cusps = in.plan->path.cusps;
          status_.phase = Phase::kManoeuvre;
        } else {
          steering_->reset(in.steer_rad);
          status_.phase = Phase::kLaw;
        }
        phase_since_s_ = in.now_s;
      } else if (in.now_s - phase_since_s_ > c.plan_timeout_s) {
        fail("planner did not answer", in.now_s);
      }
      break;
    case Phase::kManoeuvre: {
      const geometry::Pose2 axle = geometry::ahead(in.vehicle, -c.heel_offset_m);
      const double dt = std::max(in.now_s - last_now_s_, 0.0);
      const control::TrackerCommand t = tracker_.step(axle, in.speed_mps, in.steer_rad, dt);
      status_.cross_track_m = t.cross_track_m;
      if (t.done) {
        steering_->reset(in.steer_rad);
        status_.phase = Phase::kLaw;
        phase_since_s_ = in.now_s;
        break;
      }
      steer_cmd_ = t.steer_rad;
      out.setpoint.motion = true;
      out.setpoint.speed_mps = t.speed_mps;
      out.setpoint.steer_rad = t.steer_rad;
      break;
    }
    case Phase::kLaw: {
      // The heel along the place line; for a bed, stop before the pallet reaches the edge and
      // lift it over.
      if (truck) keep_place_target_at_bed_edge();
      const double heel_along =
          geometry::inverse_transform(place_line_.origin, {in.vehicle.x_m, in.vehicle.y_m}).x_m;
      const double stop_at = truck ? -(pallet_centre + 0.5 * carried_depth_m_ + 0.4) : 0.0;
      const double v = std::min(
          truck ? c.approach_speed_mps : c.travel_speed_mps,
          stopping_speed(stop_at - heel_along, c.stop_decel_mps2, 0.03, c.stop_tolerance_m));
      if (v == 0.0) {
        stand(out);
        if (in.standing) {
          if (truck) {
            status_.phase = Phase::kMastToStart;
            phase_since_s_ = in.now_s;
          } else {
            back_out_from_along_m_ = 0.0;
            enter(State::kLower, in.now_s);
          }
        }
        return;
      }
      (void)follow_line(in, place_line_, v, out);
      break;
    }
    case Phase::kMastToStart: {
      stand(out);
      const double target = support_height() + c.set_down_clearance_m + carried_deck_bottom_m_;
      if (std::abs(mast_to(in, target, out)) <= c.mast_tolerance_m) {
        status_.phase = Phase::kDriveIn;
        phase_since_s_ = in.now_s;
      }
      break;
    }
    case Phase::kDriveIn: {
      out.setpoint.mode = control::JogMode::kInsertion;
      keep_place_target_at_bed_edge();
      const double heel_along =
          geometry::inverse_transform(place_line_.origin, {in.vehicle.x_m, in.vehicle.y_m}).x_m;
      const double v =
          std::min(c.insertion_speed_mps,
                   stopping_speed(-heel_along, c.stop_decel_mps2, 0.02, c.stop_tolerance_m));
      if (v == 0.0) {
        stand(out);
        if (in.standing) enter(State::kLower, in.now_s);
        return;
      }
      (void)follow_line(in, place_line_, v, out);
      break;
    }
    default:
      break;
  }
}

// A wrong first pair (one plane on a wheel, the other on the bed) fixes a wrong line, and the
// windows built from it then keep the real bed out of the detector, so the filter would never
// see what it needs to restart. Standing, with nothing accepted for bed_restart_s, it starts
// again from the VOI's prior.
void Mission::restart_bed_if_stuck(const MissionInputs& in) {
  if (bed_.accepted() != bed_accepted_seen_ || !in.standing) {
    bed_accepted_seen_ = bed_.accepted();
    last_bed_accept_s_ = in.now_s;
    return;
  }
  if (in.now_s - last_bed_accept_s_ <= config_.bed_restart_s) return;
  bed_.initialise_from_voi(status_.directive.voi, in.vehicle, config_.bed_prior);
  bed_accepted_seen_ = bed_.accepted();
  last_bed_accept_s_ = in.now_s;
  ++status_.bed_restarts;
}

geometry::Point2 Mission::away_from_corners(const geometry::Point2& p, double max_shift_m,
                                            const std::optional<geometry::Pose2>& from) const {
  const double yaw = bed_.edge_heading(), rho = bed_.state()(1);
  const std::optional<double> left =
      estimation::corner_along(bed_.end(estimation::BedSide::kLeft), yaw);
  const std::optional<double> right =
      estimation::corner_along(bed_.end(estimation::BedSide::kRight), yaw);
  const double max_shift = std::max(max_shift_m, 0.0);
  const auto moved = [&](double shift) {
    return geometry::Point2{p.x_m - shift * std::sin(yaw), p.y_m + shift * std::cos(yaw)};
  };
  const MissionConfig& c = config_;
  if (!from) {
    const double at = estimation::along_edge(yaw, p);
    return moved(shift_inside_corners(at + c.vertical_left_y_m, at + c.vertical_right_y_m, left,
                                      right, c.bed_corner_margin_m, max_shift));
  }
  // Facing the moved point from `from` turns the planes too: a few rounds settle the move (each
  // leaves a fraction of the last one's error, the edge being nearer than the point).
  double shift = 0.0;
  for (int round = 0; round < 4; ++round) {
    const geometry::Point2 aim = moved(shift);
    const double heading = std::atan2(aim.y_m - from->y_m, aim.x_m - from->x_m);
    const PlaneCrossings at = plane_crossings({from->x_m, from->y_m, heading}, c.vertical_left_y_m,
                                              c.vertical_right_y_m, yaw, rho);
    shift = std::clamp(shift + shift_inside_corners(at.left_m, at.right_m, left, right,
                                                    c.bed_corner_margin_m, 2.0 * max_shift),
                       -max_shift, max_shift);
  }
  return moved(shift);
}

double shift_inside_corners(double left_at_m, double right_at_m,
                            std::optional<double> left_corner_m,
                            std::optional<double> right_corner_m, double margin_m,
                            double max_shift_m) {
  // The moves allowed: each corner bounds them from one side.
  const double lo = right_corner_m ? *right_corner_m + margin_m - right_at_m
                                   : -std::numeric_limits<double>::infinity();
  const double hi = left_corner_m ? *left_corner_m - margin_m - left_at_m
                                  : std::numeric_limits<double>::infinity();
  const double shift = lo <= hi ? std::clamp(0.0, lo, hi) : 0.5 * (lo + hi);
  return std::clamp(shift, -max_shift_m, max_shift_m);
}

PlaneCrossings plane_crossings(const geometry::Pose2& truck, double left_m, double right_m,
                               double edge_yaw, double edge_rho) {
  const double off = truck.yaw_rad - edge_yaw;
  const auto crossing = [&](double across_m) {
    const geometry::Point2 origin{truck.x_m - across_m * std::sin(truck.yaw_rad),
                                  truck.y_m + across_m * std::cos(truck.yaw_rad)};
    const double along = estimation::along_edge(edge_yaw, origin);
    if (std::cos(off) < 0.2) return along;
    const double to_edge =
        (edge_rho - std::cos(edge_yaw) * origin.x_m - std::sin(edge_yaw) * origin.y_m) /
        std::cos(off);
    return along + to_edge * std::sin(off);
  };
  return {crossing(left_m), crossing(right_m)};
}

// The bed estimate moves in the odometry frame while the truck drives (slip makes the odometry
// overestimate the distance, so the edge recedes by a few percent of the distance driven): the
// heel's target follows it along the place line, so it stops before the edge the filter sees
// now, not where the edge was believed to be when the place was planned.
void Mission::keep_place_target_at_bed_edge() {
  const geometry::Pose2& origin = place_line_.origin;
  const double cos_to_edge = std::cos(origin.yaw_rad - bed_.yaw_rad());
  if (cos_to_edge < 0.5) return;  // not facing the bed: the mission fails elsewhere
  const double shift =
      (-config_.bed_edge_clearance_m - bed_.depth_of({origin.x_m, origin.y_m})) / cos_to_edge;
  place_line_.origin = geometry::ahead(origin, shift);
  status_.set_down_target = geometry::ahead(place_line_.origin, carried_face_offset_m_);
}

// ---- Calibration --------------------------------------------------------------------------

void Mission::step_calibrate(const MissionInputs& in, MissionOutputs& out) {
  const MissionConfig& c = config_;
  out.setpoint.mode = control::JogMode::kInsertion;
  if (state_age(in.now_s) > c.calibrate_timeout_s) {
    fail("calibration did not finish", in.now_s);
    return;
  }
  if (status_.phase == Phase::kSolving) {
    stand(out);
    if (in.calibration != nullptr) {
      status_.calibration = *in.calibration;
      status_.has_calibration = true;
      enter(State::kDone, in.now_s);
    } else if (in.calibration_error != nullptr) {
      fail(in.calibration_error, in.now_s);
    }
    return;
  }
  // The script (estimation/mount_calibration.hpp): four arcs (forward and back the same way, each
  // side) at the far distance, straight in to the near one, four arcs, straight back out, four
  // arcs. Arcs end where they began, so the target stays in view; driving back out separates the
  // odometry's heading drift from the mount's yaw (the drift keeps growing, the mount's effect
  // reverses with the range).
  constexpr int kArcs = 4;
  constexpr int kIn = kArcs;
  constexpr int kOut = 2 * kArcs + 1;
  constexpr int kSteps = 3 * kArcs + 2;
  if (script_step_ >= kSteps) {
    stand(out);
    out.calibration_requested = true;
    out.calibration_observations = {observations_->data(), observation_count_};
    status_.phase = Phase::kSolving;
    phase_since_s_ = in.now_s;
    return;
  }
  const auto next = [&] {
    ++script_step_;
    step_start_ = in.vehicle;
    travelled_at_step_m_ = travelled_m_;
  };
  if (script_step_ == kIn || script_step_ == kOut) {
    const bool in_step = script_step_ == kIn;
    const double left = in_step ? tips_to_face(in.vehicle) - c.calib_near_m
                                : c.calib_far_m - tips_to_face(in.vehicle);
    const double v = std::min(c.calib_speed_mps,
                              stopping_speed(left, c.stop_decel_mps2, 0.03, c.stop_tolerance_m));
    if (v == 0.0) {
      stand(out);
      if (in.standing) next();
      return;
    }
    if (in_step) {
      (void)follow_line(in, target_line(), v, out);
    } else {
      // Straight back (the law steers forward only); the arcs at the far end do not need the line.
      steer_cmd_ = 0.0;
      out.setpoint.motion = true;
      out.setpoint.speed_mps = -v;
      out.setpoint.steer_rad = 0.0;
    }
    return;
  }
  const int arc = script_step_ % (kArcs + 1);  // 0..3 within its group
  const double steer = (arc < 2 ? 1.0 : -1.0) * c.calib_steer_rad;
  const double direction = arc % 2 == 0 ? 1.0 : -1.0;
  const double left = c.calib_arc_m - (travelled_m_ - travelled_at_step_m_);
  const double v = std::min(c.calib_speed_mps,
                            stopping_speed(left, c.stop_decel_mps2, 0.03, c.stop_tolerance_m));
  steer_cmd_ = steer;
  if (v == 0.0) {
    stand(out);
    if (in.standing) next();
    return;
  }
  out.setpoint.motion = true;
  out.setpoint.speed_mps = direction * v;
  out.setpoint.steer_rad = steer;
}

}  // namespace forklift::mission
