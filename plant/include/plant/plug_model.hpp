#pragma once
/// \file The plug model: decides, from what the needles actually did in one cell, whether
/// the seedling's plug is lifted out (else S1 / N_u, "not picked"), whether it crumbles
/// (S2 / N_p, "broken"), and how it leaves the claw at the drop. Implementations:
/// analytic (TIAN et al. 2023 eqs. 9-13), dem (particles), surrogate (table fitted from dem).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace rowfeed::plant {

/// One sample of the needle pair's motion, relative to the cell: how deep the tips went in
/// below the plug's top surface (negative = above it), how far the claw has been lifted
/// since, and the distance between the two tips. The tips are (tip_depth_mm - lift_mm)
/// below the plug's original top: during the lift tip_depth_mm stays at the depth gripped.
struct NeedleSample {
  double t_s = 0.0;            ///< time since the needles first touched the plug
  double tip_depth_mm = 0.0;   ///< inserted depth below the plug top, + downwards
  double tip_gap_mm = 0.0;     ///< distance between the two needle tips
  double needle_angle_deg = 0.0;  ///< each needle's angle from vertical
  double lift_mm = 0.0;        ///< how far the claw has risen since the grip (>= 0)
};

/// The seedling in one cell, drawn once per cell from the run's seeded generator.
struct Seedling {
  bool present = true;          ///< cells can be empty (HU et al. 2022: 138-141 of 144)
  double moisture_pct = 40.0;   ///< substrate moisture, % wet basis
  double height_mm = 50.0;      ///< shoot height above the plug
  double root_binding = 1.0;    ///< 1 = nominal root mass holding the plug together
  double offset_x_mm = 0.0;     ///< stem off the cell centre, across the row
  double offset_y_mm = 0.0;     ///< along the row
  std::uint64_t seed = 0;       ///< per-cell stream for models that draw (DEM packing)
};

/// What the machine did to the cell during one pick.
struct PickConditions {
  int tray_cells = 72;                  ///< 72, 105 or 128
  double cell_top_mm = 42.0;            ///< cell opening, square side
  double cell_bottom_mm = 18.5;         ///< cell floor, square side
  double cell_depth_mm = 44.0;
  double needle_diameter_mm = 2.0;
  std::vector<NeedleSample> path;       ///< insertion, clamp and lift, in time order
  double insertion_depth_mm = 0.0;      ///< deepest tip depth reached (I_d)
  double clamp_start_depth_mm = 0.0;    ///< tip depth when the needles began to close (C_i)
  double insertion_speed_mm_s = 0.0;    ///< mean tip speed while entering (I_v)
};

struct PickOutcome {
  bool lifted = false;             ///< came out of the cell with the claw
  bool broken = false;             ///< lifted but crumbled (mass lost above threshold)
  double mass_lost_fraction = 0.0;
  double pull_out_force_n = 0.0;   ///< force needed to draw the plug from the cell
  double grip_force_n = 0.0;       ///< what the needles could hold (analytic: eq. 13)
  double root_damage = 0.0;        ///< fraction of root bonds broken, 0..1
  double release_speed_mm_s = 0.0; ///< plug's downward speed leaving the needles at the drop
  double release_delay_s = 0.0;    ///< needles opening to the plug leaving them (0: at once)
  bool stuck_on_needles = false;   ///< the plug did not come off the opened needles
};

class PlugModel {
 public:
  virtual ~PlugModel() = default;
  virtual std::string name() const = 0;
  /// Decide one cell. Must be a pure function of its arguments (determinism: any random
  /// draw comes from `seedling.seed`).
  virtual PickOutcome pick(const PickConditions& conditions, const Seedling& seedling) = 0;
  /// Decide a whole row; the default calls pick() in order. Implementations may run the
  /// cells in parallel but must return what sequential pick() calls would.
  virtual std::vector<PickOutcome> pick_row(std::span<const PickConditions> conditions,
                                            std::span<const Seedling> seedlings);
};

}  // namespace rowfeed::plant
