#pragma once
// forkliftd's configuration: TOML (toml++) read into typed structs and validated. Every problem is
// reported as "FILE:LINE:COLUMN: error: MESSAGE" (CONTRACTS.md) through ConfigError; the daemon
// prints it and exits 2.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry/carriage.hpp"
#include "hal/utility/source_error.hpp"
#include "mast_sensor/poller.hpp"

namespace forklift::app {

class ConfigError : public hal::SourceError {
 public:
  using hal::SourceError::SourceError;
};

struct LoopSection {
  double rate_hz = 100.0;
  int realtime_priority = 0;  // 0 = stay SCHED_OTHER; 1..99 = ask for SCHED_FIFO
  std::vector<int> cpu_affinity;
  bool lock_memory = false;
};

struct LogSection {
  std::string level = "info";  // trace, debug, info, warn, error, critical, off
};

struct CommandServerSection {
  // "auto": $FORKLIFTD_SOCKET, else /run/forkliftd/forkliftd.sock when /run/forkliftd is writable,
  // else $XDG_RUNTIME_DIR/forkliftd.sock, else /tmp/forkliftd-UID.sock (the same search as
  // forkliftctl's, so both find each other without flags).
  std::string socket = "auto";
  std::uint32_t mode = 0660;  // at most 0660: the socket's group is who may connect
  // Who may do what (the peer's credentials, SO_PEERCRED): members of operator_group command
  // motion and missions; members of read_only_group only read status; root and the daemon's own
  // user always operate. With a read-only group the socket belongs to it (so its members can
  // connect at all), else to the operator group. "" = no such group.
  std::string operator_group = "forkliftd";
  std::string read_only_group;
};

struct VehicleSection {
  std::string can;                   // device URL: "sim:truck" or "socketcan:can0" (required)
  double wheelbase_m = 1.6;          // drive axle to steered axle, for odometry
  double heel_offset_m = 0.45;       // drive axle centre to the tine heel (vehicle frame origin)
  double feedback_timeout_s = 0.02;  // no wheel report (100 Hz) for this long -> controlled stop
  double state_timeout_s = 0.1;      // no system-state report (20 Hz) for this long -> stop
  double max_speed_mps = 1.5;        // bench and mission speed limit
  double max_steer_deg = 70.0;
  double max_lift_mps = 0.3;
  double max_tilt_deg = 8.0;
  double stop_decel_mps2 = 1.0;          // requested deceleration for a controlled stop
  double shutdown_timeout_s = 5.0;       // --run-for / SIGTERM: longest wait for standstill
  double encoder_counts_per_m = 1000.0;  // odometry from the wheel report's encoder (0: speed)
  bool use_gyro = true;                  // heading from the yaw-rate report
};

struct SimTruckSection {
  std::uint64_t seed = 1;
  double rate_hz = 200.0;  // gateway + model step rate on the simulation thread
};

// One Hokuyo of the configuration: [lidar.tine], [lidar.left], [lidar.right].
struct LidarSection {
  std::string name;        // "tine" (horizontal, pallets), "left" / "right" (vertical, truck beds)
  std::string url;         // tcp://HOST:PORT, serial:///dev/ttyACM0, usb://SERIAL, sim:NAME
  bool intensity = false;  // ME (range + intensity) instead of MD
  geometry::Mount mount;   // on the carriage (mount_* keys; forkliftctl calibrate writes them)
};

// The default mounting of each LIDAR (docs/sim-scene.md): the tine LIDAR on the left tine, 0.1 m
// behind the tip of a 1.2 m tine, its plane at the tine's mid-thickness; the vertical ones on
// the carriage sides, 0.5 m above the tine top, rolled to scan the vertical plane.
geometry::Mount default_mount(std::string_view name);

// What the missions drive with.
struct MissionSection {
  std::string controller = "steering-law";  // "steering-law" (seed 000) or "mpc" (seed 003)
  double travel_speed_mps = 0.8;
  double approach_speed_mps = 0.5;
  double insertion_speed_mps = 0.2;
  double tine_length_m = 1.2;
  double nominal_bed_height_m = 1.0;  // the truck-bed filter's prior (seed 000: 1 m)
};

struct SimSection {
  // The scene the simulated LIDARs see (CONTRACTS.md scenario format); relative paths are taken
  // from the configuration file's folder. Empty: the ground and nothing else.
  std::string scenario;
};

// The safety lines: the e-stop chain input, the autonomy-enable relay, the beacon and the horn.
// Each is a GPIO line URL (hal/linux/gpiod_lines.hpp: "gpiochip0:17?bias=pull-up") or
// "sim:NAME" (the simulated world's chip); all real or all simulated. Without a [gpio] table the
// daemon has no e-stop input of its own (the truck's chain still acts) and says so at start.
struct GpioSection {
  bool configured = false;              // a [gpio] table is present
  std::string estop;                    // required in [gpio]
  bool estop_closed_reads_low = false;  // wiring through an inverting opto-coupler
  double estop_release_s = 0.05;        // the chain must stay closed this long to count as released
  std::string relay;                    // required in [gpio]
  bool relay_pulsed = true;             // "pulsed" (watchdog relay module) or "level"
  std::string beacon;                   // optional
  std::string horn;                     // optional
  double horn_s = 0.5;                  // sounded when the truck becomes engaged
  [[nodiscard]] bool simulated() const { return estop.rfind("sim:", 0) == 0; }
};

// The mast/load sensor module over Modbus: "modbus-tcp://HOST:PORT?unit=1",
// "modbus-rtu:///dev/ttyUSB0?baud=19200&slave=3", "sim:mast" (the simulated module over Modbus TCP
// on loopback) or "sim:mast-rtu" (the same over Modbus RTU on a pty). Empty = not fitted.
[[nodiscard]] inline bool simulated_mast_sensor(const std::string& url) {
  return url == "sim:mast" || url == "sim:mast-rtu";
}
struct MastSensorSection {
  std::string url;
  mast_sensor::PollerConfig poller;  // rate, attempts, register map, load calibration
  double stale_s = 0.5;              // no good reading this long: mast inhibited, crawl only
};

struct BenchSection {
  double default_duration_s = 1.0;  // jog/mast without --for
  double max_duration_s = 30.0;
};

// forkliftd --record's files (docs/recording.md). Recording is on when `dir` is set here or
// --record DIR is given (which takes precedence).
struct RecordSection {
  std::string dir;           // relative to the configuration file's directory; "" = off
  double segment_mb = 64.0;  // each file, before the next one is started
  double total_mb = 1024.0;  // each kind of file (scans, CAN, loop): the oldest files go
};

struct Config {
  std::string path;
  LoopSection loop;
  LogSection log;
  CommandServerSection command_server;
  VehicleSection vehicle;
  SimTruckSection sim_truck;
  SimSection sim;
  std::vector<LidarSection> lidars;
  GpioSection gpio;
  MastSensorSection mast_sensor;
  BenchSection bench;
  MissionSection mission;
  RecordSection record;
};

// Reads and validates a configuration file. Throws ConfigError.
Config load_config(const std::string& path);
// Same, from text already in memory; `path` is used in messages only.
Config parse_config(const std::string& text, const std::string& path);

}  // namespace forklift::app
