#pragma once
/// \file The composed machine: the ONE object the simulation backend talks to.
///
/// Frame (see tray.hpp): horizontal axis 0 = position A (over the cups), + toward the tray;
/// vertical axis 0 = raised (home), + = down; claw 0 at lateral 0; heights relative to the
/// tray's top surface. With the arm raised and the rod retracted the needle tips are
/// raised_tip_height_mm (60) above the tray top, so position C (tips 10 mm above it) is
/// vertical = 50 mm. Sensors derive from geometry only.
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "plant/belt_axis.hpp"
#include "plant/claw.hpp"
#include "plant/fault.hpp"
#include "plant/push_rod.hpp"
#include "plant/spread.hpp"
#include "plant/switch.hpp"
#include "plant/tray.hpp"

namespace rowfeed::plant {

/// What the PLC's outputs and pulse trains say, this sub-step.
struct MachineCommands {
  std::int64_t horizontal_steps = 0, vertical_steps = 0, spread_steps = 0;  ///< cumulative commanded microsteps
  bool drives_enabled = false, rod_extend = false, rod_retract = false, tray_advance = false;
  /// Each pulse train's mean count over the sub-step minus its end count, microsteps (pulse
  /// edges part-way through it; mean_count_offset()); 0 = the count held all sub-step.
  double horizontal_offset_steps = 0.0, vertical_offset_steps = 0.0, spread_offset_steps = 0.0;
};

/// The mean over an interval of a pulse count llround(x(t)), minus its end count llround(x1),
/// with x moving linearly from x0 to x1 pulses: each edge (x crossing a half pulse) at its time.
double mean_count_offset(double x0_pulses, double x1_pulses);

/// Electrical signals at the PLC terminals (after faults, bounce, wiring).
struct Sensors {
  bool h_home = false, h_end = false, v_home = false, v_low = false, rod_retracted = false,
       rod_extended = false, spread_gathered = false, spread_open = false, tray_present = false,
       tray_indexed = false;
  double rod_pot_mm = 0.0;  ///< potentiometer reading, mm (0 with a broken wire)
};

struct MachineState {
  double t_s = 0.0;
  DriveAxisState horizontal, vertical, spread;
  PushRodState rod;
  std::vector<double> claw_lateral_mm;  ///< claw i's lateral position, mm (claw 0 at 0)
  ClawPose claw;                        ///< tip_z_mm: above the tray top (negative = inside the cells)
  TrayState tray;
  Sensors sensors;
};

struct MachineParams {
  DriveAxisParams horizontal;  ///< hard stops -5 .. 710 mm, 6 kg carriage, 20 N pull (TIAN et al. 2023 §2.1)
  DriveAxisParams vertical;    ///< hard stops -5 .. 120 mm, + = down, 3 kg with gravity, brake when disabled
  SpreadParams spread;
  PushRodParams rod;
  ClawDesign claw;
  TrayChangerParams tray_changer;
  CupParams cups;
  double first_row_x_mm = 150.0;       ///< horizontal position of tray row 0's centre (assumption)
  double raised_tip_height_mm = 60.0;  ///< retracted tips above the tray top with the arm raised
  double pot_noise_mm = 0.0;           ///< +/- uniform noise on rod_pot_mm (seeded)
  /// Axes at rest are held instead of integrated (DriveAxis::resting); false: every sub-step
  /// integrates every axis (the fine-step reference of the tests).
  bool rest_shortcut = true;
  // Sensors. Positions in each one's own coordinate: h_* on horizontal mm, v_* on vertical mm,
  // rod_* on rod mm, spread_gathered on spread travel, spread_open measured back from the full
  // travel of the tray in use (actuation_mm = 1 -> closes at travel >= max - 1),
  // tray_present on the gap from its sensing point to the nearest tray (0 = covered),
  // tray_indexed on the distance of the nearest tray's leading edge from the stop.
  SwitchParams h_home, h_end, v_home, v_low, rod_retracted, rod_extended, spread_gathered,
      spread_open, tray_present, tray_indexed;
  MachineParams();  ///< all defaults (papers + documented assumptions)
  /// Commanded microsteps per mm of each axis: microsteps/rev / (pi * pulley diameter).
  double horizontal_steps_per_mm() const { return horizontal.steps_per_mm(); }
  double vertical_steps_per_mm() const { return vertical.steps_per_mm(); }
  double spread_steps_per_mm() const { return spread.drive.steps_per_mm(); }
};

class Machine {
 public:
  using Params = MachineParams;
  /// Defaults overridden by the keys present (config/machine.json layout); throws
  /// ConfigError naming where.key and what was expected.
  static Params params_from_json(const nlohmann::json& j, const std::string& where);

  /// tray_cells 72 | 105 | 128 (else ConfigError); trays_in_magazine = all trays of the
  /// run, the first starts indexed under the arm (0: no tray); seed feeds bounce and noise.
  Machine(Params p, int tray_cells, int trays_in_magazine, std::uint64_t seed);

  /// One sub-step (dt_s ~ 2.5e-4, at most ~0.6 stable_substep_s()). No allocation.
  const MachineState& step(double dt_s, const MachineCommands& cmd);
  /// The shortest of the three belt axes' DriveAxisParams::stable_substep_s(), s (the push
  /// rod's lag and the tray changer are stepped exactly).
  double stable_substep_s() const;
  /// step(dt, cmd) would change nothing but the clock: every axis at rest with the same
  /// commands, the rod and the conveyor still, no switch bouncing, no fault, no pot noise.
  bool quiescent(const MachineCommands& cmd) const;
  /// n sub-steps of dt_s while quiescent(cmd): only the clock moves (as n step() calls would move it).
  void idle(double dt_s, int n);
  const MachineState& state() const { return state_; }
  /// The ten switches in Sensors' order (h_home, h_end, v_home, v_low, rod_retracted,
  /// rod_extended, spread_gathered, spread_open, tray_present, tray_indexed): their edge times.
  std::array<const Switch*, 10> switches() const {
    return {&h_home_, &h_end_, &v_home_, &v_low_, &rod_retracted_, &rod_extended_, &spread_gathered_,
            &spread_open_, &tray_present_, &tray_indexed_};
  }

  /// Target must be one of list_faults() with a matching kind; else ConfigError.
  void inject(const FaultSpec& f);
  /// Every (target NAME, KIND) pair inject() accepts.
  static std::vector<std::pair<std::string, std::string>> list_faults();

  Tray& tray() { return changer_.current(); }  ///< current tray (at the stop or leaving)
  const Tray& tray() const { return changer_.current(); }
  const TrayLayout& layout() const { return layout_; }
  const Params& params() const { return p_; }

  /// Cell (row, column) of the current tray in machine coordinates (follows the changer).
  CellPosition cell(int row, int column) const;
  /// Horizontal axis position (mm) that puts the claws over tray row k.
  double row_x_mm(int row) const { return p_.first_row_x_mm + row * layout_.row_pitch_mm; }
  /// Cup i's lateral position, mm (i * cup pitch).
  double cup_lateral_mm(int claw) const { return claw * p_.spread.cup_pitch_mm; }

 private:
  /// The ten switches at time t_s on the present positions, into state_.sensors.
  void step_switches(double t_s);
  void update_claw_pose();
  Params p_;
  TrayLayout layout_;
  DriveAxis horizontal_, vertical_;
  Spread spread_;
  PushRod rod_;
  TrayChanger changer_;
  Switch h_home_, h_end_, v_home_, v_low_, rod_retracted_, rod_extended_, spread_gathered_,
      spread_open_, tray_present_, tray_indexed_;
  SplitMix64 noise_;
  ActiveFault pot_fault_;
  double plate_z_raised_mm_ = 0.0;  // fixed plate height above the tray top, arm raised
  NeedlePose pose_;                 // needle_pose() at pose_rod_mm_ (cached: the rod is mostly still)
  double pose_rod_mm_ = -1.0;
  MachineState state_;
};

}  // namespace rowfeed::plant
