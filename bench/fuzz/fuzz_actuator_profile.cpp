// libFuzzer target: the actuator profile parser on arbitrary bytes (docs/reliability.md). parse_actuator_profile
// must return a profile or throw ProfileError — no crash, no sanitizer report, no other exception.
#include <cstddef>
#include <cstdint>
#include <string>

#include "finhil/bench/actuator_profile.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const finhil::bench::ActuatorProfile p = finhil::bench::parse_actuator_profile(text, "fuzz.yaml");
    (void)p.name.size();
  } catch (const finhil::bench::ProfileError&) {
  }
  return 0;
}
