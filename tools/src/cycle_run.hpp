#pragma once
/// \file One cycle test at one rate: the feeder program on the simulated machine, every
/// seedling scored by the plant (SeedlingHandling + a PlugModel), on the simulated clock.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app.hpp"
#include "pick_record.hpp"
#include "plant/plug_model.hpp"
#include "plant/seedling_handling.hpp"
#include "sequences/feeder.hpp"

namespace rowfeed::tools {

struct CycleTestOptions {
  int tray_cells = 72;
  int trays = 2;
  std::uint64_t seed = 1;
  std::string plug = "analytic";  ///< analytic | dem | surrogate
  std::vector<std::string> faults;
  std::string recipe_file;        ///< empty: config/recipes/tray<N>.json
  std::string dem_params_file;    ///< --plug dem: DemParams JSON (empty: the defaults)
  PickObserver on_pick;           ///< called for every decided cell (cycletest --picks)
};

struct RateResult {
  double rate_per_min = 0, cycle_s = 0, achieved_rate_per_min = 0;
  int cells = 0, seedlings = 0, pick_failures = 0, broken = 0, drop_failures = 0;
  double success_pct = 0;
  int rows = 0, late_cycles = 0;
  std::string limited_by;          ///< the motion that set the pace ("" when none ran late)
  double sim_s = 0;
  std::uint64_t scans = 0, substeps = 0;
  std::optional<std::string> alarm;  ///< name: text of the alarm that stopped the run
  std::vector<plant::CellRecord> cells_detail;
  std::vector<sequences::CycleRecord> cycles;
};

/// The plug model by name; throws hal::ConfigError on an unknown one. dem_params_file: the
/// DEM's parameters (JSON keys of DemParams) for "dem"; empty = defaults.
std::unique_ptr<plant::PlugModel> make_plug_model(const CommonOptions& common, const std::string& name,
                                                  const std::string& dem_params_file = {});

using Progress = std::function<void(int rows_done, int rows_total)>;

RateResult run_cycle_test(const CommonOptions& common, const CycleTestOptions& opt,
                          double rate_per_min, const Progress& progress = {});

/// The step that took longest on average, named with its axis, e.g. "RETURN (horizontal
/// travel + spreading), 0.81 s of 2.50 s".
std::string bottleneck(const std::vector<sequences::CycleRecord>& cycles, double cycle_s);

}  // namespace rowfeed::tools
