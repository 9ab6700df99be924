// libFuzzer target: an arbitrary register block and map into the mast sensor's decoder. A map the
// validator accepts decodes any block of its size into finite values, with a mass never negative.
#include <cmath>
#include <cstring>
#include <vector>

#include "fuzz_common.hpp"
#include "mast_sensor/register_map.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using forklift::fuzz::check;
  namespace ms = forklift::mast_sensor;
  if (size < 10) return 0;
  ms::RegisterMap map;
  map.count = static_cast<std::uint16_t>(1 + data[0] % 130);
  map.lift_height = data[1] % 132;
  map.tilt = data[2] % 132;
  map.load_pressure = data[3] % 132;
  map.status = data[4] % 132;
  map.pressure_bar_per_count = 0.001 * (1 + data[5]);
  ms::LoadCalibration cal;
  cal.tare_pressure_bar = data[6];
  std::vector<std::uint16_t> regs((size - 7) / 2);
  std::memcpy(regs.data(), data + 7, regs.size() * 2);
  if (!ms::validate(map, cal).ok()) return 0;
  const auto reading = ms::decode_mast_registers(regs, map, cal, 1.0);
  if (regs.size() < map.count) {
    check(!reading.ok());
    return 0;
  }
  check(reading.ok());
  check(std::isfinite(reading->lift_height_m) && std::isfinite(reading->tilt_rad));
  check(std::isfinite(reading->load_mass_kg) && reading->load_mass_kg >= 0.0);
  return 0;
}
