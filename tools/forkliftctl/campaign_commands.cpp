// forkliftctl sim campaign (CONTRACTS.md): Monte-Carlo campaigns of whole missions on virtual time
// (src/app/campaign), the report JSON on stdout or a folder of figures and pages (--out).
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "app/campaign.hpp"
#include "app/campaign_report.hpp"
#include "forklift_version.hpp"
#include "forkliftctl/commands.hpp"

namespace forkliftctl {

namespace {

// A scenario file, or the name of one of the default campaign's (as a failure's re-run names it).
forklift::sim::Scenario resolve_scenario(const std::string& name) {
  if (std::filesystem::exists(name)) return forklift::sim::load_scenario(name);
  for (const forklift::app::CampaignScenario& c : forklift::app::default_campaign(0)) {
    if (c.name == name || c.name + ".toml" == name) return c.scenario;
  }
  return forklift::sim::load_scenario(name);  // names the missing file in its error
}

void print_progress(int done, int total, int failures, double elapsed_s) {
  constexpr int kWidth = 30;
  const int filled = total > 0 ? done * kWidth / total : kWidth;
  std::cerr << '\r' << '[' << std::string(static_cast<std::size_t>(filled), '#')
            << std::string(static_cast<std::size_t>(kWidth - filled), ' ') << "] " << done << '/'
            << total << " trials, " << failures << " failed, " << static_cast<int>(elapsed_s)
            << " s" << std::flush;
  if (done == total) std::cerr << '\n';
}

}  // namespace

void add_campaign_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* sim = command_group(app, "sim", "simulated devices");
  struct Options {
    std::string scenario, controller, out, trace, config, record;
    int trials = 200;
    std::uint64_t seed = 1;
    int jobs = 1;
    int trial = -1;
    bool json = false;
    bool calibrate = false;
    double max_trial_s = 300.0;
  };
  auto o = std::make_shared<Options>();
  auto* cmd = sim->add_subcommand(
      "campaign",
      "Monte-Carlo campaign of missions on virtual time (the daemon's loop, mission, filters, "
      "detectors and supervisor against the simulated truck, LIDARs and pallet)");
  cmd->add_option("--scenario", o->scenario,
                  "scenario TOML file, or a default campaign scenario's name (default: the whole "
                  "default campaign)");
  cmd->add_option("--trials", o->trials, "trials (shared among the default campaign's scenarios)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", o->seed, "campaign seed: trial N's seed is derived from it and N");
  cmd->add_option("--jobs", o->jobs, "trials run in parallel")->check(CLI::Range(1, 256));
  cmd->add_option("--controller", o->controller,
                  "steering-law or mpc (default: the configuration's)")
      ->check(CLI::IsMember({"steering-law", "mpc"}));
  cmd->add_option("--config", o->config,
                  "forkliftd configuration the loop is built from "
                  "(default: built-in defaults)");
  cmd->add_option("--trial", o->trial, "run only trial N (with the campaign's --seed)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--trace", o->trace, "with --trial: write a JSON Lines trace (10 Hz)");
  cmd->add_option("--record", o->record,
                  "with --trial: record the trial into this directory as forkliftd --record does "
                  "(for forkliftctl replay)");
  cmd->add_option("--max-trial-s", o->max_trial_s, "virtual time limit of a trial")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--calibrate", o->calibrate,
                "calibrate the tine LIDAR first in each trial (forkliftctl calibrate tine-lidar, "
                "from the trial's start in front of its pallet), then run the mission with it");
  cmd->add_option("--out", o->out, "write report.json, SVG figures, README.md and index.html here");
  cmd->add_flag("--json", o->json, "print the report JSON on stdout");
  registry.on(cmd, [o] {
    using namespace forklift;
    app::CampaignOptions options;
    try {
      if (!o->config.empty()) options.trial.config = app::load_config(o->config);
    } catch (const app::ConfigError& e) {
      std::cerr << e.what() << '\n';
      return 2;
    }
    std::vector<app::CampaignScenario> scenarios;
    try {
      if (o->scenario.empty()) {
        scenarios = app::default_campaign(o->trials);
      } else {
        app::CampaignScenario c;
        c.name = std::filesystem::path(o->scenario).stem().string();
        c.scenario = resolve_scenario(o->scenario);
        c.trials = o->trial >= 0 ? o->trial + 1 : o->trials;
        scenarios.push_back(std::move(c));
      }
    } catch (const sim::ScenarioError& e) {
      std::cerr << e.what() << '\n';
      return 2;
    }
    if (!o->trace.empty() && o->trial < 0) {
      std::cerr << "forkliftctl: error: --trace needs --trial N\n";
      return 2;
    }
    if (!o->record.empty() && o->trial < 0) {
      std::cerr << "forkliftctl: error: --record needs --trial N\n";
      return 2;
    }
    options.trial.record_dir = o->record;
    std::ofstream trace;
    if (!o->trace.empty()) {
      trace.open(o->trace);
      if (!trace) {
        std::cerr << "forkliftctl: error: cannot write " << o->trace << '\n';
        return 1;
      }
      options.trial.trace = &trace;
    }
    options.trial.controller = o->controller;
    options.trial.calibrate = o->calibrate;
    options.trial.max_trial_s = o->max_trial_s;
    options.seed = o->seed;
    options.jobs = o->jobs;
    if (o->trial >= 0) options.only_trial = o->trial;
    const auto started = std::chrono::steady_clock::now();
    const auto elapsed = [started] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    };
    if (::isatty(STDERR_FILENO) != 0) {
      options.progress = [&elapsed](int done, int total, int failures) {
        print_progress(done, total, failures, elapsed());
      };
    }
    const std::vector<app::TrialRecord> records = app::run_campaign(scenarios, options);
    app::CampaignMeta meta;
    meta.scenario = o->scenario.empty() ? "default campaign" : o->scenario;
    meta.seed = o->seed;
    meta.jobs = o->jobs;
    meta.wall_s = elapsed();
    meta.controller = o->controller;
    meta.build = std::string("forkliftctl ") + kVersion;
    meta.command_line = "forkliftctl sim campaign" +
                        (o->scenario.empty() ? std::string() : " --scenario " + o->scenario) +
                        " --trials " + std::to_string(o->trials) + " --seed " +
                        std::to_string(o->seed) + " --jobs " + std::to_string(o->jobs) +
                        (o->controller.empty() ? std::string() : " --controller " + o->controller) +
                        (o->calibrate ? " --calibrate" : "");
    const nlohmann::json summary = app::campaign_summary(records, meta);
    if (!o->out.empty()) app::write_campaign_outputs(o->out, records, meta);
    if (o->json) {
      std::cout << summary.dump() << '\n';
    } else {
      std::cout << fmt::format(
          "{} of {} trials succeeded ({:.1f} %), {} pallet contacts; lateral p95 {:.1f} mm, "
          "heading p95 {:.2f} deg; {:.0f} s simulated in {:.1f} s on {} jobs\n",
          summary["successes"].get<int>(), summary["trials"].get<int>(),
          100.0 * summary["success_rate"].get<double>(), summary["pallet_contacts"].get<int>(),
          summary["lateral_error_m"].is_null()
              ? 0.0
              : 1000.0 * summary["lateral_error_m"]["p95"].get<double>(),
          summary["heading_error_deg"].is_null()
              ? 0.0
              : summary["heading_error_deg"]["p95"].get<double>(),
          summary["sim_s"].get<double>(), meta.wall_s, o->jobs);
      if (summary.contains("calibration")) {
        const auto& c = summary["calibration"];
        std::cout << fmt::format(
            "calibration: {} of {} trials calibrated; mounting yaw error p95 {:.3f} deg, after "
            "calibration p95 {:.3f} deg\n",
            c["calibrated"].get<int>(), c["trials"].get<int>(),
            c["mount_yaw_error_deg"].is_null() ? 0.0
                                               : c["mount_yaw_error_deg"]["p95"].get<double>(),
            c["residual_yaw_error_deg"].is_null()
                ? 0.0
                : c["residual_yaw_error_deg"]["p95"].get<double>());
      }
      for (const auto& f : summary["failures"]) {
        std::cout << "  trial " << f["trial"].get<int>() << " (" << f["scenario"].get<std::string>()
                  << "): " << f["reason"].get<std::string>() << " in "
                  << f["state"].get<std::string>() << '\n';
      }
      if (!o->out.empty()) std::cout << "report: " << o->out << "/index.html\n";
    }
    return 0;
  });
}

}  // namespace forkliftctl
