// libFuzzer target: the plant card parser on arbitrary bytes (docs/reliability.md). parse_plant_card must return
// validated parameters or throw PlantCardError — no crash, no sanitizer report, no other exception.
#include <cstddef>
#include <cstdint>
#include <string>

#include "finhil/plant/plant_card.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const finhil::plant::PlantParams p = finhil::plant::parse_plant_card(text, "fuzz.yaml");
    (void)p.dt;
  } catch (const finhil::plant::PlantCardError&) {
  }
  return 0;
}
