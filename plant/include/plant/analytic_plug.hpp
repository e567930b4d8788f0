#pragma once
/// \file The analytic plug model (`--plug analytic`): TIAN et al. 2023 eqs. (9)-(13) applied to what
/// the needles actually did in the cell.
///
/// Clamping deformation: the needles enter the plug at the tip gap they had at the surface
/// and converge to the final gap; the compression of the plug grows along each needle from
/// about zero at the surface to x_tip = gap_at_entry - gap_final at the tips. The plug's
/// resisting force is the mean of TIAN et al. 2023's measured curve F(u) = 0.0650 u^3 - 0.6742 u^2 +
/// 3.6020 u - 0.7548 over that profile, scaled by the plug's root binding. The grip it gives
/// (eq. 13) is F_L = 2 F S_J (mu cos a + sin a) / S_Y with S_J growing with depth (160 mm^2 at
/// 40 mm, TIAN et al. 2023), a the final needle angle, mu = 0.52 (HU et al. 2022), S_Y = 1417.5 mm^2.
/// Lifted when F_L exceeds the plug's pull-out force, drawn per seedling around the
/// measured values (largest of HU et al. 2022's trial: 2.443 N) and scaled for smaller cells by the
/// size of the cell wall the plug holds to.
///
/// Breakage: a damage index from the compression (x_tip against a crushing deformation that
/// scales with root binding and moisture: dry substrate crumbles, wet is soft) and from
/// needle tips reaching the root mat at the cell floor (TIAN et al. 2023: at 40 mm depth plugs are
/// damaged). Broken when it exceeds 1.
#include <nlohmann/json_fwd.hpp>

#include "plant/plug_model.hpp"

namespace rowfeed::plant {

struct AnalyticPlugParams {
  double friction = 0.52;              ///< needle-plug, HU et al. 2022
  double compressed_area_mm2 = 1417.5; ///< S_Y, TIAN et al. 2023
  double grip_area_per_mm_mm2 = 4.0;   ///< S_J per mm of depth: 160 mm^2 at 40 mm, TIAN et al. 2023
  double pull_out_mean_n = 1.9;        ///< at 40 % moisture; HU et al. 2022's largest 2.443 N ~ mean + 2.7 sd
  double pull_out_cv = 0.10;           // assumption
  double pull_out_per_10pct_moisture = 0.08;  ///< wetter plugs stick to the cell (assumption)
  double crush_deformation_mm = 20.0;  ///< x_tip that crushes a nominal plug (assumption)
  double strength_cv = 0.08;           // assumption
  double best_moisture_pct = 45.0;     ///< cohesion peaks between TIAN et al. 2023's 30-50 % (assumption)
  double moisture_width_pct = 30.0;    ///< strength falls by half this far from the best
  double plug_height_mm = 43.96;       ///< HU et al. 2022: 43.27-44.65 mm
  double plug_height_spread_mm = 0.69;
  double floor_clearance_mm = 6.0;     ///< tips closer than this to the floor tear the root mat
  static AnalyticPlugParams from_json(const nlohmann::json& j, const std::string& where);
};

/// The plug's compression force for deformation x_mm (TIAN et al. 2023 eq. 12), N.
double plug_compression_force_n(double x_mm);
/// Mean of eq. 12 over a deformation growing linearly from 0 to x_tip_mm, N (>= 0).
double plug_mean_compression_force_n(double x_tip_mm);
/// TIAN et al. 2023 eq. (13): the pull the needles can hold, F_L = 2 F S_J (mu cos a + sin a) / S_Y, N.
double grip_force_n(double compression_force_n, double grip_area_mm2, double alpha_deg, double friction,
                    double compressed_area_mm2);

/// HU et al. 2022 eqs. (2)-(3) solved for what a pick needs: the clamping force F_1 and the
/// clamping deformation x that hold the largest measured pull-out force at insertion depth
/// I_d (its Table 1). F = 2 F_1 A_1 (mu cos a' + sin a') / A_2, F_1 = 0.06502 x^3 - 0.6742 x^2
/// + 3.602 x - 0.7548, A_1 = 135 + 5 (I_d - 27) mm^2 (135-180 mm^2 for 27-36 mm).
struct ClampingRequirementParams {
  double pull_out_n = 2.443;           ///< HU 2022: the largest pull-out force measured
  double compressed_area_mm2 = 1260.0; ///< A_2, HU 2022 (the plug's largest section)
  double friction = 0.52;              ///< mu, HU 2022
  /// a', inferred: HU 2022 does not print the angle it used in eq. (2). Its Table 1 has
  /// F_1 A_1 = 3525.6 +- 0.9 N mm^2 at every depth, i.e. mu cos a' + sin a' = 0.4365, which
  /// mu = 0.52 gives at a' = -4.688 deg (the least-squares fit to its ten rows). Its Table 2
  /// angle (11 deg) would give 0.701, and F_1 38 % lower than printed.
  double clamp_angle_deg = -4.688;
};
struct ClampingRequirement {
  double grip_area_mm2 = 0.0;        ///< A_1
  double compression_force_n = 0.0;  ///< F_1, the force the plug must resist
  double deformation_mm = 0.0;       ///< x, the clamping deformation that gives F_1 (eq. 3)
};
/// Throws std::invalid_argument when the depth gives no grip area or F_1 is beyond eq. (3)'s
/// reach below 15 mm of deformation.
ClampingRequirement clamping_requirement(double insertion_depth_mm, const ClampingRequirementParams& p = {});
/// HU 2022 eq. (3), N: F_1(x), x in mm.
double hu2022_compression_force_n(double x_mm);

class AnalyticPlugModel : public PlugModel {
 public:
  explicit AnalyticPlugModel(AnalyticPlugParams p = {}) : p_(p) {}
  std::string name() const override { return "analytic"; }
  PickOutcome pick(const PickConditions& c, const Seedling& s) override;
  const AnalyticPlugParams& params() const { return p_; }

 private:
  AnalyticPlugParams p_;
};

}  // namespace rowfeed::plant
