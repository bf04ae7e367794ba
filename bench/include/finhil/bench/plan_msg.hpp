#pragma once
// finhil::bench — conversion between the scenario's resolved Plan (bench::Plan, scenario.hpp) and the DDS
// message finhil::msg::Plan (idl/finhil.idl). Field by field, lossless both ways (tested).
#include <finhil/msg/finhil.h>

#include "finhil/bench/scenario.hpp"

namespace finhil::bench {

/// bench::Plan → msg::Plan (what the bench publishes on finhil/plan).
[[nodiscard]] msg::Plan to_msg(const Plan& plan);
/// msg::Plan → bench::Plan (tests, tools that listen to plans).
[[nodiscard]] Plan from_msg(const msg::Plan& plan);

}  // namespace finhil::bench
