#include "mast_sensor/register_map.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace forklift::mast_sensor {

namespace {

constexpr double kGravity = 9.80665;
constexpr double kPascalPerBar = 1e5;
constexpr double kRadPerCentideg = std::numbers::pi / 18000.0;

std::uint16_t saturate_u16(double v) {
  return static_cast<std::uint16_t>(std::clamp(std::lround(v), 0L, 65535L));
}

}  // namespace

Result<void> validate(const RegisterMap& map, const LoadCalibration& calibration) {
  if (map.count == 0 || map.count > 125)
    return invalid_argument("mast sensor block must be 1..125 registers");
  if (map.first + map.count > 65536)
    return invalid_argument("mast sensor block runs past register 65535");
  for (const std::uint16_t offset : {map.lift_height, map.tilt, map.load_pressure, map.status}) {
    if (offset >= map.count)
      return invalid_argument("mast sensor register offset outside the block");
  }
  if (!(map.pressure_bar_per_count > 0.0))
    return invalid_argument("pressure scale must be positive");
  if (!(calibration.piston_area_m2 > 0.0)) return invalid_argument("piston area must be positive");
  if (!(calibration.force_ratio > 0.0)) return invalid_argument("force ratio must be positive");
  if (!(calibration.tare_pressure_bar >= 0.0))
    return invalid_argument("tare pressure must not be negative");
  return ok();
}

Result<MastSensorReading> decode_mast_registers(std::span<const std::uint16_t> regs,
                                                const RegisterMap& map,
                                                const LoadCalibration& calibration,
                                                double stamp_s) {
  if (regs.size() < map.count)
    return invalid_argument("fewer registers than the mast sensor block");
  MastSensorReading r;
  r.stamp_s = stamp_s;
  r.lift_height_m = regs[map.lift_height] * 1e-3;
  r.tilt_rad = static_cast<std::int16_t>(regs[map.tilt]) * kRadPerCentideg;
  r.load_pressure_bar = regs[map.load_pressure] * map.pressure_bar_per_count;
  const double net_pa =
      std::max(0.0, r.load_pressure_bar - calibration.tare_pressure_bar) * kPascalPerBar;
  r.load_mass_kg = net_pa * calibration.piston_area_m2 * calibration.force_ratio / kGravity;
  r.status_word = regs[map.status];
  r.healthy =
      (r.status_word & kStatusAllGood) == kStatusAllGood && (r.status_word & kStatusFault) == 0;
  return r;
}

void encode_mast_registers(const MastValues& values, const RegisterMap& map,
                           const LoadCalibration& calibration, std::span<std::uint16_t> regs) {
  if (regs.size() < map.count) return;
  regs[map.lift_height] = saturate_u16(values.lift_height_m * 1e3);
  const long centideg = std::clamp(std::lround(values.tilt_rad / kRadPerCentideg), -32768L, 32767L);
  regs[map.tilt] = static_cast<std::uint16_t>(static_cast<std::int16_t>(centideg));
  const double pressure_bar =
      calibration.tare_pressure_bar + std::max(0.0, values.load_mass_kg) * kGravity /
                                          (calibration.force_ratio * calibration.piston_area_m2) /
                                          kPascalPerBar;
  regs[map.load_pressure] = saturate_u16(pressure_bar / map.pressure_bar_per_count);
  regs[map.status] = values.status_word;
}

}  // namespace forklift::mast_sensor
