// SocketCanBus against the real kernel CAN stack: vcan0 inside User-Mode Linux (run_in_uml.sh).
// On a kernel without CAN these tests fail on purpose: run them through the script.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>
#include <ctime>
#include <vector>

#include "hal/linux/socketcan_bus.hpp"
#ifdef FORKLIFT_HAVE_VEHICLE_CODEC
#include "vehicle/codec.hpp"
#endif

namespace forklift::hal {
namespace {

constexpr const char* kIface = "vcan0";

double mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

std::unique_ptr<SocketCanBus> open_bus(const char* iface = kIface, SocketCanOptions options = {}) {
  auto r = SocketCanBus::open(iface, options);
  EXPECT_TRUE(r.ok()) << "SocketCanBus::open(" << iface << "): " << (r.ok() ? "" : r.error().what)
                      << " errno " << (r.ok() ? 0 : r.error().sys_errno)
                      << " (run this binary with tests/kernel/run_in_uml.sh)";
  return r.ok() ? std::move(*r) : nullptr;
}

// Polls for the next frame for up to one second (vcan delivers in a softirq, not inside write()).
std::optional<CanEvent> wait_event(CanBus& bus) {
  const double deadline = mono_now() + 1.0;
  while (mono_now() < deadline) {
    auto r = bus.receive();
    EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().what);
    if (!r.ok()) return std::nullopt;
    if (*r) return *r;
    timespec pause{0, 100'000};
    nanosleep(&pause, nullptr);
  }
  return std::nullopt;
}

std::vector<CanFrame> drain(CanBus& bus, double settle_s = 0.05) {
  std::vector<CanFrame> out;
  double quiet_until = mono_now() + settle_s;
  while (mono_now() < quiet_until) {
    auto r = bus.receive();
    if (r.ok() && *r) {
      if ((*r)->type == CanEvent::Type::kFrame) out.push_back((*r)->frame);
      quiet_until = mono_now() + settle_s;
    }
  }
  return out;
}

CanFrame make_frame(std::uint32_t id, std::uint8_t len, std::uint8_t seed, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(seed + i * 17);
  return f;
}

TEST(SocketCan, FrameSentOnOneSocketArrivesOnTheOther) {
  auto a = open_bus();
  auto b = open_bus();
  ASSERT_TRUE(a && b);
  const CanFrame sent = make_frame(0x123, 8, 5);
  ASSERT_TRUE(a->send(sent).ok());
  auto ev = wait_event(*b);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->type, CanEvent::Type::kFrame);
  EXPECT_EQ(ev->frame.id, 0x123U);
  EXPECT_FALSE(ev->frame.extended);
  EXPECT_EQ(ev->frame.len, 8);
  EXPECT_EQ(ev->frame.data, sent.data);
  EXPECT_TRUE(drain(*a).empty()) << "no own frames without receive_own";
  EXPECT_EQ(a->stats().tx_frames, 1U);
  EXPECT_EQ(b->stats().rx_frames, 1U);
}

TEST(SocketCan, ExtendedAndShortFramesKeepIdAndLength) {
  auto a = open_bus();
  auto b = open_bus();
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->send(make_frame(0x18FEF100, 3, 1, true)).ok());
  ASSERT_TRUE(a->send(make_frame(0x7FF, 0, 0)).ok());
  auto frames = drain(*b);
  ASSERT_EQ(frames.size(), 2U);
  EXPECT_TRUE(frames[0].extended);
  EXPECT_EQ(frames[0].id, 0x18FEF100U);
  EXPECT_EQ(frames[0].len, 3);
  EXPECT_EQ(frames[0].data[2], 1 + 2 * 17);
  EXPECT_FALSE(frames[1].extended);
  EXPECT_EQ(frames[1].id, 0x7FFU);
  EXPECT_EQ(frames[1].len, 0);
}

TEST(SocketCan, ReceiveOwnEchoesWhenAskedFor) {
  auto a = open_bus(kIface, SocketCanOptions{.receive_own = true});
  ASSERT_TRUE(a);
  ASSERT_TRUE(a->send(make_frame(0x321, 2, 9)).ok());
  auto ev = wait_event(*a);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->frame.id, 0x321U);
}

TEST(SocketCan, FiltersSelectIdsAndEmptyMeansAll) {
  auto a = open_bus();
  auto b = open_bus();
  ASSERT_TRUE(a && b);
  const std::array<CanFilter, 2> filters{CanFilter{0x100, 0x7F0}, CanFilter{0x200, 0x7FF}};
  ASSERT_TRUE(b->set_filters(filters).ok());
  for (std::uint32_t id : {0x100U, 0x10FU, 0x110U, 0x200U, 0x201U})
    ASSERT_TRUE(a->send(make_frame(id, 1, 0)).ok());
  auto frames = drain(*b);
  ASSERT_EQ(frames.size(), 3U);
  EXPECT_EQ(frames[0].id, 0x100U);
  EXPECT_EQ(frames[1].id, 0x10FU);
  EXPECT_EQ(frames[2].id, 0x200U);

  ASSERT_TRUE(b->set_filters({}).ok());
  ASSERT_TRUE(a->send(make_frame(0x555, 1, 0)).ok());
  frames = drain(*b);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].id, 0x555U);

  std::array<CanFilter, SocketCanBus::kMaxFilters + 1> too_many{};
  EXPECT_EQ(b->set_filters(too_many).error().code, ErrorCode::kInvalidArgument);
}

TEST(SocketCan, TimestampsAreHostMonotonicAndRecent) {
  auto a = open_bus();
  auto b = open_bus();
  ASSERT_TRUE(a && b);
  double previous = 0.0;
  for (int i = 0; i < 20; ++i) {
    const double before = mono_now();
    ASSERT_TRUE(a->send(make_frame(0x10, 1, static_cast<std::uint8_t>(i))).ok());
    auto ev = wait_event(*b);
    const double after = mono_now();
    ASSERT_TRUE(ev);
    // 2 ms slack: the realtime -> monotonic offset is sampled, and under UML each clock read is a
    // syscall that may be preempted.
    EXPECT_GE(ev->frame.stamp_s, before - 2e-3);
    EXPECT_LE(ev->frame.stamp_s, after);
    EXPECT_GE(ev->frame.stamp_s, previous - 2e-3);
    previous = ev->frame.stamp_s;
  }
}

TEST(SocketCan, StampIsTheKernelReceiveTimeNotTheReadTime) {
  auto a = open_bus();
  auto b = open_bus();
  ASSERT_TRUE(a && b);
  const double sent_at = mono_now();
  ASSERT_TRUE(a->send(make_frame(0x11, 1, 0)).ok());
  timespec pause{0, 200'000'000};  // the frame waits 200 ms in the socket
  nanosleep(&pause, nullptr);
  auto ev = wait_event(*b);
  ASSERT_TRUE(ev);
  EXPECT_LT(ev->frame.stamp_s - sent_at, 0.1);
  EXPECT_GT(mono_now() - ev->frame.stamp_s, 0.15);
}

TEST(SocketCan, ErrorFilterSubscribesToControllerEventsButNotBusErrors) {
  auto a = open_bus();
  ASSERT_TRUE(a);
  can_err_mask_t mask = 0;
  socklen_t len = sizeof mask;
  ASSERT_EQ(getsockopt(a->fd(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, &len), 0);
  EXPECT_EQ(mask, CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED | CAN_ERR_TX_TIMEOUT);
  EXPECT_EQ(mask & CAN_ERR_BUSERROR, 0U);
  int on = 0;
  len = sizeof on;
  ASSERT_EQ(getsockopt(a->fd(), SOL_SOCKET, SO_RXQ_OVFL, &on, &len), 0);
  EXPECT_EQ(on, 1);
}

// vcan cannot go bus-off, but an error frame written by another raw socket travels through the
// kernel's error-frame path (CAN_RAW_ERR_FILTER) exactly as one from a controller driver would.
void inject_error_frame(int fd, canid_t err_bits, std::uint8_t data1 = 0) {
  can_frame raw{};
  raw.can_id = CAN_ERR_FLAG | err_bits;
  raw.len = CAN_ERR_DLC;
  raw.data[1] = data1;
  ASSERT_EQ(write(fd, &raw, sizeof raw), static_cast<ssize_t>(sizeof raw));
}

TEST(SocketCan, ErrorFramesBecomeEventsAndTrackBusOff) {
  auto injector = open_bus();
  auto b = open_bus();
  ASSERT_TRUE(injector && b);
  inject_error_frame(injector->fd(), CAN_ERR_BUSERROR);  // not subscribed: must not arrive
  inject_error_frame(injector->fd(), CAN_ERR_BUSOFF);
  auto ev = wait_event(*b);
  ASSERT_TRUE(ev);
  ASSERT_EQ(ev->type, CanEvent::Type::kError);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kBusOff);
  EXPECT_GT(ev->error.stamp_s, 0.0);
  EXPECT_TRUE(b->stats().bus_off);

  inject_error_frame(injector->fd(), CAN_ERR_CRTL, CAN_ERR_CRTL_RX_OVERFLOW);
  ev = wait_event(*b);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kRxOverflow);

  inject_error_frame(injector->fd(), CAN_ERR_RESTARTED);
  ev = wait_event(*b);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->error.kind, CanErrorKind::kRestarted);
  EXPECT_FALSE(b->stats().bus_off);
  EXPECT_EQ(b->stats().error_events, 3U);
  EXPECT_EQ(b->stats().rx_frames, 0U);
  auto none = b->receive();
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(*none);
}

TEST(SocketCan, MissingInterfaceIsNotFound) {
  auto r = SocketCanBus::open("vcan99");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

TEST(SocketCan, SocketOverflowIsCountedAndReported) {
  auto a = open_bus();
  // The smallest receive buffer the kernel allows holds only a few frames.
  auto b = open_bus(kIface, SocketCanOptions{.receive_buffer_bytes = 1});
  ASSERT_TRUE(a && b);
  constexpr int kSent = 300;
  for (int i = 0; i < kSent; ++i)
    ASSERT_TRUE(a->send(make_frame(0x20, 8, static_cast<std::uint8_t>(i))).ok());
  timespec pause{0, 50'000'000};
  nanosleep(&pause, nullptr);
  std::size_t frames = 0;
  bool overflow_event = false;
  const auto read_all = [&] {
    for (;;) {
      auto r = b->receive();
      ASSERT_TRUE(r.ok());
      if (!*r) break;
      if ((*r)->type == CanEvent::Type::kFrame) ++frames;
      if ((*r)->type == CanEvent::Type::kError && (*r)->error.kind == CanErrorKind::kRxOverflow) {
        overflow_event = true;
      }
    }
  };
  read_all();
  EXPECT_LT(frames, static_cast<std::size_t>(kSent)) << "the small buffer must have overflowed";
  EXPECT_FALSE(overflow_event) << "frames queued before the overflow carry no drop count";
  // The kernel reports drops with the next frame queued after them.
  ASSERT_TRUE(a->send(make_frame(0x21, 1, 0)).ok());
  nanosleep(&pause, nullptr);
  read_all();
  const CanBusStats s = b->stats();
  EXPECT_TRUE(overflow_event);
  EXPECT_GT(s.rx_dropped, 0U);
  EXPECT_EQ(s.rx_frames, frames);
  EXPECT_EQ(frames + s.rx_dropped, static_cast<std::size_t>(kSent) + 1)
      << "every frame was either read or counted as dropped";
  EXPECT_EQ(s.error_events, 1U);
}

// vcan itself never refuses a frame (it has no queue of its own: qdisc noqueue), so a slow token
// bucket qdisc on a second interface stands in for a saturated controller: once it is full,
// write() fails with ENOBUFS and send() must give up within its budget and count the drop.
TEST(SocketCan, FullTransmitQueueDropsAndCountsWithinTheBudget) {
  const int rc = std::system(
      "ip link add dev vcan1 type vcan && ip link set vcan1 up && "
      "tc qdisc add dev vcan1 root tbf rate 8bit burst 16 limit 32");
  if (rc != 0) GTEST_SKIP() << "cannot set up vcan1 with a tbf qdisc (needs root and sch_tbf.ko)";
  auto a = open_bus("vcan1", SocketCanOptions{.send_retry_budget_s = 0.0005});
  ASSERT_TRUE(a);
  constexpr int kSent = 50;
  int dropped = 0;
  int other_errors = 0;
  for (int i = 0; i < kSent; ++i) {
    auto r = a->send(make_frame(0x30, 8, static_cast<std::uint8_t>(i)));
    if (!r.ok()) {
      if (r.error().code == ErrorCode::kDropped) {
        ++dropped;
        EXPECT_EQ(r.error().sys_errno, ENOBUFS);
      } else {
        ++other_errors;
      }
    }
  }
  (void)std::system("ip link del dev vcan1");
  const CanBusStats s = a->stats();
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(other_errors, 0);
  EXPECT_EQ(s.tx_dropped, static_cast<std::uint64_t>(dropped));
  EXPECT_EQ(s.tx_frames + s.tx_dropped, static_cast<std::uint64_t>(kSent));
}

#ifdef FORKLIFT_HAVE_VEHICLE_CODEC
TEST(SocketCan, EncodedDbcFramesSurviveTheKernelRoundTrip) {
  auto daemon = open_bus();
  auto truck = open_bus();
  ASSERT_TRUE(daemon && truck);
  vehicle::SteeringCommand steer;
  steer.enable = true;
  steer.angle_rad = -0.2512;
  vehicle::DriveCommand drive;
  drive.enable = true;
  drive.direction = vehicle::Direction::kReverse;
  drive.speed_mps = 0.75;
  ASSERT_TRUE(daemon->send(vehicle::encode(steer, 7)).ok());
  ASSERT_TRUE(daemon->send(vehicle::encode(drive, 8)).ok());
  auto frames = drain(*truck);
  ASSERT_EQ(frames.size(), 2U);

  auto m0 = vehicle::decode(frames[0]);
  ASSERT_TRUE(m0.ok()) << m0.error().what;
  const auto* s = std::get_if<vehicle::SteeringCommand>(&*m0);
  ASSERT_NE(s, nullptr);
  EXPECT_TRUE(s->enable);
  EXPECT_NEAR(s->angle_rad, -0.2512, 1e-4);
  EXPECT_EQ(s->counter, 7);

  auto m1 = vehicle::decode(frames[1]);
  ASSERT_TRUE(m1.ok()) << m1.error().what;
  const auto* d = std::get_if<vehicle::DriveCommand>(&*m1);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->direction, vehicle::Direction::kReverse);
  EXPECT_NEAR(d->speed_mps, 0.75, 1e-3);
  EXPECT_EQ(d->counter, 8);

  // A byte flipped on the wire is caught by the CRC after the kernel hands the frame over.
  CanFrame bad = vehicle::encode(steer, 9);
  bad.data[0] ^= 0x01;
  ASSERT_TRUE(daemon->send(bad).ok());
  auto ev = wait_event(*truck);
  ASSERT_TRUE(ev);
  auto m2 = vehicle::decode(ev->frame);
  ASSERT_FALSE(m2.ok());
  EXPECT_EQ(vehicle::decode_fault(m2.error()), vehicle::DecodeFault::kBadCrc);
}
#endif

}  // namespace
}  // namespace forklift::hal
