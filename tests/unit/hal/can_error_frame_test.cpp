#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>

#include <vector>

#include "hal/linux/socketcan_bus.hpp"

namespace forklift::hal {
namespace {

std::vector<CanErrorKind> decode(std::uint32_t can_id, std::uint8_t data1 = 0) {
  std::array<std::uint8_t, 8> data{};
  data[1] = data1;
  std::array<CanErrorKind, kMaxCanErrorKinds> out{};
  const std::size_t n = decode_can_error_frame(can_id, data, out);
  return {out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n)};
}

using K = CanErrorKind;

TEST(CanErrorFrame, DecodesEachSubscribedCondition) {
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_BUSOFF), std::vector<K>{K::kBusOff});
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_RESTARTED), std::vector<K>{K::kRestarted});
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_TX_TIMEOUT), std::vector<K>{K::kTxTimeout});
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_CRTL_RX_PASSIVE),
            std::vector<K>{K::kControllerProblem});
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_CRTL_RX_OVERFLOW),
            std::vector<K>{K::kRxOverflow});
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_CRTL_TX_OVERFLOW),
            std::vector<K>{K::kControllerProblem});
}

TEST(CanErrorFrame, OneFrameMayCarrySeveralConditionsInAFixedOrder) {
  EXPECT_EQ(
      decode(CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_TX_TIMEOUT | CAN_ERR_RESTARTED | CAN_ERR_BUSOFF),
      (std::vector<K>{K::kBusOff, K::kRestarted, K::kTxTimeout, K::kControllerProblem}));
}

TEST(CanErrorFrame, AnythingElseIsAProtocolError) {
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_PROT), std::vector<K>{K::kProtocol});
  EXPECT_EQ(decode(CAN_ERR_FLAG | CAN_ERR_ACK), std::vector<K>{K::kProtocol});
}

}  // namespace
}  // namespace forklift::hal
