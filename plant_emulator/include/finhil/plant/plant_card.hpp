#pragma once
// Loading and validating a plant card (YAML, SI units). Errors are exceptions naming file, key and value.
#include <cstddef>
#include <map>
#include <stdexcept>
#include <string>

#include "finhil/plant/plant_params.hpp"

namespace finhil::plant {

class PlantCardError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Load from a file. Throws PlantCardError("FILE: key 'K': value 'V' …") on any problem.
[[nodiscard]] PlantParams load_plant_card(const std::string& path);
/// Parse from YAML text; `origin` names the source in error messages.
[[nodiscard]] PlantParams parse_plant_card(const std::string& yaml_text, const std::string& origin);
/// Apply `key=value` overrides using the card's dotted key names (e.g. "load.U=12", "R_c=0.3"); re-validates.
void apply_overrides(PlantParams& p, const std::map<std::string, std::string>& overrides, const std::string& origin);
/// Validate ranges (positive inertias, L ≥ 0, …). Throws PlantCardError.
void validate(const PlantParams& p, const std::string& origin);
/// Serialize back to YAML (round-trips through parse_plant_card).
[[nodiscard]] std::string to_yaml(const PlantParams& p);
/// Levenshtein distance: the "did you mean" of the card loader, the scenario loader and the CLI.
[[nodiscard]] std::size_t edit_distance(const std::string& a, const std::string& b);

}  // namespace finhil::plant
