#pragma once
/// \file `rowfeed dem --validate`: the reference engine against the fast one on a fixed set
/// of picks (docs/dem.md, Validation harness).
#include <string>

#include "plant/dem/params.hpp"
#include "tools/cli/app.hpp"

namespace rowfeed::tools {

struct ValidateOptions {
  plant::dem::DemParams params{};  ///< both engines' parameters (engine is set per run)
  std::string cache_dir;           ///< packing files
  std::string json_path;           ///< non-empty: the table as JSON
  bool small = false;              ///< the test's set (8 picks) instead of the full one (48)
  bool progress = true;            ///< a bar with the time left, on a terminal only
  unsigned threads = 0;            ///< 0: all cores
  CommonOptions common;
};

/// Prints the table; throws CLI::RuntimeError(1) when the fast engine misses the tolerance.
void run_dem_validate(const ValidateOptions& o);

}  // namespace rowfeed::tools
