#pragma once
// Serves one SimHokuyo to one client at a time on its own thread: a real TCP listener (the
// UTM-30LX-EW's Ethernet port, e.g. 127.0.0.1:10940) or the master of a pty whose slave path a
// driver opens like /dev/ttyACM0. The thread reads the client's bytes, steps the device on the
// given clock and writes its replies and scans; a reboot or an injected disconnect drops a TCP
// client as a real unit does (a pty keeps its line: the device just forgets the session).
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "hal/byte_stream.hpp"
#include "hal/clock.hpp"
#include "hal/linux/pty_pair.hpp"
#include "hal/linux/tcp_stream.hpp"
#include "hal/result.hpp"
#include "sim/sim_hokuyo.hpp"

namespace forklift::sim {

struct SimHokuyoServerStats {
  std::uint64_t connections = 0;
  std::uint64_t bytes_in = 0;
  std::uint64_t bytes_out = 0;
  std::uint64_t scans_sent = 0;
  DeviceState state = DeviceState::kBooting;
};

class SimHokuyoServer {
 public:
  // Listens on host:port (port 0 = ephemeral; port() tells which). The clock must outlive the
  // server; a VirtualClock works (the thread then polls every millisecond of wall time).
  static Result<std::unique_ptr<SimHokuyoServer>> listen_tcp(std::unique_ptr<SimHokuyo> device,
                                                             const hal::Clock& clock,
                                                             std::string_view host,
                                                             std::uint16_t port);
  // Opens a pty; the client opens pty_path().
  static Result<std::unique_ptr<SimHokuyoServer>> open_pty(std::unique_ptr<SimHokuyo> device,
                                                           const hal::Clock& clock);

  ~SimHokuyoServer();
  SimHokuyoServer(const SimHokuyoServer&) = delete;
  SimHokuyoServer& operator=(const SimHokuyoServer&) = delete;

  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] const std::string& pty_path() const { return pty_path_; }

  // Runs `action` on the server thread with the device and the current time, before the next
  // step (fault injection: `[](SimHokuyo& d, double now) { d.stall(now, 1.0); }`).
  void post(std::function<void(SimHokuyo&, double)> action);
  [[nodiscard]] SimHokuyoServerStats stats() const;
  void stop();

 private:
  SimHokuyoServer(std::unique_ptr<SimHokuyo> device, const hal::Clock& clock);
  void start();
  void run();
  void serve(hal::ByteStream& stream, bool is_tcp);
  void flush(hal::ByteStream& stream, double budget_s);

  std::unique_ptr<SimHokuyo> device_;
  const hal::Clock& clock_;
  std::unique_ptr<hal::TcpListener> listener_;
  std::unique_ptr<hal::ByteStream> pty_master_;
  std::unique_ptr<hal::PtyPair> pty_;
  std::unique_ptr<hal::TcpStream> client_;
  std::uint16_t port_ = 0;
  std::string pty_path_;

  std::mutex actions_mutex_;
  std::vector<std::function<void(SimHokuyo&, double)>> actions_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> connections_{0};
  std::atomic<std::uint64_t> bytes_in_{0};
  std::atomic<std::uint64_t> bytes_out_{0};
  std::atomic<std::uint64_t> scans_sent_{0};
  std::atomic<DeviceState> state_{DeviceState::kBooting};
  std::thread thread_;
};

}  // namespace forklift::sim
