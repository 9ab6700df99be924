#pragma once
// The status the command server returns and the statistics file --stats-json writes.
#include <nlohmann/json.hpp>

#include "app/config.hpp"
#include "app/control_loop.hpp"
#include "app/device_factory.hpp"
#include "app/lidar_set.hpp"
#include "core/loop_stats.hpp"
#include "core/rt_setup.hpp"

namespace forklift::app {

struct StatusContext {
  const Config& config;
  Devices& devices;
  LidarSet& lidars;
  const core::RtReport& rt;
  double started_s;
};

// CONTRACTS.md --stats-json fields, plus mean/min/stddev and the histograms.
nlohmann::json loop_stats_to_json(const core::LoopStatsSnapshot& stats);
// The mission: its state, the filters' estimates and their uncertainty.
nlohmann::json mission_to_json(const LoopStatus& status);
// `forkliftctl status --json`: daemon, loop, vehicle (with odometry), mission, command, devices,
// sim.
nlohmann::json status_to_json(const StatusContext& context, const LoopStatus& status,
                              const core::LoopStatsSnapshot& stats);

}  // namespace forklift::app
