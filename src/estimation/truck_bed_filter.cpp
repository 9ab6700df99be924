#include "estimation/truck_bed_filter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "estimation/squared.hpp"

namespace forklift::estimation {

void EdgeTrace::add(const geometry::Point2& p, double min_spacing_m) {
  if (count > 0) {
    const geometry::Point2& last = points[(next + kCapacity - 1) % kCapacity];
    if (std::hypot(p.x_m - last.x_m, p.y_m - last.y_m) < min_spacing_m) return;
  }
  points[next] = p;
  next = (next + 1) % kCapacity;
  if (count < kCapacity) ++count;
}

bool trace_yaw(const EdgeTrace& trace, double yaw_hint, double min_extent_m, double max_rms_m,
               double& yaw) {
  if (trace.count < 5) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < trace.count; ++i) {
    mean += Eigen::Vector2d(trace.points[i].x_m, trace.points[i].y_m);
  }
  mean /= static_cast<double>(trace.count);
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < trace.count; ++i) {
    const Eigen::Vector2d d = Eigen::Vector2d(trace.points[i].x_m, trace.points[i].y_m) - mean;
    scatter += d * d.transpose();
  }
  // The principal direction is the line's; the other eigenvalue is the scatter across it.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
  const Eigen::Vector2d along = eig.eigenvectors().col(1);
  double lo = 0.0, hi = 0.0;
  for (std::size_t i = 0; i < trace.count; ++i) {
    const double t = along.dot(Eigen::Vector2d(trace.points[i].x_m, trace.points[i].y_m) - mean);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  const double rms =
      std::sqrt(std::max(eig.eigenvalues()(0), 0.0) / static_cast<double>(trace.count));
  if (hi - lo < min_extent_m || rms > max_rms_m) return false;
  // The normal: the line's direction turned a quarter, the way that points along the hint.
  const double a = std::atan2(along.x(), -along.y());
  yaw = std::cos(a - yaw_hint) >= 0.0 ? a : geometry::wrap_angle(a + M_PI);
  return true;
}

double along_edge(double yaw, const geometry::Point2& p) {
  return -std::sin(yaw) * p.x_m + std::cos(yaw) * p.y_m;
}

void note_inside(BedEnd& end, double yaw, double outward, const geometry::Point2& p,
                 double tolerance_m) {
  const double s = outward * along_edge(yaw, p);
  if (!end.has_inside || s > outward * along_edge(yaw, end.inside)) {
    end.inside = p;
    end.has_inside = true;
  }
  if (end.has_beyond && s > outward * along_edge(yaw, end.beyond) + tolerance_m) {
    end.has_beyond = false;
  }
}

void note_beyond(BedEnd& end, double yaw, double outward, const geometry::Point2& p,
                 double tolerance_m) {
  const double s = outward * along_edge(yaw, p);
  if (end.has_inside && s < outward * along_edge(yaw, end.inside) - tolerance_m) return;
  if (!end.has_beyond || s < outward * along_edge(yaw, end.beyond)) {
    end.beyond = p;
    end.has_beyond = true;
  }
}

std::optional<double> corner_along(const BedEnd& end, double yaw) {
  if (!end.has_beyond) return std::nullopt;
  return along_edge(yaw, end.beyond);
}

geometry::Point2 trace_mean(const EdgeTrace& trace) {
  geometry::Point2 mean;
  if (trace.count == 0) return mean;
  for (std::size_t i = 0; i < trace.count; ++i) {
    mean.x_m += trace.points[i].x_m;
    mean.y_m += trace.points[i].y_m;
  }
  mean.x_m /= static_cast<double>(trace.count);
  mean.y_m /= static_cast<double>(trace.count);
  return mean;
}

void TruckBedFilter::initialise_from_voi(const geometry::Point2& voi, const geometry::Pose2& truck,
                                         const BedPriorConfig& prior) {
  const double yaw = std::atan2(voi.y_m - truck.y_m, voi.x_m - truck.x_m);
  const double rho = std::cos(yaw) * voi.x_m + std::sin(yaw) * voi.y_m - prior.edge_before_voi_m;
  x_ << prior.nominal_height_m, rho, yaw;
  prior_yaw_ = yaw;
  p_ = Eigen::Vector3d(squared(prior.sigma_height_m), squared(prior.sigma_edge_m),
                       squared(prior.sigma_yaw_rad))
           .asDiagonal();
  initialised_ = true;
  rejections_in_a_row_ = 0;
  accepted_ = rejected_ = two_sided_ = 0;
  refused_by_trace_ = 0;
  refused_by_extent_ = 0;
  guard_run_ = 0;
  // The ends are kept: a restart from the prior (the line was stuck) learns nothing new about
  // where the bed's corners are. reset() forgets them. The traces go: kept, one made before the
  // restart refused more good pairs than wrong ones (187 against 190 of 200 bed places, seed
  // 2027).
  left_trace_.clear();
  right_trace_.clear();
}

void TruckBedFilter::initialise(const BedMeasurement& m) {
  if (!m.has_left || !m.has_right) return;  // one point gives no heading to start from
  // The edge runs from the right point to the left one; the bed lies to its right-hand side.
  const double yaw = std::atan2(-(m.left.x_m - m.right.x_m), m.left.y_m - m.right.y_m);
  x_ << m.height_m,
      std::cos(yaw) * 0.5 * (m.left.x_m + m.right.x_m) +
          std::sin(yaw) * 0.5 * (m.left.y_m + m.right.y_m),
      yaw;
  p_ = Eigen::Vector3d(
           squared(config_.sigma_height_m) + squared(config_.sigma_height_per_m * m.range_m),
           squared(config_.sigma_point_m), squared(2.0 * config_.sigma_point_m))
           .asDiagonal();
}

void TruckBedFilter::predict(double distance_driven_m) {
  if (!initialised_) return;
  p_(0, 0) += squared(config_.height_drift_per_m) * std::abs(distance_driven_m);
  p_(1, 1) += squared(config_.drift_per_m) * std::abs(distance_driven_m);
}

BedUpdate TruckBedFilter::update(const BedMeasurement& m) {
  if (!initialised_) return BedUpdate::kNotInitialised;
  const bool both = m.has_left && m.has_right;
  if (m.has_left) left_trace_.add(m.left, config_.trace_point_spacing_m);
  if (m.has_right) right_trace_.add(m.right, config_.trace_point_spacing_m);
  // One edge point cannot turn the line reliably while its heading is still the prior's: until
  // both sides have been seen, a one-sided point moves only the height and the edge's distance.
  const bool hold_yaw = !both && two_sided_ < config_.two_sided_before_one_sided;
  if (both) {
    // The two points' own heading: a pair that disagrees with the estimate by more than the
    // guard saw something else with one of its planes (a load, a wheel), whatever the gate says
    // while the prior is still loose.
    // The guard holds for the first pair too: a plane that passes the bed's side meets its side
    // edge obliquely, at the bed's height, and makes a pair turned by 0.4-0.9 rad. A bed really
    // turned that far from the VOI's bearing is not found (a named failure, not a wrong line).
    const double yaw_m = std::atan2(-(m.left.x_m - m.right.x_m), m.left.y_m - m.right.y_m);
    if (pair_leaves_the_face(m)) {
      // Not counted towards re-initialising (that would start the line from this very pair):
      // its other point agrees with the line. First, as it also tells where the corner is.
      ++rejected_;
      ++refused_by_extent_;
      return BedUpdate::kRejected;
    }
    if (const std::optional<TraceLine> line = contradicting_trace(yaw_m)) {
      // Not counted towards re-initialising: that would start the line from this very pair.
      note_side_hit(m, *line);
      ++rejected_;
      ++refused_by_trace_;
      return BedUpdate::kRejected;
    }
    if (std::abs(geometry::wrap_angle(yaw_m - x_(2))) > config_.max_pair_yaw_change_rad) {
      ++rejected_;
      if (!line_fixed()) note_guard_refusal(m, yaw_m);
      // A run of them, though, says the line is the wrong one (it came from such a pair): the
      // latest pair, seen from where the wrong line led the truck, starts it again.
      if (++rejections_in_a_row_ >= config_.reinit_after_rejections) {
        initialise(m);
        rejections_in_a_row_ = 0;
        two_sided_ = 1;
        return BedUpdate::kReinitialised;
      }
      return BedUpdate::kRejected;
    }
    guard_run_ = 0;
    if (two_sided_ == 0) {
      // The first pair fixes the line; the prior only judged it.
      const double h = x_(0);
      const BedMatrix p_prior = p_;
      initialise(m);
      if (std::abs(m.height_m - h) > 3.0 * std::sqrt(p_prior(0, 0))) {
        x_(0) = h;
        p_(0, 0) = p_prior(0, 0);
      }
      ++accepted_;
      ++two_sided_;
      note_on_face(m.left);
      note_on_face(m.right);
      return BedUpdate::kAccepted;
    }
  }
  const double yaw = x_(2), rho = x_(1);
  const double c = std::cos(yaw), s = std::sin(yaw);
  // Observed: the height, and each edge point's distance from the line (zero when on it).
  const Eigen::Vector3d z(m.height_m, 0.0, 0.0);
  const Eigen::Vector3d h(x_(0), c * m.left.x_m + s * m.left.y_m - rho,
                          c * m.right.x_m + s * m.right.y_m - rho);
  Eigen::Matrix3d jh = Eigen::Matrix3d::Zero();
  jh(0, 0) = 1.0;
  jh(1, 1) = jh(2, 1) = -1.0;
  jh(1, 2) = hold_yaw ? 0.0 : -s * m.left.x_m + c * m.left.y_m;
  jh(2, 2) = hold_yaw ? 0.0 : -s * m.right.x_m + c * m.right.y_m;
  // A side that did not see the bed: its row carries no information (a variance of 1e6 m^2).
  constexpr double kNoInformation = 1e6;
  const Eigen::Matrix3d r =
      Eigen::Vector3d(
          squared(config_.sigma_height_m) + squared(config_.sigma_height_per_m * m.range_m),
          m.has_left ? squared(config_.sigma_point_m) : kNoInformation,
          m.has_right ? squared(config_.sigma_point_m) : kNoInformation)
          .asDiagonal();
  Eigen::Vector3d innovation = z - h;
  if (!m.has_left) innovation(1) = 0.0;
  if (!m.has_right) innovation(2) = 0.0;
  const Eigen::Matrix3d sm = jh * p_ * jh.transpose() + r;
  const Eigen::LLT<Eigen::Matrix3d> llt(sm);
  last_d2_ = innovation.dot(llt.solve(innovation));
  if (!(last_d2_ <= config_.gate_chi2)) {
    ++rejected_;
    if (++rejections_in_a_row_ >= config_.reinit_after_rejections) {
      initialise(m);
      rejections_in_a_row_ = 0;
      return BedUpdate::kReinitialised;
    }
    return BedUpdate::kRejected;
  }
  rejections_in_a_row_ = 0;
  const Eigen::Matrix3d k = p_ * jh.transpose() * llt.solve(Eigen::Matrix3d::Identity());
  x_ += k * innovation;
  x_(2) = geometry::wrap_angle(x_(2));
  const Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity() - k * jh;
  p_ = i_kh * p_ * i_kh.transpose() + k * r * k.transpose();
  ++accepted_;
  if (both) ++two_sided_;
  // Only points that judged the line (a one-sided point before both sides were seen moved only
  // its distance, so it says nothing about where along the edge the face is).
  if (!hold_yaw) {
    if (m.has_left) note_on_face(m.left);
    if (m.has_right) note_on_face(m.right);
  }
  return BedUpdate::kAccepted;
}

bool TruckBedFilter::line_judges_points() const {
  return line_fixed() && std::sqrt(p_(1, 1)) <= config_.extent_min_sigma_m &&
         std::sqrt(p_(2, 2)) <= config_.extent_max_yaw_sigma_rad;
}

void TruckBedFilter::note_on_face(const geometry::Point2& p) {
  note_inside(ends_[0], x_(2), 1.0, p, config_.corner_tolerance_m);
  note_inside(ends_[1], x_(2), -1.0, p, config_.corner_tolerance_m);
}

bool TruckBedFilter::pair_leaves_the_face(const BedMeasurement& m) {
  if (!line_judges_points()) return false;
  const double yaw = x_(2);
  // A point's depth from the line and its 1-sigma from the estimate's covariance.
  const auto judge = [&](const geometry::Point2& p, bool& on, bool& deep) {
    const Eigen::RowVector3d j(0.0, -1.0, along_edge(yaw, p));
    const double sigma = std::sqrt(std::max((j * p_ * j.transpose())(0, 0), 0.0));
    const double d = depth_of(p);
    on = std::abs(d) <= config_.on_face_m + 3.0 * sigma;
    deep = d > config_.off_face_m + 3.0 * sigma;
  };
  bool left_on = false, left_deep = false, right_on = false, right_deep = false;
  judge(m.left, left_on, left_deep);
  judge(m.right, right_on, right_deep);
  if (left_on && right_deep) {
    note_on_face(m.left);
    note_beyond(ends_[1], yaw, -1.0, m.right, config_.corner_tolerance_m);
    return true;
  }
  if (right_on && left_deep) {
    note_on_face(m.right);
    note_beyond(ends_[0], yaw, 1.0, m.left, config_.corner_tolerance_m);
    return true;
  }
  // A plane past a corner already found, whatever it saw there, unless it is on the face (then
  // the face reaches that far, and the update will say so).
  const auto past = [&](const BedEnd& e, double outward, const geometry::Point2& p, bool on) {
    return e.has_beyond && !on &&
           outward * along_edge(yaw, p) >= outward * along_edge(yaw, e.beyond);
  };
  return past(ends_[0], 1.0, m.left, left_on) || past(ends_[1], -1.0, m.right, right_on);
}

void TruckBedFilter::note_past_corner(BedSide side, double yaw, const geometry::Point2& on_face,
                                      const geometry::Point2& beyond) {
  const bool left = side == BedSide::kLeft;
  BedEnd& e = ends_[left ? 0 : 1];
  const double outward = left ? 1.0 : -1.0;
  note_inside(e, yaw, outward, on_face, config_.corner_tolerance_m);
  note_beyond(e, yaw, outward, beyond, config_.corner_tolerance_m);
}

void TruckBedFilter::note_guard_refusal(const BedMeasurement& m, double pair_yaw) {
  const std::int32_t turn = geometry::wrap_angle(pair_yaw - x_(2)) > 0.0 ? 1 : -1;
  guard_run_ = (guard_run_ * turn > 0) ? guard_run_ + turn : turn;
  if (static_cast<std::uint32_t>(std::abs(guard_run_)) < config_.suspect_after_refusals) return;
  const double yaw = x_(2);
  if (turn > 0) {  // the right plane past the right corner
    note_past_corner(BedSide::kRight, yaw, m.left, m.right);
  } else {
    note_past_corner(BedSide::kLeft, yaw, m.right, m.left);
  }
}

std::optional<geometry::Point2> TruckBedFilter::corner(BedSide side) const {
  const double yaw = x_(2);
  const std::optional<double> s = corner_along(end(side), yaw);
  if (!s) return std::nullopt;
  const double c = std::cos(yaw), sn = std::sin(yaw);
  return geometry::Point2{x_(1) * c - *s * sn, x_(1) * sn + *s * c};
}

std::optional<TruckBedFilter::TraceLine> TruckBedFilter::contradicting_trace(
    double pair_yaw) const {
  for (const EdgeTrace* t : {&left_trace_, &right_trace_}) {
    double trace_line_yaw = 0.0;
    // A trace far from the prior's heading ran along the bed's side, not its rear edge.
    if (trace_yaw(*t, pair_yaw, config_.trace_min_extent_m, config_.trace_max_rms_m,
                  trace_line_yaw) &&
        std::abs(geometry::wrap_angle(trace_line_yaw - prior_yaw_)) <=
            config_.trace_max_off_prior_rad &&
        std::abs(geometry::wrap_angle(trace_line_yaw - pair_yaw)) >
            config_.trace_pair_tolerance_rad) {
      const geometry::Point2 mean = trace_mean(*t);
      return TraceLine{trace_line_yaw,
                       std::cos(trace_line_yaw) * mean.x_m + std::sin(trace_line_yaw) * mean.y_m};
    }
  }
  return std::nullopt;
}

void TruckBedFilter::note_side_hit(const BedMeasurement& m, const TraceLine& line) {
  const double c = std::cos(line.yaw), s = std::sin(line.yaw);
  const double left = c * m.left.x_m + s * m.left.y_m - line.rho;
  const double right = c * m.right.x_m + s * m.right.y_m - line.rho;
  if (std::abs(left) <= config_.on_face_m && right > config_.off_face_m) {
    note_past_corner(BedSide::kRight, line.yaw, m.left, m.right);
  } else if (std::abs(right) <= config_.on_face_m && left > config_.off_face_m) {
    note_past_corner(BedSide::kLeft, line.yaw, m.right, m.left);
  }
}

double TruckBedFilter::edge_heading() const {
  if (line_fixed()) return x_(2);
  // The longer of the two traces that make a line near the prior's heading.
  double best = x_(2), best_extent = 0.0;
  for (const EdgeTrace* t : {&left_trace_, &right_trace_}) {
    double yaw = 0.0;
    if (!trace_yaw(*t, x_(2), config_.trace_min_extent_m, config_.trace_max_rms_m, yaw) ||
        std::abs(geometry::wrap_angle(yaw - prior_yaw_)) > config_.trace_max_off_prior_rad) {
      continue;
    }
    double lo = 0.0, hi = 0.0;
    for (std::size_t i = 0; i < t->count; ++i) {
      const double a = along_edge(yaw, t->points[i]);
      lo = i == 0 ? a : std::min(lo, a);
      hi = i == 0 ? a : std::max(hi, a);
    }
    if (hi - lo > best_extent) {
      best_extent = hi - lo;
      best = yaw;
    }
  }
  return best;
}

geometry::Pose2 TruckBedFilter::edge_at(const geometry::Point2& p) const {
  const double c = std::cos(x_(2)), s = std::sin(x_(2));
  const double d = c * p.x_m + s * p.y_m - x_(1);
  return {p.x_m - d * c, p.y_m - d * s, x_(2)};
}

double TruckBedFilter::depth_of(const geometry::Point2& p) const {
  return std::cos(x_(2)) * p.x_m + std::sin(x_(2)) * p.y_m - x_(1);
}

}  // namespace forklift::estimation
