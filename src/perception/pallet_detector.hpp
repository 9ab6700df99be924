#pragma once
// Single-scan pallet detection (seed 000, section V) and, beyond the paper, detection without a
// volume of interest. Two face estimators share the classifier and the output: EDGEFIND (seed 000)
// and the Hough line + segment scan of seed 001. Every buffer is allocated in the constructor for
// kMaxSteps points; detect() and detect_all() do not allocate.
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "hokuyo/scan.hpp"
#include "perception/classifier.hpp"
#include "perception/closest_edge.hpp"
#include "perception/face_bound.hpp"
#include "perception/face_runs.hpp"
#include "perception/hough_estimator.hpp"
#include "perception/scan_points.hpp"

namespace forklift::perception {

enum class FaceEstimator { kEdgeFind, kHough };

struct PalletDetectorConfig {
  FaceEstimator estimator = FaceEstimator::kEdgeFind;
  // EDGEFIND: nu and the number of normals; the normals span +-sweep_half_span_rad around the
  // bearing of the volume of interest (faces yawed up to about 25 deg, plus margin).
  double edge_nu = 3.0;
  int edge_normals = 24;
  double sweep_half_span_rad = 0.80;
  // When that finds no pallet: two more sweeps centred this far either side of the bearing
  // (0 turns them off), each +-oblique_half_span_rad wide: faces 20-70 deg off the line of sight.
  double oblique_offset_rad = 0.75;
  double oblique_half_span_rad = 0.45;
  // ...and what they find counts only 30-65 deg off the line of sight.
  double oblique_min_off_sight_rad = 0.52;
  double oblique_max_off_sight_rad = 1.13;
  Selection selection = Selection::kNthElement;
  double box_depth_m = 0.20;          // epsilon: the box around the edge (10-40 cm work)
  double box_margin_m = 0.08;         // box extends this far past each end of the edge
  double slot_probe_offset_m = 0.25;  // the slot origins, left and right of the face centre
  double slot_nu = 1.0;               // DISTFIND's nu for the four slot point sets
  std::size_t min_points = 5;         // fewer points than this in the VOI: no candidate
  // Fewer returns than this on the face (the box, and the face line's refit): no candidate. A
  // face of three blocks or stringers needs at least one return on each; at 5-8 m a 35 mm
  // stringer gives one.
  std::size_t min_face_points = 3;
  // Beyond the paper: refit the face line by total least squares over the box points (with one
  // round of residual trimming) and take the width from the extreme face returns, corrected by
  // half a point spacing at each end; slot edges are corrected for DISTFIND's (nu/2)-spacing pull.
  bool refine_face = true;
  // Orientation search around EDGEFIND's normal: +-12 x 1 deg, then +-4 x 0.25 deg.
  int refine_coarse_steps = 12;
  double refine_coarse_step_rad = 0.0174533;
  int refine_fine_steps = 4;
  double refine_fine_step_rad = 0.0043633;
  double range_sigma_m = 0.010;  // the scanner's range noise (UTM-30LX: 10 mm below 10 m)
  // Beyond the paper: once a face is classified as a stringer type (PalletTypeSpec::stringer),
  // refit the face line on the front of each of the three stringer columns the slots separate.
  // A column's front face is its nearest surface; its long side and mixed pixels lie behind it,
  // so only returns within a few sigmas of the front are kept. The total least squares line
  // through them gives the yaw. (On block faces it measured no better than the refit above.)
  bool refit_columns = true;
  bool single_point_slots = true;  // a slot set with one return uses it (nu = 1)
  ClassifierConfig classifier;
  HoughConfig hough;
  // Detection without a volume of interest: candidate discs of search_radius_m centred on scan
  // points every search_stride_m of scan arc length; detections closer than merge_distance_m
  // are the same pallet (the most typical one is kept).
  double search_radius_m = 0.90;
  double search_stride_m = 0.20;
  double search_max_range_m = 10.0;
  double merge_distance_m = 0.40;
  double max_pallet_depth_m = 1.30;  // a face this far behind a nearer one is inside it
};

struct SlotEstimate {
  double center_m = 0.0;  // signed offset along the face from the face centre, positive = left
  double width_m = 0.0;
};

struct PalletDetection {
  bool detected = false;
  const char* reason = "";  // why not, when !detected (static string)
  double x_m = 0.0;         // front-face centre, sensor frame
  double y_m = 0.0;
  double yaw_rad = 0.0;  // direction into the pallet
  double width_m = 0.0;
  SlotEstimate left, right;
  PalletFeatures features;
  Classification classification;
  std::size_t voi_points = 0;
  std::size_t face_points = 0;
  // Runs of returns along the refined face line (face_runs.hpp): 3 for a clean face; more when
  // something stands beside it in its plane (then the best three consecutive ones were taken).
  std::size_t face_runs = 0;
  // How far to trust this one scan (1 sigma, from the returns used): yaw and depth of the face
  // line by the Cramér-Rao bound of its returns (face_bound.hpp); the lateral position from the
  // six edges it is made of, each known to within one point spacing and the range noise's
  // share along the face.
  double sigma_yaw_rad = 0.0;
  double sigma_depth_m = 0.0;
  double sigma_lateral_m = 0.0;
  // Weak evidence: returns on the sparsest of the three columns, and quality = that / 3 (at
  // most 1). A stringer at 6 m with one return gives 0.33: a detection to weigh, not to drop.
  std::size_t min_column_returns = 0;
  double quality = 0.0;
  // One column lay behind the face by more than its noise (broken back): the face line is the
  // other two columns'.
  bool recessed_column = false;
  // The middle column stood in front of both outer ones: one of them is broken back, one scan
  // cannot tell which, and sigma_yaw_rad includes half the yaw difference of the two readings.
  bool yaw_ambiguous = false;
  // Found by one of the oblique sweeps (the face 20-70 deg off the line of sight).
  bool oblique = false;
};

class PalletDetector {
 public:
  static constexpr std::size_t kMaxDetections = 8;
  explicit PalletDetector(PalletDetectorConfig config = {});

  // Section V: the pallet face in the volume of interest, if any.
  PalletDetection detect(const hokuyo::Scan& scan, const Voi& voi);
  // The same on points already in the sensor frame (scan order), with the scan's angular step.
  PalletDetection detect_points(const PointSet& points, const Voi& voi, double angle_increment_rad);
  // Every pallet face anywhere in the scan (no operator gesture); valid until the next call.
  std::span<const PalletDetection> detect_all(const hokuyo::Scan& scan);
  std::span<const PalletDetection> detect_all_points(const PointSet& points,
                                                     double angle_increment_rad);

  [[nodiscard]] const PalletDetectorConfig& config() const { return config_; }

 private:
  PalletDetection detect_in(const PointSet& points, const Voi& voi, double angle_increment_rad,
                            bool oblique_sweeps);
  PalletDetection detect_edgefind(const PointSet& voi_points, const Voi& voi, double increment);
  // The sweeps either side of the bearing after a failed head-on one; replaces `d` on a find.
  void detect_oblique(const PointSet& voi_points, const Voi& voi, double increment,
                      PalletDetection& d);
  PalletDetection detect_hough(const PointSet& voi_points, const Voi& voi, double increment);
  bool measure_slots(const Vec2& centre, const Vec2& along, double spacing, PalletFeatures& f,
                     const char*& reason);
  // box_pts_: the VOI returns within half_depth of the line through `origin` (normal n, along
  // u) and between lo and hi along it, plus the box margin.
  void fill_box(const PointSet& voi_points, const Vec2& origin, const Vec2& n, const Vec2& u,
                double lo, double hi, double half_depth);
  // The face made of runs_[first .. first + 2]: the line refitted on their returns, the box,
  // then finish(); true when it was accepted.
  bool face_from_runs(std::span<const Vec2> cand, const Vec2& origin, const Vec2& n,
                      std::size_t first, double half_depth, double increment,
                      const PointSet& voi_points, PalletDetection& d);
  // Whether the runs on both sides of runs_[first .. first + 2] repeat its columns and gaps.
  [[nodiscard]] bool periodic_beyond(std::size_t first, std::size_t runs, double spacing) const;
  // From a face (centre, normal, width) with box_pts_ filled: slots, classification, the column
  // refit and the output fields of `d`.
  void finish(Vec2 centre, Vec2 n, double width, double spacing, PalletDetection& d);
  // A face whose one column is broken back: the line through the other two (see the
  // definition); false (and centre, n unchanged) when the columns are on one line.
  // When the middle column stands in front of both outer ones (either may be broken),
  // yaw_ambiguity receives half the yaw difference of the two readings.
  bool drop_recessed_column(const PalletFeatures& f, Vec2& centre, Vec2& n, double& yaw_ambiguity);
  // The column refit (refit_columns); false (and n, c unchanged) when a column has no front.
  bool refit_by_columns(const PalletFeatures& f, Vec2& centre, Vec2& n);

  PalletDetectorConfig config_;
  EdgeWorkspace ws_;
  ScanConverter converter_;
  HoughEstimator hough_;
  std::vector<Vec2> voi_pts_, box_pts_, fit_pts_, set_pts_;
  std::vector<std::uint16_t> voi_steps_;
  std::vector<double> residual_;
  std::vector<Vec2> col_pts_;
  std::vector<FaceRay> rays_;
  // The sigmas and quality of a detection from its final face (box_pts_ filled).
  void assess(PalletDetection& d, const Vec2& centre, const Vec2& n, double spacing);
  std::array<FaceRun, 24> runs_{};
  PointSet all_points_;  // the whole scan of the current detect_points() call
  std::size_t box_count_ = 0;
  std::array<PalletDetection, kMaxDetections> found_{};
  std::size_t found_count_ = 0;
};

}  // namespace forklift::perception
