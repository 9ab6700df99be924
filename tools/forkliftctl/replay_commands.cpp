// forkliftctl replay DIR: re-runs a recording made by forkliftd --record (or sim campaign
// --record) offline and reports where perception's or the mission's decisions differ from the
// recorded ones (app/replay.hpp). Exit 0 when they are identical, 1 when any differs, 2 when DIR
// is not a readable recording.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <stdexcept>

#include "app/replay.hpp"
#include "forkliftctl/commands.hpp"

namespace forkliftctl {

void add_replay_commands(CLI::App& app, CommandRegistry& registry) {
  struct Options {
    std::string dir;
    bool json = false;
    std::size_t max_listed = 10;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "re-run a recording (forkliftd --record DIR) offline: perception, the filters and the "
      "mission, compared with what was recorded");
  cmd->add_option("dir", o->dir, "the recording's directory")->required();
  cmd->add_flag("--json", o->json, "print the report as JSON");
  cmd->add_option("--max-listed", o->max_listed, "differences listed in full")
      ->check(CLI::NonNegativeNumber);
  registry.on(cmd, [o] {
    forklift::app::ReplayReport r;
    try {
      r = forklift::app::replay_recording(o->dir, o->max_listed);
    } catch (const std::exception& e) {
      std::cerr << "forkliftctl: replay: " << e.what() << '\n';
      return 2;
    }
    if (o->json) {
      std::cout << forklift::app::replay_report_to_json(r).dump(2) << '\n';
      return r.identical() ? 0 : 1;
    }
    std::cout << fmt::format(
        "replayed {} ticks ({:.1f} s of loop time) and {} scans in {:.2f} s ({:.0f}x real time)\n"
        "{} missions started, {} scans with a detection\n"
        "detection differences: {}\ndecision differences: {}\nticks naming a scan not recorded: "
        "{}\n",
        r.cycles, r.recorded_s, r.scans, r.wall_s, r.wall_s > 0.0 ? r.recorded_s / r.wall_s : 0.0,
        r.missions_started, r.detections, r.detection_differences, r.decision_differences,
        r.missing_scans);
    if (r.torn_tail_bytes > 0 || r.unreadable_lines > 0) {
      std::cout << fmt::format("torn tail: {} bytes (a write cut short); unreadable lines: {}\n",
                               r.torn_tail_bytes, r.unreadable_lines);
    }
    for (const std::string& n : r.notes) {
      std::cout << "note: " << n << '\n';
    }
    for (const forklift::app::ReplayDifference& d : r.first) {
      std::cout << fmt::format("{} at {}:\n  recorded {}\n  replayed {}\n", d.kind, d.cycle,
                               d.recorded.dump(), d.replayed.dump());
    }
    if (!r.identical()) {
      std::cout << "DIFFERENT\n";
    } else {
      std::cout << (r.decisions_compared ? "identical\n"
                                         : "identical detections (decisions not compared)\n");
    }
    return r.identical() ? 0 : 1;
  });
}

}  // namespace forkliftctl
