#pragma once
// `finhil bench falsify`: added to the `bench` subcommand by cmd_bench.cpp (this one hook).
#include "subcommand.hpp"

namespace finhil::cli {
/// Adds `falsify` under `bench`; returns the function to run when it was chosen.
RunFn add_bench_falsify(CLI::App& bench, CLI::App*& falsify_sub);
}  // namespace finhil::cli
