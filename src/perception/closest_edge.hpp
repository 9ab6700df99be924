#pragma once
// Closest-edge detection from 2D range points (seed 000, section IV): DUALSOLVE solves the dual LP
// (2), DISTFIND recovers the primal optimum rho* of LP (1), EDGEFIND sweeps normals and fits the
// edge. Every function works on caller-provided buffers (EdgeWorkspace), so nothing allocates once
// the workspace exists: these run on every scan in the perception path.
#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <vector>

#include "hal/result.hpp"

namespace forklift::perception {

using Vec2 = Eigen::Vector2d;

// How DUALSOLVE finds the floor(nu) + 1 smallest projections.
enum class Selection {
  // Algorithm 1 as printed: sort when log n < nu, otherwise floor(nu) + 1 passes of MIN, which is
  // O(n min(nu, log n)).
  kPaper,
  // std::nth_element (introselect): O(n) expected whatever nu is.
  kNthElement,
};

// Preallocated scratch space for up to `capacity` points.
class EdgeWorkspace {
 public:
  explicit EdgeWorkspace(std::size_t capacity);
  [[nodiscard]] std::size_t capacity() const { return d_.size(); }

 private:
  friend struct WorkspaceAccess;
  std::vector<double> d_;
  std::vector<std::size_t> order_;
  std::vector<Vec2> sweep_;
};

// The optimal dual solution in sparse form. Algorithm 1 gives weight 1/nu to the floor(nu)
// smallest projections and 1 - floor(nu)/nu to the next one; every other lambda_i is zero.
struct DualSolution {
  // Indices into the point set: the floor(nu) full-weight ones (ascending d with kPaper, any order
  // with kNthElement), then the one with the fractional weight. Valid until the workspace's next
  // use.
  std::span<const std::size_t> support;
  double full_weight = 0.0;  // 1/nu
  double last_weight = 0.0;  // 1 - floor(nu)/nu (may be 0)
  double rho = 0.0;          // sum(lambda_i d_i): the optimum of LPs (1) and (2)
  Vec2 centroid{0.0, 0.0};   // z = sum(lambda_i x_i)
};

// Why a closest-edge call refused its input (Error::what names the rule; all static strings).
inline constexpr const char* kNuBelowOne = "nu must be >= 1";
inline constexpr const char* kNuNotFinite = "nu must be finite";
inline constexpr const char* kTooFewPoints = "need at least floor(nu) + 1 points";
inline constexpr const char* kEmptySet = "empty point set";
inline constexpr const char* kNonFinitePoint = "non-finite point";
inline constexpr const char* kNormalNotUnit = "normal must be a finite unit vector";
inline constexpr const char* kCapacity = "more points than the workspace holds";
inline constexpr const char* kBadSweep = "sweep needs N >= 2 and theta_min < theta_max";

// DUALSOLVE(nu, a, X): the optimal dual variables of LP (2) for d_i = <a, x_i>. `lambda`, when not
// empty, must have points.size() entries and receives the dense solution. No trigonometry: only
// dot products, comparisons and additions.
Result<DualSolution> dual_solve(double nu, const Vec2& a, std::span<const Vec2> points,
                                EdgeWorkspace& ws, Selection selection = Selection::kNthElement,
                                std::span<double> lambda = {});

// DISTFIND(nu, a, X): rho* = sum(lambda_i d_i), the distance of the closest edge with normal a,
// at most nu points being outliers (on the origin's side of the line).
Result<double> dist_find(double nu, const Vec2& a, std::span<const Vec2> points, EdgeWorkspace& ws,
                         Selection selection = Selection::kNthElement);

// Total least squares line fit of a point set: midpoint of the covered segment, unit direction,
// unit normal (direction rotated by -90 deg, flipped to point away from the origin) and the
// segment's extent along the direction.
struct LineSegment {
  Vec2 midpoint{0.0, 0.0};
  Vec2 direction{0.0, 1.0};  // along the segment; normal rotated +90 deg (to the left of it)
  Vec2 normal{1.0, 0.0};     // points away from the origin
  double width = 0.0;
  double rms_residual = 0.0;  // RMS orthogonal distance of the points to the line
};
Result<LineSegment> line_fit(std::span<const Vec2> points);

// EDGEFIND(nu, X, theta_min, theta_max, N): N normals at angles uniformly placed from theta_min
// to theta_max inclusive (the text of section IV-B; Algorithm 3's j/N would skip theta_min),
// z_j = sum(lambda_i x_i) for each, and LINEFIT over the z_j.
struct EdgeSweep {
  double nu = 3.0;
  double theta_min = -0.7;
  double theta_max = 0.7;
  int normals = 24;
  Selection selection = Selection::kNthElement;
};
Result<LineSegment> edge_find(const EdgeSweep& sweep, std::span<const Vec2> points,
                              EdgeWorkspace& ws);

}  // namespace forklift::perception
