#include "sim/sim_hokuyo_server.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "hal/linux/serial_stream.hpp"
#include "hal/linux/tcp_stream.hpp"
#include "sim/scene.hpp"

namespace forklift::sim {
namespace {

// Reads until `count` replies (each ends in an empty line) arrived or 3 s passed.
std::string read_replies(hal::ByteStream& s, int count, bool* disconnected = nullptr) {
  std::string got;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  std::array<std::uint8_t, 8192> buf{};
  while (std::chrono::steady_clock::now() < until) {
    int n = 0;
    for (std::size_t at = got.find("\n\n"); at != std::string::npos; at = got.find("\n\n", at + 2))
      ++n;
    if (n >= count) break;
    (void)s.wait_readable(0.05);
    auto r = s.read(buf);
    if (!r) {
      if (disconnected != nullptr) *disconnected = true;
      break;
    }
    got.append(reinterpret_cast<const char*>(buf.data()), *r);
  }
  return got;
}

void write_all(hal::ByteStream& s, const std::string& text) {
  auto r = s.write(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()),
                                                 text.size()));
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(*r, text.size());
}

struct World {
  Scene scene;
  std::unique_ptr<RayCaster> caster;
  std::unique_ptr<LidarModel> model;
  World() {
    PalletSpec p;
    p.x_m = 3.0;
    scene.objects.push_back(make_pallet(p, 0.0));
    caster = std::make_unique<RayCaster>(scene);
    model = std::make_unique<LidarModel>(*caster, NoiseSpec{}, 0);
  }
  std::unique_ptr<SimHokuyo> device(const hal::Clock& clock) {
    return std::make_unique<SimHokuyo>(SimHokuyoParams{},
                                       scene_scan_source(*model,
                                                         [](double) {
                                                           Eigen::Isometry3d t =
                                                               Eigen::Isometry3d::Identity();
                                                           t.translate(Eigen::Vector3d(0, 0, 0.07));
                                                           return t;
                                                         }),
                                       clock.now());
  }
};

TEST(SimHokuyoServer, ServesScipOverLoopbackTcp) {
  World world;
  hal::MonotonicClock clock;
  auto server = SimHokuyoServer::listen_tcp(world.device(clock), clock, "127.0.0.1", 0);
  ASSERT_TRUE(server.ok());
  const std::uint16_t port = (*server)->port();
  ASSERT_NE(port, 0);

  auto client = hal::TcpStream::connect("127.0.0.1", port, 1.0);
  ASSERT_TRUE(client.ok());
  write_all(**client, "PP\n");
  EXPECT_EQ(read_replies(**client, 1),
            "PP\n00P\nMODL:UTM-30LX-EW;I\nDMIN:23;7\nDMAX:60000;J\nARES:1440;^\nAMIN:0;?\n"
            "AMAX:1080;Z\nAFRT:540;0\nSCAN:2400;U\n\n");

  write_all(**client, "MD0000108001005\n");
  const std::string stream = read_replies(**client, 6);
  ASSERT_EQ(stream.substr(0, 21), "MD0000108001005\n00P\n\n");
  EXPECT_NE(stream.find("MD0000108001000\n99b\n"), std::string::npos);
  EXPECT_NE(stream.find("MD0000108001004\n99b\n"), std::string::npos);
  EXPECT_EQ(stream.size(), 21 + 5 * (20u + 6 + 1081 * 3 + 51 * 2 + 1));

  // An injected disconnect drops the client; the next connection is served.
  (*server)->post([](SimHokuyo& d, double) { d.disconnect(); });
  bool dropped = false;
  (void)read_replies(**client, 1, &dropped);
  EXPECT_TRUE(dropped);
  auto again = hal::TcpStream::connect("127.0.0.1", port, 1.0);
  ASSERT_TRUE(again.ok());
  write_all(**again, "XX\n");
  EXPECT_EQ(read_replies(**again, 1), "XX\n0Ee\n\n");
  EXPECT_EQ((*server)->stats().connections, 2u);
  EXPECT_EQ((*server)->stats().scans_sent, 5u);
}

TEST(SimHokuyoServer, ServesScipOnAPty) {
  World world;
  hal::MonotonicClock clock;
  auto server = SimHokuyoServer::open_pty(world.device(clock), clock);
  ASSERT_TRUE(server.ok());
  ASSERT_FALSE((*server)->pty_path().empty());
  auto serial = hal::SerialStream::open((*server)->pty_path(), 115200);
  ASSERT_TRUE(serial.ok());
  write_all(**serial, "TM0\n");
  EXPECT_EQ(read_replies(**serial, 1), "TM0\n00P\n\n");
  write_all(**serial, "TM2\nMD0540054000002\n");
  const std::string got = read_replies(**serial, 4);
  ASSERT_EQ(got.substr(0, 30), "TM2\n00P\n\nMD0540054000002\n00P\n\n");
  // Step 540 looks straight at the centre block 3 m ahead: 3000 mm.
  std::string value;
  const std::size_t at = got.find("MD0540054000001\n99b\n");
  ASSERT_NE(at, std::string::npos);
  value = got.substr(at + 26, 3);
  const int mm = ((value[0] - 0x30) << 12) | ((value[1] - 0x30) << 6) | (value[2] - 0x30);
  EXPECT_NEAR(mm, 3000, 40);  // 10 mm noise
}

}  // namespace
}  // namespace forklift::sim
