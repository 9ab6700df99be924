// Interoperability: the libmodbus client and the mast sensor decoder against pymodbus, an
// independent Modbus implementation (tests/unit/devices/pymodbus_server.py).
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <numbers>
#include <string>

#include "hal/linux/modbus_client_libmodbus.hpp"
#include "hal/modbus_errors.hpp"
#include "mast_sensor/register_map.hpp"

extern char** environ;

namespace forklift {
namespace {

// The pymodbus server as a child process; its stdin is our pipe, closing it stops the server.
class PymodbusServer {
 public:
  PymodbusServer() {
    std::array<int, 2> in{-1, -1};
    std::array<int, 2> out{-1, -1};
    if (::pipe(in.data()) != 0 || ::pipe(out.data()) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, in[0], 0);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, in[1]);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    std::string python = FORKLIFT_SYSTEM_PYTHON;
    std::string script = FORKLIFT_PYMODBUS_SERVER;
    std::array<char*, 3> argv{python.data(), script.data(), nullptr};
    const int rc = posix_spawn(&pid_, python.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(in[0]);
    ::close(out[1]);
    stdin_ = in[1];
    stdout_ = out[0];
    if (rc != 0) pid_ = -1;
  }
  ~PymodbusServer() {
    if (stdin_ >= 0) ::close(stdin_);
    if (pid_ > 0) {
      // Closing stdin lets it exit by itself; a stuck child is killed after a bounded wait.
      int status = 0;
      for (int i = 0; i < 200 && ::waitpid(pid_, &status, WNOHANG) == 0; ++i) ::usleep(10000);
      if (::waitpid(pid_, &status, WNOHANG) == 0) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
      }
    }
    if (stdout_ >= 0) ::close(stdout_);
  }
  PymodbusServer(const PymodbusServer&) = delete;
  PymodbusServer& operator=(const PymodbusServer&) = delete;

  // The "PORT n" line, waiting up to 20 s (python imports are slow on a loaded machine).
  int port() {
    std::string line;
    while (line.find('\n') == std::string::npos) {
      pollfd p{stdout_, POLLIN, 0};
      if (::poll(&p, 1, 20000) <= 0) return -1;
      std::array<char, 64> buf{};
      const ssize_t n = ::read(stdout_, buf.data(), buf.size());
      if (n <= 0) return -1;
      line.append(buf.data(), static_cast<std::size_t>(n));
    }
    if (line.rfind("PORT ", 0) != 0) return -1;
    return std::stoi(line.substr(5));
  }

 private:
  pid_t pid_ = -1;
  int stdin_ = -1;
  int stdout_ = -1;
};

TEST(PymodbusInterop, ClientReadsAndDecodesThePymodbusRegisterMap) {
  PymodbusServer server;
  const int port = server.port();
  ASSERT_GT(port, 0) << "pymodbus server did not start: is python3-pymodbus installed "
                        "(tools/setup.sh)?";
  auto url = hal::parse_modbus_url("modbus-tcp://127.0.0.1:" + std::to_string(port) +
                                   "?unit=3&timeout_ms=1000");
  ASSERT_TRUE(url.ok());
  auto client = hal::LibmodbusClient::connect(*url);
  ASSERT_TRUE(client.ok()) << client.error().what;

  std::array<std::uint16_t, 4> regs{};
  auto r = (*client)->read_input_registers(0, regs);
  ASSERT_TRUE(r.ok()) << r.error().what;
  EXPECT_EQ(regs, (std::array<std::uint16_t, 4>{1234, 0xFF06, 523, 0x000F}));
  auto reading = mast_sensor::decode_mast_registers(regs, mast_sensor::RegisterMap{},
                                                    mast_sensor::LoadCalibration{}, 1.0);
  ASSERT_TRUE(reading.ok());
  EXPECT_DOUBLE_EQ(reading->lift_height_m, 1.234);
  EXPECT_NEAR(reading->tilt_rad, -2.5 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(reading->load_pressure_bar, 52.3, 1e-9);
  EXPECT_TRUE(reading->healthy);

  std::array<std::uint16_t, 4> holding{};
  ASSERT_TRUE((*client)->read_holding_registers(40, holding).ok());
  EXPECT_EQ(holding, (std::array<std::uint16_t, 4>{1, 2, 3, 4}));
  ASSERT_TRUE((*client)->write_register(41, 777).ok());
  ASSERT_TRUE((*client)->read_holding_registers(40, holding).ok());
  EXPECT_EQ(holding, (std::array<std::uint16_t, 4>{1, 777, 3, 4}));

  // pymodbus's own exception response for an unmapped address.
  auto outside = (*client)->read_input_registers(500, regs);
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(hal::classify_modbus_error(outside.error()), hal::ModbusFailure::kException);
  EXPECT_EQ(hal::modbus_exception_code(outside.error()), 2);
  EXPECT_EQ((*client)->counters().exceptions, 1u);
  EXPECT_EQ((*client)->counters().requests, 5u);
}

}  // namespace
}  // namespace forklift
