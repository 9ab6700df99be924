#include "perception/pallet_detector.hpp"

#include <algorithm>
#include <cmath>

#include "geometry/pose2.hpp"
#include "perception/face_bound.hpp"
#include "perception/face_runs.hpp"

namespace forklift::perception {

namespace {

constexpr const char* kFewVoiPoints = "too few points in the volume of interest";
constexpr const char* kFewFacePoints = "too few points on the face";
constexpr const char* kEdgeFailed = "no edge found";
// Two faces of neighbouring pallets may touch; closer than this to overlapping they are taken
// for one face seen twice.
constexpr double kOverlapSlack = 0.05;
constexpr const char* kManySlots =
    "more than two slot-wide gaps along the face line and no three columns make a pallet";
constexpr const char* kPeriodic =
    "columns repeat on both sides of every candidate face (a fence or a row of posts)";

double face_spacing(const Vec2& centre, const Vec2& n, double increment) {
  return perception::face_spacing(centre.x(), centre.y(), n.x(), n.y(), increment);
}

// Which face column a position along the face (from the centre, positive left) belongs to:
// 0 left of the left slot's centre, 1 between the slots' centres, 2 right of the right one's.
int face_column(double s, double left_slot_center, double right_slot_center) {
  return s >= left_slot_center ? 0 : s > right_slot_center ? 1 : 2;
}

}  // namespace

PalletDetector::PalletDetector(PalletDetectorConfig config)
    : config_(std::move(config)),
      ws_(hokuyo::kMaxSteps),
      hough_(config_.hough),
      voi_pts_(hokuyo::kMaxSteps),
      box_pts_(hokuyo::kMaxSteps),
      fit_pts_(hokuyo::kMaxSteps),
      set_pts_(hokuyo::kMaxSteps),
      voi_steps_(hokuyo::kMaxSteps),
      residual_(hokuyo::kMaxSteps),
      col_pts_(hokuyo::kMaxSteps),
      rays_(hokuyo::kMaxSteps) {}

PalletDetection PalletDetector::detect(const hokuyo::Scan& scan, const Voi& voi) {
  const PointSet pts = converter_.convert(scan);
  return detect_points(pts, voi, scan.angle_increment_rad);
}

PalletDetection PalletDetector::detect_points(const PointSet& points, const Voi& voi,
                                              double angle_increment_rad) {
  return detect_in(points, voi, angle_increment_rad, true);
}

PalletDetection PalletDetector::detect_in(const PointSet& points, const Voi& voi,
                                          double angle_increment_rad, bool oblique_sweeps) {
  all_points_ = points;
  PointSet in_voi{voi_pts_, voi_steps_, 0};
  cull_to_voi(points, voi, in_voi);
  if (in_voi.size < config_.min_points) {
    PalletDetection d;
    d.reason = kFewVoiPoints;
    d.voi_points = in_voi.size;
    return d;
  }
  PalletDetection d = config_.estimator == FaceEstimator::kHough
                          ? detect_hough(in_voi, voi, angle_increment_rad)
                          : detect_edgefind(in_voi, voi, angle_increment_rad);
  // Only when the head-on sweep failed for how the face was seen, not for what stands there (too
  // few returns, columns repeating like a fence's), and no face normal is known.
  const bool refused_for_what_it_is =
      d.reason == kFewFacePoints || d.reason == kPeriodic || d.reason == kManySlots;
  if (oblique_sweeps && config_.estimator == FaceEstimator::kEdgeFind && !d.detected &&
      !voi.has_normal && !refused_for_what_it_is && config_.oblique_offset_rad > 0.0) {
    detect_oblique(in_voi, voi, angle_increment_rad, d);
  }
  d.voi_points = in_voi.size;
  return d;
}

// A face seen 40 deg or more off its normal is outside EDGEFIND's sweep, and on a stringer pallet
// the stringers' sides (long, dense lines through the slots) win the orientation consensus over
// the few returns of the column fronts. Sweeps centred either side of the bearing give the face
// its own chance; the classifier decides. What they find counts only 30-65 deg off the line of
// sight: nearer head-on it was the first sweep's to find (what that refused is not taken from a
// sweep started elsewhere), and beyond 65 deg a face is a few rays a column (the side of a stack
// seen edge-on passes for one).
void PalletDetector::detect_oblique(const PointSet& voi_points, const Voi& voi, double increment,
                                    PalletDetection& d) {
  const double bearing = std::atan2(voi.y_m, voi.x_m);
  for (const double side : {1.0, -1.0}) {
    Voi oblique = voi;
    oblique.has_normal = true;
    oblique.normal_rad = bearing + side * config_.oblique_offset_rad;
    oblique.normal_half_span_rad = config_.oblique_half_span_rad;
    PalletDetection o = detect_edgefind(voi_points, oblique, increment);
    const double off_sight = std::abs(geometry::wrap_angle(o.yaw_rad - std::atan2(o.y_m, o.x_m)));
    if (o.detected && off_sight >= config_.oblique_min_off_sight_rad &&
        off_sight <= config_.oblique_max_off_sight_rad) {
      o.oblique = true;
      d = o;
      return;
    }
  }
}

bool PalletDetector::measure_slots(const Vec2& centre, const Vec2& along, double spacing,
                                   PalletFeatures& f, const char*& reason) {
  const double off = config_.slot_probe_offset_m;
  // DISTFIND along `dir` from `origin` over the box points on one side of it; the paper's sets
  // X2..X5 (section V), built one at a time in set_pts_.
  const auto probe = [&](const Vec2& origin, const Vec2& dir, bool beyond, double& rho) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < box_count_; ++i) {
      const Vec2 q = box_pts_[i] - origin;
      const bool is_beyond = dir.dot(q) >= 0.0;
      if (is_beyond == beyond) set_pts_[k++] = q;
    }
    const Vec2 a = beyond ? dir : Vec2(-dir);
    if (k == 1 && config_.single_point_slots) {
      // One return (a stringer at range): LP (1) with nu = 1 is then solved by that point.
      rho = a.dot(set_pts_[0]) - (config_.refine_face ? 0.5 * spacing : 0.0);
      return true;
    }
    auto r = dist_find(config_.slot_nu, a, std::span<const Vec2>(set_pts_.data(), k), ws_,
                       config_.selection);
    if (!r) return false;
    rho = *r - (config_.refine_face ? 0.5 * config_.slot_nu * spacing : 0.0);
    return true;
  };
  const Vec2 left_origin = centre + along * off;
  const Vec2 right_origin = centre - along * off;
  double rho = 0.0;
  if (!probe(left_origin, along, true, rho))
    return reason = "too few points beyond the left slot", false;
  f.far_left = off + rho;
  if (!probe(left_origin, along, false, rho))
    return reason = "too few points inside the left slot", false;
  f.near_left = off - rho;
  if (!probe(right_origin, Vec2(-along), true, rho))
    return reason = "too few points beyond the right slot", false;
  f.far_right = off + rho;
  if (!probe(right_origin, Vec2(-along), false, rho))
    return reason = "too few points inside the right slot", false;
  f.near_right = off - rho;
  f.slot_width_left = f.far_left - f.near_left;
  f.slot_width_right = f.far_right - f.near_right;
  f.slot_center_left = 0.5 * (f.far_left + f.near_left);
  f.slot_center_right = -0.5 * (f.far_right + f.near_right);
  return true;
}

bool PalletDetector::refit_by_columns(const PalletFeatures& f, Vec2& centre, Vec2& n) {
  const double sigma = config_.range_sigma_m;
  Vec2 fn = n;
  Vec2 fc = centre;
  for (int pass = 0; pass < 2; ++pass) {
    const Vec2 u{-fn.y(), fn.x()};
    std::size_t kept = 0;
    const auto in_column = [&f](int col, double s) {
      return face_column(s, f.slot_center_left, f.slot_center_right) == col;
    };
    for (int col = 0; col < 3; ++col) {
      std::size_t k = 0;
      for (std::size_t i = 0; i < box_count_; ++i) {
        const Vec2 q = box_pts_[i] - fc;
        if (in_column(col, u.dot(q))) residual_[k++] = fn.dot(q);
      }
      if (k == 0) return false;
      // The front: the nearest depth with another return within 4 sigma behind it (in a column
      // of four or more; with fewer there is no telling an outlier, so the nearest). Then a
      // trimmed mean from there (the returns within 2.5 sigma, three times): a column's nearest
      // return sits sigmas in front of its face when the column has many returns.
      const auto first = residual_.begin();
      std::sort(first, first + static_cast<std::ptrdiff_t>(k));
      std::size_t a = 0;
      if (k >= 4) {
        while (a + 1 < k && residual_[a + 1] - residual_[a] > 4.0 * sigma) ++a;
        if (a + 1 >= k) return false;
      }
      double face = residual_[a];
      for (int it = 0; it < 3; ++it) {
        double sum = 0.0;
        int cnt = 0;
        for (std::size_t j = a; j < k && residual_[j] <= face + 2.5 * sigma; ++j) {
          if (residual_[j] >= face - 2.5 * sigma) {
            sum += residual_[j];
            ++cnt;
          }
        }
        if (cnt == 0) break;
        face = sum / cnt;
      }
      // Keep the column's returns within 2.5 sigma of its face depth.
      for (std::size_t i = 0; i < box_count_; ++i) {
        const Vec2 q = box_pts_[i] - fc;
        if (in_column(col, u.dot(q)) && std::abs(fn.dot(q) - face) <= 2.5 * sigma) {
          col_pts_[kept++] = box_pts_[i];
        }
      }
    }
    const auto fit = line_fit(std::span<const Vec2>(col_pts_.data(), kept));
    if (kept < 3 || !fit) return false;
    fn = fit->normal;
    // The old centre moved onto the new line (the lateral position stays the face ends').
    fc = fc + fn * fn.dot(fit->midpoint - fc);
  }
  n = fn;
  centre = fc;
  return true;
}

PalletDetection PalletDetector::detect_edgefind(const PointSet& voi_points, const Voi& voi,
                                                double increment) {
  PalletDetection d;
  const double centre_normal = voi.has_normal ? voi.normal_rad : std::atan2(voi.y_m, voi.x_m);
  const double normal_span =
      voi.has_normal ? voi.normal_half_span_rad : config_.sweep_half_span_rad;
  EdgeSweep sweep{config_.edge_nu, centre_normal - normal_span, centre_normal + normal_span,
                  config_.edge_normals, config_.selection};
  const auto edge = edge_find(sweep, voi_points.view(), ws_);
  if (!edge) {
    d.reason = kEdgeFailed;
    return d;
  }
  Vec2 centre = edge->midpoint;
  Vec2 n = edge->normal;
  Vec2 u = edge->direction;
  double width = edge->width;

  // The box of depth epsilon and the edge's width (plus a margin) around the edge.
  box_count_ = 0;
  const double half_depth = 0.5 * config_.box_depth_m;
  // EDGEFIND's ends are nu-point averages, up to nu spacings inside the face (sparse stringers).
  const double half_width =
      0.5 * width + config_.box_margin_m + config_.edge_nu * face_spacing(centre, n, increment);
  for (std::size_t i = 0; i < voi_points.size; ++i) {
    const Vec2 q = voi_points.points[i] - centre;
    if (std::abs(n.dot(q)) <= half_depth && std::abs(u.dot(q)) <= half_width) {
      box_pts_[box_count_++] = voi_points.points[i];
    }
  }
  d.face_points = box_count_;
  if (box_count_ < config_.min_face_points) {
    d.reason = kFewFacePoints;
    return d;
  }

  double spacing = face_spacing(centre, n, increment);
  if (config_.refine_face) {
    // The candidate face returns: within epsilon/2 of the edge and as far along it as the widest
    // pallet face reaches from EDGEFIND's centre (its ends are nu-point averages and can sit
    // inside the face by more than a sparse stringer).
    const Vec2 c0 = centre;
    const double reach =
        std::max(half_width, 0.5 * config_.classifier.face_width.max) + config_.box_margin_m;
    // Deep enough for the ends of a face whose normal is off by the whole search span.
    const double span = config_.refine_coarse_step_rad * config_.refine_coarse_steps;
    const double cand_depth = half_depth + reach * std::sin(span);
    std::size_t m_count = 0;
    for (std::size_t i = 0; i < voi_points.size; ++i) {
      const Vec2 q = voi_points.points[i] - c0;
      if (std::abs(n.dot(q)) <= cand_depth && std::abs(u.dot(q)) <= reach) {
        fit_pts_[m_count++] = voi_points.points[i];
      }
    }
    const std::span<const Vec2> cand(fit_pts_.data(), m_count);
    // Orientation by consensus: around EDGEFIND's normal, the normal whose closest edge
    // (DISTFIND) has the most returns on it. Block sides seen through the slots (long on
    // stringer pallets) tilt EDGEFIND's z_j by degrees; they never lie on the face line.
    // DISTFIND's soft minimum sits about 2 sigmas in front of a noisy face: the band counted as
    // "on the line" runs from 1 sigma before it to 5 behind.
    const double band_lo = 1.0 * config_.range_sigma_m, band_hi = 5.0 * config_.range_sigma_m;
    const double tight = 2.0 * config_.range_sigma_m;
    double best_theta = std::atan2(n.y(), n.x()), best_rho = n.dot(c0);
    std::size_t best_count = 0;
    const auto search = [&](double theta0, double step, int steps) {
      for (int j = -steps; j <= steps; ++j) {
        const double th = theta0 + step * j;
        const Vec2 a{std::cos(th), std::sin(th)};
        auto rho = dist_find(config_.edge_nu, a, cand, ws_, config_.selection);
        if (!rho) return;
        // The face's own offset: the median projection in the band; then count the returns
        // within 2 sigmas of it (a tilted line through one block and its side scores less).
        std::size_t in_band = 0;
        for (const Vec2& p : cand) {
          const double e = a.dot(p) - *rho;
          if (e >= -band_lo && e <= band_hi) residual_[in_band++] = e;
        }
        if (in_band == 0) continue;
        const auto mid = residual_.begin() + static_cast<std::ptrdiff_t>(in_band / 2);
        std::nth_element(residual_.begin(), mid,
                         residual_.begin() + static_cast<std::ptrdiff_t>(in_band));
        const double offset = *rho + *mid;
        std::size_t count = 0;
        for (const Vec2& p : cand) {
          count += std::abs(a.dot(p) - offset) <= tight ? 1u : 0u;
        }
        if (count > best_count) {
          best_count = count;
          best_theta = th;
          best_rho = offset;
        }
      }
    };
    // Coarse to fine: EDGEFIND's normal first (j = 0 wins ties), then around the best.
    search(best_theta, config_.refine_coarse_step_rad, config_.refine_coarse_steps);
    search(best_theta, config_.refine_fine_step_rad, config_.refine_fine_steps);
    // Total least squares on the returns near that line, narrowing from 3 to 2.5 sigmas.
    Vec2 fn{std::cos(best_theta), std::sin(best_theta)};
    // The point of that line nearest EDGEFIND's midpoint.
    Vec2 fm = c0 - fn * (fn.dot(c0) - best_rho);
    for (const double sigmas : {3.0, 2.5}) {
      const double tol = std::max(sigmas * config_.range_sigma_m, 0.005);
      std::size_t k = 0;
      for (const Vec2& p : cand) {
        if (std::abs(fn.dot(p - fm)) <= tol) box_pts_[k++] = p;
      }
      auto refit = line_fit(std::span<const Vec2>(box_pts_.data(), k));
      if (k < config_.min_face_points || !refit) break;
      fn = refit->normal;
      fm = refit->midpoint;
    }
    n = fn;
    u = Vec2{-fn.y(), fn.x()};
    spacing = face_spacing(fm, n, increment);
    // The face extent: the returns within the box depth of the refined line (an end stringer at
    // range may be one mixed pixel behind the face), each end pushed out by half a spacing (the
    // extreme return sits on average that far inside the true end). Then the box of depth
    // epsilon around the refined face, for the slots.
    const double on_line = half_depth;
    double lo = 0.0, hi = 0.0;
    bool any = false;
    for (const Vec2& p : cand) {
      if (std::abs(n.dot(p - fm)) > on_line) continue;
      const double t = u.dot(p - fm);
      lo = any ? std::min(lo, t) : t;
      hi = any ? std::max(hi, t) : t;
      any = true;
    }
    // What else stands in the face's plane (a rack upright, the next pallet, a post) is more
    // runs of returns along the line: with more than three, each three consecutive runs are a
    // candidate face, and the most typical one the classifier accepts is the pallet.
    // The runs are taken from the whole scan, a face width beyond the candidate region on each
    // side: whether columns repeat beyond a candidate face is decided on what is really there,
    // not on what the volume of interest happens to cut off. Candidate faces must be centred in
    // the volume of interest.
    std::size_t on_line_count = 0;
    const double run_reach = reach + config_.classifier.face_width.max;
    for (const Vec2& p : all_points_.view()) {
      const Vec2 q = p - fm;
      if (std::abs(n.dot(q)) <= on_line && std::abs(u.dot(q)) <= run_reach) {
        residual_[on_line_count++] = u.dot(q);
      }
    }
    const std::size_t runs = split_into_runs(std::span<double>(residual_.data(), on_line_count),
                                             run_gap(spacing), runs_);
    if (runs > 3 && runs <= runs_.size()) {
      PalletDetection best;
      const char* periodic_reason = nullptr;
      for (std::size_t i = 0; i + 2 < runs; ++i) {
        const Vec2 middle = fm + u * (0.5 * (runs_[i].lo_m + runs_[i + 2].hi_m));
        if ((middle - Vec2{voi.x_m, voi.y_m}).norm() > voi.radius_m) continue;
        PalletDetection t = d;
        if (!face_from_runs(cand, fm, n, i, half_depth, increment, voi_points, t)) continue;
        if (periodic_beyond(i, runs, t.features.spacing_m)) {
          periodic_reason = kPeriodic;
          continue;
        }
        if (!best.detected || t.classification.score < best.classification.score) best = t;
      }
      if (best.detected) {
        best.face_runs = runs;
        return best;
      }
      if (periodic_reason) {
        d.reason = periodic_reason;
        d.face_runs = runs;
        return d;
      }
      // No three runs make a pallet. The whole extent still may (a column split in two by
      // dropouts), but not when it holds more than the two slot-wide gaps of one face.
      std::size_t wide_gaps = 0;
      for (std::size_t i = 0; i + 1 < runs; ++i) {
        const double gap = runs_[i + 1].lo_m - runs_[i].hi_m;
        if (runs_[i].hi_m >= lo && runs_[i + 1].lo_m <= hi &&
            gap >= config_.classifier.slot_width.min - spacing) {
          ++wide_gaps;
        }
      }
      if (wide_gaps > 2) {
        d.reason = kManySlots;
        d.face_runs = runs;
        return d;
      }
    }
    d.face_runs = runs;
    fill_box(voi_points, fm, n, u, lo, hi, half_depth);
    d.face_points = box_count_;
    centre = fm + u * (0.5 * (lo + hi));
    width = hi - lo + spacing;
  }
  finish(centre, n, width, spacing, d);
  return d;
}

bool PalletDetector::face_from_runs(std::span<const Vec2> cand, const Vec2& origin, const Vec2& n,
                                    std::size_t first, double half_depth, double increment,
                                    const PointSet& voi_points, PalletDetection& d) {
  // The line again, through the returns of these three runs only: a neighbour or a post in
  // nearly the same plane must not tilt it.
  const Vec2 u{-n.y(), n.x()};
  const double lo = runs_[first].lo_m, hi = runs_[first + 2].hi_m;
  const double tol = std::max(2.5 * config_.range_sigma_m, 0.005);
  std::size_t k = 0;
  for (const Vec2& p : cand) {
    const Vec2 q = p - origin;
    const double t = u.dot(q);
    if (t >= lo && t <= hi && std::abs(n.dot(q)) <= tol) col_pts_[k++] = p;
  }
  Vec2 fn = n, fm = origin;
  if (const auto fit = line_fit(std::span<const Vec2>(col_pts_.data(), k));
      k >= config_.min_face_points && fit) {
    fn = fit->normal.dot(n) < 0.0 ? Vec2(-fit->normal) : fit->normal;
    fm = fit->midpoint;
  }
  const Vec2 fu{-fn.y(), fn.x()};
  // The runs' ends measured along the new line.
  const double shift = fu.dot(origin - fm);
  const double new_lo = lo + shift, new_hi = hi + shift;
  fill_box(voi_points, fm, fn, fu, new_lo, new_hi, half_depth);
  d.face_points = box_count_;
  const double spacing = face_spacing(fm, fn, increment);
  finish(fm + fu * (0.5 * (new_lo + new_hi)), fn, new_hi - new_lo + spacing, spacing, d);
  return d.detected;
}

bool PalletDetector::periodic_beyond(std::size_t first, std::size_t runs, double spacing) const {
  // A fence (or any row of posts) repeats its column and gap on both sides of any three posts;
  // a pallet's neighbours do not, unless they stand exactly a slot away with columns of its
  // width. Both sides must repeat, within a tolerance of a few centimetres.
  if (first == 0 || first + 3 >= runs) return false;
  // Two spacings: each run's end is known to within one spacing.
  const double tolerance = std::max(0.03, 2.0 * spacing);
  const auto width = [this](std::size_t i) { return runs_[i].hi_m - runs_[i].lo_m; };
  const auto gap = [this](std::size_t i) { return runs_[i + 1].lo_m - runs_[i].hi_m; };
  const bool right = std::abs(gap(first - 1) - gap(first)) < tolerance &&
                     std::abs(width(first - 1) - width(first)) < tolerance;
  const bool left = std::abs(gap(first + 2) - gap(first + 1)) < tolerance &&
                    std::abs(width(first + 3) - width(first + 2)) < tolerance;
  return right && left;
}

bool PalletDetector::drop_recessed_column(const PalletFeatures& f, Vec2& centre, Vec2& n,
                                          double& yaw_ambiguity) {
  // A pallet's face is its front-most plane: a broken column lies behind it, never in front.
  // With three column fronts (mean depth of each column's returns near the line), the face is
  // the line through two of them with the third behind or on it. When the three are not on one
  // line within their noise, and exactly one pair leaves the third behind, the line is refitted
  // on that pair's returns (a line through both outer columns, one of them broken 2-6 cm back,
  // is off by degrees and leaves the sound middle column in front of it).
  const double sigma = config_.range_sigma_m;
  const Vec2 u{-n.y(), n.x()};
  const auto column_of = [&f](double s) {
    return face_column(s, f.slot_center_left, f.slot_center_right);
  };
  std::array<double, 3> sum_s{}, sum_d{};
  std::array<std::size_t, 3> count{};
  // Near the line only: a stringer's long side seen at an angle lies farther behind its front.
  const double band = std::max(4.0 * sigma, 0.03);
  for (std::size_t i = 0; i < box_count_; ++i) {
    const Vec2 q = box_pts_[i] - centre;
    const double depth = n.dot(q);
    if (std::abs(depth) > band) continue;
    const int c = column_of(u.dot(q));
    sum_s[c] += u.dot(q);
    sum_d[c] += depth;
    ++count[c];
  }
  std::array<double, 3> s{}, dep{};
  for (int c = 0; c < 3; ++c) {
    if (count[c] == 0) return false;
    s[c] = sum_s[c] / static_cast<double>(count[c]);
    dep[c] = sum_d[c] / static_cast<double>(count[c]);
  }
  // The residual of column k from the line through i and j, and its tolerance (three sigmas of
  // the three column means).
  const auto residual = [&](int i, int j, int k) {
    const double t = (s[k] - s[i]) / (s[j] - s[i]);
    return dep[k] - (dep[i] + t * (dep[j] - dep[i]));
  };
  double inverse_counts = 0.0;
  for (int c = 0; c < 3; ++c) inverse_counts += 1.0 / static_cast<double>(count[c]);
  const double tolerance = 3.0 * sigma * std::sqrt(inverse_counts);
  constexpr std::array<std::array<int, 3>, 3> kPairs{{{0, 1, 2}, {1, 2, 0}, {0, 2, 1}}};
  int accepted = -1, behind = 0;
  for (int p = 0; p < 3; ++p) {
    const auto [i, j, k] = kPairs[p];
    if (std::abs(s[j] - s[i]) < 1e-6) return false;
    const double r = residual(i, j, k);
    if (r < -tolerance) continue;  // the third column in front: not the face
    if (r > tolerance) {
      ++behind;
      accepted = p;
    }
  }
  if (behind == 2) {
    // A V: the middle column in front of the outer ones. Either outer column may be the broken
    // one, and the two readings differ in yaw: one scan cannot tell, so the line stays and the
    // yaw is reported as uncertain by half the difference.
    const double a = std::atan((dep[1] - dep[0]) / (s[1] - s[0]));
    const double b = std::atan((dep[2] - dep[1]) / (s[2] - s[1]));
    yaw_ambiguity = 0.5 * std::abs(a - b);
    return false;
  }
  if (behind != 1) return false;  // collinear (nothing to do) or no single broken column
  const auto [i, j, k] = kPairs[accepted];
  (void)k;
  std::size_t kept = 0;
  for (std::size_t m = 0; m < box_count_; ++m) {
    const Vec2 q = box_pts_[m] - centre;
    if (std::abs(n.dot(q)) > band) continue;
    const int c = column_of(u.dot(q));
    if (c == i || c == j) col_pts_[kept++] = box_pts_[m];
  }
  const auto fit = line_fit(std::span<const Vec2>(col_pts_.data(), kept));
  if (kept < 3 || !fit) return false;
  const Vec2 fn = fit->normal.dot(n) < 0.0 ? Vec2(-fit->normal) : fit->normal;
  centre = centre + fn * fn.dot(fit->midpoint - centre);
  n = fn;
  return true;
}

void PalletDetector::fill_box(const PointSet& voi_points, const Vec2& origin, const Vec2& n,
                              const Vec2& u, double lo, double hi, double half_depth) {
  box_count_ = 0;
  for (std::size_t i = 0; i < voi_points.size; ++i) {
    const Vec2 q = voi_points.points[i] - origin;
    const double t = u.dot(q);
    if (std::abs(n.dot(q)) <= half_depth && t >= lo - config_.box_margin_m &&
        t <= hi + config_.box_margin_m) {
      box_pts_[box_count_++] = voi_points.points[i];
    }
  }
}

void PalletDetector::finish(Vec2 centre, Vec2 n, double width, double spacing, PalletDetection& d) {
  Vec2 u{-n.y(), n.x()};
  d.features.face_width = width;
  d.features.spacing_m = spacing;
  if (!measure_slots(centre, u, spacing, d.features, d.reason)) return;
  d.classification = classify(d.features, config_.classifier);
  if (!d.classification.accepted) {
    d.reason = d.classification.rejection.reason;
    return;
  }
  const bool stringer =
      config_.classifier.types[static_cast<std::size_t>(d.classification.type_index)].stringer;
  if (config_.refine_face && config_.refit_columns && stringer &&
      refit_by_columns(d.features, centre, n)) {
    u = Vec2{-n.y(), n.x()};
  }
  double yaw_ambiguity = 0.0;
  if (config_.refine_face && drop_recessed_column(d.features, centre, n, yaw_ambiguity)) {
    u = Vec2{-n.y(), n.x()};
    d.recessed_column = true;
  }
  // Symmetric slots locate the centre independently of the face ends; average both estimates.
  const double shift = config_.refine_face
                           ? 0.25 * (d.features.slot_center_left + d.features.slot_center_right)
                           : 0.0;
  centre += u * shift;
  d.detected = true;
  d.reason = "";
  d.x_m = centre.x();
  d.y_m = centre.y();
  d.yaw_rad = std::atan2(n.y(), n.x());
  d.width_m = width;
  d.left = {d.features.slot_center_left - shift, d.features.slot_width_left};
  d.right = {d.features.slot_center_right - shift, d.features.slot_width_right};
  assess(d, centre, n, spacing);
  d.sigma_yaw_rad = std::hypot(d.sigma_yaw_rad, yaw_ambiguity);
  d.yaw_ambiguous = yaw_ambiguity > 0.0;
}

void PalletDetector::assess(PalletDetection& d, const Vec2& centre, const Vec2& n, double spacing) {
  const double sigma = config_.range_sigma_m;
  const Vec2 u{-n.y(), n.x()};
  const double tol = std::max(2.5 * sigma, 0.005);
  std::size_t k = 0;
  std::array<std::size_t, 3> per_column{};
  double sin_sum = 0.0;
  for (std::size_t i = 0; i < box_count_; ++i) {
    const Vec2 q = box_pts_[i] - centre;
    if (std::abs(n.dot(q)) > tol) continue;
    const double r = box_pts_[i].norm();
    const double cos_incidence = r > 0.0 ? std::abs(n.dot(box_pts_[i])) / r : 1.0;
    const double s = u.dot(q);
    rays_[k++] = FaceRay{s, cos_incidence};
    sin_sum += std::sqrt(std::max(0.0, 1.0 - cos_incidence * cos_incidence));
    // Columns split at the slot centres, as in the column refit.
    ++per_column[static_cast<std::size_t>(face_column(s, d.left.center_m, d.right.center_m))];
  }
  const LineBound b = line_fit_bound(std::span<const FaceRay>(rays_.data(), k), sigma);
  d.sigma_yaw_rad = b.sigma_yaw_rad;
  d.sigma_depth_m = b.sigma_offset_m;
  // Each edge: uniform within one spacing (sigma spacing / sqrt 12) and the range noise moved
  // along the face by the incidence (sigma sin a). The centre is half the extent's midpoint
  // (two edges) and half the slots' symmetry centre (four edges, an eighth each):
  // var = var_edge (1/8 + 1/16).
  const double mean_sin = k > 0 ? sin_sum / static_cast<double>(k) : 0.0;
  const double var_edge = spacing * spacing / 12.0 + sigma * sigma * mean_sin * mean_sin;
  d.sigma_lateral_m = std::sqrt(var_edge * (1.0 / 8.0 + 1.0 / 16.0));
  d.min_column_returns = std::min({per_column[0], per_column[1], per_column[2]});
  d.quality = std::min(1.0, static_cast<double>(d.min_column_returns) / 3.0);
}

PalletDetection PalletDetector::detect_hough(const PointSet& voi_points, const Voi& voi,
                                             double increment) {
  PalletDetection d;
  const Vec2 c{voi.x_m, voi.y_m};
  const double bearing = voi.has_normal ? voi.normal_rad : std::atan2(c.y(), c.x());
  const double normal_span =
      voi.has_normal ? voi.normal_half_span_rad : config_.sweep_half_span_rad;
  const double range = c.norm();
  const auto face = hough_.estimate(voi_points.view(), bearing - normal_span, bearing + normal_span,
                                    std::max(0.0, range - voi.radius_m), range + voi.radius_m,
                                    range * std::abs(increment));
  if (!face) {
    d.reason = face.error().what;
    return d;
  }
  d.face_points = face->inliers;
  const auto& lo = face->seg_lo;
  const auto& hi = face->seg_hi;
  const std::size_t last = face->segments - 1;
  const double t_right = lo[0];
  const double t_left = hi[last];
  const double t_mid = 0.5 * (t_left + t_right);
  PalletFeatures& f = d.features;
  f.face_width = (face->left_end - face->right_end).norm();
  // Segments run right to left; the slots are the gaps between consecutive ones.
  f.near_right = t_mid - lo[1];
  f.far_right = t_mid - hi[0];
  f.near_left = hi[last - 1] - t_mid;
  f.far_left = lo[last] - t_mid;
  f.slot_width_left = f.far_left - f.near_left;
  f.slot_width_right = f.far_right - f.near_right;
  f.slot_center_left = 0.5 * (f.far_left + f.near_left);
  f.slot_center_right = -0.5 * (f.far_right + f.near_right);
  d.classification = classify(f, config_.classifier);
  if (!d.classification.accepted) {
    d.reason = d.classification.rejection.reason;
    return d;
  }
  // Seed 001: alpha = asin(delta d / nominal width), the sign from which end is farther.
  const double nominal =
      config_.classifier.types[static_cast<std::size_t>(d.classification.type_index)]
          .face_width.nominal;
  const double dd = face->left_end.x() - face->right_end.x();
  const double yaw = -std::asin(std::clamp(dd / nominal, -1.0, 1.0));
  const Vec2 centre = 0.5 * (face->left_end + face->right_end);
  d.detected = true;
  d.reason = "";
  d.x_m = centre.x();
  d.y_m = centre.y();
  d.yaw_rad = yaw;
  d.width_m = f.face_width;
  d.left = {f.slot_center_left, f.slot_width_left};
  d.right = {f.slot_center_right, f.slot_width_right};
  return d;
}

std::span<const PalletDetection> PalletDetector::detect_all(const hokuyo::Scan& scan) {
  const PointSet pts = converter_.convert(scan);
  return detect_all_points(pts, scan.angle_increment_rad);
}

std::span<const PalletDetection> PalletDetector::detect_all_points(const PointSet& points,
                                                                   double angle_increment_rad) {
  found_count_ = 0;
  double arc = config_.search_stride_m;  // the first point is a candidate
  const double max_r2 = config_.search_max_range_m * config_.search_max_range_m;
  for (std::size_t i = 0; i < points.size; ++i) {
    if (i > 0) arc += (points.points[i] - points.points[i - 1]).norm();
    if (arc < config_.search_stride_m) continue;
    const Vec2 p = points.points[i];
    if (p.squaredNorm() > max_r2) continue;
    arc = 0.0;
    const Voi voi{p.x(), p.y(), config_.search_radius_m};
    // Without the operator's volume of interest the oblique sweeps stay off: every window of
    // the scan would get three chances to see a pallet in clutter.
    const PalletDetection det = detect_in(points, voi, angle_increment_rad, false);
    if (!det.detected) continue;
    bool merged = false;
    for (std::size_t j = 0; j < found_count_; ++j) {
      PalletDetection& other = found_[j];
      // Structure inside a pallet (stringer sides, block rows seen through the slots) can look
      // like a face behind the real one: a "face" within the footprint of a nearer one is the
      // same pallet, and the nearer face is the one the tines enter. This comes first: such a
      // face can be closer than merge_distance_m (the stringer sides 0.35 m in on a GMA) and
      // then must not win on typicality.
      const PalletDetection& front =
          std::hypot(det.x_m, det.y_m) < std::hypot(other.x_m, other.y_m) ? det : other;
      const PalletDetection& back = &front == &det ? other : det;
      const Vec2 n{std::cos(front.yaw_rad), std::sin(front.yaw_rad)};
      const Vec2 e{back.x_m - front.x_m, back.y_m - front.y_m};
      const double depth = n.dot(e);
      const double lateral = std::abs(n.x() * e.y() - n.y() * e.x());
      // Two estimates of one face differ by far less than half the box depth.
      if (depth > 0.5 * config_.box_depth_m && depth < config_.max_pallet_depth_m &&
          lateral < 0.5 * front.width_m) {
        if (&front == &det) other = det;
        merged = true;
        break;
      }
      // Two faces in one plane that overlap along it cannot both be pallets (a face merged
      // from one pallet's column and its neighbour's overlaps both): the more typical stays.
      const bool overlapping = std::abs(depth) <= 0.5 * config_.box_depth_m &&
                               lateral < 0.5 * (front.width_m + back.width_m) - kOverlapSlack;
      if (overlapping ||
          std::hypot(other.x_m - det.x_m, other.y_m - det.y_m) < config_.merge_distance_m) {
        if (det.classification.score < other.classification.score) other = det;
        merged = true;
        break;
      }
    }
    if (!merged && found_count_ < found_.size()) found_[found_count_++] = det;
  }
  return {found_.data(), found_count_};
}

}  // namespace forklift::perception
