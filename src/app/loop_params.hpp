#pragma once
// The control loop's parameters from a configuration: the daemon and the campaign runner build
// the loop from the same configuration, so a campaign measures what the daemon would do.
#include "app/config.hpp"
#include "app/control_loop.hpp"

namespace forklift::app {

ControlLoopParams loop_params(const Config& config);
mission::MissionConfig mission_config(const Config& config, const ControlLoopParams& params);
// Perception as the daemon runs it, with the mounts the loop believes (replay builds the same).
perception::ScanProcessorConfig scan_processor_config(
    const std::array<geometry::Mount, kMaxLidars>& mounts);

}  // namespace forklift::app
