// forkliftctl detect pallet / detect truck: the perception detectors on recorded JSON Lines scans
// (CONTRACTS.md), one output line per scan (or per left/right pair).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "forkliftctl/commands.hpp"
#include "geometry/pose2.hpp"
#include "perception/pallet_detector.hpp"
#include "perception/scan_file.hpp"
#include "perception/target_rule.hpp"
#include "perception/truck_detector.hpp"

namespace forkliftctl {

namespace {

using nlohmann::json;
namespace fp = forklift::perception;

double rad_to_deg(double r) {
  return r * forklift::geometry::kRadToDeg;
}

// "X,Y,R" -> Voi; nullopt if malformed.
std::optional<fp::Voi> parse_voi(const std::string& text) {
  fp::Voi v;
  char c1 = 0, c2 = 0;
  std::istringstream in(text);
  if (!(in >> v.x_m >> c1 >> v.y_m >> c2 >> v.radius_m) || c1 != ',' || c2 != ',' ||
      fp::voi_error(v)) {
    return std::nullopt;
  }
  in >> std::ws;
  if (!in.eof()) return std::nullopt;
  return v;
}

json features_json(const fp::PalletFeatures& f) {
  return {{"face_width", f.face_width},
          {"far_left", f.far_left},
          {"near_left", f.near_left},
          {"far_right", f.far_right},
          {"near_right", f.near_right},
          {"slot_width_left", f.slot_width_left},
          {"slot_width_right", f.slot_width_right},
          {"slot_center_left", f.slot_center_left},
          {"slot_center_right", f.slot_center_right}};
}

json pose_json(const fp::PalletDetection& d) {
  return {{"x", d.x_m},
          {"y", d.y_m},
          {"yaw", d.yaw_rad},
          {"width", d.width_m},
          {"type", d.classification.type},
          {"slots", json::array({{{"center", d.left.center_m}, {"width", d.left.width_m}},
                                 {{"center", d.right.center_m}, {"width", d.right.width_m}}})}};
}

json detection_json(std::size_t index, const fp::PalletDetection& d, double elapsed_us) {
  json j = {{"index", index}, {"detected", d.detected}};
  if (d.detected) {
    j.update(pose_json(d));
  } else {
    j["reason"] = d.reason;
    if (!d.classification.accepted && d.classification.rejection.feature[0] != '\0') {
      const auto& r = d.classification.rejection;
      j["rejection"] = {{"feature", r.feature},
                        {"value", r.value},
                        {"min", r.min},
                        {"max", r.max},
                        {"type", r.type}};
    }
  }
  j["features"] = features_json(d.features);
  j["voi_points"] = d.voi_points;
  j["face_points"] = d.face_points;
  j["face_runs"] = d.face_runs;
  if (d.detected) {
    j["sigma"] = {
        {"yaw", d.sigma_yaw_rad}, {"depth", d.sigma_depth_m}, {"lateral", d.sigma_lateral_m}};
    j["quality"] = d.quality;
    j["min_column_returns"] = d.min_column_returns;
    j["recessed_column"] = d.recessed_column;
    j["yaw_ambiguous"] = d.yaw_ambiguous;
    j["oblique"] = d.oblique;
  }
  j["elapsed_us"] = elapsed_us;
  return j;
}

std::string detection_text(std::size_t index, const fp::PalletDetection& d, double elapsed_us) {
  char buf[320];
  if (d.detected) {
    std::snprintf(
        buf, sizeof buf,
        "scan %zu: %s pallet at x=%.3f y=%.3f yaw=%.2f deg, width %.3f m, slots %+.3f/%.3f "
        "%+.3f/%.3f m (%.0f us)",
        index, d.classification.type, d.x_m, d.y_m, rad_to_deg(d.yaw_rad), d.width_m,
        d.left.center_m, d.left.width_m, d.right.center_m, d.right.width_m, elapsed_us);
  } else if (d.classification.rejection.feature[0] != '\0') {
    std::snprintf(buf, sizeof buf, "scan %zu: no pallet: %s (%.0f us)", index,
                  fp::describe(d.classification.rejection).c_str(), elapsed_us);
  } else {
    std::snprintf(buf, sizeof buf, "scan %zu: no pallet: %s (%.0f us)", index, d.reason,
                  elapsed_us);
  }
  return buf;
}

int detect_pallet(const std::string& path, const std::string& voi_text, bool as_json,
                  const std::string& estimator) {
  std::optional<fp::Voi> voi;
  if (!voi_text.empty()) {
    voi = parse_voi(voi_text);
    if (!voi) {
      std::cerr << "forkliftctl: error: --voi must be X,Y,R (a finite centre within 1000 m, R in "
                   "(0, 50] m), got '"
                << voi_text << "'\n";
      return 2;
    }
  }
  fp::PalletDetectorConfig config;
  if (estimator == "hough") config.estimator = fp::FaceEstimator::kHough;
  fp::PalletDetector detector(config);
  const fp::ScanFile file = fp::read_scan_file(path);
  for (std::size_t i = 0; i < file.scans.size(); ++i) {
    const fp::ScanRecord& rec = file.scans[i];
    const std::optional<fp::Voi> use = rec.voi ? rec.voi : voi;
    const auto t0 = std::chrono::steady_clock::now();
    fp::PalletDetection d;
    std::span<const fp::PalletDetection> all;
    if (use) {
      d = detector.detect(*rec.scan, *use);
    } else {
      all = detector.detect_all(*rec.scan);
      // The nearest face leads the line; every face found follows in "detections".
      for (const auto& c : all) {
        if (!d.detected || std::hypot(c.x_m, c.y_m) < std::hypot(d.x_m, d.y_m)) d = c;
      }
      if (!d.detected) d.reason = "no pallet face found";
    }
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (as_json) {
      json j = detection_json(i, d, us);
      if (!use) {
        j["detections"] = json::array();
        for (const auto& c : all) j["detections"].push_back(pose_json(c));
      }
      std::cout << j.dump() << '\n';
    } else {
      std::cout << detection_text(i, d, us);
      if (!use && all.size() > 1) std::cout << " [" << all.size() << " faces]";
      std::cout << '\n';
    }
  }
  if (!file.ok()) {
    std::cerr << "forkliftctl: error: " << file.error << '\n';
    return 2;  // bad input (CONTRACTS.md); the scans before the bad line were printed
  }
  return 0;
}

// LO,HI with finite LO <= HI.
std::optional<fp::TargetWindow> parse_window(const std::string& text) {
  fp::TargetWindow w;
  char comma = 0;
  std::istringstream in(text);
  if (!(in >> w.lo >> comma >> w.hi) || comma != ',' || !std::isfinite(w.lo) ||
      !std::isfinite(w.hi) || w.lo > w.hi || !(in >> std::ws).eof()) {
    return std::nullopt;
  }
  return w;
}

struct AllOptions {
  std::string depth, lateral, width, side = "left";
};

// --all: every face of every scan, and the one the target rule (seed 002) takes.
int detect_all_pallets(const std::string& path, const AllOptions& o, bool as_json,
                       const std::string& estimator) {
  fp::TargetRule rule;
  rule.side = o.side == "right" ? fp::UnloadSide::kRight : fp::UnloadSide::kLeft;
  const std::pair<const std::string*, std::optional<fp::TargetWindow>*> windows[] = {
      {&o.depth, &rule.depth_m}, {&o.lateral, &rule.lateral_m}, {&o.width, &rule.width_m}};
  for (const auto& [text, window] : windows) {
    if (text->empty()) continue;
    *window = parse_window(*text);
    if (!*window) {
      std::cerr << "forkliftctl: error: a window must be LO,HI (finite, LO <= HI), got '" << *text
                << "'\n";
      return 2;
    }
  }
  fp::PalletDetectorConfig config;
  if (estimator == "hough") config.estimator = fp::FaceEstimator::kHough;
  fp::PalletDetector detector(config);
  const fp::ScanFile file = fp::read_scan_file(path);
  std::vector<fp::TargetCandidate> candidates;
  for (std::size_t i = 0; i < file.scans.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto all = detector.detect_all(*file.scans[i].scan);
    candidates.clear();
    for (const auto& d : all) candidates.push_back({fp::Vec2{d.x_m, d.y_m}, d.width_m, 0.0});
    const fp::TargetChoice choice = fp::choose_target(candidates, rule);
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (as_json) {
      json j = {{"index", i}, {"detections", json::array()}};
      for (const auto& d : all) j["detections"].push_back(pose_json(d));
      j["target"] = choice.index ? json(*choice.index) : json(nullptr);
      j["target_reason"] = choice.reason;
      j["elapsed_us"] = us;
      std::cout << j.dump() << '\n';
      continue;
    }
    std::printf("scan %zu: %zu pallet face%s (%.0f us)\n", i, all.size(),
                all.size() == 1 ? "" : "s", us);
    for (std::size_t k = 0; k < all.size(); ++k) {
      const auto& d = all[k];
      std::printf("  #%zu %s at x=%.3f y=%.3f yaw=%.2f deg, width %.3f m\n", k,
                  d.classification.type, d.x_m, d.y_m, rad_to_deg(d.yaw_rad), d.width_m);
    }
    if (choice.index) {
      std::printf("  target #%zu: %s\n", *choice.index, choice.reason.c_str());
    } else {
      std::printf("  no target: %s\n", choice.reason.c_str());
    }
  }
  if (!file.ok()) {
    std::cerr << "forkliftctl: error: " << file.error << '\n';
    return 2;
  }
  return 0;
}

json side_json(const fp::TruckSide& s) {
  json j = {{"ok", s.ok}, {"points_above_ground", s.above_ground}, {"band_points", s.band_points}};
  if (s.ok) {
    j["distance"] = s.distance_m;
    j["height"] = s.height_m;
    j["x"] = s.point.x();
    j["y"] = s.point.y();
  } else {
    j["reason"] = s.reason;
  }
  return j;
}

struct TruckOptions {
  std::string left, right;
  bool json = false;
  double sensor_height = 1.0;
  double baseline = 0.9;
  double ground_z = 0.0;
};

int detect_truck(const TruckOptions& o) {
  fp::TruckDetectorConfig config;
  config.left.z_m = config.right.z_m = o.sensor_height;
  config.left.y_m = 0.5 * o.baseline;
  config.right.y_m = -0.5 * o.baseline;
  config.ground_z_m = o.ground_z;
  fp::TruckDetector detector(config);
  const fp::ScanFile left = fp::read_scan_file(o.left);
  const fp::ScanFile right = fp::read_scan_file(o.right);
  for (const fp::ScanFile* f : {&left, &right}) {
    if (!f->ok()) {
      std::cerr << "forkliftctl: error: " << f->error << '\n';
      return 2;
    }
  }
  if (left.scans.size() != right.scans.size()) {
    std::cerr << "forkliftctl: warning: " << left.scans.size() << " left and " << right.scans.size()
              << " right scans; pairing the first "
              << std::min(left.scans.size(), right.scans.size()) << '\n';
  }
  const std::size_t n = std::min(left.scans.size(), right.scans.size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const fp::TruckDetection d = detector.detect(*left.scans[i].scan, *right.scans[i].scan);
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    if (o.json) {
      json j = {{"index", i}, {"detected", d.detected}};
      if (d.detected) {
        j.update({{"height", d.height_m}, {"x", d.x_m}, {"y", d.y_m}, {"yaw", d.yaw_rad}});
      } else {
        j["reason"] = d.reason;
      }
      j["left"] = side_json(d.left);
      j["right"] = side_json(d.right);
      j["elapsed_us"] = us;
      std::cout << j.dump() << '\n';
    } else if (d.detected) {
      std::printf("pair %zu: truck bed %.3f m high at x=%.3f y=%.3f yaw=%.2f deg (%.0f us)\n", i,
                  d.height_m, d.x_m, d.y_m, rad_to_deg(d.yaw_rad), us);
    } else {
      std::printf("pair %zu: no truck bed: %s (%.0f us)\n", i, d.reason, us);
    }
  }
  return 0;
}

}  // namespace

void add_detect_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* detect = command_group(app, "detect", "run the perception detectors on scan files");

  struct Pallet {
    std::string scan, voi, estimator = "edgefind";
    bool json = false, all = false;
    AllOptions target;
  };
  auto p = std::make_shared<Pallet>();
  auto* pallet = detect->add_subcommand(
      "pallet", "detect pallet faces in horizontal scans (one output line per scan)");
  pallet->add_option("--scan", p->scan, "JSON Lines scan file")->required();
  pallet->add_option("--voi", p->voi,
                     "volume of interest X,Y,R in the sensor frame (a line's own \"voi\" wins); "
                     "without one every face in the scan is searched");
  pallet
      ->add_option("--estimator", p->estimator, "edgefind (seed 000, default) or hough (seed 001)")
      ->check(CLI::IsMember({"edgefind", "hough"}));
  pallet->add_flag("--json", p->json, "one JSON object per scan");
  auto* all = pallet->add_flag(
      "--all", p->all,
      "every pallet face of each scan (no volume of interest; a line's own is ignored) and the "
      "one the target rule takes (seed 002)");
  all->excludes(pallet->get_option("--voi"));
  pallet
      ->add_option("--unload-side", p->target.side,
                   "with --all: the side unloaded first (left: from a flatbed's rear)")
      ->check(CLI::IsMember({"left", "right"}))
      ->needs(all);
  pallet->add_option("--depth", p->target.depth, "with --all: window on the face's x, LO,HI m")
      ->needs(all);
  pallet->add_option("--lateral", p->target.lateral, "with --all: window on the face's y, LO,HI m")
      ->needs(all);
  pallet->add_option("--width", p->target.width, "with --all: window on the face width, LO,HI m")
      ->needs(all);
  registry.on(pallet, [p] {
    return p->all ? detect_all_pallets(p->scan, p->target, p->json, p->estimator)
                  : detect_pallet(p->scan, p->voi, p->json, p->estimator);
  });

  auto t = std::make_shared<TruckOptions>();
  auto* truck = detect->add_subcommand(
      "truck", "detect the truck bed from left and right vertical scans (paired by line)");
  truck->add_option("--left", t->left, "JSON Lines scans of the left vertical lidar")->required();
  truck->add_option("--right", t->right, "JSON Lines scans of the right vertical lidar")
      ->required();
  truck->add_option("--sensor-height", t->sensor_height,
                    "height of both lidars above the ground, m");
  truck->add_option("--baseline", t->baseline, "lateral distance between the two lidars, m");
  truck->add_option("--ground-z", t->ground_z, "current ground estimate, m");
  truck->add_flag("--json", t->json, "one JSON object per pair");
  registry.on(truck, [t] { return detect_truck(*t); });
}

}  // namespace forkliftctl
