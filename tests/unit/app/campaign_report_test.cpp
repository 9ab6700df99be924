#include "app/campaign_report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "geometry/pose2.hpp"

namespace forklift::app {
namespace {

using geometry::kDegToRad;
using nlohmann::json;

// A straight approach from (x0, y0) to the face, sampled every 0.1 m.
std::vector<TrajectoryPoint> approach(double x0, double y0, int samples = 40) {
  std::vector<TrajectoryPoint> t;
  for (int i = 0; i < samples; ++i) {
    const double f = static_cast<double>(i) / (samples - 1);
    t.push_back({0.1 * i, x0 * (1 - f), y0 * (1 - f), -std::atan2(y0, -x0) * (1 - f)});
  }
  return t;
}

TrialRecord success(int trial, double lateral_m, double heading_deg) {
  TrialRecord r;
  r.trial = trial;
  r.seed = 1000 + static_cast<std::uint64_t>(trial);
  r.scenario = "ground_pickup.toml";
  r.controller = "steering-law";
  r.pallet_type = "epal";
  r.action = "pickup";
  r.support = "ground";
  r.success = true;
  r.measured = true;
  r.lateral_error_m = lateral_m;
  r.heading_error_rad = heading_deg * kDegToRad;
  r.start_x_m = -6.0 - 0.1 * trial;
  r.start_y_m = 0.3 * (trial % 5) - 0.6;
  r.trajectory = approach(r.start_x_m, r.start_y_m);
  r.start_yaw_rad = r.trajectory.front().yaw_rad;
  r.sim_s = 30.0;
  return r;
}

TrialRecord failure(int trial, std::uint64_t seed, const std::string& reason,
                    const std::string& state) {
  TrialRecord r;
  r.trial = trial;
  r.seed = seed;
  r.scenario = "ground_pickup.toml";
  r.controller = "mpc";
  r.pallet_type = "gma";
  r.action = "pickup";
  r.support = "truck";
  r.failure_reason = reason;
  r.failure_state = state;
  r.start_x_m = -9.0;
  r.start_y_m = 3.0 + trial * 0.1;
  r.sim_s = 12.5;
  return r;
}

// The hand-made campaign: 8 measured ground pickups, one success whose crossing was not
// measured, two failures (one after touching the pallet), one place. Out of trial order, as
// parallel jobs deliver them.
std::vector<TrialRecord> campaign() {
  std::vector<TrialRecord> v;
  const double lateral[] = {0.001, -0.002, 0.003, -0.004, 0.005, 0.006, -0.007, 0.020};
  const double heading[] = {0.1, -0.2, 0.3, -0.4, 0.5, 0.6, -0.7, 2.0};
  TrialRecord contact = failure(10, 77, "pallet contact", "insert");
  contact.pallet_contact = true;
  v.push_back(contact);
  for (int i = 0; i < 8; ++i) v.push_back(success(i, lateral[i], heading[i]));
  TrialRecord unmeasured = success(8, 0.0, 0.0);
  unmeasured.measured = false;
  unmeasured.pallet_type = "gma";
  unmeasured.support = "truck";
  v.push_back(unmeasured);
  v.push_back(failure(9, 123, "pallet not detected", "detect"));
  TrialRecord place = success(11, 0.0105, 1.0);
  place.action = "place";
  place.placed = true;
  place.place_position_error_m = 0.012;
  place.place_yaw_error_rad = -0.5 * kDegToRad;
  place.place_inside_voi = true;
  v.push_back(place);
  return v;
}

CampaignMeta meta() {
  CampaignMeta m;
  m.scenario = "ground_pickup.toml";
  m.seed = 7;
  m.jobs = 2;
  m.wall_s = 10.0;
  m.command_line = "forkliftctl sim campaign --scenario ground_pickup.toml --trials 12";
  m.build = "test";
  return m;
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

// Every element opened is closed in order (or self-closed); returns the first problem, "" if
// none. Enough to catch a missing </g> or a stray quote, which is what goes wrong when SVG is
// assembled from strings; text never holds '<' because it is escaped.
std::string tag_balance(const std::string& s) {
  std::vector<std::string> open;
  std::size_t i = 0;
  while ((i = s.find('<', i)) != std::string::npos) {
    const auto end = s.find('>', i);
    if (end == std::string::npos) return "unterminated tag at " + std::to_string(i);
    const std::string tag = s.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty()) return "empty tag";
    if (tag[0] == '?' || tag[0] == '!') continue;
    if (count(tag, "\"") % 2 != 0) return "odd quotes in <" + tag + ">";
    if (tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (open.empty() || open.back() != name) return "unexpected </" + name + ">";
      open.pop_back();
      continue;
    }
    if (tag.back() == '/') continue;
    open.push_back(tag.substr(0, tag.find_first_of(" \n\t")));
  }
  return open.empty() ? "" : "unclosed <" + open.back() + ">";
}

// trial number -> stroke colour of its polyline.
std::map<int, std::string> polyline_colours(const std::string& svg) {
  std::map<int, std::string> out;
  for (auto p = svg.find("<polyline"); p != std::string::npos; p = svg.find("<polyline", p + 1)) {
    const auto stroke = svg.find("stroke=\"", p) + 8;
    const auto title = svg.find("<title>trial ", p) + 13;
    out[std::stoi(svg.substr(title))] = svg.substr(stroke, svg.find('"', stroke) - stroke);
  }
  return out;
}

std::vector<int> data_counts(const std::string& svg) {
  std::vector<int> out;
  const std::string key = "data-count=\"";
  for (auto p = svg.find(key); p != std::string::npos; p = svg.find(key, p + 1)) {
    out.push_back(std::stoi(svg.substr(p + key.size())));
  }
  return out;
}

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(CampaignReport, WilsonInterval) {
  const auto [lo, hi] = wilson_interval(995, 1000);
  EXPECT_NEAR(lo, 0.98835, 5e-5);  // closed-loop.md: "about 98.8-99.8 %"
  EXPECT_NEAR(hi, 0.99787, 5e-5);
  // All successes: the upper bound is 1 and the lower one 1 / (1 + z^2 / n).
  const auto [lo10, hi10] = wilson_interval(10, 10);
  EXPECT_NEAR(lo10, 1.0 / (1.0 + 1.96 * 1.96 / 10), 1e-12);
  EXPECT_DOUBLE_EQ(hi10, 1.0);
  const auto [lo0, hi0] = wilson_interval(0, 20);
  EXPECT_DOUBLE_EQ(lo0, 0.0);
  EXPECT_NEAR(hi0, 0.1611, 1e-4);
  const auto none = wilson_interval(0, 0);
  EXPECT_EQ(none, std::make_pair(0.0, 1.0));
}

TEST(CampaignReport, SummaryContractFields) {
  const json s = campaign_summary(campaign(), meta());
  EXPECT_EQ(s["trials"], 12);
  EXPECT_EQ(s["successes"], 10);
  EXPECT_DOUBLE_EQ(s["success_rate"].get<double>(), 10.0 / 12.0);
  EXPECT_EQ(s["seed"], 7);
  // |lateral| of the 9 measured successes sorted: 1 2 3 4 5 6 7 10.5 20 mm; nearest rank: p50 is
  // the 5th, p95 the 9th.
  EXPECT_DOUBLE_EQ(s["lateral_error_m"]["p50"].get<double>(), 0.005);
  EXPECT_DOUBLE_EQ(s["lateral_error_m"]["p95"].get<double>(), 0.020);
  EXPECT_DOUBLE_EQ(s["lateral_error_m"]["max"].get<double>(), 0.020);
  EXPECT_NEAR(s["heading_error_deg"]["p50"].get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(s["heading_error_deg"]["max"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(s["measured"], 9);
  ASSERT_EQ(s["failures"].size(), 2u);
  EXPECT_EQ(s["failures"][0]["trial"], 9);  // in trial order whatever the record order
  EXPECT_EQ(s["failures"][0]["seed"], 123);
  EXPECT_EQ(s["failures"][0]["reason"], "pallet not detected");
  EXPECT_EQ(s["failures"][0]["state"], "detect");
  EXPECT_EQ(s["failures"][1]["trial"], 10);
  EXPECT_EQ(s["failures"][1]["reason"], "pallet contact");
  EXPECT_EQ(s["failure_reasons"]["pallet contact"], 1);
  EXPECT_EQ(s["pallet_contacts"], 1);
  EXPECT_DOUBLE_EQ(s["sim_s"].get<double>(), 10 * 30.0 + 2 * 12.5);
  EXPECT_DOUBLE_EQ(s["wall_s"].get<double>(), 10.0);
  EXPECT_EQ(s["jobs"], 2);
  EXPECT_DOUBLE_EQ(s["realtime_factor_per_core"].get<double>(), 325.0 / 10.0 / 2.0);
  const auto [lo, hi] = wilson_interval(10, 12);
  EXPECT_DOUBLE_EQ(s["success_rate_ci95"][0].get<double>(), lo);
  EXPECT_DOUBLE_EQ(s["success_rate_ci95"][1].get<double>(), hi);
}

TEST(CampaignReport, SummaryBreakdownsAndPlace) {
  const json s = campaign_summary(campaign(), meta());
  const json& gma = s["per"]["pallet_type"]["gma"];
  EXPECT_EQ(gma["trials"], 3);
  EXPECT_EQ(gma["successes"], 1);
  EXPECT_TRUE(gma["lateral_error_m"].is_null());  // its one success was not measured
  EXPECT_EQ(s["per"]["support"]["ground"]["trials"], 9);
  EXPECT_EQ(s["per"]["controller"]["mpc"]["successes"], 0);
  EXPECT_DOUBLE_EQ(s["per"]["controller"]["mpc"]["rate"].get<double>(), 0.0);
  EXPECT_EQ(s["per"]["action"]["place"]["trials"], 1);
  ASSERT_TRUE(s["place"].is_object());
  EXPECT_EQ(s["place"]["trials"], 1);
  EXPECT_EQ(s["place"]["placed"], 1);
  EXPECT_EQ(s["place"]["inside_voi"], 1);
  EXPECT_DOUBLE_EQ(s["place"]["position_error_m"]["p95"].get<double>(), 0.012);
  EXPECT_NEAR(s["place"]["yaw_error_deg"]["max"].get<double>(), 0.5, 1e-12);
}

TEST(CampaignReport, NearestRankOnTwentyAndEmptySets) {
  std::vector<TrialRecord> v;
  for (int i = 1; i <= 20; ++i) v.push_back(success(i, -0.001 * i, 0.1 * i));
  const json s = campaign_summary(v, meta());
  EXPECT_NEAR(s["lateral_error_m"]["p50"].get<double>(), 0.010, 1e-12);  // 10th of 20
  EXPECT_NEAR(s["lateral_error_m"]["p95"].get<double>(), 0.019, 1e-12);  // 19th of 20
  EXPECT_FALSE(s.contains("place"));
  EXPECT_TRUE(s["failures"].empty());

  const json e = campaign_summary({}, CampaignMeta{});
  EXPECT_EQ(e["trials"], 0);
  EXPECT_TRUE(e["success_rate"].is_null());
  EXPECT_TRUE(e["lateral_error_m"].is_null());
  EXPECT_TRUE(e["heading_error_deg"].is_null());
  EXPECT_TRUE(e["realtime_factor_per_core"].is_null());
}

TEST(CampaignReport, TrajectoryFigure) {
  const auto records = campaign();
  for (ColourBy by : {ColourBy::kHeadingDeg, ColourBy::kLateralCm}) {
    const std::string svg = svg_trajectories(records, by);
    EXPECT_EQ(svg.rfind("<svg", 0), 0u);
    EXPECT_NE(svg.find("xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
    EXPECT_EQ(tag_balance(svg), "");
    EXPECT_EQ(count(svg, "<polyline"), 10u);  // one per success, measured or not
    EXPECT_EQ(count(svg, "class=\"fail\""), 2u);
    EXPECT_NE(svg.find("<title>trial 9 (seed 123): pallet not detected in state detect</title>"),
              std::string::npos);
    EXPECT_NE(svg.find("class=\"pallet\""), std::string::npos);
    EXPECT_EQ(svg, svg_trajectories(records, by));  // deterministic
    const auto colours = polyline_colours(svg);
    ASSERT_EQ(colours.size(), 10u);
    EXPECT_NE(colours.at(0), colours.at(7));  // 1 mm / 0.1 deg against 20 mm / 2 deg
    EXPECT_NE(colours.at(6), colours.at(7));
    EXPECT_EQ(colours.at(8), "#9a9a9a");  // not measured: grey
  }
  // The two figures colour by different errors: trial 11 (10.5 mm, 1 deg) sits at a different
  // place on each scale.
  EXPECT_NE(polyline_colours(svg_trajectories(records, ColourBy::kHeadingDeg)).at(11),
            polyline_colours(svg_trajectories(records, ColourBy::kLateralCm)).at(11));
}

TEST(CampaignReport, TrajectoryFigureStaysSmall) {
  std::vector<TrialRecord> v;
  for (int i = 0; i < 500; ++i) v.push_back(success(i, 0.0001 * i, 0.01 * i));
  for (auto& r : v) r.trajectory = approach(r.start_x_m, r.start_y_m, 4000);
  const std::string svg = svg_trajectories(v, ColourBy::kLateralCm);
  EXPECT_EQ(count(svg, "<polyline"), 500u);
  EXPECT_LT(svg.size(), 1500000u);
  EXPECT_EQ(tag_balance(svg), "");
  // Nothing at all still gives a valid figure (the pallet and the axes).
  const std::string empty = svg_trajectories({}, ColourBy::kHeadingDeg);
  EXPECT_EQ(tag_balance(empty), "");
  EXPECT_EQ(count(empty, "<polyline"), 0u);
}

TEST(CampaignReport, Histogram) {
  std::vector<double> values;
  for (int i = 0; i < 37; ++i) values.push_back(std::sin(i) * 3.0);
  const std::string svg = svg_histogram(values, "Heading error", "deg", 7);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
  EXPECT_EQ(tag_balance(svg), "");
  EXPECT_EQ(count(svg, "class=\"bar\""), 7u);
  const auto counts = data_counts(svg);
  ASSERT_EQ(counts.size(), 7u);
  int sum = 0;
  for (int c : counts) sum += c;
  EXPECT_EQ(sum, 37);
  EXPECT_GE(count(svg, "class=\"marker\""), 2u);  // p50 and p95, each on both sides
  EXPECT_NE(svg.find("Heading error"), std::string::npos);

  const std::string same = svg_histogram({1.0, 1.0, 1.0}, "t", "cm", 4);
  EXPECT_EQ(data_counts(same).size(), 4u);
  EXPECT_EQ(tag_balance(same), "");
  const std::string none = svg_histogram({}, "t & <u>", "cm", 3);
  EXPECT_EQ(count(none, "class=\"bar\""), 3u);
  EXPECT_EQ(tag_balance(none), "");
  EXPECT_NE(none.find("t &amp; &lt;u&gt;"), std::string::npos);
  EXPECT_THROW(svg_histogram(values, "t", "cm", 0), std::invalid_argument);
}

TEST(CampaignReport, PagesCarryRerunCommands) {
  const json s = campaign_summary(campaign(), meta());
  const std::string cmd =
      "forkliftctl sim campaign --scenario ground_pickup.toml --trial 9 --seed 7 --controller mpc "
      "--trace trace.jsonl";
  EXPECT_EQ(rerun_command(s["failures"][0]), cmd);
  const std::vector<std::string> figures{"trajectories_heading.svg", "hist_lateral.svg"};
  const std::string html = html_page(s, figures);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(tag_balance(html.substr(html.find("<html"))), "");
  EXPECT_NE(html.find(cmd), std::string::npos);
  EXPECT_NE(html.find("<img src=\"trajectories_heading.svg\""), std::string::npos);
  EXPECT_NE(html.find("pallet not detected"), std::string::npos);
  const std::string md = markdown_page(s, figures);
  EXPECT_NE(md.find(cmd), std::string::npos);
  EXPECT_NE(md.find("![hist_lateral.svg](hist_lateral.svg)"), std::string::npos);
  EXPECT_NE(md.find("83.33 %"), std::string::npos);
  EXPECT_NE(md.find("| lateral error, absolute (mm) | p50 5.0, p95 20.0, max 20.0 |"),
            std::string::npos);

  json odd = s["failures"][0];
  odd["scenario"] = "my scenario's.toml";
  EXPECT_NE(rerun_command(odd).find("--scenario 'my scenario'\\''s.toml' "), std::string::npos);
}

TEST(CampaignReport, WritesEveryFile) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(testing::TempDir()) / "campaign_report_test" / "out";
  fs::remove_all(dir.parent_path());
  write_campaign_outputs(dir.string(), campaign(), meta());
  for (const char* name :
       {"report.json", "trajectories_heading.svg", "trajectories_lateral.svg", "hist_heading.svg",
        "hist_lateral.svg", "place_error.svg", "index.html", "README.md"}) {
    ASSERT_TRUE(fs::exists(dir / name)) << name;
    EXPECT_GT(fs::file_size(dir / name), 100u) << name;
  }
  EXPECT_EQ(json::parse(read(dir / "report.json")), campaign_summary(campaign(), meta()));
  EXPECT_NE(read(dir / "index.html").find("<img src=\"place_error.svg\""), std::string::npos);
  EXPECT_EQ(data_counts(read(dir / "hist_lateral.svg")).size(), 5u);  // sqrt rule, at least 5

  // Pickups only: no place figure.
  const fs::path picks = dir.parent_path() / "picks";
  std::vector<TrialRecord> v = campaign();
  v.pop_back();
  write_campaign_outputs(picks.string(), v, meta());
  EXPECT_TRUE(fs::exists(picks / "README.md"));
  EXPECT_FALSE(fs::exists(picks / "place_error.svg"));

  // A path that cannot be a directory: the error names it.
  const fs::path blocker = dir.parent_path() / "file";
  std::ofstream(blocker) << "x";
  try {
    write_campaign_outputs((blocker / "sub").string(), v, meta());
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find((blocker / "sub").string()), std::string::npos);
  }
  fs::remove_all(dir.parent_path());
}

}  // namespace
}  // namespace forklift::app
