// forkliftctl demo: the product's main job against a running forkliftd (tools/dev run starts one
// on config/demo.toml): pick a pallet up from a truck bed, set it down on the ground, with
// progress on the terminal, a short summary at the end and the trajectory as an SVG. It only
// sends the operator's directives and reads the status; the daemon does the rest.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

#include "app/command_server.hpp"
#include "forkliftctl/commands.hpp"

namespace forkliftctl {

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct Sample {
  double t_s, x_m, y_m, truth_x_m, truth_y_m;
  bool carrying;
};

bool parse_voi(const std::string& text, std::array<double, 3>& v) {
  char c1 = 0, c2 = 0;
  std::istringstream in(text);
  return static_cast<bool>(in >> v[0] >> c1 >> v[1] >> c2 >> v[2]) && c1 == ',' && c2 == ',' &&
         v[2] > 0.0;
}

// The site frame seen from above: the truck's path (odometry, and the simulator's truth where
// there is one), carrying or not, the two VOIs and where the pallet ended.
std::string trajectory_svg(const std::vector<Sample>& samples, const std::array<double, 3>& pick,
                           const std::array<double, 3>& place, const json& pallet_end) {
  double x0 = std::min(pick[0] - pick[2], place[0] - place[2]), x1 = std::max(pick[0] + pick[2], place[0] + place[2]);
  double y0 = std::min(pick[1] - pick[2], place[1] - place[2]), y1 = std::max(pick[1] + pick[2], place[1] + place[2]);
  for (const Sample& s : samples) {
    x0 = std::min(x0, s.x_m), x1 = std::max(x1, s.x_m), y0 = std::min(y0, s.y_m), y1 = std::max(y1, s.y_m);
  }
  x0 -= 1.0, x1 += 1.0, y0 -= 1.0, y1 += 1.0;
  const double scale = 700.0 / std::max(x1 - x0, y1 - y0);
  const auto px = [&](double x) { return 40.0 + (x - x0) * scale; };
  const auto py = [&](double y) { return 40.0 + (y1 - y) * scale; };
  std::string out = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0f}\" height=\"{:.0f}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
      "fill=\"white\"/>\n<text x=\"40\" y=\"24\" font-size=\"15\">forklift demo: pick up from the "
      "truck bed, set down on the ground (site frame, 1 m grid)</text>\n",
      80.0 + (x1 - x0) * scale, 80.0 + (y1 - y0) * scale);
  for (double gx = std::ceil(x0); gx <= x1; gx += 1.0) {
    out += fmt::format("<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#eee\"/>\n",
                       px(gx), py(y0), py(y1));
  }
  for (double gy = std::ceil(y0); gy <= y1; gy += 1.0) {
    out += fmt::format("<line x1=\"{1:.1f}\" y1=\"{0:.1f}\" x2=\"{2:.1f}\" y2=\"{0:.1f}\" stroke=\"#eee\"/>\n",
                       py(gy), px(x0), px(x1));
  }
  const auto circle = [&](const std::array<double, 3>& v, const char* colour, const char* label) {
    out += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\" fill=\"none\" stroke=\"{}\" "
        "stroke-dasharray=\"6 4\"/><text x=\"{:.1f}\" y=\"{:.1f}\" fill=\"{}\">{}</text>\n",
        px(v[0]), py(v[1]), v[2] * scale, colour, px(v[0]) + v[2] * scale + 4, py(v[1]), colour,
        label);
  };
  circle(pick, "#d62728", "pick-up VOI");
  circle(place, "#2ca02c", "place VOI");
  // The path in runs of carrying / empty, odometry solid, truth dotted.
  for (int pass = 0; pass < 2; ++pass) {
    std::string points;
    bool carrying = !samples.empty() && samples.front().carrying;
    const auto flush = [&] {
      if (points.empty()) return;
      out += fmt::format("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" {} points=\"{}\"/>\n",
                         carrying ? "#1f77b4" : "#555", pass == 0 ? 2 : 1,
                         pass == 0 ? "" : "stroke-dasharray=\"2 3\"", points);
      points.clear();
    };
    for (const Sample& s : samples) {
      if (s.carrying != carrying) {
        flush();
        carrying = s.carrying;
      }
      const double x = pass == 0 ? s.x_m : s.truth_x_m, y = pass == 0 ? s.y_m : s.truth_y_m;
      if (pass == 1 && std::isnan(x)) continue;
      points += fmt::format("{:.1f},{:.1f} ", px(x), py(y));
    }
    flush();
  }
  if (pallet_end.is_object()) {
    out += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"8\" height=\"8\" fill=\"#ff7f0e\"/>"
                       "<text x=\"{:.1f}\" y=\"{:.1f}\">pallet (truth)</text>\n",
                       px(pallet_end["x_m"].get<double>()) - 4, py(pallet_end["y_m"].get<double>()) - 4,
                       px(pallet_end["x_m"].get<double>()) + 8, py(pallet_end["y_m"].get<double>()) + 14);
  }
  out += "<text x=\"40\" y=\"" + fmt::format("{:.0f}", 60.0 + (y1 - y0) * scale) +
         "\">grey: empty, blue: carrying; solid: the truck's odometry (tine heel), dotted: the "
         "simulator's truth</text>\n</svg>\n";
  return out;
}

}  // namespace

void add_demo_commands(CLI::App& app, CommandRegistry& registry, const Globals& globals) {
  struct Options {
    std::string pick_voi = "5.6,0.05,1.0";  // config/scenarios/demo_truck_to_ground.toml
    std::string pick_from = "truck";
    std::string place_voi = "4.9,0.05,0.8";
    std::string place_on = "ground";
    std::string svg;
    double timeout_s = 120.0;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = app.add_subcommand(
      "demo", "the main job on a running forkliftd: a pick-up, then a place, with progress, a "
              "summary and the trajectory SVG");
  cmd->add_option("--pickup-voi", o->pick_voi, "X,Y,R of the pallet to pick up (site frame)");
  cmd->add_option("--pickup-from", o->pick_from, "ground or truck")
      ->check(CLI::IsMember({"ground", "truck"}));
  cmd->add_option("--place-voi", o->place_voi, "X,Y,R of where to set it down");
  cmd->add_option("--place-on", o->place_on, "ground or truck")
      ->check(CLI::IsMember({"ground", "truck"}));
  cmd->add_option("--svg", o->svg, "write the trajectory here");
  cmd->add_option("--timeout", o->timeout_s, "seconds per mission")->check(CLI::PositiveNumber);
  registry.on(cmd, [&globals, o] {
    std::array<double, 3> pick{}, place{};
    if (!parse_voi(o->pick_voi, pick) || !parse_voi(o->place_voi, place)) {
      std::cerr << "forkliftctl: a VOI must be X,Y,R with R > 0\n";
      return 2;
    }
    const auto started = Clock::now();
    const auto since = [&] { return std::chrono::duration<double>(Clock::now() - started).count(); };
    // Wait for the daemon to engage the truck.
    for (;;) {
      const json s = forklift::app::send_request(globals.socket, {{"cmd", "status"}});
      if (s.value("ok", false) && s["status"]["safety"]["state"] == "normal") break;
      if (since() > 20.0) {
        std::cerr << "forkliftctl: the truck did not engage within 20 s\n";
        return 1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    std::vector<Sample> samples;
    json last_status;
    struct Leg {
      const char* cmd;
      const char* key;
      std::string support;
      std::array<double, 3> voi;
    };
    const std::array<Leg, 2> legs{Leg{"pickup", "from", o->pick_from, pick},
                                  Leg{"place", "on", o->place_on, place}};
    std::vector<std::pair<std::string, double>> durations;
    for (const Leg& leg : legs) {
      const json r = forklift::app::send_request(
          globals.socket, {{"cmd", leg.cmd}, {leg.key, leg.support}, {"voi", leg.voi}});
      if (!r.value("ok", false)) {
        std::cerr << "forkliftctl: forkliftd refused the " << leg.cmd << ": "
                  << r.value("error", "?") << '\n';
        return 1;
      }
      const double leg_start = since();
      std::cout << fmt::format("[{:5.1f} s] {} {} VOI ({:.1f}, {:.1f}) r {:.1f}\n", since(), leg.cmd,
                               leg.support, leg.voi[0], leg.voi[1], leg.voi[2]);
      std::string last;
      std::uint32_t missions = 0;
      for (;;) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        const json s = forklift::app::send_request(globals.socket, {{"cmd", "status"}});
        if (!s.value("ok", false)) continue;
        last_status = s["status"];
        const json& m = last_status["mission"];
        const json& odo = last_status["vehicle"]["odometry"];
        const json truth = last_status.contains("sim") ? last_status["sim"]["truck"] : json();
        samples.push_back({since(), odo["x_m"].get<double>(), odo["y_m"].get<double>(),
                           truth.is_object() ? truth["x_m"].get<double>() : NAN,
                           truth.is_object() ? truth["y_m"].get<double>() : NAN,
                           m.value("carrying", false)});
        if (missions == 0) missions = m.value("missions", 0u);
        const std::string state = m.value("state", "");
        const std::string line = state + (m.value("phase", "").empty() ? "" : " " + m.value("phase", ""));
        if (line != last) {
          std::cout << fmt::format("[{:5.1f} s]   {}\n", since(), line);
          last = line;
        }
        if (m.value("missions", 0u) >= missions && missions > 0 &&
            (state == "done" || state == "failed" || state == "aborted")) {
          break;
        }
        if (since() - leg_start > o->timeout_s) {
          (void)forklift::app::send_request(globals.socket, {{"cmd", "abort"}});
          std::cerr << "forkliftctl: " << leg.cmd << " timed out (aborted)\n";
          return 1;
        }
      }
      const json& m = last_status["mission"];
      durations.emplace_back(leg.cmd, since() - leg_start);
      if (m.value("state", "") != "done") {
        std::cout << fmt::format("{} failed: {}\n", leg.cmd,
                                 m.contains("failure") ? m["failure"].value("reason", "?") : "?");
        return 1;
      }
    }
    // The summary: what the operator asked, what the truck did, and the simulator's truth.
    const json& m = last_status["mission"];
    std::cout << "\nsummary\n";
    for (const auto& [what, seconds] : durations) {
      std::cout << fmt::format("  {:<7} {:5.1f} s\n", what, seconds);
    }
    const json& odo = last_status["vehicle"]["odometry"];
    std::cout << fmt::format("  driven  {:.1f} m (odometry), loop {} cycles, {} overruns, {} loop "
                             "allocations\n",
                             odo["distance_m"].get<double>(),
                             last_status["loop"].value("cycles", 0),
                             last_status["loop"].value("overruns", 0),
                             last_status["loop"].value("loop_heap_allocations", 0));
    if (m.contains("set_down_target")) {
      const json& t = m["set_down_target"];
      std::cout << fmt::format("  aimed   pallet face at ({:+.3f}, {:+.3f}) m, yaw {:+.1f} deg\n",
                               t["x_m"].get<double>(), t["y_m"].get<double>(),
                               t["yaw_deg"].get<double>());
    }
    json pallet_end;
    if (last_status.contains("sim") && last_status["sim"]["pallet"].is_object()) {
      pallet_end = last_status["sim"]["pallet"];
      std::cout << fmt::format(
          "  pallet  (simulator's truth) at ({:+.3f}, {:+.3f}) m, yaw {:+.1f} deg, {} the tines, "
          "touched: {}\n",
          pallet_end["x_m"].get<double>(), pallet_end["y_m"].get<double>(),
          pallet_end["yaw_deg"].get<double>(), pallet_end.value("carried", false) ? "on" : "off",
          pallet_end.value("contact", false) ? "yes" : "no");
    }
    if (!o->svg.empty()) {
      std::ofstream svg(o->svg);
      svg << trajectory_svg(samples, pick, place, pallet_end);
      if (!svg) {
        std::cerr << "forkliftctl: cannot write " << o->svg << '\n';
        return 1;
      }
      std::cout << "  trajectory: " << o->svg << '\n';
    }
    return pallet_end.is_object() && pallet_end.value("contact", false) ? 1 : 0;
  });
}

}  // namespace forkliftctl
