#pragma once
// The mast/load sensor module, simulated as a real libmodbus server so the driver's whole stack
// (libmodbus framing, CRC, timeouts) runs against it: Modbus TCP on a loopback listener, or
// Modbus RTU on a pty whose slave path the client opens like /dev/ttyUSB0.
//
// RTU on a pty: libmodbus's RTU backend opens a tty by path, and a pty's master has no path. The
// server therefore never calls modbus_connect(): it adopts the master descriptor with
// modbus_set_socket() (the RTU backend only select()s, read()s and write()s ctx->s) and receives
// requests there. Replies are built by libmodbus into a second RTU context whose "socket" is one
// end of a socketpair; the server forwards those bytes to the master, flipping a CRC bit when
// that fault is injected. The client is a plain modbus_new_rtu() on the slave path.
//
// The register values come from a callback (the simulated mast) called on the server thread for
// every request it answers, so it must be thread-safe.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include "hal/linux/pty_pair.hpp"
#include "hal/linux/tcp_stream.hpp"
#include "hal/linux/unique_fd.hpp"
#include "hal/result.hpp"
#include "mast_sensor/register_map.hpp"
#include "sim/forklift_model.hpp"

namespace forklift::sim {

enum class MastSensorFault : std::uint8_t {
  kNone,
  kSilent,      // receive requests, answer nothing (a dead module, a cut line)
  kException,   // answer every request with an exception response
  kCorruptCrc,  // RTU only: answer with the CRC's last bit flipped
};

struct SimMastSensorConfig {
  mast_sensor::RegisterMap map;
  mast_sensor::LoadCalibration calibration;
  int unit = 1;  // slave address / unit id
};

using MastValuesSource = std::function<mast_sensor::MastValues()>;

// What the module measures on the simulated truck: its mast height and tilt (same conventions),
// the load on the forks, all status bits good.
inline mast_sensor::MastValues mast_values_from(const ForkliftState& state, double load_kg) {
  return {state.mast_height_m, state.tilt_rad, load_kg, mast_sensor::kStatusAllGood};
}

struct SimMastSensorStats {
  std::uint64_t requests = 0;  // requests received for this unit
  std::uint64_t replies = 0;   // normal responses sent
  std::uint64_t exceptions = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t ignored = 0;  // requests left unanswered by the silent fault
  std::uint64_t connections = 0;
};

class SimMastSensorServer {
 public:
  // Modbus TCP on host:port (port 0 = ephemeral; port() tells which), one client at a time.
  static Result<std::unique_ptr<SimMastSensorServer>> listen_tcp(const SimMastSensorConfig& config,
                                                                 MastValuesSource source,
                                                                 std::string_view host,
                                                                 std::uint16_t port);
  // Modbus RTU (19200 8N1 nominal; a pty ignores the rate) on a new pty; clients open pty_path().
  static Result<std::unique_ptr<SimMastSensorServer>> open_rtu_pty(
      const SimMastSensorConfig& config, MastValuesSource source);

  ~SimMastSensorServer();
  SimMastSensorServer(const SimMastSensorServer&) = delete;
  SimMastSensorServer& operator=(const SimMastSensorServer&) = delete;

  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] const std::string& pty_path() const { return pty_path_; }

  // Takes effect from the next request. kCorruptCrc on TCP is kNotSupported (TCP has no CRC).
  Result<void> set_fault(MastSensorFault fault, std::uint8_t exception_code = 4);
  [[nodiscard]] SimMastSensorStats stats() const;
  void stop();

  // Public for std::make_unique only; use the factories.
  struct Parts;
  explicit SimMastSensorServer(std::unique_ptr<Parts> parts);

 private:
  void run_tcp();
  void run_rtu();
  // Handles one received request of `length` bytes; false when the connection broke.
  bool answer(const std::uint8_t* request, int length);
  void fill_registers();

  std::unique_ptr<Parts> parts_;
  std::uint16_t port_ = 0;
  std::string pty_path_;
  std::atomic<MastSensorFault> fault_{MastSensorFault::kNone};
  std::atomic<std::uint8_t> exception_code_{4};
  std::atomic<bool> running_{false};
  struct AtomicStats {
    std::atomic<std::uint64_t> requests{0}, replies{0}, exceptions{0}, corrupted{0}, ignored{0},
        connections{0};
  } stats_;
  std::thread thread_;
};

}  // namespace forklift::sim
