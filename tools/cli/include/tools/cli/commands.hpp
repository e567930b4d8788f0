#pragma once
/// \file Each subcommand registers itself on the top-level app; main() calls these.
#include <CLI/CLI.hpp>

namespace rowfeed::tools {

void register_run(CLI::App& app);
void register_bench(CLI::App& app);
void register_cycletest(CLI::App& app);
void register_step(CLI::App& app);
void register_trace(CLI::App& app);
void register_plot(CLI::App& app);
void register_plant_server(CLI::App& app);
void register_faults(CLI::App& app);
/// `sweep` and `merge`.
void register_sweep(CLI::App& app);
void register_log(CLI::App& app);
/// `bench realtime`, registered under the `bench` subcommand.
void register_bench_realtime(CLI::App& bench);

}  // namespace rowfeed::tools
