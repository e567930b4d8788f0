#pragma once
/// \file A recipe: everything the feeder program needs to know about one tray type and one
/// way of running it. Selecting a recipe is how an operator "selects another PLC program"
/// (TIAN et al. 2023 §2.2.3). Loaded from JSON (recipes/*.json); every field is checked and a bad
/// one is refused with a message naming the file and the field.
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace rowfeed::sequences {

/// Speed and acceleration of one axis move.
struct AxisMotion {
  double speed_mm_s = 0.0;
  double accel_mm_s2 = 0.0;
};

struct Recipe {
  std::string name;
  int tray_cells = 72;                 ///< 72, 105 or 128
  int claws = 6;                       ///< one per tray column
  int rows = 12;                       ///< picks per tray
  double tray_pitch_mm = 43.0;         ///< claw pitch when gathered (TIAN et al. 2023 §2.2.3)
  double cup_pitch_mm = 85.0;          ///< claw pitch when spread
  double row_pitch_mm = 45.0;          ///< tray rows along the horizontal axis
  double first_row_x_mm = 150.0;       ///< horizontal position of row 0 (taught)
  double raised_tip_height_mm = 60.0;  ///< retracted tips above the tray top, arm raised (taught)

  double rate_per_min = 24.0;  ///< picks (rows) per minute; sets the cycle period

  // Claw timing (HU et al. 2022 §3): the arm lowers until the retracted tips are clamp_start_mm
  // inside the plug (C_i), then the push rod extends by insertion_depth_mm - clamp_start_mm
  // (I_d is the aim at one mm of tip depth per mm of stroke). The claw linkage is not 1:1:
  // the tips the plant reports reach 37.7 mm for the 72-cell recipe's 38 / -11, and 37.2 mm,
  // 3 mm past the aim, for 34 / -4 (stroke ending near mid travel); the pick record's
  // insertion_depth_mm is the depth reached.
  double insertion_depth_mm = 34.0;
  double clamp_start_mm = 4.0;
  double rod_coast_mm = 0.0;     ///< stop the rod this much early (its motor runs on)
  double drop_height_mm = 30.0;  ///< vertical travel from raised to the drop position at A

  double grip_dwell_s = 0.05;  ///< needles closed before lifting
  double drop_dwell_s = 0.05;  ///< needles open before gathering

  // Motion at the reference rate; at another rate speeds scale with rate and accelerations
  // with rate^2 (the cam is run faster), capped by the axis limits below.
  double reference_rate_per_min = 24.0;
  bool scale_motion_with_rate = true;
  AxisMotion horizontal{1400.0, 9000.0};
  AxisMotion vertical{700.0, 9000.0};
  AxisMotion spread{700.0, 4000.0};
  AxisMotion horizontal_limit{1600.0, 12000.0};
  AxisMotion vertical_limit{900.0, 12000.0};
  AxisMotion spread_limit{731.5, 5000.0};  ///< 307.2 r/min on the 45.48 mm pulley (TIAN et al. 2023 §2.1)

  // Step supervision times (s): beyond them the step raises its alarm.
  double move_supervision_s = 3.0;
  double rod_supervision_s = 1.5;
  double tray_change_supervision_s = 8.0;
  /// Shortest plausible time from I_TRAY_PRESENT seeing the next tray to I_TRAY_INDEXED, s:
  /// the sensor sits at mid tray, 270 mm before the stop, 0.675 s at the changer's 400 mm/s
  /// (machine.json); half of that, so a fast conveyor still passes.
  double tray_index_min_s = 0.3;

  double cycle_period_s() const { return 60.0 / rate_per_min; }
  /// Speed/acceleration of an axis at the recipe's rate (scaled, then capped).
  AxisMotion at_rate(const AxisMotion& reference, const AxisMotion& limit) const;
  /// Stroke the rod runs to: from clamp start to insertion depth (the tips go down about
  /// one mm per mm of stroke).
  double rod_stroke_mm() const { return insertion_depth_mm - clamp_start_mm; }
  /// Vertical position (mm down from raised) that puts the retracted tips at clamp start.
  double pick_position_mm() const { return raised_tip_height_mm + clamp_start_mm; }

  /// Every key is checked (type, range with unit, unknown keys named with the nearest known
  /// one). Required: tray_cells, claws, rows, tray_pitch_mm, cup_pitch_mm, row_pitch_mm,
  /// first_row_x_mm, raised_tip_height_mm, rate_per_min, insertion_depth_mm, clamp_start_mm,
  /// drop_height_mm and the six motions (horizontal, vertical, spread and their _limit, each
  /// with speed_mm_s and accel_mm_s2): the machine's geometry and motion are never guessed.
  /// Optional, with the defaults above: name, rod_coast_mm, grip_dwell_s, drop_dwell_s,
  /// reference_rate_per_min, scale_motion_with_rate and the three supervision times.
  /// Whether the geometry fits the plant's tray is checked where both are known
  /// (rig::load_recipe).
  static Recipe from_json(const nlohmann::json& j, const std::string& origin);
  static Recipe load(const std::string& path);
  /// The recipe shipped for a tray type: recipes/tray<N>.json in the config folder.
  static Recipe for_tray(const std::string& config_dir, int tray_cells);
};

}  // namespace rowfeed::sequences
