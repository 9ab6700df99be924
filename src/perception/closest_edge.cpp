#include "perception/closest_edge.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace forklift::perception {

struct WorkspaceAccess {
  static std::vector<double>& d(EdgeWorkspace& ws) { return ws.d_; }
  static std::vector<std::size_t>& order(EdgeWorkspace& ws) { return ws.order_; }
  static std::vector<Vec2>& sweep(EdgeWorkspace& ws) { return ws.sweep_; }
};

EdgeWorkspace::EdgeWorkspace(std::size_t capacity)
    : d_(capacity), order_(capacity), sweep_(capacity) {}

namespace {

bool finite(const Vec2& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y());
}

// Validates nu and the point count; on success `full` = floor(nu).
Result<std::size_t> check_nu(double nu, std::size_t n) {
  if (!std::isfinite(nu)) return invalid_argument(kNuNotFinite);
  if (nu < 1.0) return invalid_argument(kNuBelowOne);
  if (n == 0) return invalid_argument(kEmptySet);
  const double full = std::floor(nu);
  // Algorithm 1 indexes J(floor(nu) + 1), so that many points must exist (which also makes LP (2)
  // feasible: n / nu >= 1).
  if (static_cast<double>(n) < full + 1.0) return invalid_argument(kTooFewPoints);
  return static_cast<std::size_t>(full);
}

}  // namespace

Result<DualSolution> dual_solve(double nu, const Vec2& a, std::span<const Vec2> points,
                                EdgeWorkspace& ws, Selection selection, std::span<double> lambda) {
  const std::size_t n = points.size();
  auto full_or = check_nu(nu, n);
  if (!full_or) return full_or.error();
  const std::size_t full = *full_or;
  if (!finite(a) || std::abs(a.squaredNorm() - 1.0) > 1e-9) return invalid_argument(kNormalNotUnit);
  if (n > ws.capacity()) return invalid_argument(kCapacity);
  if (!lambda.empty() && lambda.size() != n) return invalid_argument(kCapacity);

  auto& d = WorkspaceAccess::d(ws);
  auto& order = WorkspaceAccess::order(ws);
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(points[i])) return invalid_argument(kNonFinitePoint);
    d[i] = a.dot(points[i]);
    order[i] = i;
  }
  const auto first = order.begin();
  const auto last = order.begin() + static_cast<std::ptrdiff_t>(n);
  const auto by_distance = [&d](std::size_t l, std::size_t r) { return d[l] < d[r]; };
  const auto kth = first + static_cast<std::ptrdiff_t>(full);

  switch (selection) {
    case Selection::kPaper:
      if (std::log(static_cast<double>(n)) < nu) {
        std::sort(first, last, by_distance);
      } else {
        // floor(nu) + 1 passes of MIN; removing d_j from D = swapping it to the front.
        for (auto it = first; it <= kth; ++it)
          std::iter_swap(it, std::min_element(it, last, by_distance));
      }
      break;
    case Selection::kNthElement:
      std::nth_element(first, kth, last, by_distance);
      break;
  }

  DualSolution s;
  s.full_weight = 1.0 / nu;
  s.last_weight = 1.0 - static_cast<double>(full) / nu;
  s.support = std::span<const std::size_t>(order.data(), full + 1);
  double sum_d = 0.0;
  double lo = d[order[full]];
  Vec2 sum_x{0.0, 0.0};
  for (std::size_t j = 0; j < full; ++j) {
    sum_d += d[order[j]];
    lo = std::min(lo, d[order[j]]);
    sum_x += points[order[j]];
  }
  const std::size_t frac = order[full];
  // rho is a convex combination of the support's d, the largest being d[frac]. Rounding can push
  // the sum a few ulps outside that range; clamping keeps Propositions IV.2 (min d <= rho) and
  // IV.3 (at most floor(nu) points with d < rho) exact in floating point.
  s.rho = std::clamp(s.full_weight * sum_d + s.last_weight * d[frac], lo, d[frac]);
  s.centroid = s.full_weight * sum_x + s.last_weight * points[frac];
  if (!lambda.empty()) {
    std::fill(lambda.begin(), lambda.end(), 0.0);
    for (std::size_t j = 0; j < full; ++j) lambda[order[j]] = s.full_weight;
    lambda[frac] = s.last_weight;
  }
  return s;
}

Result<double> dist_find(double nu, const Vec2& a, std::span<const Vec2> points, EdgeWorkspace& ws,
                         Selection selection) {
  auto s = dual_solve(nu, a, points, ws, selection);
  if (!s) return s.error();
  return s->rho;
}

Result<LineSegment> line_fit(std::span<const Vec2> points) {
  if (points.empty()) return invalid_argument(kEmptySet);
  if (points.size() < 2) return invalid_argument(kTooFewPoints);
  Vec2 mean{0.0, 0.0};
  for (const Vec2& p : points) {
    if (!finite(p)) return invalid_argument(kNonFinitePoint);
    mean += p;
  }
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Vec2& p : points) {
    const Vec2 q = p - mean;
    scatter += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig;
  eig.computeDirect(scatter);
  // Eigenvalues ascending: the largest one's vector runs along the line, the smallest's across it.
  Vec2 normal = eig.eigenvectors().col(0).normalized();
  if (normal.dot(mean) < 0.0) normal = -normal;
  LineSegment seg;
  seg.normal = normal;
  seg.direction = Vec2{-normal.y(), normal.x()};
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  double sq = 0.0;
  for (const Vec2& p : points) {
    const Vec2 q = p - mean;
    const double t = seg.direction.dot(q);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
    const double r = seg.normal.dot(q);
    sq += r * r;
  }
  seg.width = hi - lo;
  seg.midpoint = mean + seg.direction * (0.5 * (lo + hi));
  seg.rms_residual = std::sqrt(sq / static_cast<double>(points.size()));
  return seg;
}

Result<LineSegment> edge_find(const EdgeSweep& sweep, std::span<const Vec2> points,
                              EdgeWorkspace& ws) {
  if (sweep.normals < 2 || !(sweep.theta_min < sweep.theta_max) ||
      !std::isfinite(sweep.theta_min) || !std::isfinite(sweep.theta_max)) {
    return invalid_argument(kBadSweep);
  }
  const auto count = static_cast<std::size_t>(sweep.normals);
  auto& z = WorkspaceAccess::sweep(ws);
  if (count > z.size()) return invalid_argument(kCapacity);
  const double step = (sweep.theta_max - sweep.theta_min) / static_cast<double>(sweep.normals - 1);
  for (std::size_t j = 0; j < count; ++j) {
    const double theta = sweep.theta_min + step * static_cast<double>(j);
    const Vec2 a{std::cos(theta), std::sin(theta)};
    auto s = dual_solve(sweep.nu, a, points, ws, sweep.selection);
    if (!s) return s.error();
    z[j] = s->centroid;
  }
  return line_fit(std::span<const Vec2>(z.data(), count));
}

}  // namespace forklift::perception
