#include "control/path_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

// Why the controlled point is ahead of the axle forward and behind it in reverse.
//
// Take a straight stretch of path along x and the unicycle of the drive-axle centre A:
//   y_A' = v sin(e_theta),  e_theta' = v tan(steer) / L,
// with e_theta the truck's heading minus the path's and v signed. The controlled point P is
// rigidly d ahead of A (d < 0: behind), its reference the same point of a truck standing on the
// path, so its cross-track error is e_y = y_A + d sin(e_theta) and
//   e_y' = v sin(e_theta) + d cos(e_theta) e_theta'  ~=  v e_theta + (d v / L) steer.
// With steer = -(k_y e_y + k_theta e_theta) (atan(e_y) ~= e_y), linearised:
//   d/dt [e_y, e_theta] = (v / L) [[-d k_y, L - d k_theta], [-k_y, -k_theta]] [e_y, e_theta]
//   trace = -(v / L) (d k_y + k_theta),   det = (v / L)^2 (d k_y k_theta + k_y (L - d k_theta))
//                                               = v^2 k_y / L.
// The determinant is positive in both directions (k_y > 0), so the loop is stable exactly when
// the trace is negative:
//   forward (v > 0): d k_y + k_theta > 0, i.e. d > -k_theta / k_y: any point ahead of the axle
//     (the law of control/steering.hpp); per metre travelled s^2 + (d k_y + k_theta)/L s + k_y/L.
//   reverse (v < 0): d k_y + k_theta < 0, i.e. d < -k_theta / k_y: P must be BEHIND the axle by
//     more than k_theta / k_y. With b = -d, per metre travelled s^2 + (b k_y - k_theta)/L s +
//     k_y/L. A point ahead of the axle (d >= 0) has both roots in the right half plane for any
//     positive gains: the truck reversing is steered by its rear, the point that leads.
// (control/steering.hpp's "determinant -k_y/L" is the same fact with the errors measured in the
// direction of travel: the lateral error to the left of the travel direction is -e_y, which flips
// the sign of k_y in the law and makes the linearisation a saddle.)
// The signs are those of the path's heading frame in both directions: the same law, a different
// point. tests/unit/control/path_tracker_test.cpp checks both on sim::ForkliftModel, and that a
// reversing point ahead of the axle diverges.

namespace forklift::control {
namespace {

bool positive(double x) {
  return std::isfinite(x) && x > 0.0;
}

// Overlap of the intervals [a0, a1] and [b0, b1].
double overlap(double a0, double a1, double b0, double b1) {
  return std::max(0.0, std::min(a1, b1) - std::max(a0, b0));
}

// Lateral offset of `point` from the line through `reference` along its heading, to the left.
double lateral_m(const geometry::Pose2& reference, const geometry::Pose2& point) {
  return geometry::inverse_transform(reference, {point.x_m, point.y_m}).y_m;
}

// 1 below `slow`, 0 above `stop`, linear between.
double ramp_down(double value, double slow, double stop) {
  if (stop <= slow) return value <= slow ? 1.0 : 0.0;
  return std::clamp((stop - value) / (stop - slow), 0.0, 1.0);
}

}  // namespace

Result<void> validate(const PathTrackerConfig& c) {
  if (!positive(c.wheelbase_m)) return invalid_argument("wheelbase must be > 0");
  if (!positive(c.max_steer_rad) || c.max_steer_rad >= 1.5) {
    return invalid_argument("max steer must be in (0, 1.5) rad");
  }
  if (!positive(c.max_steer_rate_radps)) return invalid_argument("max steer rate must be > 0");
  for (const TrackingGains* g : {&c.forward, &c.reverse}) {
    if (!positive(g->k_y) || !positive(g->k_theta) || !std::isfinite(g->point_ahead_m)) {
      return invalid_argument("tracking gains must be > 0");
    }
  }
  if (c.forward.point_ahead_m * c.forward.k_y + c.forward.k_theta <= 0.0) {
    return invalid_argument("forward point must be ahead of -k_theta/k_y");
  }
  if (c.reverse.point_ahead_m * c.reverse.k_y + c.reverse.k_theta >= 0.0) {
    return invalid_argument("reverse point must be behind the axle by more than k_theta/k_y");
  }
  if (!positive(c.max_speed_mps) || !positive(c.accel_mps2) || !positive(c.decel_mps2) ||
      !positive(c.creep_speed_mps) || c.creep_speed_mps > c.max_speed_mps) {
    return invalid_argument("speeds and accelerations must be > 0, creep <= max");
  }
  if (!positive(c.stop_tolerance_m) || !positive(c.standstill_speed_mps) ||
      !(std::isfinite(c.speed_lag_s) && c.speed_lag_s >= 0.0)) {
    return invalid_argument("stop tolerance and standstill speed must be > 0, lag >= 0");
  }
  if (!positive(c.max_lateral_accel_mps2) || !(c.curvature_preview_m >= 0.0) ||
      !(c.feedforward_window_m >= 0.0) || !(c.feedforward_lead_s >= 0.0) ||
      !(c.steer_preview_m >= 0.0) || !(c.steer_error_slow_rad >= 0.0) ||
      !(c.steer_error_stop_rad >= c.steer_error_slow_rad) || c.search_window_samples == 0) {
    return invalid_argument("curvature, preview and steer-error limits out of range");
  }
  return ok();
}

void PathTracker::start(const Path& path) {
  path_ = &path;
  steer_known_ = false;
  speed_mps_ = 0.0;
  begin_run(0);
  // A path of one sample: already there, only the stop remains.
  if (path.count < 2) phase_ = Phase::kStopping;
}

void PathTracker::begin_run(std::size_t first) {
  const auto& s = path_->samples;
  const std::size_t last = path_->count == 0 ? 0 : path_->count - 1;
  run_begin_ = first;
  index_ = first;
  direction_ = path_->count == 0 ? 1 : s[first].direction;
  std::size_t end = std::min(first + 1, last);
  while (end < last && s[end].direction == direction_) ++end;
  run_end_ = end;
  phase_ = Phase::kDriving;
}

PathTracker::Progress PathTracker::project(const geometry::Pose2& axle) {
  const auto& s = path_->samples;
  const std::size_t last_segment = run_end_ - 1;  // segments k -> k + 1 with k + 1 <= run_end_
  const std::size_t window_end = std::min(index_ + config_.search_window_samples, last_segment);
  std::size_t best = index_;
  double best_t = 0.0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t k = index_; k <= window_end; ++k) {
    const geometry::Pose2& a = s[k].pose;
    const geometry::Pose2& b = s[k + 1].pose;
    const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
    const double len2 = dx * dx + dy * dy;
    const double px = axle.x_m - a.x_m, py = axle.y_m - a.y_m;
    const double t = len2 > 0.0 ? (px * dx + py * dy) / len2 : 0.0;
    const double tc = std::clamp(t, 0.0, 1.0);
    const double ex = px - tc * dx, ey = py - tc * dy;
    const double d2 = ex * ex + ey * ey;
    if (d2 < best_d2) {
      best_d2 = d2;
      best = k;
      // Past the run's last sample (an overshoot) or before its first, the line extends the
      // path so that the distance to the stop goes negative instead of sticking at zero.
      const bool extend = (k == last_segment && t > 1.0) || (k == run_begin_ && t < 0.0);
      best_t = extend ? t : tc;
    }
  }
  index_ = best;
  const PathSample& a = s[best];
  const PathSample& b = s[best + 1];
  Progress p;
  p.reference = geometry::interpolate(a.pose, b.pose, best_t);
  p.s_m = a.s_m + best_t * (b.s_m - a.s_m);
  p.cross_track_m = lateral_m(p.reference, axle);
  return p;
}

// Mean curvature of the current run over [from_m, to_m] (clipped to the run).
double PathTracker::mean_curvature(double from_m, double to_m) const {
  const auto& s = path_->samples;
  std::size_t k = index_;
  while (k > run_begin_ && s[k].s_m > from_m) --k;
  double sum = 0.0, length = 0.0;
  for (; k < run_end_ && s[k].s_m < to_m; ++k) {
    const double w = overlap(s[k].s_m, s[k + 1].s_m, from_m, to_m);
    sum += w * s[k].curvature_1pm;
    length += w;
  }
  return length > 0.0 ? sum / length : s[index_].curvature_1pm;
}

// Largest |curvature| of the current run over [from_m, to_m].
double PathTracker::max_abs_curvature(double from_m, double to_m) const {
  const auto& s = path_->samples;
  double most = std::abs(s[index_].curvature_1pm);
  for (std::size_t k = index_; k < run_end_ && s[k].s_m < to_m; ++k) {
    if (s[k + 1].s_m > from_m) most = std::max(most, std::abs(s[k].curvature_1pm));
  }
  return most;
}

PathTracker::Steering PathTracker::steering(const geometry::Pose2& axle, const Progress& p,
                                            double speed_mps) const {
  const TrackingGains& g = direction_ > 0 ? config_.forward : config_.reverse;
  const double half = 0.5 * config_.feedforward_window_m;
  const double centre = p.s_m + speed_mps * config_.feedforward_lead_s;
  // Reversing, the yaw falls along a left-steered arc: the steering curvature is direction x the
  // path's (control/reeds_shepp.hpp).
  const double curvature = direction_ * mean_curvature(centre - half, centre + half);
  const double e_y = lateral_m(geometry::ahead(p.reference, g.point_ahead_m),
                               geometry::ahead(axle, g.point_ahead_m));
  const double e_theta = geometry::wrap_angle(axle.yaw_rad - p.reference.yaw_rad);
  return {std::atan(config_.wheelbase_m * curvature),
          -(g.k_y * std::atan(e_y) + g.k_theta * e_theta)};
}

double PathTracker::to_stop_m(const Progress& p) const {
  return path_->samples[run_end_].s_m - p.s_m;
}

// The speed at which the wheel, now at `wheel_rad`, reaches each steering angle the run needs
// over the preview in time (see steer_preview_m). The stretch the truck is on is the steering
// error's business (speed_wanted).
double PathTracker::steerable_speed(const Progress& p, const Steering& steer, double coast_m,
                                    double wheel_rad) const {
  const PathTrackerConfig& c = config_;
  const auto& s = path_->samples;
  const double slack = 0.5 * c.feedforward_window_m;
  double v = c.max_speed_mps;
  double curvature = s[index_].curvature_1pm;
  for (std::size_t k = index_ + 1; k < run_end_ && s[k].s_m < p.s_m + c.steer_preview_m; ++k) {
    if (s[k].curvature_1pm == curvature) continue;  // same angle, and farther: no new limit
    curvature = s[k].curvature_1pm;
    // The feedback of now stays: the wheel must reach the path's angle plus it.
    const double needed = std::atan(c.wheelbase_m * direction_ * curvature) + steer.feedback_rad;
    const double excess_rad = std::abs(needed - wheel_rad) - c.steer_error_slow_rad;
    if (excess_rad <= 0.0) continue;
    const double room_m = std::max(s[k].s_m - p.s_m + slack - coast_m, 0.0);
    v = std::min(v, room_m * c.max_steer_rate_radps / excess_rad);
  }
  return v;
}

// Speed magnitude for the driving phase; 0 from here means the wheel must catch up first.
double PathTracker::speed_wanted(const Progress& p, const Steering& steer, double to_stop_m,
                                 double coast_m, double wheel_rad, double dt_s) const {
  const PathTrackerConfig& c = config_;
  // Brake so as to stop on the point: the profile aims at where the lag would leave the truck.
  const double before_coast = std::max(to_stop_m - coast_m, 0.0);
  double v = std::max(std::sqrt(2.0 * c.decel_mps2 * before_coast), c.creep_speed_mps);
  v = std::min(v, c.max_speed_mps);
  const double curvature = max_abs_curvature(p.s_m, p.s_m + c.curvature_preview_m);
  if (curvature > 0.0) v = std::min(v, std::sqrt(c.max_lateral_accel_mps2 / curvature));
  v = std::min(v, steerable_speed(p, steer, coast_m, wheel_rad));
  const double wanted =
      std::clamp(steer.feed_forward_rad + steer.feedback_rad, -c.max_steer_rad, c.max_steer_rad);
  v *= ramp_down(std::abs(wanted - wheel_rad), c.steer_error_slow_rad, c.steer_error_stop_rad);
  return std::min(v, speed_mps_ + c.accel_mps2 * dt_s);
}

double PathTracker::slew_steer(double wanted_rad, double dt_s) {
  const double limit = config_.max_steer_rad;
  const double wanted =
      std::isfinite(wanted_rad) ? std::clamp(wanted_rad, -limit, limit) : steer_rad_;
  const double max_change = config_.max_steer_rate_radps * dt_s;
  steer_rad_ = std::clamp(steer_rad_ + std::clamp(wanted - steer_rad_, -max_change, max_change),
                          -limit, limit);
  return steer_rad_;
}

TrackerCommand PathTracker::step(const geometry::Pose2& axle_pose, double measured_speed_mps,
                                 double measured_steer_rad, double dt_s) {
  const double dt = std::isfinite(dt_s) ? std::max(dt_s, 0.0) : 0.0;
  if (!steer_known_) {
    // The slew starts where the wheel is (where it is believed to be when unknown).
    const double wheel = std::isfinite(measured_steer_rad) ? measured_steer_rad : 0.0;
    steer_rad_ = std::clamp(wheel, -config_.max_steer_rad, config_.max_steer_rad);
    steer_known_ = true;
  }
  TrackerCommand cmd;
  cmd.steer_rad = steer_rad_;
  if (path_ == nullptr || path_->count == 0) {
    cmd.done = true;
    return cmd;
  }
  if (!finite(axle_pose)) {
    // No pose to follow the path with: stand still until there is one again.
    speed_mps_ = 0.0;
    cmd.done = phase_ == Phase::kDone;
    cmd.at_cusp = phase_ == Phase::kStopping && run_end_ + 1 < path_->count;
    return cmd;
  }
  if (path_->count < 2) {
    // Already at the goal: only the stop remains.
    speed_mps_ = 0.0;
    if (std::abs(measured_speed_mps) < config_.standstill_speed_mps) phase_ = Phase::kDone;
    cmd.done = phase_ == Phase::kDone;
    return cmd;
  }
  // Unknown speed: assume the last command's, so neither the coast nor the standstill is missed.
  const double speed =
      std::isfinite(measured_speed_mps) ? std::abs(measured_speed_mps) : speed_mps_;
  const double wheel = std::isfinite(measured_steer_rad) ? measured_steer_rad : steer_rad_;

  const Progress p = project(axle_pose);
  const double to_stop = to_stop_m(p);
  cmd.cross_track_m = p.cross_track_m;
  cmd.remaining_m = path_->length_m - p.s_m;
  const bool last_run = run_end_ + 1 == path_->count;

  if (phase_ == Phase::kDriving && to_stop - speed * config_.speed_lag_s <= 0.0) {
    phase_ = Phase::kStopping;
  }
  if (phase_ == Phase::kStopping && speed < config_.standstill_speed_mps) {
    if (to_stop > config_.stop_tolerance_m) {
      phase_ = Phase::kDriving;  // stopped short: creep on
    } else if (last_run) {
      phase_ = Phase::kDone;
    } else {
      begin_run(run_end_);  // at the cusp and stopped: leave it the other way
      cmd.at_cusp = true;
      speed_mps_ = 0.0;
      const Steering steer = steering(axle_pose, project(axle_pose), 0.0);
      cmd.steer_rad = slew_steer(steer.feed_forward_rad + steer.feedback_rad, dt);
      return cmd;
    }
  }

  switch (phase_) {
    case Phase::kDriving: {
      const Steering steer = steering(axle_pose, p, speed);
      cmd.steer_rad = slew_steer(steer.feed_forward_rad + steer.feedback_rad, dt);
      speed_mps_ = speed_wanted(p, steer, to_stop, speed * config_.speed_lag_s, wheel, dt);
      cmd.speed_mps = direction_ * speed_mps_;
      break;
    }
    case Phase::kStopping:
      cmd.at_cusp = !last_run;
      speed_mps_ = 0.0;
      break;
    case Phase::kDone:
      speed_mps_ = 0.0;
      cmd.done = true;
      break;
  }
  return cmd;
}

}  // namespace forklift::control
