#pragma once
// The Monte-Carlo campaign's report: the summary (CONTRACTS.md "Campaign report" plus
// extensions), the figures in the style of seed 000 (Fig. 10: trajectories relative to the pallet
// coloured by the error just before insertion, failed starts as red crosses; Fig. 11: histograms
// of the errors) and a Markdown and an HTML page joining them. Pure functions of the trial
// records; only write_campaign_outputs touches the file system.
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "app/campaign_record.hpp"

namespace forklift::app {

// Wilson score interval of a binomial proportion (z = 1.96: 95 %). Chosen over the normal
// approximation because campaigns sit near 100 % success, where that one collapses to zero width
// or leaves [0, 1]. No trials give [0, 1] (nothing is known).
std::pair<double, double> wilson_interval(int successes, int trials, double z = 1.96);

// report.json. CONTRACTS.md fields: trials, successes, success_rate, seed, lateral_error_m and
// heading_error_deg {p50, p95, max} over |error| of successful measured trials, failures [{trial,
// seed, reason}], pallet_contacts, sim_s (sum over trials), wall_s, jobs. Extensions: failures[]
// also carry state, scenario, controller and the start pose; success_rate_ci95 [lo, hi] (Wilson);
// failure_reasons {reason: count}; per {pallet_type|support|action|controller: {value: {trials,
// successes, rate, rate_ci95, lateral_error_m, heading_error_deg}}}; place {trials, placed,
// inside_voi, position_error_m, yaw_error_deg} when any trial is a place; measured (successful
// trials with errors, the percentiles' sample size); realtime_factor_per_core
// (sim_s / wall_s / jobs); scenario, controller, command_line, build from the meta. Percentiles
// are nearest-rank; an empty set gives null.
nlohmann::json campaign_summary(const std::vector<TrialRecord>& records, const CampaignMeta& meta);

// The error a trajectory figure is coloured by: heading (deg) or lateral cross-track (cm), both
// as measured just before the tine tips cross the face.
enum class ColourBy { kHeadingDeg, kLateralCm };

// Fig. 10 style, a standalone SVG: the pallet frame seen from above (x into the pallet to the
// right, y left upwards, metres, equal scale), the pallet outline at the origin, each successful
// trial's trajectory as one <polyline class="traj"> coloured by its error (colour bar on the
// right) with an arrow of the forward direction at its start, and each failed trial's start as a
// red cross <g class="fail"> whose <title> gives trial, seed, reason and state. Deterministic;
// long trajectories are thinned so that the file stays small whatever the campaign's size.
std::string svg_trajectories(const std::vector<TrialRecord>& records, ColourBy by);

// Fig. 11 style histogram of the finite values as given (signed or not), `bins` equal-width bars
// (one <rect class="bar" data-count="N"> each, empty bins included) over [min, max] widened to take
// in 0, counts above the bars, and dashed markers at the nearest-rank p50 and p95 of |value| (at +p
// and, where the axis reaches it, -p: the same figures as report.json). Throws
// std::invalid_argument for bins < 1.
std::string svg_histogram(const std::vector<double>& values, const std::string& title,
                          const std::string& unit, int bins);

// The command that re-runs one failure of a campaign_summary() alone with a trace: the campaign's
// seed and the trial's index select it (forkliftctl sim campaign --trial).
std::string rerun_command(const nlohmann::json& failure);

// README.md / index.html of a campaign folder: the headline figures, the per-case breakdown, the
// failures each with its re-run command, and the figures (file names relative to the page).
std::string markdown_page(const nlohmann::json& summary,
                          const std::vector<std::string>& figure_files);
std::string html_page(const nlohmann::json& summary, const std::vector<std::string>& figure_files);

// Creates dir (and parents) and writes report.json, trajectories_heading.svg,
// trajectories_lateral.svg, hist_heading.svg, hist_lateral.svg, place_error.svg (only when there
// are place trials), index.html and README.md. Throws std::runtime_error naming the path that
// could not be created or written.
void write_campaign_outputs(const std::string& dir, const std::vector<TrialRecord>& records,
                            const CampaignMeta& meta);

}  // namespace forklift::app
