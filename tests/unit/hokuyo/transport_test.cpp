#include "hokuyo/transport.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "device_thread.hpp"
#include "hal/fake/fake_usb_enumerator.hpp"
#include "hal/linux/pty_pair.hpp"
#include "hal/linux/tcp_stream.hpp"
#include "hokuyo/scan_pool.hpp"
#include "hokuyo/sensor_thread.hpp"
#include "hokuyo/sensor_url.hpp"
#include "scripted_device.hpp"

namespace forklift::hokuyo {
namespace {

namespace fs = std::filesystem;

TEST(SensorUrl, ParsesTheThreeSchemes) {
  auto tcp = parse_sensor_url("tcp://192.168.0.10:10940");
  ASSERT_TRUE(tcp.ok());
  EXPECT_EQ(tcp->kind, SensorUrl::Kind::kTcp);
  EXPECT_EQ(tcp->host, "192.168.0.10");
  EXPECT_EQ(tcp->port, 10940);
  auto default_port = parse_sensor_url("tcp://lidar-tine");
  ASSERT_TRUE(default_port.ok());
  EXPECT_EQ(default_port->port, kDefaultTcpPort);
  auto v6 = parse_sensor_url("tcp://[::1]:2000");
  ASSERT_TRUE(v6.ok());
  EXPECT_EQ(v6->host, "::1");
  EXPECT_EQ(v6->port, 2000);
  EXPECT_EQ(v6->to_string(), "tcp://[::1]:2000");
  auto serial = parse_sensor_url("serial:///dev/ttyACM0");
  ASSERT_TRUE(serial.ok());
  EXPECT_EQ(serial->kind, SensorUrl::Kind::kSerial);
  EXPECT_EQ(serial->path, "/dev/ttyACM0");
  EXPECT_EQ(serial->baud, 115200);
  auto baud = parse_sensor_url("serial:///dev/ttyUSB1?baud=19200");
  ASSERT_TRUE(baud.ok());
  EXPECT_EQ(baud->baud, 19200);
  auto usb = parse_sensor_url("usb://H1234567");
  ASSERT_TRUE(usb.ok());
  EXPECT_EQ(usb->kind, SensorUrl::Kind::kUsb);
  EXPECT_EQ(usb->serial, "H1234567");
  EXPECT_EQ(usb->to_string(), "usb://H1234567");
}

TEST(SensorUrl, ClearErrors) {
  const std::pair<const char*, const char*> cases[] = {
      {"192.168.0.10",
       "not a URL: expected tcp://HOST[:PORT], serial:///dev/ttyACM0 or usb://SERIAL"},
      {"udp://1.2.3.4:5", "unknown URL scheme: a Hokuyo is tcp://, serial:// or usb://"},
      {"tcp://", "tcp:// URL without a host: expected tcp://HOST[:PORT]"},
      {"tcp://:10940", "tcp:// URL without a host: expected tcp://HOST[:PORT]"},
      {"tcp://host:", "empty port after ':'"},
      {"tcp://host:99999", "port must be a number from 1 to 65535"},
      {"tcp://host:12ab", "port must be a number from 1 to 65535"},
      {"tcp://[::1", "IPv6 address without its closing ']'"},
      {"tcp://host/path", "tcp:// URLs have no path"},
      {"serial://dev/ttyACM0",
       "serial:// needs an absolute device path, e.g. serial:///dev/ttyACM0"},
      {"serial:///dev/ttyACM0?speed=9", "unknown URL option: the only option is ?baud=N"},
      {"serial:///dev/ttyACM0?baud=fast",
       "baud must be a positive whole number, e.g. ?baud=115200"},
      {"usb://", "usb:// needs the sensor's USB serial number, e.g. usb://H1234567"},
      {"usb://H12/34", "a USB serial number has only letters, digits, '-', '_' and '.'"},
  };
  for (const auto& [url, message] : cases) {
    auto r = parse_sensor_url(url);
    ASSERT_FALSE(r.ok()) << url;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_STREQ(r.error().what, message) << url;
  }
}

// A fake sysfs tree and /dev in a temporary directory.
struct FakeSystem {
  fs::path root = fs::temp_directory_path() /
                  ("hokuyo_usb_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  inline static int counter = 0;
  FakeSystem() {
    fs::create_directories(root / "sys/bus/usb/devices");
    fs::create_directories(root / "dev");
  }
  ~FakeSystem() { fs::remove_all(root); }
  void add_tty(const std::string& port_path, const std::string& tty, const std::string& target) {
    fs::create_directories(root / "sys/bus/usb/devices" / (port_path + ":1.0") / "tty" / tty);
    fs::create_directories(root / "sys/bus/usb/devices" / port_path);
    std::error_code ec;
    fs::remove(root / "dev" / tty, ec);
    if (!target.empty()) fs::create_symlink(target, root / "dev" / tty);
  }
  void remove_tty(const std::string& port_path) {
    fs::remove_all(root / "sys/bus/usb/devices" / (port_path + ":1.0"));
  }
  [[nodiscard]] std::string sys() const { return (root / "sys").string(); }
  [[nodiscard]] std::string dev() const { return (root / "dev").string(); }
};

hal::UsbDeviceInfo hokuyo(const std::string& serial, const std::string& port) {
  return {kHokuyoUsbVendor, 0x0000, serial, 1, port};
}

TEST(UsbTty, FindsTheTtyOfASerialNumberAndRefindsItAfterReplug) {
  FakeSystem sys;
  hal::FakeUsbEnumerator usb;
  usb.plug({0x1234, 0x0001, "H1234567", 1, "1-9"});  // another vendor, same serial: ignored
  usb.plug(hokuyo("H7654321", "1-1"));
  sys.add_tty("1-1", "ttyACM0", "");
  auto missing = find_usb_tty(usb, "H1234567", sys.sys(), sys.dev());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_STREQ(missing.error().what, "no Hokuyo with that USB serial number is plugged in");

  usb.plug(hokuyo("H1234567", "1-2.3"));
  auto no_tty = find_usb_tty(usb, "H1234567", sys.sys(), sys.dev());
  ASSERT_FALSE(no_tty.ok());
  EXPECT_STREQ(no_tty.error().what,
               "the Hokuyo is plugged in but has no tty (is the cdc_acm driver bound?)");
  sys.add_tty("1-2.3", "ttyACM1", "");
  auto found = find_usb_tty(usb, "H1234567", sys.sys(), sys.dev());
  ASSERT_TRUE(found.ok());
  EXPECT_EQ(*found, sys.dev() + "/ttyACM1");

  // Replugged into another port: another tty.
  usb.unplug("H1234567");
  sys.remove_tty("1-2.3");
  usb.plug(hokuyo("H1234567", "1-4"));
  sys.add_tty("1-4", "ttyACM2", "");
  auto again = find_usb_tty(usb, "H1234567", sys.sys(), sys.dev());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(*again, sys.dev() + "/ttyACM2");

  usb.set_failing(true);
  EXPECT_EQ(find_usb_tty(usb, "H1234567", sys.sys(), sys.dev()).error().code, ErrorCode::kIo);
}

// Runs a session on its I/O thread until `n` scans arrived (or a generous bound passed).
std::vector<std::uint16_t> collect(const StreamFactory& factory, std::size_t n,
                                   SessionConfig config = {}) {
  ScanPool<8> pool;
  Session session(config, factory, pool);
  hal::MonotonicClock clock;
  SensorThread io(session, clock);
  io.start();
  std::vector<std::uint16_t> counts;
  const double give_up = clock.now() + 10.0;
  while (counts.size() < n && clock.now() < give_up) {
    while (const Scan* s = pool.front()) {
      counts.push_back(s->count);
      EXPECT_TRUE(std::isfinite(s->stamp_s));
      pool.release();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  io.stop();
  EXPECT_EQ(io.status().state, SessionState::kStreaming);
  return counts;
}

TEST(Transport, SessionOverTcpLoopback) {
  auto listener = hal::TcpListener::listen("127.0.0.1", 0);
  ASSERT_TRUE(listener.ok());
  const std::uint16_t port = listener->port();
  testing::DeviceThread device;
  device.serve_tcp(std::move(listener).value());
  auto url = parse_sensor_url("tcp://127.0.0.1:" + std::to_string(port));
  ASSERT_TRUE(url.ok());
  const auto counts = collect(make_stream_factory(*url, {}), 10);
  ASSERT_EQ(counts.size(), 10U);
  for (auto c : counts) EXPECT_EQ(c, 1081);
}

TEST(Transport, SessionOverPtyAsSerial) {
  auto pty = hal::PtyPair::open();
  ASSERT_TRUE(pty.ok());
  testing::DeviceThread device;
  device.serve(pty->take_master());
  auto url = parse_sensor_url("serial://" + pty->slave_path());
  ASSERT_TRUE(url.ok());
  const auto counts = collect(make_stream_factory(*url, {}), 10);
  ASSERT_EQ(counts.size(), 10U);
  for (auto c : counts) EXPECT_EQ(c, 1081);
}

TEST(Transport, UsbUrlResolvesThroughSysfsToTheTty) {
  auto pty = hal::PtyPair::open();
  ASSERT_TRUE(pty.ok());
  FakeSystem sys;
  hal::FakeUsbEnumerator usb;
  usb.plug(hokuyo("H0000042", "3-1"));
  sys.add_tty("3-1", "ttyACM5", pty->slave_path());
  testing::DeviceThread device;
  device.serve(pty->take_master());
  auto url = parse_sensor_url("usb://H0000042");
  ASSERT_TRUE(url.ok());
  TransportOptions options;
  options.usb = &usb;
  options.sysfs_root = sys.sys();
  options.dev_root = sys.dev();
  const auto counts = collect(make_stream_factory(*url, options), 5);
  EXPECT_EQ(counts.size(), 5U);
  EXPECT_GE(usb.list_calls(), 1U);
}

TEST(Transport, UsbSensorIsFoundAgainAfterReplugIntoAnotherPort) {
  FakeSystem sys;
  hal::FakeUsbEnumerator usb;
  auto first = hal::PtyPair::open();
  ASSERT_TRUE(first.ok());
  usb.plug(hokuyo("H0000042", "3-1"));
  sys.add_tty("3-1", "ttyACM0", first->slave_path());
  auto device = std::make_unique<testing::DeviceThread>();
  device->serve(first->take_master());

  auto url = parse_sensor_url("usb://H0000042");
  ASSERT_TRUE(url.ok());
  TransportOptions options;
  options.usb = &usb;
  options.sysfs_root = sys.sys();
  options.dev_root = sys.dev();
  ScanPool<8> pool;
  Session session({}, make_stream_factory(*url, options), pool);
  hal::MonotonicClock clock;
  SensorThread io(session, clock);
  io.start();
  const auto wait_scans = [&](std::size_t n) {
    std::size_t got = 0;
    const double give_up = clock.now() + 10.0;
    while (got < n && clock.now() < give_up) {
      while (pool.front() != nullptr) {
        ++got;
        pool.release();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return got;
  };
  ASSERT_EQ(wait_scans(5), 5U);

  // Unplug: the tty goes away (the pty master closes, the slave hangs up) and so does the
  // device entry; replug into port 3-2, which the kernel names ttyACM1.
  device.reset();
  { auto gone = std::move(first); }
  usb.unplug("H0000042");
  sys.remove_tty("3-1");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto second = hal::PtyPair::open();
  ASSERT_TRUE(second.ok());
  sys.add_tty("3-2", "ttyACM1", second->slave_path());
  usb.plug(hokuyo("H0000042", "3-2"));
  device = std::make_unique<testing::DeviceThread>();
  device->serve(second->take_master());
  ASSERT_EQ(wait_scans(5), 5U);
  io.stop();
  EXPECT_GE(io.status().errors.reconnects, 1U);
  EXPECT_EQ(io.status().state, SessionState::kStreaming);
}

TEST(Transport, UsbWithoutEnumeratorIsNotSupported) {
  auto url = parse_sensor_url("usb://H0000042");
  ASSERT_TRUE(url.ok());
  auto stream = make_stream_factory(*url, {})();
  ASSERT_FALSE(stream.ok());
  EXPECT_EQ(stream.error().code, ErrorCode::kNotSupported);
}

TEST(Transport, RefusedTcpConnectionIsAnError) {
  auto listener = hal::TcpListener::listen("127.0.0.1", 0);
  ASSERT_TRUE(listener.ok());
  const std::uint16_t port = listener->port();
  { auto closed = std::move(listener); }  // nobody listens there any more
  auto url = parse_sensor_url("tcp://127.0.0.1:" + std::to_string(port));
  ASSERT_TRUE(url.ok());
  auto stream = make_stream_factory(*url, {})();
  EXPECT_FALSE(stream.ok());
}

}  // namespace
}  // namespace forklift::hokuyo
