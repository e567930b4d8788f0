#pragma once
/// \file Tray layouts (SPEC §1), cell positions in machine coordinates, the drop cups and
/// the tray changer (conveyor + magazine).
///
/// Machine frame: x along the horizontal axis (0 = position A over the cups, + toward the
/// tray), lateral y across (claw 0 at y = 0, claw i at +y), heights z relative to the tray's
/// top surface (+ up). Tray rows run across (one row = one pick of all claws); row k's centre
/// is at x = first_row_x_mm + k * row_pitch_mm, column j at y = j * column_pitch_mm.
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/plug_model.hpp"
#include "plant/switch.hpp"

namespace rowfeed::plant {

struct TrayLayout {
  int cells = 72;
  int rows = 12;                 ///< along the 540 mm length (picks per tray)
  int columns = 6;               ///< across = number of claws
  double column_pitch_mm = 43.0; ///< claw pitch at the tray (SPEC §1)
  double row_pitch_mm = 45.0;    ///< 540 / rows
  double length_mm = 540.0, width_mm = 280.0, height_mm = 40.0;  // SPEC §1 standard tray
  double cell_top_mm = 42.0;     ///< square opening side (72: SPEC §2)
  double cell_bottom_mm = 18.5;  ///< square floor side (72: SPEC §2)
  double cell_depth_mm = 44.0;   ///< (72: SPEC §2)
};

/// 72 (6 x 12, pitch 43), 105 (7 x 15, 37) or 128 (8 x 16, 32); throws ConfigError.
/// Cells: 72 from SPEC §2 (42 / 18.5 / 44 mm, the plug is taller than the 40 mm tray);
/// 105 and 128 (assumption): top = min(column, row pitch) - 1 mm wall (35 / 31 mm), bottom
/// scaled by the 72's ratio 18.5/42 (15.42 / 13.65 mm), depth = tray height 40 mm.
TrayLayout tray_layout(int cells);

struct CellPosition {
  double x_mm = 0.0;  ///< machine x of the cell centre
  double y_mm = 0.0;  ///< lateral y of the cell centre
  double top_z_mm = 0.0;     ///< the cell opening (tray top surface) = 0
  double bottom_z_mm = 0.0;  ///< -depth
};

class Tray {
 public:
  Tray(TrayLayout layout, int serial);
  const TrayLayout& layout() const { return layout_; }
  int serial() const { return serial_; }  ///< 0 for the first tray of a run, then 1, 2, ...
  /// Cell (row, column) position, the tray indexed (offset 0) and first row at first_row_x_mm;
  /// offset_mm shifts it along x while the changer moves it.
  CellPosition cell(int row, int column, double first_row_x_mm, double offset_mm = 0.0) const;
  int index(int row, int column) const { return row * layout_.columns + column; }
  /// One per cell, row-major (index()); empty until the lead's filler sets them.
  const std::vector<Seedling>& seedlings() const { return seedlings_; }
  std::vector<Seedling>& seedlings() { return seedlings_; }
  void set_seedlings(std::vector<Seedling> s) { seedlings_ = std::move(s); }

 private:
  TrayLayout layout_;
  int serial_;
  std::vector<Seedling> seedlings_;
};

/// Drop cups: one per claw at the cup pitch, at horizontal position A (x = 0).
struct CupParams {
  double mouth_diameter_mm = 60.0;  // assumption
  double mouth_z_mm = -80.0;        ///< cup mouth height relative to the tray top (assumption: the cups sit below the tray)
  static CupParams from_json(const nlohmann::json& j, const std::string& where);
};

struct TrayChangerParams {
  double speed_mm_s = 400.0;  // conveyor (assumption): a 600 mm change in 1.5 s keeps a 24/min cycle going
  double gap_mm = 60.0;       // between trays on the conveyor (assumption)
  double present_point_mm = -270.0;  ///< tray_present sensor, conveyor coordinate (mid tray)
  double indexed_window_mm = 2.0;    ///< TrayState::indexed while the leading edge is within this of the stop
  double slow_factor = 0.3;
  static TrayChangerParams from_json(const nlohmann::json& j, const std::string& where);
};

struct TrayState {
  int cells = 72;
  int trays_in_magazine = 0;  ///< still waiting in the magazine (0: no further tray arrives)
  int trays_delivered = 0;    ///< trays that reached the stop, incl. the one there at start
  bool has_tray = false;      ///< a current tray exists (at the stop or leaving)
  double offset_mm = 0.0;     ///< current tray's leading edge from the stop, + = leaving (0 = indexed)
  bool incoming = false;      ///< a next tray is on the conveyor
  double incoming_offset_mm = 0.0;
  bool conveyor_running = false;
  bool present = false;       ///< geometry: a tray covers the present sensor point
  bool indexed = false;       ///< geometry: the current tray sits at the stop
  double present_gap_mm = 1e9;  ///< distance from the present sensor point to the nearest tray (0 = covered)
  double stop_gap_mm = 1e9;     ///< distance of the nearest tray's leading edge from the stop
};

/// Conveyor with a stop. The trays move along +x in conveyor coordinates (0 = stop, the
/// leading edge of an indexed tray). On a rising edge of `advance` the stop releases the
/// tray there; while advance is on, every tray moves at the conveyor speed, the next tray
/// comes off the magazine (length + gap behind) and is held by the stop when it reaches 0.
class TrayChanger {
 public:
  using Params = TrayChangerParams;
  /// trays_in_magazine: all trays of the run; the first starts indexed at the stop (0: none).
  TrayChanger(Params p, TrayLayout layout, int trays_in_magazine);
  const TrayState& step(double dt_s, bool advance);
  const TrayState& state() const { return state_; }
  Tray& current() { return current_; }
  const Tray& current() const { return current_; }
  void set_fault(ActiveFault f) { fault_ = f; }
  void set_time(double t_s) { t_s_ = t_s; }
  /// step(dt, advance) would change nothing: the conveyor was and stays off, no fault.
  bool still(bool advance) const {
    return !advance && !last_advance_ && !state_.conveyor_running && fault_.kind == FaultKind::none;
  }

 private:
  void update_sensing();
  Params p_;
  TrayLayout layout_;
  Tray current_;
  TrayState state_;
  bool last_advance_ = false;
  bool released_ = false;
  ActiveFault fault_;
  double t_s_ = 0.0;
};

}  // namespace rowfeed::plant
