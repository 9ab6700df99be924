#pragma once
// The truck bed as a Kalman filter (seed 000, section VI): the bed's height above the ground and
// its rear edge as a line in the site frame, n(yaw) . p = rho, with n = (cos yaw, sin yaw) the
// direction into the bed. A conservative prior comes from the operator's volume of interest and a
// nominal height; each detection of the two vertical LIDARs then gives the edge points they saw
// (left and right) and the heights there. The measurement is nonlinear in yaw (an extended Kalman
// filter); detections beyond the chi-square gate are counted and not used. Fixed size, no
// allocation.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "geometry/pose2.hpp"

namespace forklift::estimation {

using BedVector = Eigen::Vector3d;  // height, rho, yaw
using BedMatrix = Eigen::Matrix3d;

struct BedPriorConfig {
  double nominal_height_m = 1.0;  // seed 000: h_prior = 1 m
  double sigma_height_m = 0.35;
  double sigma_edge_m = 1.0;  // where along the line of sight the edge is
  double sigma_yaw_rad = 0.35;
  double edge_before_voi_m = 0.5;  // the edge is expected this far before the VOI's centre
};

struct BedMeasurement {
  double stamp_s = 0.0;
  geometry::Point2 left;  // the edge points the two scans found, site frame
  geometry::Point2 right;
  double height_m = 0.0;  // mean of the two
  double range_m = 0.0;   // how far ahead of the planes the edge was (mean of the two)
  // One side may miss the bed (a place near the bed's side): its point then tells nothing.
  bool has_left = true;
  bool has_right = true;
};

struct TruckBedFilterConfig {
  double sigma_point_m = 0.01;  // an edge point along the bed's normal
  double sigma_height_m = 0.01;
  // A vertical plane's pitch error (0.3 deg: the mounts are not calibrated) moves the height it
  // sees by range x angle, the same in every scan: far heights are worth less than near ones...
  double sigma_height_per_m = 0.005;
  // ... and the estimate forgets what it saw from afar as the truck drives closer (a random walk
  // per metre driven), so the set-down height comes from the last metres.
  double height_drift_per_m = 0.005;
  double drift_per_m = 0.04;  // odometry drift moves the edge estimate (per metre driven: slip)
  double gate_chi2 = 11.34;   // chi-square, 3 degrees of freedom, 99 %
  std::uint32_t reinit_after_rejections = 15;
  std::uint32_t two_sided_before_one_sided = 5;  // accepted two-sided updates first
  double max_pair_yaw_change_rad = 0.3;  // a pair's own heading this far off the estimate: not it
  // One plane's own edge points, as the truck turns or moves sideways, trace the edge line. A
  // plane that passes outside the bed's corner meets its side instead, at the same height and as
  // sharp an edge, and the pair it makes is turned by tenths of a radian; while driving straight
  // it even stays put. A trace this long (across the plane), and straight within the residual,
  // outvotes a pair that disagrees with it by more than the tolerance.
  double trace_min_extent_m = 0.3;
  double trace_max_rms_m = 0.015;
  double trace_pair_tolerance_rad = 0.12;
  double trace_max_off_prior_rad = 0.5;  // farther from the prior's heading: the bed's side
  double trace_point_spacing_m = 0.02;   // a point nearer than this to the last kept is not kept
  // The bed's lateral extent. Once the line is known this well, a pair with one point on it and
  // the other deeper than it by more than off_face_m saw the rear face with one plane and the
  // bed's side (past the corner) with the other: the deep plane is beyond the corner. The edge
  // points scatter by 1 cm along the normal; a side hit is 5 cm to 0.8 m deeper.
  double extent_min_sigma_m = 0.03;        // the line's distance known this well (1 sigma) first
  double extent_max_yaw_sigma_rad = 0.03;  // ... and its heading
  double on_face_m = 0.03;
  double off_face_m = 0.06;
  // Before the line is fixed, pairs the guard refuses this many times in a row, all turned the
  // same way from the estimate, name the plane past the corner: a plane past the right corner
  // meets the side behind the rear edge, which turns the pair's normal to the left (positive),
  // and past the left corner to the right. A bed really turned past the guard from the VOI's
  // bearing makes such a run too; what the mission does with the corner is bounded by the VOI.
  std::uint32_t suspect_after_refusals = 5;
  // A side hit lies on the side's line, so along the edge it is at the corner, where the face's
  // own outermost points can be too: within this of each other they do not contradict.
  double corner_tolerance_m = 0.05;
};

// One end of the bed's rear edge (left: along +t, t the edge's direction to the left seen from
// the truck, t = (-sin yaw, cos yaw); right: along -t). `inside` is the outermost point towards
// this end where a plane saw the rear face, `beyond` the innermost point a plane past the corner
// saw instead: the bed's side, behind the rear edge. The side runs into the bed from the corner,
// so along the edge that point is the corner.
struct BedEnd {
  bool has_inside = false;
  bool has_beyond = false;
  geometry::Point2 inside;
  geometry::Point2 beyond;
};

enum class BedSide : std::uint8_t { kLeft, kRight };

// The coordinate of `p` along an edge whose inward normal has angle `yaw` (positive to the left).
double along_edge(double yaw, const geometry::Point2& p);
// Notes evidence for one end, `outward` +1 for the left end and -1 for the right. A point on the
// face more than `tolerance_m` past `beyond` clears it (the face reaches that far); a point
// beyond that lies more than that inside a known face point is contradicted and ignored.
void note_inside(BedEnd& end, double yaw, double outward, const geometry::Point2& p,
                 double tolerance_m);
void note_beyond(BedEnd& end, double yaw, double outward, const geometry::Point2& p,
                 double tolerance_m);
// The corner's coordinate along the edge (beyond's); nothing when no plane has been past it.
std::optional<double> corner_along(const BedEnd& end, double yaw);

// The last points one vertical plane found on an edge, site frame, a fixed ring.
struct EdgeTrace {
  static constexpr std::size_t kCapacity = 32;
  std::array<geometry::Point2, kCapacity> points{};
  std::size_t count = 0;
  std::size_t next = 0;
  void clear() { count = next = 0; }
  void add(const geometry::Point2& p, double min_spacing_m);
};

// The line through a trace (total least squares): its inward normal's angle, taking the one of
// the two normals nearest `yaw_hint`. False when the trace is shorter than `min_extent_m` along
// the line or scatters more than `max_rms_m` about it.
bool trace_yaw(const EdgeTrace& trace, double yaw_hint, double min_extent_m, double max_rms_m,
               double& yaw);

// The mean of a trace's points: with trace_yaw's normal, the line through it.
geometry::Point2 trace_mean(const EdgeTrace& trace);

// kIgnored: a one-sided measurement before both sides have fixed the bed's heading (one edge
// point against the prior's loose heading would turn the line about it).
enum class BedUpdate : std::uint8_t {
  kAccepted,
  kRejected,
  kReinitialised,
  kNotInitialised,
  kIgnored
};

class TruckBedFilter {
 public:
  explicit TruckBedFilter(const TruckBedFilterConfig& config = {}) : config_(config) {}

  // The prior from a volume of interest (its centre in the site frame) seen from the truck at
  // `truck`: the bed faces the truck, its edge somewhat before the VOI.
  void initialise_from_voi(const geometry::Point2& voi_centre, const geometry::Pose2& truck,
                           const BedPriorConfig& prior);
  void reset() {
    initialised_ = false;
    ends_ = {};
    left_trace_.clear();
    right_trace_.clear();
  }
  void predict(double distance_driven_m);
  BedUpdate update(const BedMeasurement& m);

  [[nodiscard]] const TruckBedFilterConfig& config() const { return config_; }
  [[nodiscard]] bool initialised() const { return initialised_; }
  [[nodiscard]] bool detected() const { return accepted_ > 0; }
  [[nodiscard]] const BedVector& state() const { return x_; }
  [[nodiscard]] const BedMatrix& covariance() const { return p_; }
  [[nodiscard]] double height_m() const { return x_(0); }
  [[nodiscard]] double yaw_rad() const { return x_(2); }
  // The point of the edge line nearest to `p`, with the edge's inward direction as yaw.
  [[nodiscard]] geometry::Pose2 edge_at(const geometry::Point2& p) const;
  // Signed distance of `p` beyond the edge (positive = over the bed).
  [[nodiscard]] double depth_of(const geometry::Point2& p) const;
  // Whether a two-sided pair has fixed the edge line (before it, the heading is the prior's).
  [[nodiscard]] bool line_fixed() const { return two_sided_ > 0; }
  [[nodiscard]] std::uint64_t accepted() const { return accepted_; }
  [[nodiscard]] std::uint64_t rejected() const { return rejected_; }
  [[nodiscard]] double last_mahalanobis2() const { return last_d2_; }
  // Pairs refused because a plane's own trace disagreed with them.
  [[nodiscard]] std::uint64_t refused_by_trace() const { return refused_by_trace_; }
  // Pairs refused because one of their planes was past a corner of the bed.
  [[nodiscard]] std::uint64_t refused_by_extent() const { return refused_by_extent_; }
  [[nodiscard]] const BedEnd& end(BedSide side) const {
    return ends_[side == BedSide::kLeft ? 0 : 1];
  }
  // The corner of that end on the edge line, site frame, when a plane has been past it.
  [[nodiscard]] std::optional<geometry::Point2> corner(BedSide side) const;
  // The edge's heading as best known: the line's once a pair has fixed it, else a plane's trace
  // along the rear edge (within the prior's tolerance), else the prior's.
  [[nodiscard]] double edge_heading() const;

 private:
  void initialise(const BedMeasurement& m);
  // A line as its normal's angle and its distance from the origin.
  struct TraceLine {
    double yaw = 0.0;
    double rho = 0.0;
  };
  // The line of a plane's trace (along the rear edge) that disagrees with a pair's heading, if
  // one does.
  [[nodiscard]] std::optional<TraceLine> contradicting_trace(double pair_yaw) const;
  // A pair the trace's line refused: a point of it deeper than that line, the other on it, is a
  // plane past a corner, meeting the bed's side.
  void note_side_hit(const BedMeasurement& m, const TraceLine& line);
  // Whether the line is known well enough to judge single points against it.
  [[nodiscard]] bool line_judges_points() const;
  // A pair one of whose planes is past a corner (see TruckBedFilterConfig::off_face_m), noted.
  [[nodiscard]] bool pair_leaves_the_face(const BedMeasurement& m);
  void note_on_face(const geometry::Point2& p);
  // One plane saw the rear face at `on_face`, the other, past the corner of that side, `beyond`.
  void note_past_corner(BedSide side, double yaw, const geometry::Point2& on_face,
                        const geometry::Point2& beyond);
  // A pair the heading guard refused: a run of them turned the same way names a corner.
  void note_guard_refusal(const BedMeasurement& m, double pair_yaw);

  TruckBedFilterConfig config_;
  BedVector x_ = BedVector::Zero();
  BedMatrix p_ = BedMatrix::Identity();
  bool initialised_ = false;
  std::uint64_t accepted_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t two_sided_ = 0;  // accepted updates with both points
  std::uint32_t rejections_in_a_row_ = 0;
  double last_d2_ = 0.0;
  EdgeTrace left_trace_, right_trace_;
  std::uint64_t refused_by_trace_ = 0;
  double prior_yaw_ = 0.0;  // the heading initialise_from_voi() assumed
  std::array<BedEnd, 2> ends_{};  // left, right
  std::uint64_t refused_by_extent_ = 0;
  std::int32_t guard_run_ = 0;  // guard refusals in a row: + turned left, - turned right
};

}  // namespace forklift::estimation
