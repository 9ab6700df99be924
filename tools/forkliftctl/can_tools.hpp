#pragma once
// forkliftctl's CAN tools: watch a SocketCAN interface decoded with the DBC, check a candump log
// for CRC and counter faults, and run the simulated truck on a real (or virtual) CAN interface.
#include <cstdint>
#include <string>

namespace forkliftctl {

// Prints one decoded line per frame. Returns the exit code.
int can_monitor(const std::string& iface, std::uint64_t max_frames, double max_seconds);
// Prints a per-id summary; exit 0 only when the log holds every command stream of the DBC and
// no frame failed its CRC or rolling counter.
int can_check(const std::string& log_path);
// Runs the drive-by-wire gateway and forklift model of src/sim on `can_url` ("socketcan:IFACE")
// until SIGINT/SIGTERM or max_seconds.
int sim_truck(const std::string& can_url, std::uint64_t seed, double max_seconds);

}  // namespace forkliftctl
