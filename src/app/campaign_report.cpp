#include "app/campaign_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <stdexcept>

#include "geometry/pose2.hpp"
#include "sim/scene.hpp"

namespace forklift::app {

namespace {

using geometry::kRadToDeg;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Statistics

// Nearest-rank percentile of sorted values: sorted[ceil(q N) - 1]. Chosen over interpolation
// because the answer is always an error some trial really had, and "p95 of 200 trials" then
// means what a reader expects: the 190th smallest. The epsilon keeps q N = 190.00000000000003
// from rounding up to 191.
double nearest_rank(const std::vector<double>& sorted, double q) {
  const double n = static_cast<double>(sorted.size());
  const auto rank = static_cast<std::size_t>(std::max(1.0, std::ceil(q * n - 1e-9)));
  return sorted[std::min(rank, sorted.size()) - 1];
}

// p50/p95/max of |v| * scale; null when v is empty (a campaign without a measured success has
// no error figures, and 0 would read as perfect).
json abs_percentiles(std::vector<double> v, double scale = 1.0) {
  if (v.empty()) return nullptr;
  for (double& x : v) x = std::abs(x) * scale;
  std::sort(v.begin(), v.end());
  return {{"p50", nearest_rank(v, 0.50)}, {"p95", nearest_rank(v, 0.95)}, {"max", v.back()}};
}

// The trials of one case (the whole campaign, or e.g. all "gma" trials).
struct Group {
  int trials = 0;
  int successes = 0;
  int contacts = 0;
  std::vector<double> lateral_m;
  std::vector<double> heading_rad;

  void add(const TrialRecord& r) {
    ++trials;
    if (r.pallet_contact) ++contacts;
    if (!r.success) return;
    ++successes;
    if (!r.measured) return;
    lateral_m.push_back(r.lateral_error_m);
    heading_rad.push_back(r.heading_error_rad);
  }

  json rate() const {
    if (trials == 0) return nullptr;
    return static_cast<double>(successes) / static_cast<double>(trials);
  }
  json rate_ci95() const {
    if (trials == 0) return nullptr;
    const auto [lo, hi] = wilson_interval(successes, trials);
    return json::array({lo, hi});
  }
  json to_json() const {
    return {{"trials", trials},
            {"successes", successes},
            {"rate", rate()},
            {"rate_ci95", rate_ci95()},
            {"pallet_contacts", contacts},
            {"lateral_error_m", abs_percentiles(lateral_m)},
            {"heading_error_deg", abs_percentiles(heading_rad, kRadToDeg)}};
  }
};

std::string or_unspecified(const std::string& s) {
  return s.empty() ? "unspecified" : s;
}

// Records in trial order: parallel jobs finish in any order, and the report must not depend on it.
std::vector<const TrialRecord*> by_trial(const std::vector<TrialRecord>& records) {
  std::vector<const TrialRecord*> out(records.size());
  std::transform(records.begin(), records.end(), out.begin(),
                 [](const TrialRecord& r) { return &r; });
  std::stable_sort(out.begin(), out.end(),
                   [](const TrialRecord* a, const TrialRecord* b) { return a->trial < b->trial; });
  return out;
}

// ---------------------------------------------------------------------------------------------
// Text helpers

std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Fixed decimals without "-0.0" (a rounded tiny negative would otherwise flip the sign on a
// label and make otherwise equal outputs differ).
std::string fixed(double v, int decimals) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

// Coordinates in SVG user units (pixels): a tenth of a pixel is below what any viewer shows and
// keeps the files small.
std::string px(double v) {
  return fixed(v, 1);
}

// A tick step of 1, 2 or 5 times a power of ten giving about `target` intervals over range.
double nice_step(double range, int target) {
  if (!(range > 0.0) || !std::isfinite(range)) return 1.0;
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0) * mag;
}

int step_decimals(double step) {
  return std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
}

// Multiples of step within [lo, hi], computed from an integer index so that no sum drifts.
std::vector<double> ticks(double lo, double hi, double step) {
  std::vector<double> out;
  const auto first = static_cast<long long>(std::ceil(lo / step - 1e-9));
  const auto last = static_cast<long long>(std::floor(hi / step + 1e-9));
  for (long long k = first; k <= last && out.size() < 100; ++k) {
    out.push_back(static_cast<double>(k) * step);
  }
  return out;
}

struct Rgb {
  double r, g, b;
};

// Viridis (matplotlib's default map), sampled at nine points: perceptually uniform, readable in
// grey and for colour-blind readers, and free of red, which the figures keep for failures.
std::string viridis(double t) {
  constexpr std::array<Rgb, 9> kStops{{{68, 1, 84},
                                       {72, 40, 120},
                                       {62, 73, 137},
                                       {49, 104, 142},
                                       {38, 130, 142},
                                       {31, 158, 137},
                                       {53, 183, 121},
                                       {110, 206, 88},
                                       {253, 231, 37}}};
  t = std::clamp(std::isfinite(t) ? t : 0.5, 0.0, 1.0);
  const double pos = t * static_cast<double>(kStops.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(pos), kStops.size() - 2);
  const double f = pos - static_cast<double>(i);
  const auto mix = [&](double a, double b) {
    return static_cast<int>(std::lround(a + (b - a) * f));
  };
  return fmt::format("#{:02x}{:02x}{:02x}", mix(kStops[i].r, kStops[i + 1].r),
                     mix(kStops[i].g, kStops[i + 1].g), mix(kStops[i].b, kStops[i + 1].b));
}

constexpr const char* kFailColour = "#d62728";
constexpr const char* kUnmeasuredColour = "#9a9a9a";

void svg_open(std::string& out, double width, double height) {
  fmt::format_to(std::back_inserter(out),
                 "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" "
                 "viewBox=\"0 0 {0} {1}\" font-family=\"DejaVu Sans, Arial, sans-serif\" "
                 "font-size=\"12\">\n"
                 "<rect width=\"{0}\" height=\"{1}\" fill=\"#ffffff\"/>\n",
                 px(width), px(height));
}

void svg_text(std::string& out, double x, double y, const std::string& text,
              const std::string& attrs = "") {
  fmt::format_to(std::back_inserter(out), "<text x=\"{}\" y=\"{}\"{}{}>{}</text>\n", px(x), px(y),
                 attrs.empty() ? "" : " ", attrs, xml_escape(text));
}

// ---------------------------------------------------------------------------------------------
// Trajectory figure

// Every polyline together holds at most this many points: a 10 000-trial campaign still gives a
// file of a few hundred kilobytes that a browser draws at once.
constexpr std::size_t kPointBudget = 50000;

struct PlotFrame {
  double x_min, x_max, y_min, y_max;  // metres
  double left, top, scale;            // pixels, pixels per metre
  double width() const { return (x_max - x_min) * scale; }
  double height() const { return (y_max - y_min) * scale; }
  // The pallet frame seen from above: x to the right, y (left of the pallet's x axis) upwards.
  double sx(double x) const { return left + (x - x_min) * scale; }
  double sy(double y) const { return top + (y_max - y) * scale; }
};

double error_value(const TrialRecord& r, ColourBy by) {
  return by == ColourBy::kHeadingDeg ? r.heading_error_rad * kRadToDeg : r.lateral_error_m * 100.0;
}

// The pallet outline of the campaign: one type's standard size when every trial used it, else an
// EPAL's (the figure is about the approach; the outline only shows where the face is).
sim::PalletSize outline_of(const std::vector<TrialRecord>& records) {
  sim::PalletSpec spec;
  spec.type = sim::PalletType::kEpal;
  if (!records.empty() && std::all_of(records.begin(), records.end(), [&](const TrialRecord& r) {
        return r.pallet_type == records.front().pallet_type;
      })) {
    if (records.front().pallet_type == "gma") spec.type = sim::PalletType::kGma;
  }
  return sim::pallet_size(spec);
}

// Indices of a trajectory kept under a per-trajectory point cap: every k-th sample and always the
// last one, so the path still ends where the insertion began.
std::vector<std::size_t> thin(std::size_t n, std::size_t cap) {
  std::vector<std::size_t> out;
  if (n == 0) return out;
  const std::size_t stride = std::max<std::size_t>(1, (n + cap - 1) / cap);
  std::size_t last = 0;
  for (std::size_t i = 0; i < n; i += stride) out.push_back(last = i);
  if (last != n - 1) out.push_back(n - 1);
  return out;
}

bool finite_point(const TrajectoryPoint& p) {
  return std::isfinite(p.x_m) && std::isfinite(p.y_m);
}

// Histogram bins for n values: the square-root rule, kept between 5 and 30 so that a small
// campaign still shows a shape and a large one does not dissolve into single counts.
int auto_bins(std::size_t n) {
  return std::clamp(static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n)))), 5, 30);
}

// ---------------------------------------------------------------------------------------------
// Pages

std::string num(const json& j, double scale, int decimals) {
  if (!j.is_number()) return "–";
  return fixed(j.get<double>() * scale, decimals);
}

std::string pct_triple(const json& p, double scale, int decimals) {
  if (!p.is_object()) return "–";
  return fmt::format("p50 {}, p95 {}, max {}", num(p["p50"], scale, decimals),
                     num(p["p95"], scale, decimals), num(p["max"], scale, decimals));
}

std::string rate_text(const json& rate, const json& ci) {
  if (!rate.is_number()) return "–";
  std::string s = fmt::format("{} %", fixed(rate.get<double>() * 100.0, 2));
  if (ci.is_array() && ci.size() == 2) {
    s += fmt::format(" (95 % CI {}–{} %)", fixed(ci[0].get<double>() * 100.0, 2),
                     fixed(ci[1].get<double>() * 100.0, 2));
  }
  return s;
}

std::string str_or(const json& j, const char* key, const std::string& fallback = "") {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_string() || it->get<std::string>().empty()) return fallback;
  return it->get<std::string>();
}

std::string failure_text(const json& f) {
  std::string s = fmt::format("trial {} (seed {}): {}", f.value("trial", -1),
                              f.value("seed", std::uint64_t{0}), str_or(f, "reason", "unknown"));
  const std::string state = str_or(f, "state");
  if (!state.empty()) s += fmt::format(" in state {}", state);
  if (f.contains("start") && f["start"].is_object()) {
    const json& st = f["start"];
    s += fmt::format(", started at x {} m, y {} m, yaw {} deg", num(st["x_m"], 1.0, 2),
                     num(st["y_m"], 1.0, 2), num(st["yaw_deg"], 1.0, 1));
  }
  return s;
}

// A Markdown table cell: a '|' in a scenario or case name would otherwise split the row.
std::string md_cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

// Only so many failures are listed on a page (report.json has them all): a broken build failing
// every trial should still give a readable page.
constexpr std::size_t kListedFailures = 100;

// The headline rows shared by both pages: label, value.
std::vector<std::pair<std::string, std::string>> headline_rows(const json& s) {
  std::vector<std::pair<std::string, std::string>> rows;
  rows.emplace_back("trials", num(s["trials"], 1.0, 0));
  rows.emplace_back("successes",
                    fmt::format("{} of {}", num(s["successes"], 1.0, 0), num(s["trials"], 1.0, 0)));
  rows.emplace_back("success rate", rate_text(s["success_rate"], s["success_rate_ci95"]));
  rows.emplace_back("lateral error, absolute (mm)", pct_triple(s["lateral_error_m"], 1000.0, 1));
  rows.emplace_back("heading error, absolute (deg)", pct_triple(s["heading_error_deg"], 1.0, 2));
  rows.emplace_back("errors measured in",
                    fmt::format("{} successful trials", num(s.value("measured", json()), 1.0, 0)));
  rows.emplace_back("pallet contacts", num(s["pallet_contacts"], 1.0, 0));
  if (s.contains("place") && s["place"].is_object()) {
    const json& p = s["place"];
    rows.emplace_back("set-down position error (mm)", pct_triple(p["position_error_m"], 1000.0, 1));
    rows.emplace_back("set-down yaw error (deg)", pct_triple(p["yaw_error_deg"], 1.0, 2));
    rows.emplace_back(
        "set down inside the VOI",
        fmt::format("{} of {} placed", num(p["inside_voi"], 1.0, 0), num(p["placed"], 1.0, 0)));
  }
  rows.emplace_back("simulated time", fmt::format("{} s", num(s["sim_s"], 1.0, 1)));
  rows.emplace_back("wall time", fmt::format("{} s on {} jobs", num(s["wall_s"], 1.0, 1),
                                             num(s["jobs"], 1.0, 0)));
  rows.emplace_back("real-time factor per core",
                    num(s.value("realtime_factor_per_core", json()), 1.0, 1));
  rows.emplace_back("seed", num(s["seed"], 1.0, 0));
  return rows;
}

// One row per case of the per-breakdown: dimension, value, trials, successes, rate, lateral p95
// (mm), heading p95 (deg).
std::vector<std::array<std::string, 7>> breakdown_rows(const json& s) {
  std::vector<std::array<std::string, 7>> rows;
  if (!s.contains("per") || !s["per"].is_object()) return rows;
  for (const auto& [dim, values] : s["per"].items()) {
    for (const auto& [value, g] : values.items()) {
      const json lat = g["lateral_error_m"];
      const json head = g["heading_error_deg"];
      rows.push_back({dim, value, num(g["trials"], 1.0, 0), num(g["successes"], 1.0, 0),
                      rate_text(g["rate"], g["rate_ci95"]),
                      lat.is_object() ? num(lat["p95"], 1000.0, 1) : "–",
                      head.is_object() ? num(head["p95"], 1.0, 2) : "–"});
    }
  }
  return rows;
}

void write_file(const std::filesystem::path& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    throw std::runtime_error(
        fmt::format("cannot write {}: {}", path.string(), std::strerror(errno)));
  }
  out << content;
  out.close();
  if (!out) throw std::runtime_error(fmt::format("cannot write {}", path.string()));
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::pair<double, double> wilson_interval(int successes, int trials, double z) {
  if (trials <= 0) return {0.0, 1.0};
  const double n = static_cast<double>(trials);
  const double p = std::clamp(static_cast<double>(successes) / n, 0.0, 1.0);
  const double z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = z / denom * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

json campaign_summary(const std::vector<TrialRecord>& records, const CampaignMeta& meta) {
  Group all;
  std::map<std::string, std::map<std::string, Group>> per;
  std::map<std::string, int> reasons;
  json failures = json::array();
  double sim_s = 0.0;
  int place_trials = 0, placed = 0, inside_voi = 0;
  std::vector<double> place_pos, place_yaw;

  for (const TrialRecord* r : by_trial(records)) {
    all.add(*r);
    per["pallet_type"][or_unspecified(r->pallet_type)].add(*r);
    per["support"][or_unspecified(r->support)].add(*r);
    per["action"][or_unspecified(r->action)].add(*r);
    per["controller"][or_unspecified(r->controller)].add(*r);
    sim_s += r->sim_s;
    if (!r->success) {
      const std::string reason = r->failure_reason.empty() ? "unknown" : r->failure_reason;
      ++reasons[reason];
      failures.push_back({{"trial", r->trial},
                          {"seed", r->seed},
                          {"campaign_seed", meta.seed},
                          {"reason", reason},
                          {"state", r->failure_state},
                          {"scenario", r->scenario.empty() ? meta.scenario : r->scenario},
                          {"controller", r->controller},
                          {"pallet_type", r->pallet_type},
                          {"action", r->action},
                          {"support", r->support},
                          {"start",
                           {{"x_m", r->start_x_m},
                            {"y_m", r->start_y_m},
                            {"yaw_deg", r->start_yaw_rad * kRadToDeg}}}});
    }
    if (r->action == "place") {
      ++place_trials;
      if (r->placed) {
        ++placed;
        place_pos.push_back(r->place_position_error_m);
        place_yaw.push_back(r->place_yaw_error_rad);
        if (r->place_inside_voi) ++inside_voi;
      }
    }
  }

  json s;
  s["trials"] = all.trials;
  s["successes"] = all.successes;
  s["success_rate"] = all.rate();
  s["success_rate_ci95"] = all.rate_ci95();
  s["seed"] = meta.seed;
  s["lateral_error_m"] = abs_percentiles(all.lateral_m);
  s["heading_error_deg"] = abs_percentiles(all.heading_rad, kRadToDeg);
  s["measured"] = all.lateral_m.size();
  s["failures"] = std::move(failures);
  s["failure_reasons"] = reasons;
  s["pallet_contacts"] = all.contacts;
  s["sim_s"] = sim_s;
  s["wall_s"] = meta.wall_s;
  s["jobs"] = meta.jobs;
  s["realtime_factor_per_core"] =
      meta.wall_s > 0.0 && meta.jobs > 0 ? json(sim_s / meta.wall_s / meta.jobs) : json(nullptr);
  json per_json = json::object();
  for (const auto& [dim, groups] : per) {
    for (const auto& [value, g] : groups) per_json[dim][value] = g.to_json();
  }
  s["per"] = std::move(per_json);
  // Calibration first (--calibrate): how well the truck found its own tine LIDAR's mounting.
  std::vector<double> cal_yaw, cal_y, mount_yaw;
  int calibrated = 0, cal_tried = 0;
  json cal_failures = json::object();
  for (const TrialRecord& r : records) {
    if (!r.calibrated && r.calibration_failure.empty()) continue;
    ++cal_tried;
    mount_yaw.push_back(r.mount_yaw_error_rad);
    if (r.calibrated) {
      ++calibrated;
      cal_yaw.push_back(r.calibration_yaw_error_rad);
      cal_y.push_back(r.calibration_y_error_m);
    } else {
      cal_failures[r.calibration_failure] = cal_failures.value(r.calibration_failure, 0) + 1;
    }
  }
  if (cal_tried > 0) {
    s["calibration"] = {{"trials", cal_tried},
                        {"calibrated", calibrated},
                        {"failures", cal_failures},
                        {"mount_yaw_error_deg", abs_percentiles(mount_yaw, kRadToDeg)},
                        {"residual_yaw_error_deg", abs_percentiles(cal_yaw, kRadToDeg)},
                        {"residual_lateral_error_m", abs_percentiles(cal_y)}};
  }
  if (place_trials > 0) {
    s["place"] = {{"trials", place_trials},
                  {"placed", placed},
                  {"inside_voi", inside_voi},
                  {"position_error_m", abs_percentiles(place_pos)},
                  {"yaw_error_deg", abs_percentiles(place_yaw, kRadToDeg)}};
  }
  s["scenario"] = meta.scenario;
  s["controller"] = meta.controller;
  s["command_line"] = meta.command_line;
  s["build"] = meta.build;
  return s;
}

std::string svg_trajectories(const std::vector<TrialRecord>& records, ColourBy by) {
  const auto ordered = by_trial(records);
  std::vector<const TrialRecord*> drawn, failed;
  for (const TrialRecord* r : ordered) {
    if (r->success) {
      drawn.push_back(r);
    } else {
      failed.push_back(r);
    }
  }

  // Extent: the pallet, every drawn sample and every start.
  const sim::PalletSize pallet = outline_of(records);
  double x_min = -0.5, x_max = pallet.depth_m, y_min = -pallet.width_m / 2,
         y_max = pallet.width_m / 2;
  const auto extend = [&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x_min = std::min(x_min, x);
    x_max = std::max(x_max, x);
    y_min = std::min(y_min, y);
    y_max = std::max(y_max, y);
  };
  for (const TrialRecord* r : drawn) {
    for (const auto& p : r->trajectory) extend(p.x_m, p.y_m);
    extend(r->start_x_m, r->start_y_m);
  }
  for (const TrialRecord* r : failed) extend(r->start_x_m, r->start_y_m);
  // A margin, and neither axis under a quarter of the other, so that a campaign of straight
  // approaches still gets a readable (equal-scale) plot.
  const double margin = 0.05 * std::max(x_max - x_min, y_max - y_min) + 0.3;
  x_min -= margin;
  x_max += margin;
  y_min -= margin;
  y_max += margin;
  const auto widen = [](double& lo, double& hi, double at_least) {
    if (hi - lo >= at_least) return;
    const double mid = (lo + hi) / 2;
    lo = mid - at_least / 2;
    hi = mid + at_least / 2;
  };
  widen(y_min, y_max, 0.25 * (x_max - x_min));
  widen(x_min, x_max, 0.25 * (y_max - y_min));

  constexpr double kMaxPlotW = 680, kMaxPlotH = 560, kLeft = 70, kTop = 56, kRight = 220,
                   kBottom = 56;
  const double scale = std::min(kMaxPlotW / (x_max - x_min), kMaxPlotH / (y_max - y_min));
  const PlotFrame f{x_min, x_max, y_min, y_max, kLeft, kTop, scale};
  const double width = kLeft + f.width() + kRight;
  const double height = std::max(kTop + f.height() + kBottom, kTop + 360.0);

  // Colour scale symmetric about zero: the sign says to which side the truck erred, and the same
  // colour means the same magnitude on either side of the legend's middle.
  double span = 0.0;
  for (const TrialRecord* r : drawn) {
    if (r->measured) span = std::max(span, std::abs(error_value(*r, by)));
  }
  if (!(span > 0.0) || !std::isfinite(span)) span = 1.0;
  const auto colour_of = [&](const TrialRecord& r) -> std::string {
    if (!r.measured) return kUnmeasuredColour;
    return viridis((error_value(r, by) + span) / (2 * span));
  };
  const std::string what =
      by == ColourBy::kHeadingDeg ? "heading error (deg)" : "cross-track error (cm)";
  const char* unit = by == ColourBy::kHeadingDeg ? "deg" : "cm";

  std::string out;
  svg_open(out, width, height);
  svg_text(
      out, width / 2, 22,
      fmt::format("Trajectories relative to the pallet, coloured by {} before insertion", what),
      "text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\"");
  svg_text(out, width / 2, 40,
           fmt::format("{} successful (lines, arrow = start and forward direction), {} failed "
                       "(red x at the start)",
                       drawn.size(), failed.size()),
           "text-anchor=\"middle\" fill=\"#444444\"");

  // Grid, ticks and labels: one step for both axes, since the scale is equal.
  const double step = nice_step(std::max(x_max - x_min, y_max - y_min), 10);
  const int dec = step_decimals(step);
  out += "<g stroke=\"#e4e4e4\" stroke-width=\"1\">\n";
  for (double x : ticks(x_min, x_max, step)) {
    fmt::format_to(std::back_inserter(out), "<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\"/>\n",
                   px(f.sx(x)), px(f.sy(y_max)), px(f.sy(y_min)));
  }
  for (double y : ticks(y_min, y_max, step)) {
    fmt::format_to(std::back_inserter(out), "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\"/>\n",
                   px(f.sx(x_min)), px(f.sy(y)), px(f.sx(x_max)));
  }
  out += "</g>\n";
  fmt::format_to(std::back_inserter(out),
                 "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" "
                 "stroke=\"#333333\"/>\n",
                 px(f.left), px(f.top), px(f.width()), px(f.height()));
  out += "<g fill=\"#333333\" font-size=\"11\">\n";
  for (double x : ticks(x_min, x_max, step)) {
    svg_text(out, f.sx(x), f.top + f.height() + 15, fixed(x, dec), "text-anchor=\"middle\"");
  }
  for (double y : ticks(y_min, y_max, step)) {
    svg_text(out, f.left - 6, f.sy(y) + 4, fixed(y, dec), "text-anchor=\"end\"");
  }
  out += "</g>\n";
  svg_text(out, f.left + f.width() / 2, f.top + f.height() + 36,
           "x (m): along the pallet's axis, into the pallet", "text-anchor=\"middle\"");
  svg_text(out, 18, f.top + f.height() / 2, "y (m): to the pallet's left",
           fmt::format("text-anchor=\"middle\" transform=\"rotate(-90 18 {})\"",
                       px(f.top + f.height() / 2)));

  // The pallet: its body behind the face at x = 0, the face drawn heavier (the line the tine
  // tips cross when the errors are measured).
  fmt::format_to(std::back_inserter(out),
                 "<g class=\"pallet\"><title>pallet ({} m wide, {} m deep), front face at x = 0"
                 "</title><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#e8d5b0\" "
                 "stroke=\"#8a6d3b\"/><line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" "
                 "stroke=\"#5c4422\" stroke-width=\"3\"/></g>\n",
                 fixed(pallet.width_m, 3), fixed(pallet.depth_m, 3), px(f.sx(0)),
                 px(f.sy(pallet.width_m / 2)), px(pallet.depth_m * scale),
                 px(pallet.width_m * scale), px(f.sx(0)), px(f.sy(pallet.width_m / 2)), px(f.sx(0)),
                 px(f.sy(-pallet.width_m / 2)));

  // Trajectories, smallest error first so that the worst ones are drawn on top.
  std::vector<const TrialRecord*> lines = drawn;
  std::stable_sort(lines.begin(), lines.end(), [&](const TrialRecord* a, const TrialRecord* b) {
    const double ea = a->measured ? std::abs(error_value(*a, by)) : -1.0;
    const double eb = b->measured ? std::abs(error_value(*b, by)) : -1.0;
    return ea < eb;
  });
  const std::size_t cap =
      std::clamp<std::size_t>(kPointBudget / std::max<std::size_t>(1, lines.size()), 16, 500);
  out +=
      "<g class=\"trajectories\" fill=\"none\" stroke-width=\"1.3\" stroke-linejoin=\"round\" "
      "stroke-opacity=\"0.85\">\n";
  for (const TrialRecord* r : lines) {
    std::vector<TrajectoryPoint> pts;
    std::copy_if(r->trajectory.begin(), r->trajectory.end(), std::back_inserter(pts), finite_point);
    if (pts.empty()) {
      pts.push_back({0.0, r->start_x_m, r->start_y_m, r->start_yaw_rad});
    }
    std::string points;
    std::string last;
    for (std::size_t i : thin(pts.size(), cap)) {
      std::string p = px(f.sx(pts[i].x_m)) + "," + px(f.sy(pts[i].y_m));
      if (p == last) continue;  // equal after rounding: adds nothing but bytes
      if (!points.empty()) points += ' ';
      points += p;
      last = std::move(p);
    }
    if (points.find(' ') == std::string::npos) points += " " + last;  // a polyline needs two
    const std::string colour = colour_of(*r);
    const std::string label =
        r->measured ? fmt::format("trial {} (seed {}): {} {} {}", r->trial, r->seed,
                                  by == ColourBy::kHeadingDeg ? "heading" : "cross-track",
                                  fixed(error_value(*r, by), 2), unit)
                    : fmt::format("trial {} (seed {}): not measured", r->trial, r->seed);
    fmt::format_to(std::back_inserter(out),
                   "<polyline class=\"traj\" stroke=\"{}\" points=\"{}\"><title>{}</title>"
                   "</polyline>\n",
                   colour, points, xml_escape(label));
  }
  out += "</g>\n";

  // Start arrows: a small triangle at the first sample pointing along the truck's forward axis.
  out += "<g class=\"starts\" stroke=\"#222222\" stroke-width=\"0.5\">\n";
  for (const TrialRecord* r : lines) {
    TrajectoryPoint s{0.0, r->start_x_m, r->start_y_m, r->start_yaw_rad};
    const auto first = std::find_if(r->trajectory.begin(), r->trajectory.end(), finite_point);
    if (first != r->trajectory.end()) s = *first;
    if (!std::isfinite(s.yaw_rad)) s.yaw_rad = r->start_yaw_rad;
    const double cx = f.sx(s.x_m), cy = f.sy(s.y_m);
    const double ux = std::cos(s.yaw_rad), uy = -std::sin(s.yaw_rad);  // screen y is down
    constexpr double kLen = 11, kHalf = 4;
    fmt::format_to(std::back_inserter(out), "<path fill=\"{}\" d=\"M{},{} L{},{} L{},{} Z\"/>\n",
                   colour_of(*r), px(cx + ux * kLen), px(cy + uy * kLen), px(cx - uy * kHalf),
                   px(cy + ux * kHalf), px(cx + uy * kHalf), px(cy - ux * kHalf));
  }
  out += "</g>\n";

  // Failed starts.
  fmt::format_to(std::back_inserter(out),
                 "<g class=\"failures\" stroke=\"{}\" stroke-width=\"2\" fill=\"none\">\n",
                 kFailColour);
  for (const TrialRecord* r : failed) {
    if (!std::isfinite(r->start_x_m) || !std::isfinite(r->start_y_m)) continue;
    const double cx = f.sx(r->start_x_m), cy = f.sy(r->start_y_m);
    constexpr double kArm = 5;
    std::string label = fmt::format("trial {} (seed {}): {}", r->trial, r->seed,
                                    r->failure_reason.empty() ? "unknown" : r->failure_reason);
    if (!r->failure_state.empty()) label += " in state " + r->failure_state;
    fmt::format_to(std::back_inserter(out),
                   "<g class=\"fail\"><title>{}</title><path d=\"M{},{} L{},{} M{},{} L{},{}\"/>"
                   "</g>\n",
                   xml_escape(label), px(cx - kArm), px(cy - kArm), px(cx + kArm), px(cy + kArm),
                   px(cx - kArm), px(cy + kArm), px(cx + kArm), px(cy - kArm));
  }
  out += "</g>\n";

  // Legend: the colour bar (top = +span), then the marks.
  const double bx = f.left + f.width() + 40, by0 = f.top + 18, bh = 240, bw = 16;
  out += "<defs><linearGradient id=\"colourbar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">";
  for (int i = 0; i <= 8; ++i) {
    const double t = i / 8.0;
    fmt::format_to(std::back_inserter(out), "<stop offset=\"{}\" stop-color=\"{}\"/>", fixed(t, 3),
                   viridis(t));
  }
  out += "</linearGradient></defs>\n";
  out += "<g class=\"legend\">\n";
  svg_text(out, bx - 8, f.top + 6, what, "font-weight=\"bold\"");
  fmt::format_to(std::back_inserter(out),
                 "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"url(#colourbar)\" "
                 "stroke=\"#333333\"/>\n",
                 px(bx), px(by0), px(bw), px(bh));
  const int span_dec = std::max(0, 2 - static_cast<int>(std::floor(std::log10(span))));
  for (int i = 0; i <= 4; ++i) {
    const double v = span - i * span / 2;
    const double y = by0 + i * bh / 4;
    fmt::format_to(std::back_inserter(out),
                   "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"#333333\"/>\n",
                   px(bx + bw), px(y), px(bx + bw + 4));
    svg_text(out, bx + bw + 7, y + 4, fixed(v, std::min(span_dec, 3)));
  }
  const double ly = by0 + bh + 28;
  fmt::format_to(std::back_inserter(out),
                 "<path d=\"M{},{} L{},{} M{},{} L{},{}\" stroke=\"{}\" stroke-width=\"2\"/>\n",
                 px(bx + 3), px(ly - 5), px(bx + 13), px(ly + 5), px(bx + 3), px(ly + 5),
                 px(bx + 13), px(ly - 5), kFailColour);
  svg_text(out, bx + 22, ly + 4, fmt::format("failed start ({})", failed.size()));
  fmt::format_to(std::back_inserter(out),
                 "<path d=\"M{},{} L{},{} L{},{} Z\" fill=\"#777777\" stroke=\"#222222\" "
                 "stroke-width=\"0.5\"/>\n",
                 px(bx + 14), px(ly + 22), px(bx + 3), px(ly + 18), px(bx + 3), px(ly + 26));
  svg_text(out, bx + 22, ly + 26, "start, forward direction");
  if (std::any_of(drawn.begin(), drawn.end(), [](const TrialRecord* r) { return !r->measured; })) {
    fmt::format_to(std::back_inserter(out),
                   "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"{3}\" "
                   "stroke-width=\"2\"/>\n",
                   px(bx + 2), px(ly + 44), px(bx + 14), kUnmeasuredColour);
    svg_text(out, bx + 22, ly + 48, "not measured");
  }
  out += "</g>\n</svg>\n";
  return out;
}

std::string svg_histogram(const std::vector<double>& values, const std::string& title,
                          const std::string& unit, int bins) {
  if (bins < 1)
    throw std::invalid_argument(fmt::format("histogram bins must be >= 1, got {}", bins));
  std::vector<double> v;
  for (double x : values) {
    if (std::isfinite(x)) v.push_back(x);
  }
  double lo = 0.0, hi = 1.0;
  if (!v.empty()) {
    const auto [mn, mx] = std::minmax_element(v.begin(), v.end());
    // Errors: zero belongs on the axis, so that a bias or a set of magnitudes is seen against it.
    lo = std::min(*mn, 0.0);
    hi = std::max(*mx, 0.0);
    if (hi - lo <= 0.0) {  // all equal: give the single bar some width around the value
      const double d = std::max(0.5, std::abs(lo) * 0.05);
      lo -= d;
      hi += d;
    }
  }
  const double bin_w = (hi - lo) / bins;
  std::vector<int> counts(static_cast<std::size_t>(bins), 0);
  for (double x : v) {
    const auto i = std::clamp(static_cast<long>(std::floor((x - lo) / bin_w)), 0L,
                              static_cast<long>(bins) - 1);
    ++counts[static_cast<std::size_t>(i)];
  }
  const int max_count = std::max(1, *std::max_element(counts.begin(), counts.end()));

  constexpr double kW = 640, kH = 400, kLeft = 62, kRight = 24, kTop = 72, kBottom = 56;
  const double pw = kW - kLeft - kRight, ph = kH - kTop - kBottom;
  const auto sx = [&](double x) { return kLeft + (x - lo) / (hi - lo) * pw; };
  const double y_step = std::max(1.0, std::ceil(nice_step(max_count, 5)));
  // Headroom above the tallest bar for its count.
  const double y_top = std::ceil(max_count * 1.08 / y_step) * y_step;
  const auto sy = [&](double c) { return kTop + ph - c / y_top * ph; };

  std::vector<double> abs_sorted(v.size());
  std::transform(v.begin(), v.end(), abs_sorted.begin(), [](double x) { return std::abs(x); });
  std::sort(abs_sorted.begin(), abs_sorted.end());

  std::string out;
  svg_open(out, kW, kH);
  svg_text(out, kW / 2, 22, title, "text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\"");
  const std::string sub = abs_sorted.empty()
                              ? std::string("no values")
                              : fmt::format("{} values; |x|: p50 {} {}, p95 {} {}, max {} {}",
                                            v.size(), fixed(nearest_rank(abs_sorted, 0.5), 3), unit,
                                            fixed(nearest_rank(abs_sorted, 0.95), 3), unit,
                                            fixed(abs_sorted.back(), 3), unit);
  svg_text(out, kW / 2, 40, sub, "text-anchor=\"middle\" fill=\"#444444\"");

  // Count grid and axis.
  out += "<g stroke=\"#e4e4e4\">\n";
  for (double c : ticks(0, y_top, y_step)) {
    fmt::format_to(std::back_inserter(out), "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\"/>\n",
                   px(kLeft), px(sy(c)), px(kLeft + pw));
  }
  out += "</g>\n<g fill=\"#333333\" font-size=\"11\">\n";
  for (double c : ticks(0, y_top, y_step))
    svg_text(out, kLeft - 6, sy(c) + 4, fixed(c, 0), "text-anchor=\"end\"");
  const double x_step = nice_step(hi - lo, 8);
  for (double x : ticks(lo, hi, x_step)) {
    fmt::format_to(std::back_inserter(out),
                   "<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" stroke=\"#333333\"/>\n",
                   px(sx(x)), px(kTop + ph), px(kTop + ph + 4));
    svg_text(out, sx(x), kTop + ph + 16, fixed(x, step_decimals(x_step)), "text-anchor=\"middle\"");
  }
  out += "</g>\n";
  svg_text(out, kLeft + pw / 2, kH - 14, unit, "text-anchor=\"middle\"");
  svg_text(
      out, 16, kTop + ph / 2, "trials",
      fmt::format("text-anchor=\"middle\" transform=\"rotate(-90 16 {})\"", px(kTop + ph / 2)));

  // Bars: one per bin, empty ones too (height 0), so that a reader (or a test) finds every bin.
  const double bar_px = pw / bins;
  out += "<g class=\"bars\" fill=\"#4c78a8\" stroke=\"#ffffff\" stroke-width=\"0.5\">\n";
  for (int i = 0; i < bins; ++i) {
    const int c = counts[static_cast<std::size_t>(i)];
    const double a = lo + i * bin_w, b = a + bin_w;
    fmt::format_to(std::back_inserter(out),
                   "<rect class=\"bar\" data-count=\"{}\" x=\"{}\" y=\"{}\" width=\"{}\" "
                   "height=\"{}\"><title>[{}, {}) {}: {}</title></rect>\n",
                   c, px(sx(a)), px(sy(c)), px(bar_px), px(ph - (sy(c) - kTop)), fixed(a, 3),
                   fixed(b, 3), xml_escape(unit), c);
  }
  out += "</g>\n";
  // Counts above the bars where they fit.
  if (bar_px >= 12) {
    out += "<g fill=\"#333333\" font-size=\"10\" text-anchor=\"middle\">\n";
    for (int i = 0; i < bins; ++i) {
      const int c = counts[static_cast<std::size_t>(i)];
      if (c > 0) svg_text(out, sx(lo + (i + 0.5) * bin_w), sy(c) - 3, fmt::format("{}", c));
    }
    out += "</g>\n";
  }
  fmt::format_to(std::back_inserter(out),
                 "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"#333333\"/>\n"
                 "<line x1=\"{0}\" y1=\"{3}\" x2=\"{0}\" y2=\"{1}\" stroke=\"#333333\"/>\n",
                 px(kLeft), px(kTop + ph), px(kLeft + pw), px(kTop));

  // Percentile markers of |x| at +p and -p where the axis reaches them.
  if (!abs_sorted.empty()) {
    struct Marker {
      const char* name;
      double q;
      const char* colour;
    };
    constexpr std::array<Marker, 2> kMarkers{{{"p50", 0.5, "#2ca02c"}, {"p95", 0.95, "#ff7f0e"}}};
    out += "<g class=\"markers\" stroke-width=\"1.5\" stroke-dasharray=\"5 3\" font-size=\"10\">\n";
    int row = 0;
    for (const Marker& m : kMarkers) {
      const double p = nearest_rank(abs_sorted, m.q);
      std::vector<double> at{p};
      if (p > 0.0) at.push_back(-p);
      for (double x : at) {
        if (x < lo - 1e-12 || x > hi + 1e-12) continue;
        fmt::format_to(std::back_inserter(out),
                       "<line class=\"marker\" x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\" "
                       "stroke=\"{3}\"><title>{4} of |x|: {5} {6}</title></line>\n",
                       px(sx(x)), px(kTop), px(kTop + ph), m.colour, m.name, fixed(p, 3),
                       xml_escape(unit));
        // Named above the plot (the values are in the subtitle), a row per marker so that close
        // ones do not overprint.
        svg_text(out, sx(x), kTop - 4 - 11 * row, m.name,
                 fmt::format("text-anchor=\"middle\" fill=\"{}\" stroke=\"none\"", m.colour));
      }
      ++row;
    }
    out += "</g>\n";
  }
  out += "</svg>\n";
  return out;
}

std::string rerun_command(const json& failure) {
  // Scenario names are usually plain file names; anything else is quoted for a POSIX shell.
  std::string scenario = str_or(failure, "scenario", "SCENARIO");
  if (scenario.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789"
                                 "_-./:=+,@%") != std::string::npos) {
    std::string q = "'";
    for (char c : scenario) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    scenario = q + "'";
  }
  // A trial is its campaign's seed and its index (app/campaign.hpp: trial_seed), with the same
  // controller.
  const std::string controller = str_or(failure, "controller", "");
  return fmt::format(
      "forkliftctl sim campaign --scenario {} --trial {} --seed {}{} --trace trace.jsonl", scenario,
      failure.value("trial", -1),
      failure.value("campaign_seed", failure.value("seed", std::uint64_t{0})),
      controller.empty() ? std::string() : " --controller " + controller);
}

std::string markdown_page(const json& summary, const std::vector<std::string>& figure_files) {
  std::string out;
  const auto add = [&](const std::string& s) { out += s; };
  add(fmt::format("# Campaign report: {}\n\n", str_or(summary, "scenario", "(unnamed scenario)")));
  const std::string cmd = str_or(summary, "command_line");
  if (!cmd.empty()) add(fmt::format("Run as `{}`", cmd));
  const std::string build = str_or(summary, "build");
  if (!build.empty()) add(fmt::format("{}build {}", cmd.empty() ? "" : ", ", build));
  if (!cmd.empty() || !build.empty()) add(".\n\n");
  add("Errors are measured immediately before the tine tips cross the pallet face (CONTRACTS.md), "
      "over the successful trials; percentiles are nearest-rank of |error|.\n\n");
  add("| | |\n|---|---|\n");
  for (const auto& [k, v] : headline_rows(summary)) {
    add(fmt::format("| {} | {} |\n", md_cell(k), md_cell(v)));
  }

  const auto rows = breakdown_rows(summary);
  if (!rows.empty()) {
    add("\n## By case\n\n| by | case | trials | successes | rate | lateral p95 (mm) | heading p95 "
        "(deg) |\n|---|---|---|---|---|---|---|\n");
    for (const auto& r : rows) {
      add(fmt::format("| {} | {} | {} | {} | {} | {} | {} |\n", md_cell(r[0]), md_cell(r[1]), r[2],
                      r[3], r[4], r[5], r[6]));
    }
  }

  add("\n## Failures\n\n");
  const json failures = summary.value("failures", json::array());
  if (failures.empty()) add("None.\n");
  for (std::size_t i = 0; i < failures.size() && i < kListedFailures; ++i) {
    add(fmt::format("- {}\n\n  ```\n  {}\n  ```\n", failure_text(failures[i]),
                    rerun_command(failures[i])));
  }
  if (failures.size() > kListedFailures) {
    add(fmt::format("\n… and {} more in report.json.\n", failures.size() - kListedFailures));
  }

  if (!figure_files.empty()) {
    add("\n## Figures\n\n");
    for (const auto& f : figure_files) add(fmt::format("![{0}]({0})\n\n", f));
  }
  return out;
}

std::string html_page(const json& summary, const std::vector<std::string>& figure_files) {
  std::string out;
  const auto add = [&](const std::string& s) { out += s; };
  const std::string scenario = str_or(summary, "scenario", "(unnamed scenario)");
  add("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n");
  add(fmt::format("<title>Campaign report: {}</title>\n", xml_escape(scenario)));
  add("<style>body{font-family:sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;}"
      "table{border-collapse:collapse;margin:0.5em 0;}td,th{border:1px solid #ccc;padding:3px "
      "8px;text-align:left;}th{background:#f2f2f2;}code,pre{background:#f6f6f6;}pre{padding:4px "
      "8px;overflow-x:auto;}img{max-width:100%;display:block;margin:1em 0;}</style>\n");
  add("</head>\n<body>\n");
  add(fmt::format("<h1>Campaign report: {}</h1>\n", xml_escape(scenario)));
  const std::string cmd = str_or(summary, "command_line");
  const std::string build = str_or(summary, "build");
  if (!cmd.empty()) add(fmt::format("<p>Run as <code>{}</code></p>\n", xml_escape(cmd)));
  if (!build.empty()) add(fmt::format("<p>Build {}</p>\n", xml_escape(build)));
  add("<p>Errors are measured immediately before the tine tips cross the pallet face, over the "
      "successful trials; percentiles are nearest-rank of |error|.</p>\n");
  add("<table>\n");
  for (const auto& [k, v] : headline_rows(summary)) {
    add(fmt::format("<tr><th>{}</th><td>{}</td></tr>\n", xml_escape(k), xml_escape(v)));
  }
  add("</table>\n");

  const auto rows = breakdown_rows(summary);
  if (!rows.empty()) {
    add("<h2>By case</h2>\n<table>\n<tr><th>by</th><th>case</th><th>trials</th><th>successes</th>"
        "<th>rate</th><th>lateral p95 (mm)</th><th>heading p95 (deg)</th></tr>\n");
    for (const auto& r : rows) {
      add("<tr>");
      for (const auto& cell : r) add(fmt::format("<td>{}</td>", xml_escape(cell)));
      add("</tr>\n");
    }
    add("</table>\n");
  }

  add("<h2>Failures</h2>\n");
  const json failures = summary.value("failures", json::array());
  if (failures.empty()) {
    add("<p>None.</p>\n");
  } else {
    add("<ul>\n");
    for (std::size_t i = 0; i < failures.size() && i < kListedFailures; ++i) {
      add(fmt::format("<li>{}<pre>{}</pre></li>\n", xml_escape(failure_text(failures[i])),
                      xml_escape(rerun_command(failures[i]))));
    }
    add("</ul>\n");
    if (failures.size() > kListedFailures) {
      add(fmt::format("<p>… and {} more in report.json.</p>\n", failures.size() - kListedFailures));
    }
  }

  if (!figure_files.empty()) {
    add("<h2>Figures</h2>\n");
    for (const auto& f : figure_files) {
      add(fmt::format("<img src=\"{0}\" alt=\"{0}\"/>\n", xml_escape(f)));
    }
  }
  add("</body>\n</html>\n");
  return out;
}

void write_campaign_outputs(const std::string& dir, const std::vector<TrialRecord>& records,
                            const CampaignMeta& meta) {
  namespace fs = std::filesystem;
  const fs::path root(dir);
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec || !fs::is_directory(root)) {
    throw std::runtime_error(fmt::format("cannot create directory {}: {}", root.string(),
                                         ec ? ec.message() : "not a directory"));
  }

  const json summary = campaign_summary(records, meta);
  write_file(root / "report.json", summary.dump(2) + "\n");

  std::vector<double> heading_deg, lateral_cm, place_cm;
  bool any_place = false;
  for (const TrialRecord* r : by_trial(records)) {
    if (r->success && r->measured) {
      heading_deg.push_back(r->heading_error_rad * kRadToDeg);
      lateral_cm.push_back(r->lateral_error_m * 100.0);
    }
    if (r->action == "place") {
      any_place = true;
      if (r->placed) place_cm.push_back(r->place_position_error_m * 100.0);
    }
  }
  std::vector<std::string> figures{"trajectories_heading.svg", "trajectories_lateral.svg",
                                   "hist_heading.svg", "hist_lateral.svg"};
  write_file(root / figures[0], svg_trajectories(records, ColourBy::kHeadingDeg));
  write_file(root / figures[1], svg_trajectories(records, ColourBy::kLateralCm));
  write_file(root / figures[2],
             svg_histogram(heading_deg, "Heading error immediately before insertion", "deg",
                           auto_bins(heading_deg.size())));
  write_file(root / figures[3],
             svg_histogram(lateral_cm, "Cross-track error immediately before insertion", "cm",
                           auto_bins(lateral_cm.size())));
  if (any_place) {
    figures.emplace_back("place_error.svg");
    write_file(root / figures.back(), svg_histogram(place_cm, "Set-down position error", "cm",
                                                    auto_bins(place_cm.size())));
  }
  write_file(root / "index.html", html_page(summary, figures));
  write_file(root / "README.md", markdown_page(summary, figures));
}

}  // namespace forklift::app
