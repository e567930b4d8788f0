#pragma once
/// \file `rowfeed dem` (one plug pick in the DEM, surrogate fit, compression test) and
/// `rowfeed bench dem` (particle-steps per second per core, contacts, memory, pick wall time).
#include <CLI/CLI.hpp>

namespace rowfeed::tools {

/// Adds `dem` to the top-level app.
void register_dem_commands(CLI::App& app);
/// Adds `dem` under the existing `bench` subcommand.
void register_bench_dem(CLI::App& bench);

}  // namespace rowfeed::tools
