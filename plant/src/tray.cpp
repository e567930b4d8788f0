#include "plant/tray.hpp"

#include <algorithm>
#include <cmath>

#include "common/json_reader.hpp"

namespace rowfeed::plant {

TrayLayout tray_layout(int cells) {
  TrayLayout t;
  t.cells = cells;
  switch (cells) {
    case 72: t.columns = 6; t.rows = 12; t.column_pitch_mm = 43.0; break;
    case 105: t.columns = 7; t.rows = 15; t.column_pitch_mm = 37.0; break;
    case 128: t.columns = 8; t.rows = 16; t.column_pitch_mm = 32.0; break;
    default:
      throw rowfeed::ConfigError("tray_cells: expected 72, 105 or 128, got " + std::to_string(cells));
  }
  t.row_pitch_mm = t.length_mm / t.rows;
  if (cells == 72) {
    t.cell_top_mm = 42.0;  // SPEC §2 (HU 2022 plug: top 41.89-42.14, bottom 18.16-18.92, height 43.27-44.65)
    t.cell_bottom_mm = 18.5;
    t.cell_depth_mm = 44.0;
  } else {
    t.cell_top_mm = std::min(t.column_pitch_mm, t.row_pitch_mm) - 1.0;
    t.cell_bottom_mm = t.cell_top_mm * (18.5 / 42.0);
    t.cell_depth_mm = t.height_mm;
  }
  return t;
}

Tray::Tray(TrayLayout layout, int serial) : layout_(layout), serial_(serial) {}

CellPosition Tray::cell(int row, int column, double first_row_x_mm, double offset_mm) const {
  CellPosition c;
  c.x_mm = first_row_x_mm + row * layout_.row_pitch_mm + offset_mm;
  c.y_mm = column * layout_.column_pitch_mm;
  c.top_z_mm = 0.0;
  c.bottom_z_mm = -layout_.cell_depth_mm;
  return c;
}

CupParams CupParams::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"mouth_diameter_mm", "mouth_z_mm"});
  CupParams p;
  r.read("mouth_diameter_mm", p.mouth_diameter_mm, 1.0, 1000.0);
  r.read("mouth_z_mm", p.mouth_z_mm, -1000.0, 1000.0);
  return p;
}

TrayChangerParams TrayChangerParams::from_json(const nlohmann::json& j, const std::string& where) {
  JsonReader r(j, where);
  r.check_keys({"speed_mm_s", "gap_mm", "present_point_mm", "indexed_window_mm", "slow_factor"});
  TrayChangerParams p;
  r.read("speed_mm_s", p.speed_mm_s, 1e-3, 1e4);
  r.read("gap_mm", p.gap_mm, 0.0, 1e4);
  r.read("present_point_mm", p.present_point_mm, -1e4, 1e4);
  r.read("indexed_window_mm", p.indexed_window_mm, 0.0, 100.0);
  r.read("slow_factor", p.slow_factor, 0.0, 1.0);
  return p;
}

TrayChanger::TrayChanger(Params p, TrayLayout layout, int trays_in_magazine)
    : p_(p), layout_(layout), current_(layout, 0) {
  state_.cells = layout.cells;
  const int total = std::max(trays_in_magazine, 0);
  state_.has_tray = total > 0;
  state_.trays_delivered = total > 0 ? 1 : 0;
  state_.trays_in_magazine = std::max(total - 1, 0);
  state_.offset_mm = 0.0;
  update_sensing();
}

void TrayChanger::update_sensing() {
  const double L = layout_.length_mm;
  const double pt = p_.present_point_mm;
  auto gap = [&](double lead) { return pt > lead ? pt - lead : (pt < lead - L ? lead - L - pt : 0.0); };
  state_.present_gap_mm = 1e9;
  state_.stop_gap_mm = 1e9;
  if (state_.has_tray) {
    state_.present_gap_mm = gap(state_.offset_mm);
    state_.stop_gap_mm = std::abs(state_.offset_mm);
  }
  if (state_.incoming) {
    state_.present_gap_mm = std::min(state_.present_gap_mm, gap(state_.incoming_offset_mm));
    state_.stop_gap_mm = std::min(state_.stop_gap_mm, std::abs(state_.incoming_offset_mm));
  }
  state_.present = state_.present_gap_mm <= 0.0;
  state_.indexed = state_.has_tray && std::abs(state_.offset_mm) <= p_.indexed_window_mm;
}

const TrayState& TrayChanger::step(double dt_s, bool advance) {
  const double L = layout_.length_mm;
  if (advance && !last_advance_) released_ = true;  // the stop lets the tray there go
  last_advance_ = advance;
  const bool faulted = fault_.active(t_s_);
  double v = advance ? p_.speed_mm_s : 0.0;
  if (faulted && fault_.kind == FaultKind::jammed) v = 0.0;
  if (faulted && fault_.kind == FaultKind::slow) v *= p_.slow_factor;
  state_.conveyor_running = v > 0.0;

  if (v > 0.0) {
    const double dx = v * dt_s;
    const bool leaving = state_.has_tray && (released_ || state_.offset_mm > 0.0);
    if (leaving) state_.offset_mm += dx;
    // The magazine puts the next tray on the conveyor one gap behind the one leaving (or at
    // the far end when the conveyor is empty).
    if (!state_.incoming && state_.trays_in_magazine > 0 && (leaving || !state_.has_tray)) {
      state_.incoming = true;
      --state_.trays_in_magazine;
      state_.incoming_offset_mm = (state_.has_tray ? state_.offset_mm : 0.0) - L - p_.gap_mm;
    } else if (state_.incoming) {
      state_.incoming_offset_mm += dx;
    }
    if (state_.has_tray && state_.offset_mm > L + p_.gap_mm) state_.has_tray = false;  // off the end
    // A held tray short of the stop is pushed on to it.
    if (state_.has_tray && !released_ && state_.offset_mm < 0.0)
      state_.offset_mm = std::min(0.0, state_.offset_mm + dx);
    // The next tray counts as arrived once inside the stop's window: the tray_indexed sensor
    // sees it there, and the PLC may stop the conveyor before it touches the stop.
    if (state_.incoming && state_.incoming_offset_mm >= -p_.indexed_window_mm) {
      current_ = Tray(layout_, state_.trays_delivered);
      ++state_.trays_delivered;
      state_.has_tray = true;
      state_.offset_mm = std::min(0.0, state_.incoming_offset_mm);
      state_.incoming = false;
      released_ = false;
    }
  }
  update_sensing();
  return state_;
}

}  // namespace rowfeed::plant
