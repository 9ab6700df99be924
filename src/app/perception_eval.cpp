#include "app/perception_eval.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "geometry/pose2.hpp"
#include "perception/face_bound.hpp"
#include "perception/scan_file.hpp"
#include "perception/target_rule.hpp"
#include "perception/truck_detector.hpp"
#include "sim/lidar_model.hpp"
#include "sim/ray_caster.hpp"
#include "sim/scene.hpp"
#include "sim/scene_conditions.hpp"

namespace forklift::app {

namespace {

using geometry::kDegToRad;
using nlohmann::json;

double wrap(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}

json percentiles(std::vector<double> v, double scale = 1.0) {
  if (v.empty()) return nullptr;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    return scale * v[static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)))];
  };
  return {{"p50", at(0.5)}, {"p95", at(0.95)}, {"max", scale * v.back()}};
}

struct Band {
  Band(double l, double h) : lo(l), hi(h) {}
  double lo, hi;
  int trials = 0, detected = 0;
  std::vector<double> lateral, depth, yaw, width;
  // Cramér-Rao bounds (sigma) from the true rays on the front face: all of them, and only those
  // away from depth edges (no possible mixed pixel); the face-point counts.
  std::vector<double> yaw_sigma, yaw_sigma_clean, depth_sigma, face_points, clean_points;
  // The lateral position's bound: six edges (two face ends, four slot edges), each known only to
  // within one point spacing s (the last return on a block and the first ray past it). For n
  // samples with uniform errors the best location estimate has variance s^2 / (2 (n+1) (n+2))
  // (the midrange's), so sigma >= s / sqrt(112): no estimator does better from one scan.
  std::vector<double> lateral_sigma;
  int unbounded = 0;          // trials with fewer than two distinct face points
  int all_columns_hit = 0;    // trials in which each of the three face columns has a ray
  int all_columns_clean = 0;  // trials in which each of the three face columns has a clean ray
  // Detections whose error lies within 1.96 of their own sigma (95 % if the sigmas are honest).
  int lateral_within = 0, depth_within = 0, yaw_within = 0;
  std::vector<double> quality;
};

// The p95 of |e| when each trial's error is N(0, sigma_k^2): solves mean_k erf(x / (sigma_k
// sqrt 2)) = 0.95 by bisection.
double mixture_p95(const std::vector<double>& sigma) {
  if (sigma.empty()) return 0.0;
  double hi = 0.0;
  for (double v : sigma) hi = std::max(hi, 4.0 * v);
  double lo = 0.0;
  for (int it = 0; it < 100; ++it) {
    const double x = 0.5 * (lo + hi);
    double f = 0.0;
    for (double v : sigma) f += std::erf(x / (v * std::numbers::sqrt2));
    (f / static_cast<double>(sigma.size()) < 0.95 ? lo : hi) = x;
  }
  return 0.5 * (lo + hi);
}

// The rays of the tine lidar (at its true pose, extrinsic error included) that hit the pallet's
// front face (block or stringer faces in the face plane), from the scene's exact geometry:
// where each meets the face (along the face from the face centre, positive left) and the cosine
// of its incidence. `clean` keeps only rays whose scan neighbours are not across a depth edge
// (where the scanner can return a mixed pixel).
void true_face_rays(const sim::Scene& scene, const sim::RayCaster& caster,
                    const sim::LidarModel& lidar, const Eigen::Isometry3d& nominal_pose,
                    const sim::NoiseSpec& noise, std::vector<perception::FaceRay>& all,
                    std::vector<perception::FaceRay>& clean, int& columns, int& clean_columns) {
  all.clear();
  clean.clear();
  columns = 0;
  clean_columns = 0;
  const sim::SceneObject* pallet = nullptr;
  int pallet_index = -1;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    if (scene.objects[i].kind == sim::ObjectKind::kPallet) {
      pallet = &scene.objects[i];
      pallet_index = static_cast<int>(i);
      break;
    }
  }
  if (!pallet) return;
  const Eigen::Isometry3d pose = nominal_pose * lidar.extrinsic_error();
  const sim::LidarGeometry& g = lidar.geometry();
  const double c = std::cos(pallet->yaw_rad), sn = std::sin(pallet->yaw_rad);
  const Eigen::Vector3d normal(c, sn, 0.0);  // into the pallet
  std::vector<double> range;
  std::vector<perception::FaceRay> ray_on;
  std::vector<bool> on_face;
  std::vector<int> part_of;
  for (int step = g.amin; step <= g.amax; ++step) {
    const double a = g.angle_of_step(step);
    const sim::Ray ray{pose.translation(),
                       pose.linear() * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0)};
    const sim::Hit hit = caster.cast(ray, noise.max_range_m);
    range.push_back(hit.hit() ? hit.distance_m : std::numeric_limits<double>::infinity());
    bool face = false;
    perception::FaceRay fr;
    if (hit.object == pallet_index && hit.part >= 0) {
      const sim::PartKind kind = pallet->parts[static_cast<std::size_t>(hit.part)].kind;
      const Eigen::Vector3d rel = ray.origin + hit.distance_m * ray.direction - pallet->position;
      const double x_obj = c * rel.x() + sn * rel.y();
      const double y_obj = -sn * rel.x() + c * rel.y();
      if ((kind == sim::PartKind::kBlock || kind == sim::PartKind::kStringer) &&
          std::abs(x_obj) < 1e-6) {
        face = true;
        fr = {y_obj, std::abs(normal.dot(ray.direction))};
      }
    }
    on_face.push_back(face);
    ray_on.push_back(fr);
    part_of.push_back(face ? hit.part : -1);
  }
  // The face columns (block or stringer parts) with a ray, and with a clean ray.
  std::vector<int> parts_hit, parts_clean;
  const auto add = [](std::vector<int>& parts, int part) {
    if (std::find(parts.begin(), parts.end(), part) == parts.end()) parts.push_back(part);
  };
  for (std::size_t i = 0; i < range.size(); ++i) {
    if (!on_face[i]) continue;
    all.push_back(ray_on[i]);
    add(parts_hit, part_of[i]);
    bool edge = false;
    for (std::size_t j : {i - 1, i + 1}) {  // i - 1 wraps to a huge index at i = 0
      if (j >= range.size() || !std::isfinite(range[j])) continue;
      if (std::abs(range[j] - range[i]) >= noise.mixed_pixel_min_jump_m) edge = true;
    }
    if (!edge) {
      clean.push_back(ray_on[i]);
      add(parts_clean, part_of[i]);
    }
  }
  columns = static_cast<int>(parts_hit.size());
  clean_columns = static_cast<int>(parts_clean.size());
}

void set_pallet_type(sim::PalletSpec& p, const std::string& type) {
  if (type.empty()) return;
  p.face.clear();
  if (type == "epal") {
    p.type = sim::PalletType::kEpal;
  } else if (type == "gma") {
    p.type = sim::PalletType::kGma;
  } else if (type == "epal-short") {
    // The EPAL entered on its 800 mm face: 100/145/100 mm blocks, 227.5 mm openings.
    p.type = sim::PalletType::kCustom;
    p.width_m = 0.8, p.depth_m = 1.2, p.height_m = 0.144;
    p.face = {{-0.35, 0.10}, {0.0, 0.145}, {0.35, 0.10}};
  } else if (type == "block") {
    // An ISO 1100 x 1100 block pallet with 120 mm blocks.
    p.type = sim::PalletType::kCustom;
    p.width_m = 1.1, p.depth_m = 1.1, p.height_m = 0.144;
    p.face = {{-0.49, 0.12}, {0.0, 0.12}, {0.49, 0.12}};
  } else {
    throw std::invalid_argument("unknown pallet type '" + type +
                                "' (epal, epal-short, gma, block)");
  }
}

json band_json(const Band& b) {
  return {
      {"range_m", {b.lo, b.hi}},
      {"trials", b.trials},
      {"detected", b.detected},
      {"detection_rate", static_cast<double>(b.detected) / b.trials},
      {"lateral_error_m", percentiles(b.lateral)},
      {"depth_error_m", percentiles(b.depth)},
      {"yaw_error_deg", percentiles(b.yaw, 1.0 / kDegToRad)},
      {"width_error_m", percentiles(b.width)},
      {"own_sigma",
       {{"lateral_within_1_96",
         b.detected > 0 ? static_cast<double>(b.lateral_within) / b.detected : 0.0},
        {"depth_within_1_96",
         b.detected > 0 ? static_cast<double>(b.depth_within) / b.detected : 0.0},
        {"yaw_within_1_96", b.detected > 0 ? static_cast<double>(b.yaw_within) / b.detected : 0.0},
        {"quality", percentiles(b.quality)}}},
      {"bound",
       {{"face_points", percentiles(b.face_points)},
        {"clean_face_points", percentiles(b.clean_points)},
        {"unbounded_trials", b.unbounded},
        {"all_columns_hit_rate", static_cast<double>(b.all_columns_hit) / b.trials},
        {"all_columns_clean_rate", static_cast<double>(b.all_columns_clean) / b.trials},
        {"yaw_1_96_sigma_deg", percentiles(b.yaw_sigma, 1.96 / kDegToRad)},
        {"yaw_p95_deg", mixture_p95(b.yaw_sigma) / kDegToRad},
        {"lateral_sigma_m", percentiles(b.lateral_sigma)},
        {"lateral_p95_m", mixture_p95(b.lateral_sigma)},
        {"yaw_clean_1_96_sigma_deg", percentiles(b.yaw_sigma_clean, 1.96 / kDegToRad)},
        {"yaw_clean_p95_deg", mixture_p95(b.yaw_sigma_clean) / kDegToRad},
        {"depth_1_96_sigma_m", percentiles(b.depth_sigma, 1.96)}}}};
}

// Site-frame point -> sensor frame (x, y).
perception::Vec2 to_sensor(const Eigen::Isometry3d& sensor, double x, double y, double z) {
  const Eigen::Vector3d p = sensor.inverse() * Eigen::Vector3d(x, y, z);
  return {p.x(), p.y()};
}

double heading_of(const Eigen::Isometry3d& t) {
  const Eigen::Vector3d x = t.linear().col(0);
  return std::atan2(x.y(), x.x());
}

}  // namespace

namespace {

// One evaluation: every trial under `condition` (none: the scenario exactly as before conditions
// existed, so the figures of earlier runs still reproduce).
json evaluate(const sim::Scenario& base, const PerceptionEvalOptions& o,
              std::optional<sim::SceneCondition> condition) {
  const auto wall0 = std::chrono::steady_clock::now();
  perception::PalletDetectorConfig pconfig;
  pconfig.estimator = o.estimator;
  perception::PalletDetector detector(pconfig);
  std::vector<Band> bands{{1.0, 3.0}, {3.0, 5.0}, {5.0, 8.0}, {8.0, 30.0}, {0.0, 1.0}};
  Band within{1.0, 5.0};  // the target range, as one more summary
  int pallet_trials = 0, tp = 0, fp_scans = 0, scans = 0, other_pallet_scans = 0;
  int multi_scans = 0, multi_all_found = 0, multi_target_right = 0;
  std::map<std::string, int> misses;
  std::vector<double> elapsed_us;
  std::unique_ptr<std::ofstream> out;
  if (!o.out_scans.empty()) out = std::make_unique<std::ofstream>(o.out_scans);

  // Truck results.
  int truck_trials = 0, truck_detected = 0;
  std::vector<double> t_height, t_dist, t_yaw, t_us;
  std::map<std::string, int> truck_misses;
  std::vector<double> t_height_far, t_dist_far, t_yaw_far;
  int truck_far_trials = 0, truck_far_detected = 0;

  std::vector<perception::FaceRay> face_all, face_clean;
  auto scan = std::make_unique<hokuyo::Scan>();
  auto left = std::make_unique<hokuyo::Scan>();
  auto right = std::make_unique<hokuyo::Scan>();
  for (int trial = 0; trial < o.trials; ++trial) {
    sim::Scenario s =
        sim::randomized(base, sim::mix_seed(o.seed, static_cast<std::uint64_t>(trial), 0));
    s.noise.seed = sim::mix_seed(o.seed, static_cast<std::uint64_t>(trial), 1);
    if (!o.extrinsic) {
      s.noise.extrinsic_yaw_sigma_deg = s.noise.extrinsic_pitch_sigma_deg = 0.0;
      s.noise.extrinsic_roll_sigma_deg = s.noise.extrinsic_offset_sigma_m = 0.0;
    }
    std::mt19937_64 rng(sim::mix_seed(o.seed, static_cast<std::uint64_t>(trial), 2));
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * u01(rng); };
    // The condition's own stream: drawing it does not move any other number of the trial.
    std::mt19937_64 condition_rng(sim::mix_seed(o.seed, static_cast<std::uint64_t>(trial), 3));
    const sim::PlacementSpread spread =
        condition ? sim::placement_spread(*condition, {o.bearing_deg, o.yaw_deg})
                  : sim::PlacementSpread{o.bearing_deg, o.yaw_deg};
    const bool negative = condition && sim::info(*condition).negative;

    const bool on_truck = s.pallet && s.pallet->on == sim::Support::kTruck;
    // Truck placement override (the pallet on its bed moves with it).
    if (s.truck && o.truck_range_m) {
      const double r = uniform((*o.truck_range_m)[0], (*o.truck_range_m)[1]);
      const double yaw = s.start.yaw_rad + uniform(-o.truck_yaw_deg, o.truck_yaw_deg) * kDegToRad;
      const double dx = s.truck->x_m - (s.pallet ? s.pallet->x_m : 0.0);
      s.truck->x_m = s.start.x_m + r * std::cos(s.start.yaw_rad);
      s.truck->y_m = s.start.y_m + r * std::sin(s.start.yaw_rad);
      s.truck->yaw_rad = yaw;
      if (on_truck) {
        s.pallet->x_m = s.truck->x_m - dx * std::cos(yaw);
        s.pallet->y_m = s.truck->y_m - dx * std::sin(yaw);
        s.pallet->yaw_rad = yaw;
      }
    }
    if (s.truck && o.truck_height_m) {
      s.truck->bed_height_m = uniform((*o.truck_height_m)[0], (*o.truck_height_m)[1]);
    }
    const double support = on_truck && s.truck ? s.truck->bed_height_m : 0.0;
    const double mast = support + o.scan_height_m - s.mounts.tine.z_m;
    const sim::CarriagePose pose{s.start.x_m, s.start.y_m, s.start.yaw_rad, mast, 0.0};
    const Eigen::Isometry3d tine_pose = sim::sensor_in_site(pose, s.mounts.tine);
    if (s.pallet) {
      set_pallet_type(*s.pallet, o.pallet);
      if (o.range_m && !on_truck) {
        const double r = uniform((*o.range_m)[0], (*o.range_m)[1]);
        const double b =
            heading_of(tine_pose) + uniform(-spread.bearing_deg, spread.bearing_deg) * kDegToRad;
        const Eigen::Vector3d origin = tine_pose.translation();
        s.pallet->x_m = origin.x() + r * std::cos(b);
        s.pallet->y_m = origin.y() + r * std::sin(b);
        s.pallet->yaw_rad = b + uniform(-spread.yaw_deg, spread.yaw_deg) * kDegToRad;
      }
    }
    if (condition) sim::apply_to_scenario(*condition, condition_rng, s);

    sim::Scene scene = sim::build_scene(s);
    // Other pallets in the scene (a neighbour), site frame: finding one is not a false positive.
    std::vector<Eigen::Vector2d> other_faces;
    if (condition && s.pallet) {
      other_faces = sim::complete_scene(*condition, condition_rng, *s.pallet,
                                        sim::ConditionContext{tine_pose}, scene);
    }
    const bool pallet_present = s.pallet.has_value() && !negative;
    const sim::RayCaster caster(scene);
    const sim::LidarModel tine(caster, s.noise, 0);
    tine.render(tine_pose, static_cast<std::uint64_t>(trial), *scan);
    ++scans;

    // Ground truth in the (nominal) tine sensor frame.
    perception::Vec2 truth{0.0, 0.0};
    double truth_yaw = 0.0, truth_width = 0.0;
    if (s.pallet) {
      truth = to_sensor(tine_pose, s.pallet->x_m, s.pallet->y_m, support);
      truth_yaw = wrap(s.pallet->yaw_rad - heading_of(tine_pose));
      truth_width = sim::pallet_size(*s.pallet).width_m;
    }
    std::optional<perception::Voi> voi;
    if (o.use_voi) {
      if (s.pallet) {
        const double a = uniform(0.0, 2.0 * std::numbers::pi);
        const double rr = o.voi_offset_m * std::sqrt(u01(rng));
        voi = perception::Voi{truth.x() + rr * std::cos(a), truth.y() + rr * std::sin(a),
                              o.voi_radius_m};
      } else {
        const perception::Vec2 c = to_sensor(tine_pose, s.mission.voi[0], s.mission.voi[1], 0.0);
        voi = perception::Voi{c.x(), c.y(), s.mission.voi[2]};
      }
    }
    if (out) {
      // The scan with what was really there (sensor frame), so a file of these scans can be
      // replayed as a regression test with its expected outcome.
      json line = json::parse(perception::scan_to_json_line(*scan, "tine", voi));
      if (condition) line["condition"] = sim::info(*condition).name;
      line["truth"] =
          pallet_present
              ? json{{"x", truth.x()}, {"y", truth.y()}, {"yaw", truth_yaw}, {"width", truth_width}}
              : json(nullptr);
      json others = json::array();
      for (const Eigen::Vector2d& f : other_faces) {
        const perception::Vec2 p = to_sensor(tine_pose, f.x(), f.y(), support);
        others.push_back({p.x(), p.y()});
      }
      line["other_pallets"] = std::move(others);
      *out << line.dump() << '\n';
    }

    // Run the detector; a detection within 0.3 m of the true face centre is the pallet.
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<perception::PalletDetection> found;
    perception::PalletDetection single;
    if (voi) {
      single = detector.detect(*scan, *voi);
      if (single.detected) found.push_back(single);
    } else {
      const auto all = detector.detect_all(*scan);
      found.assign(all.begin(), all.end());
    }
    elapsed_us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    const perception::PalletDetection* hit = nullptr;
    bool false_positive = false, other_pallet = false;
    for (const auto& d : found) {
      const auto near_other = [&] {
        for (const Eigen::Vector2d& f : other_faces) {
          const perception::Vec2 p = to_sensor(tine_pose, f.x(), f.y(), support);
          if (std::hypot(d.x_m - p.x(), d.y_m - p.y()) < 0.3) return true;
        }
        return false;
      };
      if (pallet_present && std::hypot(d.x_m - truth.x(), d.y_m - truth.y()) < 0.3) {
        hit = &d;
      } else if (near_other()) {
        other_pallet = true;
      } else {
        false_positive = true;
      }
    }
    fp_scans += false_positive ? 1 : 0;
    other_pallet_scans += other_pallet ? 1 : 0;
    // Several pallets, no gesture: is every one found, and does the target rule (seed 002,
    // unloading from the left) take the same pallet from the detections as from the truth?
    if (!voi && pallet_present && !other_faces.empty()) {
      ++multi_scans;
      std::vector<perception::TargetCandidate> truths{{truth, truth_width, 0.0}};
      for (const Eigen::Vector2d& f : other_faces) {
        truths.push_back({to_sensor(tine_pose, f.x(), f.y(), support), truth_width, 0.0});
      }
      bool every = true;
      for (const auto& t : truths) {
        bool seen = false;
        for (const auto& d : found) {
          seen = seen || std::hypot(d.x_m - t.position.x(), d.y_m - t.position.y()) < 0.3;
        }
        every = every && seen;
      }
      multi_all_found += every ? 1 : 0;
      std::vector<perception::TargetCandidate> seen;
      seen.reserve(found.size());
      for (const auto& d : found) seen.push_back({{d.x_m, d.y_m}, d.width_m, 0.0});
      const perception::TargetRule rule;
      const auto want = perception::choose_target(truths, rule);
      const auto got = perception::choose_target(seen, rule);
      if (want.index && got.index) {
        const perception::Vec2 a = truths[*want.index].position;
        const perception::Vec2 b = seen[*got.index].position;
        multi_target_right += (a - b).norm() < 0.3 ? 1 : 0;
      }
    }
    if (pallet_present) {
      ++pallet_trials;
      const double range = truth.norm();
      std::vector<Band*> into{&bands.back()};  // the trial's range band, then 1-5 m if within
      for (Band& b : bands) {
        if (range >= b.lo && range < b.hi) {
          into.front() = &b;
          break;
        }
      }
      if (range >= within.lo && range < within.hi) into.push_back(&within);
      int columns = 0, clean_columns = 0;
      true_face_rays(scene, caster, tine, tine_pose, s.noise, face_all, face_clean, columns,
                     clean_columns);
      const double sigma = s.noise.range_sigma_m;
      const perception::LineBound lb = perception::line_fit_bound(face_all, sigma);
      const perception::LineBound lc = perception::line_fit_bound(face_clean, sigma);
      if (hit) ++tp;
      const double spacing =
          perception::face_spacing(truth.x(), truth.y(), std::cos(truth_yaw), std::sin(truth_yaw),
                                   2.0 * std::numbers::pi / tine.geometry().ares);
      for (Band* band : into) {
        ++band->trials;
        band->lateral_sigma.push_back(spacing / std::sqrt(112.0));
        band->all_columns_hit += columns >= 3 ? 1 : 0;
        band->all_columns_clean += clean_columns >= 3 ? 1 : 0;
        band->face_points.push_back(static_cast<double>(face_all.size()));
        band->clean_points.push_back(static_cast<double>(face_clean.size()));
        if (std::isfinite(lb.sigma_yaw_rad)) {
          band->yaw_sigma.push_back(lb.sigma_yaw_rad);
          band->depth_sigma.push_back(lb.sigma_offset_m);
        } else {
          ++band->unbounded;
        }
        if (std::isfinite(lc.sigma_yaw_rad)) band->yaw_sigma_clean.push_back(lc.sigma_yaw_rad);
        if (!hit) continue;
        ++band->detected;
        const perception::Vec2 n{std::cos(truth_yaw), std::sin(truth_yaw)};
        const perception::Vec2 along{-n.y(), n.x()};
        const perception::Vec2 e = perception::Vec2{hit->x_m, hit->y_m} - truth;
        band->lateral.push_back(std::abs(along.dot(e)));
        band->depth.push_back(std::abs(n.dot(e)));
        band->yaw.push_back(std::abs(wrap(hit->yaw_rad - truth_yaw)));
        band->width.push_back(std::abs(hit->width_m - truth_width));
        band->lateral_within += band->lateral.back() <= 1.96 * hit->sigma_lateral_m ? 1 : 0;
        band->depth_within += band->depth.back() <= 1.96 * hit->sigma_depth_m ? 1 : 0;
        band->yaw_within += band->yaw.back() <= 1.96 * hit->sigma_yaw_rad ? 1 : 0;
        band->quality.push_back(hit->quality);
      }
      if (!hit) {
        ++misses[voi && !single.detected ? std::string(single.reason)
                                         : std::string("no detection at the pallet")];
      }
    }

    // Truck bed from the left and right vertical lidars.
    if (s.truck) {
      const double tmast = o.truck_sensor_height_m - s.mounts.left.z_m;
      const sim::CarriagePose tpose{s.start.x_m, s.start.y_m, s.start.yaw_rad, tmast, 0.0};
      const sim::LidarModel lm(caster, s.noise, 1), rm(caster, s.noise, 2);
      lm.render(sim::sensor_in_site(tpose, s.mounts.left), static_cast<std::uint64_t>(trial),
                *left);
      rm.render(sim::sensor_in_site(tpose, s.mounts.right), static_cast<std::uint64_t>(trial),
                *right);
      perception::TruckDetectorConfig tc;
      tc.left = {s.mounts.left.x_m, s.mounts.left.y_m, tmast + s.mounts.left.z_m, 0.0, true};
      tc.right = {s.mounts.right.x_m, s.mounts.right.y_m, tmast + s.mounts.right.z_m, 0.0, true};
      perception::TruckDetector td(tc);
      const auto t1 = std::chrono::steady_clock::now();
      const auto d = td.detect(*left, *right);
      t_us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t1).count());
      // Truth in the carriage frame projected on the ground (the detector's frame).
      const Eigen::Isometry3d carriage = sim::carriage_in_site(tpose);
      const perception::Vec2 edge = to_sensor(carriage, s.truck->x_m, s.truck->y_m, 0.0);
      const double yaw = wrap(s.truck->yaw_rad - heading_of(carriage));
      const bool far = edge.x() >= 5.0;
      (far ? truck_far_trials : truck_trials)++;
      if (d.detected) {
        (far ? truck_far_detected : truck_detected)++;
        const perception::Vec2 n{std::cos(yaw), std::sin(yaw)};
        (far ? t_height_far : t_height).push_back(std::abs(d.height_m - s.truck->bed_height_m));
        (far ? t_dist_far : t_dist)
            .push_back(std::abs(n.dot(perception::Vec2{d.x_m, d.y_m} - edge)));
        (far ? t_yaw_far : t_yaw).push_back(std::abs(wrap(d.yaw_rad - yaw)));
      } else {
        ++truck_misses[d.reason];
      }
    }
  }

  json report;
  report["trials"] = o.trials;
  report["seed"] = o.seed;
  report["estimator"] = o.estimator == perception::FaceEstimator::kHough ? "hough" : "edgefind";
  report["voi"] = o.use_voi;
  report["scans"] = scans;
  report["false_positive_scans"] = fp_scans;
  report["false_positive_rate"] = scans > 0 ? static_cast<double>(fp_scans) / scans : 0.0;
  if (condition) report["other_pallet_scans"] = other_pallet_scans;
  if (multi_scans > 0) {
    report["multi_pallet"] = {
        {"scans", multi_scans},
        {"all_found", multi_all_found},
        {"all_found_rate", static_cast<double>(multi_all_found) / multi_scans},
        {"target_right", multi_target_right},
        {"target_right_rate", static_cast<double>(multi_target_right) / multi_scans}};
  }
  if (pallet_trials > 0) {
    json p;
    p["trials"] = pallet_trials;
    p["detected"] = tp;
    p["detection_rate"] = static_cast<double>(tp) / pallet_trials;
    json jb = json::array();
    for (const Band& b : bands) {
      if (b.trials > 0) jb.push_back(band_json(b));
    }
    p["bands"] = jb;
    if (within.trials > 0) p["within_1_5_m"] = band_json(within);
    p["misses"] = misses;
    report["pallet"] = p;
  }
  report["detector_us"] = percentiles(elapsed_us);
  if (truck_trials + truck_far_trials > 0) {
    report["truck"] = {{"trials", truck_trials},
                       {"detected", truck_detected},
                       {"height_error_m", percentiles(t_height)},
                       {"distance_error_m", percentiles(t_dist)},
                       {"heading_error_deg", percentiles(t_yaw, 1.0 / kDegToRad)},
                       {"far",
                        {{"trials", truck_far_trials},
                         {"detected", truck_far_detected},
                         {"height_error_m", percentiles(t_height_far)},
                         {"distance_error_m", percentiles(t_dist_far)},
                         {"heading_error_deg", percentiles(t_yaw_far, 1.0 / kDegToRad)}}},
                       {"misses", truck_misses},
                       {"detector_us", percentiles(t_us)}};
  }
  report["wall_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return report;
}

}  // namespace

json run_perception_eval(const sim::Scenario& base, const PerceptionEvalOptions& o) {
  if (o.conditions.empty()) return evaluate(base, o, std::nullopt);
  const auto wall0 = std::chrono::steady_clock::now();
  json report;
  report["trials"] = o.trials;
  report["seed"] = o.seed;
  report["estimator"] = o.estimator == perception::FaceEstimator::kHough ? "hough" : "edgefind";
  report["voi"] = o.use_voi;
  json rows = json::array();
  for (const sim::SceneCondition c : o.conditions) {
    json r = evaluate(base, o, c);
    const sim::SceneConditionInfo& i = sim::info(c);
    r["condition"] = i.name;
    r["description"] = i.description;
    r["negative"] = i.negative;
    rows.push_back(std::move(r));
  }
  report["conditions"] = std::move(rows);
  report["wall_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return report;
}

std::string conditions_table(const json& report) {
  std::string out =
      fmt::format("{:<18} {:>6} {:>7} {:>7} {:>7} {:>8} {:>8} {:>8} {:>8} {:>6} {:>5}  {}\n",
                  "condition", "scans", "det%", "1-5m%", "5-8m%", "lat95mm", "latB95mm", "yaw95deg",
                  "bound95", "fp%", "other", "most common miss");
  const auto rate = [](const json& j) {
    return j.is_object() ? fmt::format("{:.1f}", 100.0 * j.value("detection_rate", 0.0))
                         : std::string("-");
  };
  for (const json& c : report.value("conditions", json::array())) {
    std::string all = "-", near = "-", far = "-", lateral = "-", yaw = "-", bound = "-";
    std::string lateral_bound = "-";
    std::string miss;
    if (c.contains("pallet")) {
      const json& p = c["pallet"];
      all = rate(p);
      for (const json& b : p["bands"]) {
        if (b["range_m"][0] == 5.0) far = rate(b);
      }
      if (p.contains("within_1_5_m")) {
        const json& w = p["within_1_5_m"];
        near = rate(w);
        if (w["lateral_error_m"].is_object())
          lateral = fmt::format("{:.1f}", 1000.0 * w["lateral_error_m"]["p95"].get<double>());
        if (w["yaw_error_deg"].is_object())
          yaw = fmt::format("{:.2f}", w["yaw_error_deg"]["p95"].get<double>());
        bound = fmt::format("{:.2f}", w["bound"]["yaw_p95_deg"].get<double>());
        lateral_bound = fmt::format("{:.1f}", 1000.0 * w["bound"]["lateral_p95_m"].get<double>());
      }
      int most = 0;
      for (const auto& [reason, count] : p["misses"].items()) {
        if (count.get<int>() > most) {
          most = count.get<int>();
          miss = fmt::format("{} ({})", reason, most);
        }
      }
    }
    out += fmt::format(
        "{:<18} {:>6} {:>7} {:>7} {:>7} {:>8} {:>8} {:>8} {:>8} {:>6.2f} {:>5}  {}\n",
        c.value("condition", ""), c.value("scans", 0), all, near, far, lateral, lateral_bound, yaw,
        bound, 100.0 * c.value("false_positive_rate", 0.0), c.value("other_pallet_scans", 0), miss);
  }
  return out;
}

}  // namespace forklift::app
