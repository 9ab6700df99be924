#pragma once
// The mast/load sensor module's registers and their meaning. One block of consecutive registers is
// read per poll (one request, one consistent snapshot); the offsets say where each value sits in
// it. Units are fixed by the module: lift height in mm (unsigned), tilt in 0.01 deg (signed,
// positive = mast top forward, tine tips down, as everywhere in the project), hydraulic pressure of
// the lift cylinder in `pressure_bar_per_count` bar (0.1 bar on the reference module), and a status
// word.
//
// The load mass comes from the lift cylinder pressure: the cylinder carries the load plus the
// carriage and forks (the tare pressure), and on a chain mast the chain's 2:1 pulley doubles the
// force on the cylinder, so load force = force_ratio * (p - p_tare) * piston area.
#include <cstdint>
#include <span>

#include "hal/result.hpp"

namespace forklift::mast_sensor {

// Status word bits (a 1 is good except for the fault bits).
inline constexpr std::uint16_t kStatusReady = 1u << 0;
inline constexpr std::uint16_t kStatusHeightValid = 1u << 1;
inline constexpr std::uint16_t kStatusTiltValid = 1u << 2;
inline constexpr std::uint16_t kStatusPressureValid = 1u << 3;
inline constexpr std::uint16_t kStatusOverload = 1u << 8;  // pressure above the relief setting
inline constexpr std::uint16_t kStatusFault = 1u << 15;    // internal fault, values meaningless
inline constexpr std::uint16_t kStatusAllGood =
    kStatusReady | kStatusHeightValid | kStatusTiltValid | kStatusPressureValid;

enum class RegisterKind : std::uint8_t { kInput, kHolding };  // function 0x04 / 0x03

struct RegisterMap {
  RegisterKind kind = RegisterKind::kInput;
  std::uint16_t first = 0;  // address of the block's first register
  std::uint16_t count = 4;  // registers in the block (1..125)
  // Offsets within the block.
  std::uint16_t lift_height = 0;
  std::uint16_t tilt = 1;
  std::uint16_t load_pressure = 2;
  std::uint16_t status = 3;
  double pressure_bar_per_count = 0.1;
};

struct LoadCalibration {
  double piston_area_m2 = 0.005027;  // 80 mm bore
  double tare_pressure_bar = 15.0;   // empty carriage and forks
  double force_ratio = 0.5;          // load force per cylinder force (2:1 chain mast)
};

struct MastSensorReading {
  double stamp_s = 0.0;  // host monotonic time the response arrived (the capture time)
  double lift_height_m = 0.0;
  double tilt_rad = 0.0;
  double load_pressure_bar = 0.0;
  double load_mass_kg = 0.0;  // never negative: below the tare pressure reads 0
  std::uint16_t status_word = 0;
  bool healthy = false;  // every valid bit set, no fault bit
};

// kInvalidArgument when an offset lies outside the block, the block is empty or over 125
// registers, or the calibration is not physical.
Result<void> validate(const RegisterMap& map, const LoadCalibration& calibration);

// Pure. `regs` is the block as read (regs.size() >= map.count, else kInvalidArgument).
Result<MastSensorReading> decode_mast_registers(std::span<const std::uint16_t> regs,
                                                const RegisterMap& map,
                                                const LoadCalibration& calibration, double stamp_s);

// The other direction, for the simulated sensor: physical values to the module's registers,
// rounded and saturated to what the registers can hold. `regs` has map.count entries.
struct MastValues {
  double lift_height_m = 0.0;
  double tilt_rad = 0.0;
  double load_mass_kg = 0.0;
  std::uint16_t status_word = kStatusAllGood;
};
void encode_mast_registers(const MastValues& values, const RegisterMap& map,
                           const LoadCalibration& calibration, std::span<std::uint16_t> regs);

}  // namespace forklift::mast_sensor
