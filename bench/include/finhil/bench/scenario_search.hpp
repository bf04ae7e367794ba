#pragma once
// finhil::bench — the `search:` block of a scenario (docs/falsify.md): the space `finhil bench falsify`
// searches for the run that breaks the controller's certificate or criteria. Parsed and validated by the suite
// loader (file:line:col diagnostics, nothing runs on an error); applied to a run by apply_search_point().
//
//   search:
//     budget: 200                        # optional default for --budget (>= 1)
//     d1: box                            # a card parameter d1..d5 / U: 'box' or [lo, hi] inside the card's box
//     U: [12, 18]
//     flow: {points: 4, range: box}      # U(t) through k control points (piecewise linear), inside the box
//     load_steps: {count: 1, amplitude_nm: [-2, 2], time_s: [0.5, 1.5]}   # extra torque steps at the fin
//     reference: {amplitude_deg: [1, 5], frequency_hz: [0.5, 3]}
//     noise: {pot_sigma_max: 0.0005, tach_sigma_max: 0.02}               # rad, V (card noise_sigma overrides)
//     can_loss: {rate_max: 0.05}                                          # not representable in process
#include <array>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "finhil/bench/scenario.hpp"
#include "finhil/plant/plant_params.hpp"

namespace finhil::bench {

/// One dimension of the search box (physical units).
struct SearchDim {
  std::string name;  ///< e.g. "d1", "U", "U(t)[2]", "load[0].amplitude_nm", "load[0].time_s", "pot_sigma"
  double lo = 0.0, hi = 0.0;
};

struct SearchSpace {
  using Range = std::pair<double, double>;
  std::array<std::optional<Range>, 5> d;  ///< d1..d5: every load segment's d_i
  std::optional<Range> U;                 ///< constant flow speed (every flow segment's target)
  int flow_points = 0;                    ///< k-point U(t) (0: none)
  Range flow_range{0.0, 0.0};
  int load_steps = 0;                     ///< number of extra-torque steps (0: none)
  Range load_amplitude_nm{0.0, 0.0};
  Range load_time_s{0.0, 0.0};
  std::optional<Range> amplitude_deg, frequency_hz;  ///< reference
  std::optional<double> pot_sigma_max;    ///< [rad] pot.noise_sigma in [0, max]
  std::optional<double> tach_sigma_max;   ///< [V] tach.noise_sigma in [0, max]
  std::optional<double> can_loss_max;     ///< drop probability in [0, max] (bench only)
  std::size_t budget = 0;                 ///< 0: not given (the CLI's default)
  std::string file;                       ///< where the block is (for messages)
  int line = 0, column = 0;
  double duration_s = 0.0;                ///< the scenario's duration (U(t) spans it)

  /// The dimensions in a fixed order: d1..d5, U, U(t)[0..k-1], load[i].{amplitude_nm,time_s}, amplitude_deg,
  /// frequency_hz, pot_sigma, tach_sigma, can_loss.
  [[nodiscard]] std::vector<SearchDim> dims() const;
};

/// Parse and validate a `search:` node (file:line:col diagnostics appended to `diags`; nullptr on any error).
/// `params`: the scenario's plant (card + overrides) — its uncertainty box bounds d_i and U.
[[nodiscard]] std::shared_ptr<const SearchSpace> parse_search_block(const YAML::Node& node, const std::string& file,
                                                                    const std::string& path,
                                                                    const plant::PlantParams& params,
                                                                    double duration_s, std::vector<Diagnostic>& diags);

/// The concrete run at point x (physical values, one per dims()): load/flow schedule, reference, noise overrides.
/// `x` must have dims().size() entries (std::invalid_argument otherwise).
[[nodiscard]] RunSpec apply_search_point(const RunSpec& base, const SearchSpace& s, const std::vector<double>& x);

}  // namespace finhil::bench
