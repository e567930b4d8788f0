#pragma once
/// \file A small SVG chart writer for `rowfeed plot`: stacked panels sharing an x axis, each
/// with ticks, axis labels (with units), polylines, markers, labelled reference lines and
/// horizontal bars. Plain SVG 1.1, no scripts or external fonts.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace rowfeed::tools {

struct Series {
  std::string label, colour;
  std::vector<std::pair<double, double>> points;
  bool dashed = false;
  bool markers = false;  ///< draw points as circles, no line
  /// Error bars: for point i, its interval (low, high) in y units; empty = none. Drawn as
  /// vertical lines with caps (class "error-bar"), and kept inside the panel's y range.
  std::vector<std::pair<double, double>> y_err = {};
};

struct RefLine {
  double y = 0;
  std::string label, colour = "#888";
};

/// A bar from x0 to x1 on lane `lane` (0 = top), for timing diagrams.
struct Bar {
  int lane = 0;
  double x0 = 0, x1 = 0;
  std::string colour, text;
};

struct Panel {
  std::string y_label;  ///< with the unit, e.g. "tip gap (mm)"
  std::vector<Series> series;
  std::vector<RefLine> refs;
  std::vector<Bar> bars;
  std::vector<std::string> lanes;  ///< lane names (bars only)
  double height_px = 220;
  bool y_fixed = false;
  double y_min = 0, y_max = 1;
};

struct Chart {
  std::string title, x_label;  ///< x_label with the unit
  std::vector<Panel> panels;
  double width_px = 900;
};

/// The chart as an SVG document.
std::string render_svg(const Chart& c);

/// A tray map: cells (row, column) coloured; `legend` pairs colour and name.
std::string render_grid_svg(const std::string& title, const std::vector<std::string>& block_titles, int rows,
                            int columns, const std::vector<std::vector<std::string>>& colours_per_block,
                            const std::vector<std::pair<std::string, std::string>>& legend);

}  // namespace rowfeed::tools
