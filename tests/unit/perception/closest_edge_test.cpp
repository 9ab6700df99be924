#include "perception/closest_edge.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "glpk_lp.hpp"

namespace forklift::perception {
namespace {

std::vector<double> projections(const std::vector<Vec2>& x, const Vec2& a) {
  std::vector<double> d;
  for (const Vec2& p : x) d.push_back(a.dot(p));
  return d;
}

std::string what(const Error& e) {
  return e.what;
}

// One instance of LP (1)/(2): points, normal and nu.
struct Instance {
  std::vector<Vec2> x;
  Vec2 a;
  double nu;
  std::string kind;
};

Vec2 unit(double theta) {
  return {std::cos(theta), std::sin(theta)};
}

// A nu that Algorithm 1 accepts for n points: 1 <= nu and floor(nu) + 1 <= n.
double pick_nu(std::mt19937_64& rng, std::size_t n) {
  std::uniform_int_distribution<int> style(0, 5);
  const double top = static_cast<double>(n) - 1.0;  // floor(nu) <= n - 1
  std::uniform_real_distribution<double> u(0.0, 1.0);
  switch (style(rng)) {
    case 0:
      return 1.0;  // tiny: the plain minimum
    case 1:
      return 1.0 + 1e-12;  // tiny with a sliver of a second point
    case 2:
      return std::max(1.0, top);  // huge: every point but one in full
    case 3:
      return std::max(1.0, top + 0.999999);  // huge, just below the limit
    case 4:
      return std::floor(1.0 + u(rng) * top);  // integer: last weight is 0
    default:
      return 1.0 + u(rng) * (top + 0.999 - 1.0 > 0.0 ? top + 0.999 - 1.0 : 0.0);
  }
}

Instance make_instance(std::mt19937_64& rng, int k) {
  std::uniform_int_distribution<std::size_t> size(2, 160);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  Instance in;
  const std::size_t n = size(rng);
  in.a = unit(angle(rng));
  switch (k % 7) {
    case 0:  // uniform random
      in.kind = "random";
      for (std::size_t i = 0; i < n; ++i) in.x.emplace_back(5.0 * u(rng), 5.0 * u(rng));
      break;
    case 1: {  // ties: projections take few distinct values
      in.kind = "ties";
      const Vec2 along{-in.a.y(), in.a.x()};
      std::uniform_int_distribution<int> level(0, 3);
      for (std::size_t i = 0; i < n; ++i) {
        in.x.push_back(in.a * (0.5 * level(rng)) + along * u(rng));
      }
      break;
    }
    case 2: {  // duplicates of a few points
      in.kind = "duplicates";
      std::vector<Vec2> base;
      for (int i = 0; i < 3; ++i) base.emplace_back(u(rng), u(rng));
      std::uniform_int_distribution<int> pick(0, 2);
      for (std::size_t i = 0; i < n; ++i) in.x.push_back(base[static_cast<std::size_t>(pick(rng))]);
      break;
    }
    case 3: {  // collinear along a random line
      in.kind = "collinear";
      const Vec2 p0{u(rng), u(rng)};
      const Vec2 dir = unit(angle(rng));
      for (std::size_t i = 0; i < n; ++i) in.x.push_back(p0 + dir * (3.0 * u(rng)));
      break;
    }
    case 4: {  // collinear on a line perpendicular to a: every d_i equal
      in.kind = "all equal";
      const Vec2 along{-in.a.y(), in.a.x()};
      for (std::size_t i = 0; i < n; ++i) in.x.push_back(in.a * 2.0 + along * u(rng));
      break;
    }
    case 5:  // huge coordinates
      in.kind = "huge";
      for (std::size_t i = 0; i < n; ++i) in.x.emplace_back(1e6 * u(rng), 1e6 * u(rng));
      break;
    default:  // tiny coordinates, a pallet-like face with outliers in front
      in.kind = "tiny face";
      for (std::size_t i = 0; i < n; ++i) {
        const bool outlier = i % 9 == 0;
        in.x.emplace_back(1e-6 * (outlier ? 0.5 + 0.4 * u(rng) : 2.0 + 0.01 * u(rng)),
                          1e-6 * u(rng));
      }
      in.a = Vec2{1.0, 0.0};
      break;
  }
  in.nu = pick_nu(rng, in.x.size());
  return in;
}

TEST(DistFind, EqualsGlpkOptimumOnThousandsOfInstances) {
  std::mt19937_64 rng(20240601);
  EdgeWorkspace ws(512);
  int solved = 0;
  for (int k = 0; k < 3500; ++k) {
    const Instance in = make_instance(rng, k);
    const auto d = projections(in.x, in.a);
    const auto ours = dist_find(in.nu, in.a, in.x, ws);
    ASSERT_TRUE(ours.ok()) << in.kind << " n=" << in.x.size() << " nu=" << in.nu << ": "
                           << what(ours.error());
    const auto glpk = testing::glpk_primal(d, in.nu);
    double scale = 0.0;
    for (double v : d) scale = std::max(scale, std::abs(v));
    scale = std::max(scale, std::numeric_limits<double>::min());
    EXPECT_LE(std::abs(*ours - glpk.objective), 1e-9 * scale)
        << in.kind << " n=" << in.x.size() << " nu=" << in.nu << " ours=" << *ours
        << " glpk=" << glpk.objective;

    // GLPK's maximising rho lies between the floor(nu)-th and (floor(nu)+1)-th smallest d.
    auto sorted = d;
    std::sort(sorted.begin(), sorted.end());
    const auto full = static_cast<std::size_t>(std::floor(in.nu));
    const double lo = full == 0 ? -std::numeric_limits<double>::infinity() : sorted[full - 1];
    EXPECT_GE(glpk.rho, lo - 1e-9 * scale) << in.kind;
    EXPECT_LE(glpk.rho, sorted[full] + 1e-9 * scale) << in.kind;

    // The paper's selection gives the same optimum.
    const auto paper = dist_find(in.nu, in.a, in.x, ws, Selection::kPaper);
    ASSERT_TRUE(paper.ok());
    EXPECT_LE(std::abs(*paper - *ours), 1e-12 * scale) << in.kind;
    ++solved;
  }
  EXPECT_EQ(solved, 3500);
}

TEST(DualSolve, DenseSolutionIsFeasibleAndOptimal) {
  std::mt19937_64 rng(7);
  EdgeWorkspace ws(512);
  for (int k = 0; k < 700; ++k) {
    const Instance in = make_instance(rng, k);
    std::vector<double> lambda(in.x.size(), -1.0);
    for (Selection sel : {Selection::kPaper, Selection::kNthElement}) {
      const auto s = dual_solve(in.nu, in.a, in.x, ws, sel, lambda);
      ASSERT_TRUE(s.ok());
      double sum = 0.0, obj = 0.0;
      Vec2 z{0.0, 0.0};
      const auto d = projections(in.x, in.a);
      for (std::size_t i = 0; i < lambda.size(); ++i) {
        EXPECT_GE(lambda[i], 0.0);
        EXPECT_LE(lambda[i], 1.0 / in.nu * (1.0 + 1e-15));
        sum += lambda[i];
        obj += lambda[i] * d[i];
        z += lambda[i] * in.x[i];
      }
      EXPECT_NEAR(sum, 1.0, 1e-12) << in.kind;
      double scale = 1e-300;
      for (double v : d) scale = std::max(scale, std::abs(v));
      EXPECT_NEAR(obj, s->rho, 1e-12 * scale) << in.kind;
      EXPECT_LE((z - s->centroid).norm(), 1e-9 * std::max(1e-300, scale)) << in.kind;
      EXPECT_EQ(s->support.size(), static_cast<std::size_t>(std::floor(in.nu)) + 1);
    }
  }
}

// Proposition IV.2: min d_i <= rho*.  Proposition IV.3: at most nu points have d_i < rho*.
TEST(DistFind, PropositionsHoldOnRandomAndAdversarialInstances) {
  std::mt19937_64 rng(99);
  EdgeWorkspace ws(512);
  for (int k = 0; k < 5000; ++k) {
    const Instance in = make_instance(rng, k);
    const auto rho = dist_find(in.nu, in.a, in.x, ws);
    ASSERT_TRUE(rho.ok());
    const auto d = projections(in.x, in.a);
    EXPECT_LE(*std::min_element(d.begin(), d.end()), *rho) << in.kind;
    const auto outliers = std::count_if(d.begin(), d.end(), [&](double v) { return v < *rho; });
    EXPECT_LE(static_cast<double>(outliers), in.nu) << in.kind << " nu=" << in.nu;
  }
}

TEST(DistFind, KnownValues) {
  EdgeWorkspace ws(16);
  const std::vector<Vec2> x{{0.0, 0.0}, {10.0, 1.0}, {10.0, -1.0}};
  // nu = 2: half weight on d = 0 and on one d = 10 -> 5 (the primal rho is 10, xi_1 = 10).
  EXPECT_DOUBLE_EQ(*dist_find(2.0, {1.0, 0.0}, x, ws), 5.0);
  EXPECT_DOUBLE_EQ(*dist_find(1.0, {1.0, 0.0}, x, ws), 0.0);
  // nu = 1.5: 2/3 on 0, 1/3 on 10.
  EXPECT_NEAR(*dist_find(1.5, {1.0, 0.0}, x, ws), 10.0 / 3.0, 1e-15);
  // Looking along +y from below: d = {0, 1, -1}.
  EXPECT_DOUBLE_EQ(*dist_find(1.0, {0.0, 1.0}, x, ws), -1.0);
}

TEST(DualSolve, RejectsBadInputWithNamedErrors) {
  EdgeWorkspace ws(4);
  const std::vector<Vec2> three{{1.0, 0.0}, {2.0, 0.0}, {3.0, 0.0}};
  const Vec2 a{1.0, 0.0};
  EXPECT_EQ(what(dual_solve(0.99, a, three, ws).error()), kNuBelowOne);
  EXPECT_EQ(what(dual_solve(-1.0, a, three, ws).error()), kNuBelowOne);
  EXPECT_EQ(what(dual_solve(std::nan(""), a, three, ws).error()), kNuNotFinite);
  EXPECT_EQ(what(dual_solve(std::numeric_limits<double>::infinity(), a, three, ws).error()),
            kNuNotFinite);
  EXPECT_EQ(what(dual_solve(2.0, a, {}, ws).error()), kEmptySet);
  EXPECT_EQ(what(dual_solve(3.0, a, three, ws).error()), kTooFewPoints);  // needs 4
  EXPECT_TRUE(dual_solve(2.999, a, three, ws).ok());
  EXPECT_EQ(what(dual_solve(1.0, Vec2{1.0, 1.0}, three, ws).error()), kNormalNotUnit);
  const std::vector<Vec2> bad{{1.0, 0.0}, {std::nan(""), 0.0}};
  EXPECT_EQ(what(dual_solve(1.0, a, bad, ws).error()), kNonFinitePoint);
  // A NaN in the coordinate the normal ignores is still rejected.
  const std::vector<Vec2> bad_y{{1.0, 0.0}, {1.0, std::numeric_limits<double>::infinity()}};
  EXPECT_EQ(what(dual_solve(1.0, a, bad_y, ws).error()), kNonFinitePoint);
  const std::vector<Vec2> five(5, Vec2{1.0, 1.0});
  EXPECT_EQ(what(dual_solve(1.0, a, five, ws).error()), kCapacity);
  EXPECT_EQ(dual_solve(0.5, a, three, ws).error().code, ErrorCode::kInvalidArgument);
}

TEST(LineFit, RecoversSegmentAndOrientsNormalAwayFromOrigin) {
  std::vector<Vec2> pts;
  const Vec2 c{3.0, 1.0};
  const Vec2 dir = unit(0.3 + std::numbers::pi / 2.0);
  for (int i = 0; i <= 20; ++i) pts.push_back(c + dir * (-0.6 + 0.06 * i));
  const auto seg = line_fit(pts);
  ASSERT_TRUE(seg.ok());
  EXPECT_NEAR((seg->midpoint - c).norm(), 0.0, 1e-12);
  EXPECT_NEAR(seg->width, 1.2, 1e-12);
  EXPECT_NEAR(seg->normal.x(), std::cos(0.3), 1e-12);
  EXPECT_NEAR(seg->normal.y(), std::sin(0.3), 1e-12);
  EXPECT_NEAR(seg->direction.dot(dir), 1.0, 1e-12);  // left of the normal
  EXPECT_NEAR(seg->rms_residual, 0.0, 1e-12);
  EXPECT_EQ(what(line_fit(std::span<const Vec2>(pts.data(), 1)).error()), kTooFewPoints);
}

// Sample a face 1.2 m wide at 0.25 deg steps from the origin.
std::vector<Vec2> face_points(const Vec2& c, double yaw) {
  std::vector<Vec2> pts;
  const Vec2 n = unit(yaw);
  const Vec2 along{-n.y(), n.x()};
  for (int i = 0; i < 600; ++i) {
    const Vec2 ray = unit(-1.3 + 0.004363 * i);
    const double t = n.dot(c) / n.dot(ray);  // where the ray meets the face's line
    const Vec2 p = ray * t;
    if (t > 0.0 && std::abs(along.dot(p - c)) <= 0.6) pts.push_back(p);
  }
  return pts;
}

TEST(EdgeFind, FindsTheClosestFaceAndItsEnds) {
  const double yaw = 10.0 * std::numbers::pi / 180.0;
  const Vec2 c{2.5, 0.1};
  const Vec2 n = unit(yaw);
  const Vec2 along{-n.y(), n.x()};
  std::vector<Vec2> pts = face_points(c, yaw);
  // Deeper structure (the pallet's inside) does not move the closest edge.
  for (int i = 0; i < 30; ++i) pts.push_back(c + n * 0.5 + along * (-0.5 + 0.033 * i));
  EdgeWorkspace ws(512);
  EdgeSweep sweep;
  sweep.nu = 3.0;
  sweep.theta_min = -0.7;
  sweep.theta_max = 0.7;
  sweep.normals = 24;
  const auto edge = edge_find(sweep, pts, ws);
  ASSERT_TRUE(edge.ok());
  EXPECT_NEAR(std::atan2(edge->normal.y(), edge->normal.x()), yaw, 0.01);
  EXPECT_NEAR(along.dot(edge->midpoint - c), 0.0, 0.02);
  EXPECT_NEAR(n.dot(edge->midpoint - c), 0.0, 0.01);
  // The z_j sit nu/2 point spacings inside each end (about 11 mm here).
  EXPECT_GT(edge->width, 1.15);
  EXPECT_LT(edge->width, 1.2);
  // Both selections sweep to the same edge.
  sweep.selection = Selection::kPaper;
  const auto paper = edge_find(sweep, pts, ws);
  ASSERT_TRUE(paper.ok());
  EXPECT_NEAR((paper->midpoint - edge->midpoint).norm(), 0.0, 1e-12);
  sweep.selection = Selection::kNthElement;

  // A return in front of the face is an outlier that pulls rho by only (its depth) / nu.
  const auto clean = dist_find(3.0, n, pts, ws);
  pts.push_back(c - n * 0.3);
  const auto pulled = dist_find(3.0, n, pts, ws);
  EXPECT_NEAR(*clean - *pulled, 0.3 / 3.0, 0.01);

  sweep.normals = 1;
  EXPECT_EQ(what(edge_find(sweep, pts, ws).error()), kBadSweep);
  sweep.normals = 24;
  sweep.nu = 0.5;
  EXPECT_EQ(what(edge_find(sweep, pts, ws).error()), kNuBelowOne);
}

}  // namespace
}  // namespace forklift::perception
