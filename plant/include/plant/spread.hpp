#pragma once
/// \file Claw spreading mechanism on the arm (TIAN et al. 2023 §1.2): a stepper-driven toothed belt
/// pulls the outermost claw; a roller chain links the claws so they spread to equal pitch;
/// limit bolts stop every link at the cup pitch; gathering pushes them back to the tray pitch.
/// Claw 0 is fixed at lateral 0; claw i sits at i * pitch.
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/belt_axis.hpp"

namespace rowfeed::plant {

struct SpreadParams {
  double cup_pitch_mm = 85.0;  // assumption: 7 * (85 - 32) = 371 mm = TIAN et al. 2023's L_S (128 cells)
  double claw_mass_kg = 0.35;  // one claw with its needles and chain link (assumption)
  DriveAxisParams drive;       // belt drive; travel limits are set from the tray (0 .. (n-1)(cup - tray))
  SpreadParams();              // drive defaults: TIAN et al. 2023 §2.1 pulley, 20 N belt pull
  static SpreadParams from_json(const nlohmann::json& j, const std::string& where);
};

struct SpreadInputs {
  std::int64_t commanded_microsteps = 0;
  bool enabled = false;
  double mean_offset_microsteps = 0.0;  ///< StepperInputs::mean_offset_microsteps
};

struct SpreadState {
  double travel_mm = 0.0;               ///< outer claw's travel, 0 = gathered at the tray pitch
  double pitch_mm = 0.0;                ///< claw-to-claw spacing now
  std::vector<double> claw_lateral_mm;  ///< claw i's lateral position (claw 0 at 0)
  DriveAxisState drive;
};

class Spread {
 public:
  using Params = SpreadParams;
  /// claws 6/7/8, tray_pitch_mm 43/37/32.
  Spread(Params p, int claws, double tray_pitch_mm);
  const SpreadState& step(double dt_s, const SpreadInputs& in);
  const SpreadState& state() const { return state_; }
  double max_travel_mm() const { return max_travel_mm_; }
  int claws() const { return claws_; }
  double tray_pitch_mm() const { return tray_pitch_mm_; }
  DriveAxis& drive() { return drive_; }
  const DriveAxis& drive() const { return drive_; }

 private:
  Params p_;
  int claws_;
  double tray_pitch_mm_;
  double max_travel_mm_;
  DriveAxis drive_;
  SpreadState state_;
};

}  // namespace rowfeed::plant
