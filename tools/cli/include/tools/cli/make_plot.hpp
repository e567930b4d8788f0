#pragma once
/// \file `rowfeed plot` as a function, for the tests: the pictures of cmd_plot.cpp.
#include <cstdint>
#include <string>
#include <vector>

#include "tools/cli/app.hpp"

namespace rowfeed::tools {

/// `rowfeed plot` without the command line: the SVG text of one kind (needle, timing, rates,
/// traymap); `from` a `cycletest --json` file for rates/traymap (empty: run them). Throws
/// ConfigError on an unknown kind or a run that raised an alarm.
std::string make_plot(const CommonOptions& common, const std::string& kind, const std::string& from,
                      int tray_cells, int trays, std::uint64_t seed, const std::vector<double>& rates,
                      double rate);

}  // namespace rowfeed::tools
