#include <gtest/gtest.h>
#include <linux/can.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "hal/fake/fake_gpio_chip.hpp"
#include "hal/fake/fake_usb_enumerator.hpp"
#include "hal/fake/virtual_clock.hpp"
#include "hal/linux/socketcan_bus.hpp"

namespace forklift::hal {
namespace {

TEST(VirtualClock, MovesOnlyWhenTold) {
  VirtualClock clock(10.0);
  EXPECT_EQ(clock.now(), 10.0);
  EXPECT_EQ(clock.advance(0.25), 10.25);
  EXPECT_EQ(clock.now(), 10.25);
  clock.set(3.0);
  EXPECT_EQ(clock.now(), 3.0);
}

TEST(VirtualClock, ConcurrentAdvancesAllCount) {
  VirtualClock clock;
  auto work = [&] {
    for (int i = 0; i < 10000; ++i) clock.advance(0.5);
  };
  std::thread t1(work);
  std::thread t2(work);
  t1.join();
  t2.join();
  EXPECT_EQ(clock.now(), 10000.0);
}

TEST(MonotonicClock, NeverGoesBackwards) {
  MonotonicClock clock;
  const double a = clock.now();
  const double b = clock.now();
  EXPECT_GT(a, 0.0);
  EXPECT_GE(b, a);
}

TEST(FakeGpioChip, InputsOutputsAndStuckFault) {
  FakeGpioChip chip(3);
  EXPECT_EQ(chip.size(), 3U);
  EXPECT_FALSE(chip.read(0).value());
  chip.set_input(0, true);
  EXPECT_TRUE(chip.read(0).value());

  ASSERT_TRUE(chip.write(2, true).ok());
  EXPECT_TRUE(chip.output(2));
  ASSERT_TRUE(chip.write(2, false).ok());
  EXPECT_FALSE(chip.output(2));
  EXPECT_EQ(chip.write_count(2), 2U);

  chip.set_stuck(0, false);  // an e-stop contact welded open
  EXPECT_FALSE(chip.read(0).value());
  chip.set_input(0, true);
  EXPECT_FALSE(chip.read(0).value());
  chip.set_stuck(1, true);
  EXPECT_TRUE(chip.read(1).value());
  chip.set_stuck(0, std::nullopt);
  EXPECT_TRUE(chip.read(0).value());

  EXPECT_EQ(chip.read(3).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(chip.write(3, true).error().code, ErrorCode::kInvalidArgument);
}

TEST(FakeUsbEnumerator, ListsByVendorAndFollowsPlugAndUnplug) {
  constexpr std::uint16_t kHokuyo = 0x15d1;
  FakeUsbEnumerator usb({{kHokuyo, 0x0000, "H1234567", 1, "1-2"}, {0x1d6b, 0x0002, "hub", 1, "1"}});
  auto l = usb.list(kHokuyo);
  ASSERT_TRUE(l.ok());
  ASSERT_EQ(l->size(), 1U);
  EXPECT_EQ((*l)[0].serial, "H1234567");
  EXPECT_EQ((*l)[0].port_path, "1-2");

  usb.plug({kHokuyo, 0x0000, "H7654321", 1, "1-3"});
  EXPECT_EQ(usb.list(kHokuyo)->size(), 2U);
  EXPECT_EQ(usb.unplug("H1234567"), 1U);
  l = usb.list(kHokuyo);
  ASSERT_EQ(l->size(), 1U);
  EXPECT_EQ((*l)[0].serial, "H7654321");

  usb.set_failing(true);
  EXPECT_EQ(usb.list(kHokuyo).error().code, ErrorCode::kIo);
  usb.set_failing(false);
  usb.set_devices({});
  EXPECT_TRUE(usb.list(kHokuyo)->empty());
  EXPECT_EQ(usb.list_calls(), 5U);
}

TEST(SocketCanBus, OpenWithoutKernelCanSupportIsNotSupported) {
  // Whether this kernel has CAN is asked of the kernel itself, not of the code under test: only
  // a kernel with AF_CAN skips (its SocketCAN tests run in tests/kernel); any other outcome here
  // is a failure.
  const int probe = ::socket(AF_CAN, SOCK_RAW, CAN_RAW);
  if (probe >= 0) {
    ::close(probe);
    GTEST_SKIP() << "this kernel has AF_CAN; the SocketCAN tests run in tests/kernel";
  }
  auto r = SocketCanBus::open("vcan0");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotSupported);
  EXPECT_EQ(r.error().sys_errno, EAFNOSUPPORT);
  EXPECT_STREQ(to_string(r.error().code), "not supported");
  EXPECT_NE(std::string(r.error().what).find("SocketCAN"), std::string::npos);
}

}  // namespace
}  // namespace forklift::hal
