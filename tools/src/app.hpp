#pragma once
/// \file Shared pieces of the `rowfeed` subcommands: where configuration lives and how a
/// simulated machine plus its firmware are put together (the composition root).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "firmware/alarms.hpp"
#include "firmware/io_binding.hpp"
#include "firmware/process_image.hpp"
#include "firmware/task.hpp"
#include "hal/backend.hpp"
#include "common/config_error.hpp"
#include "hal/sim/sim_backend.hpp"
#include "hal/sim/sim_clock.hpp"
#include "hal/symbol_table.hpp"

namespace rowfeed::tools {

/// Options every subcommand shares.
struct CommonOptions {
  std::string config_dir = ROWFEED_CONFIG_DIR;
  std::string log_level = "warn";
};

void add_common_options(CLI::App& cmd, CommonOptions& o);
void apply_log_level(const std::string& level);

/// Path of a file in the configuration folder.
std::string config_file(const CommonOptions& o, const std::string& name);

/// What a simulated run needs, in the order it is built; members refer to earlier ones.
struct SimRig {
  hal::SymbolTable symbols;
  std::unique_ptr<hal::sim::SimBackend> backend;
  hal::sim::SimClock clock;
  std::unique_ptr<firmware::ProcessImage> image;
  std::unique_ptr<firmware::IoBinding> io;
  firmware::AlarmList alarms;
  firmware::FixedCostMeter meter;

  struct Options {
    int tray_cells = 72;
    int trays = 1;
    std::uint64_t seed = 1;
    std::vector<std::string> faults;  ///< "NAME:KIND[@T]"
  };
  SimRig(const CommonOptions& common, const Options& opt);
};

/// The axes every program of the feeder uses.
std::vector<std::string> feeder_axes();

}  // namespace rowfeed::tools
