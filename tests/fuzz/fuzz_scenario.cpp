// libFuzzer target: arbitrary text as a scenario file (CONTRACTS.md). A Scenario or a
// ScenarioError, nothing else; an accepted scenario can be randomised.
#include "fuzz_common.hpp"
#include "sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const forklift::sim::Scenario s =
        forklift::sim::parse_scenario(forklift::fuzz::text_of(data, size), "fuzz.toml");
    (void)forklift::sim::randomized(s, 7);
  } catch (const forklift::sim::ScenarioError&) {
  }
  return 0;
}
