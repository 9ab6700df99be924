#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "mast_sensor/register_map.hpp"

namespace forklift::mast_sensor {
namespace {

TEST(MastRegisters, DecodesUnitsAndLoad) {
  const RegisterMap map;
  const LoadCalibration cal;  // 80 mm bore, 15 bar tare, 2:1 chain
  // 1234 mm, -2.50 deg (tilted back), 52.3 bar, all good.
  const std::array<std::uint16_t, 4> regs{1234, static_cast<std::uint16_t>(-250), 523,
                                          kStatusAllGood};
  auto r = decode_mast_registers(regs, map, cal, 7.5);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->stamp_s, 7.5);
  EXPECT_DOUBLE_EQ(r->lift_height_m, 1.234);
  EXPECT_NEAR(r->tilt_rad, -2.5 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(r->load_pressure_bar, 52.3, 1e-9);
  // (52.3 - 15) bar * 1e5 Pa/bar * 0.005027 m^2 * 0.5 / 9.80665 m/s^2
  EXPECT_NEAR(r->load_mass_kg, 37.3e5 * 0.005027 * 0.5 / 9.80665, 1e-6);
  EXPECT_NEAR(r->load_mass_kg, 956.0, 0.5);
  EXPECT_TRUE(r->healthy);
}

TEST(MastRegisters, BelowTareIsNoLoadAndStatusBitsDecideHealth) {
  const RegisterMap map;
  const LoadCalibration cal;
  std::array<std::uint16_t, 4> regs{0, 0, 100, kStatusAllGood};
  auto r = decode_mast_registers(regs, map, cal, 0.0);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->load_mass_kg, 0.0);
  regs[3] = kStatusAllGood & ~kStatusTiltValid;
  EXPECT_FALSE(decode_mast_registers(regs, map, cal, 0.0)->healthy);
  regs[3] = kStatusAllGood | kStatusFault;
  EXPECT_FALSE(decode_mast_registers(regs, map, cal, 0.0)->healthy);
  regs[3] = kStatusAllGood | kStatusOverload;  // overload is reported, not a sensor fault
  auto over = decode_mast_registers(regs, map, cal, 0.0);
  EXPECT_TRUE(over->healthy);
  EXPECT_EQ(over->status_word & kStatusOverload, kStatusOverload);
}

TEST(MastRegisters, CustomLayout) {
  RegisterMap map;
  map.count = 6;
  map.status = 0;
  map.lift_height = 5;
  map.tilt = 2;
  map.load_pressure = 4;
  map.pressure_bar_per_count = 1.0;
  const std::array<std::uint16_t, 6> regs{kStatusAllGood, 0, 300, 0, 40, 2000};
  auto r = decode_mast_registers(regs, map, LoadCalibration{0.01, 0.0, 1.0}, 1.0);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->lift_height_m, 2.0);
  EXPECT_NEAR(r->tilt_rad, 3.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(r->load_mass_kg, 40e5 * 0.01 / 9.80665, 1e-6);
}

TEST(MastRegisters, ShortBlockIsRejected) {
  const std::array<std::uint16_t, 3> regs{1, 2, 3};
  auto r = decode_mast_registers(regs, RegisterMap{}, LoadCalibration{}, 0.0);
  ASSERT_FALSE(r.ok());
  EXPECT_STREQ(r.error().what, "fewer registers than the mast sensor block");
}

TEST(MastRegisters, EncodeIsTheInverseWithinResolution) {
  const RegisterMap map;
  const LoadCalibration cal;
  for (const MastValues v :
       {MastValues{0.0, 0.0, 0.0, kStatusAllGood}, MastValues{2.345, -0.05, 1500.0, kStatusAllGood},
        MastValues{4.8, 0.1, 250.0, kStatusReady}}) {
    std::array<std::uint16_t, 4> regs{};
    encode_mast_registers(v, map, cal, regs);
    auto r = decode_mast_registers(regs, map, cal, 0.0);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r->lift_height_m, v.lift_height_m, 0.0005);
    EXPECT_NEAR(r->tilt_rad, v.tilt_rad, 0.00005 * std::numbers::pi / 180.0 * 100);
    // 0.05 bar of rounding is about 1.3 kg with this cylinder.
    EXPECT_NEAR(r->load_mass_kg, v.load_mass_kg, 1.5);
    EXPECT_EQ(r->status_word, v.status_word);
  }
}

TEST(MastRegisters, EncodeSaturates) {
  std::array<std::uint16_t, 4> regs{};
  encode_mast_registers(MastValues{-1.0, 10.0, 1e9, 0}, RegisterMap{}, LoadCalibration{}, regs);
  EXPECT_EQ(regs[0], 0);
  EXPECT_EQ(regs[1], 32767);
  EXPECT_EQ(regs[2], 65535);
  encode_mast_registers(MastValues{100.0, -10.0, 0.0, 0}, RegisterMap{}, LoadCalibration{}, regs);
  EXPECT_EQ(regs[0], 65535);
  EXPECT_EQ(regs[1], static_cast<std::uint16_t>(-32768));
}

TEST(MastRegisters, Validate) {
  EXPECT_TRUE(validate(RegisterMap{}, LoadCalibration{}).ok());
  RegisterMap outside;
  outside.status = 4;
  EXPECT_STREQ(validate(outside, LoadCalibration{}).error().what,
               "mast sensor register offset outside the block");
  RegisterMap big;
  big.count = 126;
  EXPECT_STREQ(validate(big, LoadCalibration{}).error().what,
               "mast sensor block must be 1..125 registers");
  RegisterMap end;
  end.first = 65534;
  EXPECT_STREQ(validate(end, LoadCalibration{}).error().what,
               "mast sensor block runs past register 65535");
  EXPECT_STREQ(validate(RegisterMap{}, LoadCalibration{0.0, 15.0, 0.5}).error().what,
               "piston area must be positive");
}

}  // namespace
}  // namespace forklift::mast_sensor
